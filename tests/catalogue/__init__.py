"""The catalogue of bad inputs and faults: what a user can get wrong, and what the tool does.

One module per area (``robot_files``, ``arguments``, ...), each defining ``CASES``, a list of
:class:`Case`. ``tests/test_catalogue.py`` runs every case through the real command line and
asserts its expected exit code, message and files; ``scripts/reliability_report.py`` runs the
same cases and writes ``docs/reliability.md`` from what the tool did. Add a case here (in the
module of its area) rather than as a one-off test, so the report lists it.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TWO_LINK = ROOT / "robots" / "two_link.urdf"

MODULES = {"tdefx-sim": "tdefx_pin", "tdefx-sweep": "tdefx_pin.sweep.cli"}
PROGRAMS = {name: [sys.executable, "-m", module] for name, module in MODULES.items()}

# ``python -m MODULE ARGS`` as runpy does it (the same __main__, sys.argv and exit code), and at
# the end a note in the file OUT: "engine" when the run chose the kernels' mode (compiled or plain
# Python: tdefx_pin.engine.jit decides it when the first kernel module loads), "none" when it
# ended before that, so that TDEFX_PIN_FAST cannot have changed what it did.
_PROBE = """
import runpy, sys
out, module = sys.argv.pop(1), sys.argv.pop(1)
try:
    runpy.run_module(module, run_name="__main__", alter_sys=True)
finally:
    jit = sys.modules.get("tdefx_pin.engine.jit")
    with open(out, "w") as f:
        f.write("engine" if jit is not None and jit._mode else "none")
"""


@dataclass(frozen=True)
class Outcome:
    """What one run of a case did: exit code, output, and how long it took [s]."""

    returncode: int
    stdout: str
    stderr: str
    seconds: float


@dataclass(frozen=True)
class Case:
    """One bad input or fault and the behaviour the tool promises for it.

    Attributes:
        id: Short unique name (``pytest -k`` and the report use it).
        what: The input or fault, in words, for the report.
        args: Command line after the program name. ``{tmp}`` is the case's own empty folder,
            ``{two_link}`` the paper's arm.
        program: ``tdefx-sim`` or ``tdefx-sweep``.
        files: Files to create in ``{tmp}`` before the run (relative path → bytes).
        exit: Expected exit code (2 bad input, 3 diverged or interrupted, 0 ok).
        message: A substring the tool's stderr must contain.
        kept: What the tool keeps or writes, in words, for the report.
        check: Further assertions on the case folder after the run (raise AssertionError).
        driver: Runs the case itself (signals, races, concurrent runs) and returns its
            :class:`Outcome`; default: run the command line once and wait.
        timeout: Seconds before the case counts as a hang.
        known_issue: A bug this case exposes that is not fixed yet (the case is skipped with this
            text as the reason, and the report lists it); empty for a case that must pass.
        compiled_only: The case is about the compiled engine (the batch backend batches only
            compiled kernels; plain Python sends every run to the process backend).
        before_engine: The tool finds the fault before any engine kernel loads (while reading
            the command line, files and settings), so the case does the same with and without
            numba: the ``TDEFX_PIN_FAST=0`` suite skips it, and the compiled suite checks that
            it really never loads a kernel. Set by :func:`ends_before_the_engine`.
    """

    id: str
    what: str
    args: tuple[str, ...] = ()
    program: str = "tdefx-sim"
    files: Mapping[str, bytes] = field(default_factory=dict)
    exit: int = 2
    message: str = ""
    kept: str = "nothing is written"
    check: Callable[[Path], None] | None = None
    driver: Callable[[Case, Path], Outcome] | None = None
    #: A hang detector, not a speed check: a case whose kernels compile cold on a loaded
    #: 2-core machine took more than 120 s (CI, batch-diverged-run).
    timeout: float = 300.0
    compiled_only: bool = False
    known_issue: str = ""
    before_engine: bool = False

    def argv(self, tmp: Path, probe: Path | None = None) -> list[str]:
        """The full command line of this case in folder ``tmp``.

        With ``probe``, the same program run through :data:`_PROBE`, which writes to the file
        ``probe`` whether the run loaded the engine's kernels.
        """
        fill = {"tmp": str(tmp), "two_link": str(TWO_LINK)}
        args = [a.format(**fill) for a in self.args]
        if probe is None:
            return [*PROGRAMS[self.program], *args]
        return [sys.executable, "-c", _PROBE, str(probe), MODULES[self.program], *args]


def run_command(case: Case, tmp: Path, probe: Path | None = None) -> Outcome:
    """Run ``case``'s command line once in ``tmp`` (the default driver); ``probe``: see argv."""
    start = time.perf_counter()
    proc = subprocess.run(
        case.argv(tmp, probe), cwd=tmp, capture_output=True, text=True, timeout=case.timeout,
        check=False, env={**os.environ, "COLUMNS": "200"},
    )  # fmt: skip
    return Outcome(proc.returncode, proc.stdout, proc.stderr, time.perf_counter() - start)


def printing(driver: Callable[[Case, Path], Outcome], text: str) -> Callable[[Case, Path], Outcome]:
    """``driver``, failed (exit 99) unless the run printed ``text`` on stdout."""

    def checked(case: Case, tmp: Path) -> Outcome:
        out = driver(case, tmp)
        if text in out.stdout:
            return out
        return Outcome(99, out.stdout, f"{out.stderr}\n(stdout lacks {text!r})", out.seconds)

    return checked


def record_arm_run(tmp: Path) -> Outcome:
    """Copy the paper's arm to ``{tmp}/arm/arm.urdf`` and record a 5 ms run of it into ``{tmp}/o``.

    The first step of the drivers that then move, copy or edit a recorded run folder.
    """
    (tmp / "arm").mkdir()
    shutil.copyfile(TWO_LINK, tmp / "arm" / "arm.urdf")
    first = Case(id="recorded-arm-run", what="the run a case then moves or edits", exit=0,
                 args=("{tmp}/arm/arm.urdf", "--duration", "0.005", "--quiet", "--out",
                       "{tmp}/o"))  # fmt: skip
    return run_command(first, tmp)


def run_case(case: Case, tmp: Path, probe: Path | None = None) -> Outcome:
    """Create the case's files in ``tmp``, run it, and return what happened.

    ``probe`` (a case run by the default driver only): see :meth:`Case.argv`.
    """
    for name, content in case.files.items():
        path = tmp / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content)
    if probe is not None:
        if case.driver is not None:
            raise ValueError(f"case {case.id} has its own driver: it cannot be probed")
        return run_command(case, tmp, probe)
    return (case.driver or run_command)(case, tmp)


def ends_before_the_engine(cases: list[Case], *, but: tuple[str, ...] = ()) -> list[Case]:
    """Mark ``cases`` as :attr:`Case.before_engine`, but for the ids in ``but`` and the cases
    with a driver of their own (signals, races: they always run in both modes).

    Raises:
        ValueError: An id in ``but`` is not one of ``cases``.
    """
    unknown = sorted(set(but) - {c.id for c in cases})
    if unknown:
        raise ValueError(f"ends_before_the_engine: no case {unknown} here")
    return [c if c.id in but or c.driver is not None else replace(c, before_engine=True)
            for c in cases]  # fmt: skip


def problems(case: Case, outcome: Outcome, tmp: Path) -> list[str]:
    """What in ``outcome`` breaks the case's promise (empty when it holds)."""
    out: list[str] = []
    if outcome.returncode != case.exit:
        out.append(f"exit {outcome.returncode}, expected {case.exit}")
    if case.message and case.message not in outcome.stderr:
        out.append(f"stderr lacks {case.message!r}")
    if "Traceback" in outcome.stderr + outcome.stdout:
        out.append("printed a traceback")
    if case.exit == 2 and len(outcome.stderr.strip().splitlines()) > 2:
        out.append(f"{len(outcome.stderr.strip().splitlines())} lines on stderr, expected one")
    if case.check is not None and not out:
        try:
            case.check(tmp)
        except AssertionError as exc:
            out.append(f"check failed: {exc}")
    return out


def all_cases() -> list[Case]:
    """Every case of every area module in this package, in module order."""
    cases: list[Case] = []
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{__name__}.{info.name}")
        cases.extend(getattr(module, "CASES", []))
    ids = [c.id for c in cases]
    dupes = sorted({i for i in ids if ids.count(i) > 1})
    if dupes:
        raise ValueError(f"duplicate case ids in the catalogue: {dupes}")
    return cases


def area_of(case: Case) -> str:
    """The area module a case comes from (its report section)."""
    for info in pkgutil.iter_modules(__path__):
        module = importlib.import_module(f"{__name__}.{info.name}")
        if case in getattr(module, "CASES", []):
            return (module.__doc__ or info.name).strip().splitlines()[0]
    return "other"
