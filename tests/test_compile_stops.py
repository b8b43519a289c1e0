"""A stop that lands while numba compiles, inside one of its ctypes callbacks, still stops.

LLVM hands each compiled module's machine code to numba through a ctypes callback. A
``KeyboardInterrupt`` raised there (Ctrl-C's default handler, a stop handler of the command
line) cannot propagate: Python passed it to ``sys.unraisablehook`` and the callback returned as
if done. numba then failed later in the same compile (``RuntimeError: no compiled object yet``
when it cached the kernel: a SIGHUP at a random moment of tdefx-sim's first run ended in that
traceback and exit 1 in 3 of 40 tries), or finished with the stop forgotten: simulate() under
Python's own Ctrl-C handler ran to its end, and tdefx-sim stopped only at the loop's first
check, one line more than its one. ``tdefx_pin.stop.stops_swallowed_in_compiles`` keeps such
a stop and raises it when the compile ends, in place of any failure it caused.
"""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tdefx_pin.engine.jit import compiled
from tdefx_pin.stop import clear_stop, request_stop, stops_swallowed_in_compiles

REPO = Path(__file__).resolve().parents[1]

_CALLBACK = ctypes.CFUNCTYPE(None)


def _swallowed(exc: BaseException) -> None:
    """Raise ``exc`` inside a ctypes callback, where Python swallows it (as in numba's)."""

    def raises() -> None:
        raise exc

    _CALLBACK(raises)()


def test_a_stop_swallowed_in_a_callback_is_raised_in_place_of_the_failure_it_caused(capfd):
    stop = KeyboardInterrupt("the stop")
    with pytest.raises(KeyboardInterrupt) as raised, stops_swallowed_in_compiles():
        _swallowed(stop)
        raise RuntimeError("no compiled object yet")  # what numba raised next
    assert raised.value is stop
    assert raised.value.__suppress_context__  # not chained to numba's failure
    assert capfd.readouterr().err == ""  # Python printed nothing ("Exception ignored ...")


def test_a_stop_swallowed_in_a_compile_that_then_succeeded_is_raised_at_its_end():
    stop = KeyboardInterrupt("the stop")
    done = []
    with pytest.raises(KeyboardInterrupt) as raised, stops_swallowed_in_compiles():
        _swallowed(stop)
        done.append(True)
    assert done == [True] and raised.value is stop


def test_other_unraisable_exceptions_still_reach_the_hook_there_was(monkeypatch):
    seen: list[BaseException | None] = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(u.exc_value))
    problem = ValueError("not a stop")
    with stops_swallowed_in_compiles():
        _swallowed(problem)
    assert seen == [problem]
    assert sys.unraisablehook is not None and sys.unraisablehook.__name__ == "<lambda>"


def test_a_failure_without_a_stop_is_that_failure():
    with pytest.raises(RuntimeError, match="a real failure"), stops_swallowed_in_compiles():
        raise RuntimeError("a real failure")


def test_a_failure_while_a_stop_was_requested_is_the_stop():
    """The command line's handlers set the flag before they raise: the failure is the stop's."""
    request_stop()
    try:
        with pytest.raises(KeyboardInterrupt), stops_swallowed_in_compiles():
            raise RuntimeError("no compiled object yet")
    finally:
        clear_stop()


# A stop sent from inside numba's object-code callback of the stage-1 entry kernel: it lands
# in the callback, where Python swallows it (the moment of the random SIGHUP, on cue).
_LAND_IN_CALLBACK = """\
import os, signal
from numba.core import codegen

_hook = codegen.JITCodeLibrary._object_compiled_hook.__func__


def _hook_with_a_stop(cls, ll_module, buf):
    if "stage1_" in ll_module.name and not os.path.exists(os.environ["LANDED"]):
        open(os.environ["LANDED"], "w").write(ll_module.name)
        os.kill(os.getpid(), getattr(signal, os.environ["STOP_SIGNAL"]))
    return _hook(cls, ll_module, buf)


codegen.JITCodeLibrary._object_compiled_hook = classmethod(_hook_with_a_stop)
"""

_API_RUN = """\
import tdefx_pin as tp

try:
    tp.simulate(tp.load_robot("two_link"), tp.TDEFxFSMC(), "uncertain", duration=0.05)
except tp.RunInterrupted as stop:
    print("RunInterrupted", stop.result)
"""


def _with_a_stop_in_the_callback(tmp_path: Path, signame: str, args: list[str]):
    hooks = tmp_path / "hooks"
    hooks.mkdir()
    (hooks / "sitecustomize.py").write_text(_LAND_IN_CALLBACK)
    landed = tmp_path / "landed.txt"
    path = [str(hooks), *filter(None, [os.environ.get("PYTHONPATH")])]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(path), "LANDED": str(landed),
           "STOP_SIGNAL": signame, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}  # fmt: skip
    proc = subprocess.run([sys.executable, *args], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=600, check=False)  # fmt: skip
    assert landed.exists(), "the stop was not sent from numba's callback: no test"
    return proc


@pytest.mark.skipif(not compiled(), reason="needs the compiled engine (numba)")
def test_a_sighup_swallowed_in_the_first_compile_stops_tdefx_sim_with_exit_3(tmp_path):
    proc = _with_a_stop_in_the_callback(
        tmp_path, "SIGHUP",
        ["-m", "tdefx_pin", str(REPO / "robots" / "two_link.urdf"), "--out", str(tmp_path / "o")],
    )  # fmt: skip
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr
    assert proc.stderr.splitlines()[-1:] == ["tdefx-sim: interrupted (SIGHUP)"], proc.stderr


@pytest.mark.skipif(not compiled(), reason="needs the compiled engine (numba)")
def test_a_ctrl_c_swallowed_in_the_first_compile_raises_run_interrupted_from_simulate(tmp_path):
    """Python's own Ctrl-C handler (a notebook's): simulate() raises RunInterrupted, no result."""
    proc = _with_a_stop_in_the_callback(tmp_path, "SIGINT", ["-c", _API_RUN])
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "RunInterrupted None\n"
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr
