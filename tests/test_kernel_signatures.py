"""Short kernel signatures (issue 21 item 3): named layouts instead of long positional lists.

An AST walk over ``tdefx_pin/``: no ``@kernel`` function takes more than
:data:`MAX_KERNEL_PARAMETERS` parameters and no call passes more than
:data:`MAX_POSITIONAL` positional arguments. The engine's shared buffers are named layouts
declared once (the workspace's slots and rows, :class:`~tdefx_pin.engine.batch.BatchArrays`,
:class:`~tdefx_pin.engine.sensing.SensorInput`), and the kernels that take them still compile
in numba's nopython mode, cached on disk, without reference counting.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from tdefx_pin import engine

PACKAGE = Path(__file__).resolve().parents[1] / "tdefx_pin"
MAX_KERNEL_PARAMETERS = 8
MAX_POSITIONAL = 10
#: The run path's switches a kernel may take besides (friction, elastic joints, drive stages).
MAX_PATH_ARGUMENTS = 3

#: Calls over the limit allowed on purpose, as (file relative to tdefx_pin/, the called name):
#: none (simulator.py's PreparedRun took 12 positional arguments; it is keyword-only now).
KNOWN: set[tuple[str, str]] = set()


def _is_kernel(decorator: ast.expr) -> bool:
    """``@kernel``, ``@kernel(...)``, ``@jit.kernel`` or ``@jit.kernel(...)``."""
    target = decorator.func if isinstance(decorator, ast.Call) else decorator
    if isinstance(target, ast.Name):
        return target.id == "kernel"
    return isinstance(target, ast.Attribute) and target.attr == "kernel"


def _path_arguments(fn: ast.FunctionDef) -> int:
    """The parameters defaulting to ``WITH``: the run path's compile-time switches.

    They are not data (tdefx_pin.engine.jit: ``None`` prunes a part of the engine before
    numba types it, so a run without friction never compiles its kernels), so they are not
    part of the positional list this test bounds; :data:`MAX_PATH_ARGUMENTS` bounds them.
    """
    defaults = fn.args.defaults
    return sum(isinstance(d, ast.Name) and d.id == "WITH" for d in defaults)


def _parameters(fn: ast.FunctionDef) -> int:
    """The data parameters of ``fn``: every parameter but the path arguments."""
    a = fn.args
    every = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + bool(a.vararg) + bool(a.kwarg)
    return every - _path_arguments(fn)


def scan(source: str, where: str) -> tuple[list[str], list[tuple[str, str, str]], list[str]]:
    """(kernels over the limit, calls over the limit as (file, callee, text), every kernel)."""
    kernels, calls, seen = [], [], []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.FunctionDef) and any(map(_is_kernel, node.decorator_list)):
            seen.append(node.name)
            count = _parameters(node)
            if count > MAX_KERNEL_PARAMETERS:
                kernels.append(f"{where}:{node.lineno} kernel {node.name} takes {count} parameters")
            if _path_arguments(node) > MAX_PATH_ARGUMENTS:
                kernels.append(f"{where}:{node.lineno} kernel {node.name} takes "
                               f"{_path_arguments(node)} path arguments")  # fmt: skip
        if isinstance(node, ast.Call) and len(node.args) > MAX_POSITIONAL:
            callee = ast.unparse(node.func).rsplit(".", 1)[-1]
            text = f"{where}:{node.lineno} {ast.unparse(node.func)}(...)"
            calls.append((where, callee, f"{text} passes {len(node.args)} positional arguments"))
    return kernels, calls, seen


def scan_package(root: Path = PACKAGE) -> tuple[list[str], list[tuple[str, str, str]], list[str]]:
    kernels, calls, seen = [], [], []
    for path in sorted(root.rglob("*.py")):
        k, c, s = scan(path.read_text(encoding="utf-8"), path.relative_to(root).as_posix())
        kernels += k
        calls += c
        seen += s
    return kernels, calls, seen


def test_the_walk_sees_the_engines_kernels():
    """Not a vacuous walk: it finds the kernels of the engine and the laws."""
    _, _, seen = scan_package()
    assert {"sense", "batch_step", "batch_stage1", "control_step", "stage2", "law"} <= set(seen)
    assert len(seen) > 50


def test_the_walk_flags_a_long_kernel_and_a_long_call():
    src = (
        "@kernel(inline=True)\ndef k9(a, b, c, d, e, f, g, h, i):\n    pass\n"
        "@jit.kernel\ndef k8(a, b, c, d, e, f, g, *h):\n    pass\n"
        "@kernel\ndef k8p(a, b, c, d, e, f, g, h, x=WITH, y=WITH, z=WITH):\n    pass\n"
        "@kernel\ndef p4(a, w=WITH, x=WITH, y=WITH, z=WITH):\n    pass\n"
        "def plain(a, b, c, d, e, f, g, h, i, j, k):\n    pass\n"
        "plain(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, k=11)\n"
        "x.plain(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11)\n"
    )
    kernels, calls, seen = scan(src, "toy.py")
    assert seen == ["k9", "k8", "k8p", "p4"]
    assert kernels == ["toy.py:2 kernel k9 takes 9 parameters",  # the def line
                       "toy.py:11 kernel p4 takes 4 path arguments"]  # fmt: skip
    assert [(c[0], c[1]) for c in calls] == [("toy.py", "plain")]
    assert "passes 11 positional" in calls[0][2]


def test_no_kernel_takes_more_than_8_parameters():
    kernels, _, _ = scan_package()
    assert not kernels, "kernels with long positional lists:\n" + "\n".join(kernels)


def test_no_call_passes_more_than_10_positional_arguments():
    _, calls, _ = scan_package()
    over = [text for where, callee, text in calls if (where, callee) not in KNOWN]
    assert not over, "calls with long positional lists:\n" + "\n".join(over)


@pytest.mark.skipif(not engine.compiled(), reason="numba is not in use (TDEFX_PIN_FAST=0)")
def test_the_named_layout_kernels_compile_nopython_cached_without_refcounts():
    """The kernels that take a named tuple (the batch's arrays, the sensor's inputs) are numba
    dispatchers in nopython mode with a disk cache and without reference counting; the batch's
    entry kernels for its path, which call the ``batch_*`` kernels, are compiled for the loops'
    types by a batch's warm-up (which runs them)."""
    from tdefx_pin.engine import batch, sensing
    from tdefx_pin.spec import RunSpec
    from tdefx_pin.sweep import SweepSpec, parse_axis, plan_sweep
    from tdefx_pin.sweep.batch import prepare_engine
    from tdefx_pin.sweep.worker import spec_robot

    from .conftest import TWO_LINK

    plan = plan_sweep(SweepSpec(str(TWO_LINK), [parse_axis("alpha=0.5,0.6")],
                                simulation={"duration": 0.002}))  # fmt: skip
    specs = [RunSpec.from_dict(task.spec) for task in plan.tasks]
    loop = batch.BatchLoop([prepare_engine(s, spec_robot(s))[1] for s in specs])
    assert isinstance(loop.B, batch.BatchArrays)
    out = loop.run()
    assert [o.done for o in out.outcomes] == [20, 20]
    entries = list(batch.batch_entries(loop.path).values())  # what Python calls
    assert len(entries) == 5
    for k in entries:  # the inner kernels are compiled into them (or their cache)
        assert k.signatures, k  # compiled (or loaded from the cache) for the batch's types
    kernels = [sensing.sense, sensing._read, batch.batch_step, batch.batch_stage1,
               batch.batch_stage2, batch.batch_stage3, batch.batch_log, *entries]  # fmt: skip
    for k in kernels:
        assert k.targetoptions.get("nopython") is True, k
        assert k.targetoptions.get("_nrt") is False, k
        # numba's FunctionCache, a write fault of which is a warning (engine/kernel_cache.py)
        assert [c.__name__ for c in type(k._cache).__mro__[:2]] == [
            "FaultTolerantCache",
            "FunctionCache",
        ], k
