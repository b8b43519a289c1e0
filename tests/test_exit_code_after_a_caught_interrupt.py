"""A Ctrl-C the program caught does not turn its exit code into death by SIGINT.

CPython notes an interrupt that leaves code run from a string (``exec`` of a string: a
dataclass being made, a lazily imported module that makes functions so) even when the program
catches it further up, and under ``python -m`` then ends itself by SIGINT as it exits (exit -2,
130 in a shell) after the program returned its own code. A batch sweep stopped by Ctrl-C on a
loaded machine ended so (the catalogue case ``batch-interrupted``, once in a few runs). Each
program's ``main`` clears that note as it returns
(:func:`tdefx_pin.launch.forget_caught_interrupts`). Staged here deterministically: every
``print`` of the program first runs such a caught interrupt, so the last one comes after the
program's own work.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from .conftest import TWO_LINK

#: ``print`` that first runs a caught interrupt (a module of its own: runpy replaces the
#: program's ``__main__``, and code may look a function up by its module).
STAGED_PRINT = """
import builtins

real = builtins.print


def staged(*args, **kwargs):
    try:
        exec("raise KeyboardInterrupt")  # an interrupt caught as it left code run from a string
    except KeyboardInterrupt:
        pass
    real(*args, **kwargs)


builtins.print = staged
"""
STAGED_MAIN = """
import runpy, sys

import staged_print

runpy.run_module(sys.argv.pop(1), run_name="__main__", alter_sys=True)
"""


@pytest.mark.parametrize(
    ("module", "args"),
    [
        ("tdefx_pin.sweep.cli", [str(TWO_LINK), "--vary", "initial_error_scale=1,2", "--dry-run"]),
        ("tdefx_pin.sweep", [str(TWO_LINK), "--vary", "initial_error_scale=1,2", "--dry-run"]),
        ("tdefx_pin", [str(TWO_LINK), "--duration", "0.01"]),
    ],
)
def test_the_exit_code_is_the_programs_after_a_caught_interrupt(tmp_path, module, args):
    (tmp_path / "staged_print.py").write_text(STAGED_PRINT)
    (tmp_path / "staged_main.py").write_text(STAGED_MAIN)
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    argv = [sys.executable, "-m", "staged_main", module, *args, "--out", str(tmp_path / "o")]
    proc = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert proc.stdout.strip(), "the program printed nothing: the staging did not happen"
