"""Tests reach the package through its public names, but for a short, explained white-box list.

Read from the test sources with :mod:`ast` (nothing is imported). A reference to a private name
of ``tdefx_pin`` is any of:

- ``from tdefx_pin.x import _y``, or any import from a private module (``tdefx_pin._mass``,
  ``tdefx_pin.laws._math``), or ``import tdefx_pin._x``;
- ``m._y`` where ``m`` is a name a ``tdefx_pin`` import bound (a module, class or function);
- ``setattr``-style calls on such a name with a literal private attribute
  (``monkeypatch.setattr(module, "_y", ...)``), and ``monkeypatch.setattr("tdefx_pin.x._y", ...)``.

A test that needs a private helper should test through the public function, or the helper
should become public when it is a real concept. What stays white-box is listed in
:data:`WHITE_BOX`, each with its reason (mostly fault injection: a write that fails halfway, a
signal at one precise step, which no public entry point can stage).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

TESTS = Path(__file__).resolve().parent

#: Private names tests may reach, by qualified name, each with why no public path serves.
WHITE_BOX: dict[str, str] = {
    # fault injection: the writer fails after writing part of the file (full disk, Ctrl-C)
    "tdefx_pin.result._write_npz": "a save that fails mid-file",
    "tdefx_pin.result._DIGEST_COMMENT": "a forged file written as the writer writes it",
    "tdefx_pin.run_dir._fsync_dir": "an fsync of the folder that fails",
    "tdefx_pin.run_dir._check_target": "a link planted between the check and the write",
    "tdefx_pin.engine.runner.Engine._attach_energy": "the payload's energy left out on purpose",
    "tdefx_pin.cli._view": "a second run started while the viewer holds the first",
    "tdefx_pin.cli._run": "a SIGTERM swallowed after the run's last stop check",
    "tdefx_pin.cli._release_out": "a stop signal while main cleans up after the run",
    "tdefx_pin.simulator._score": "a stop signal while a finished run is scored",
    # what an Axes records for the overlay check: the label drawn is compared with it
    "tdefx_pin.plotting._SHOWS_ATTR": "the (panel, joint, unit) an Axes keeps for overlays",
    # the batch backend's pool, shards and signal window (its own tests stage a worker's death)
    "tdefx_pin.sweep.batch._ShardPool": "a shard pool whose worker dies",
    "tdefx_pin.sweep.batch._THREADED": "the threaded pool forced on",
    "tdefx_pin.sweep.batch._shards": "the split of runs into shards, checked exactly",
    "tdefx_pin.sweep.cli._signals_stop": "a signal inside the backend's stop window",
    "tdefx_pin.sweep.output._cells": "a line of 2e6 cells refused unparsed, no file written",
    # kernels: the plain-Python body and the compile switch, held to the compiled ones
    "tdefx_pin.laws._math": "the laws' shared kernel math, unit-tested term by term",
    "tdefx_pin.engine.soe._advance_vectorised": "the numpy step the kernel's plain body runs",
    "tdefx_pin.engine.jit._disabled_by_env": "TDEFX_PIN_FAST read at import",
    "tdefx_pin.engine.sensing._read": "an inner kernel's compile options (nopython, no NRT)",
    # generated tables: the lazy import map, the robot record (a faked upgrade)
    "tdefx_pin._WHERE": "every public name resolves through the lazy map",
    "tdefx_pin._robot_status": "a record made with another example-robot-data",
}


def _private(part: str) -> bool:
    return part.startswith("_") and not part.startswith("__")


def _bound_names(tree: ast.AST) -> dict[str, str]:
    """Local name -> the qualified ``tdefx_pin`` object a test file's imports bind to it."""
    bound: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "tdefx_pin":
                    bound[a.asname or "tdefx_pin"] = a.name if a.asname else "tdefx_pin"
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("tdefx_pin"):
            for a in node.names:
                bound[a.asname or a.name] = f"{node.module}.{a.name}"
    return bound


def _imports(tree: ast.AST) -> Iterator[tuple[int, str]]:
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("tdefx_pin") and any(map(_private, a.name.split("."))):
                    yield node.lineno, a.name
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("tdefx_pin"):
            module = str(node.module)
            private_module = next((i for i, p in enumerate(module.split(".")) if _private(p)), -1)
            for a in node.names:
                if private_module >= 0:
                    yield node.lineno, ".".join(module.split(".")[: private_module + 1])
                elif _private(a.name):
                    yield node.lineno, f"{module}.{a.name}"


def _reads(tree: ast.AST, bound: dict[str, str]) -> Iterator[tuple[int, str]]:
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and _private(node.attr)
                and isinstance(node.value, ast.Name) and node.value.id in bound):  # fmt: skip
            yield node.lineno, f"{bound[node.value.id]}.{node.attr}"
        if not isinstance(node, ast.Call) or not node.args:
            continue
        first = node.args[0]
        second = node.args[1] if len(node.args) > 1 else None
        if (isinstance(first, ast.Name) and first.id in bound and isinstance(second, ast.Constant)
                and isinstance(second.value, str) and _private(second.value)):  # fmt: skip
            yield node.lineno, f"{bound[first.id]}.{second.value}"
        if (isinstance(first, ast.Constant) and isinstance(first.value, str)
                and first.value.startswith("tdefx_pin.") and " " not in first.value
                and isinstance(node.func, ast.Attribute) and node.func.attr == "setattr"
                and _private(first.value.rsplit(".", 1)[-1])):  # fmt: skip
            yield node.lineno, first.value


def private_references(source: str) -> list[tuple[int, str]]:
    """``(line, qualified private name)`` of every reference of ``source`` to one."""
    tree = ast.parse(source)
    return sorted(set(_imports(tree)) | set(_reads(tree, _bound_names(tree))))


def _white_box(name: str) -> bool:
    """Whether ``name`` is a listed white-box name or lies inside one (a private module)."""
    return any(name == w or name.startswith(f"{w}.") for w in WHITE_BOX)


def test_no_test_reaches_a_private_name_outside_the_white_box_list():
    found = [
        f"{path.relative_to(TESTS.parent)}:{line}: {name}"
        for path in sorted(TESTS.rglob("*.py"))
        for line, name in private_references(path.read_text(encoding="utf-8"))
        if not _white_box(name)
    ]
    assert not found, "test through the public function, or list it in WHITE_BOX:\n" + "\n".join(
        found
    )


def test_every_white_box_entry_is_still_used():
    used = {
        name
        for path in sorted(TESTS.rglob("*.py"))
        for _, name in private_references(path.read_text(encoding="utf-8"))
    }
    stale = [w for w in WHITE_BOX if not any(n == w or n.startswith(f"{w}.") for n in used)]
    assert not stale, f"no test reaches these any more: drop them from WHITE_BOX: {stale}"


def test_the_checker_finds_each_kind_of_reach_in():
    source = """
import tdefx_pin._mass
import tdefx_pin.cli as cli
from tdefx_pin import metrics
from tdefx_pin.laws._math import c1_patch
from tdefx_pin.result import _write_npz, atomic_write
from tdefx_pin.scenarios import Scenario

metrics._row(2, 3)
Scenario._private
cli.main([])
monkeypatch.setattr(cli, "_view", None)
monkeypatch.setattr("tdefx_pin.run_dir._fsync_dir", None)
self._own = 1
"""
    assert [name for _, name in private_references(source)] == [
        "tdefx_pin._mass",
        "tdefx_pin.laws._math",
        "tdefx_pin.result._write_npz",
        "tdefx_pin.metrics._row",
        "tdefx_pin.scenarios.Scenario._private",
        "tdefx_pin.cli._view",
        "tdefx_pin.run_dir._fsync_dir",
    ]
