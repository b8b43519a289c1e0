"""A stop that lands after the control loop, while the result is scored, keeps the result.

Before: ``simulate``/``run_spec`` scored the finished run (divergence, arrays, metrics) with
SIGTERM still stopping the call, so a SIGTERM there escaped as a bare ``TerminatedCall`` (a
``KeyboardInterrupt``) and the whole run was lost. Now the stop waits until the result is
complete and is answered with ``RunInterrupted`` carrying it. Each case runs in a child that
sends itself a real signal from inside the scoring (``simulator._score`` wrapped).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

#: The child: ``_score`` (a step of finish(), after the loop) raises ``SIGNAL`` at itself first.
_PRELUDE = """
import signal
import numpy as np
import tdefx_pin as tp
import tdefx_pin.simulator as simulator
real_score = simulator._score
def score(*args):
    signal.raise_signal(SIGNAL)
    return real_score(*args)
simulator._score = score
robot = tp.load_robot("two_link")
"""


def _child(body: str, sig: str = "SIGTERM") -> subprocess.CompletedProcess[str]:
    code = f"SIGNAL = __import__('signal').{sig}\n" + textwrap.dedent(_PRELUDE)
    code += textwrap.dedent(body)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, check=False)  # fmt: skip


_SIMULATE = """
    try:
        tp.simulate(robot, tp.TDEFxFSMC(), duration=0.05)
        print("finished")
    except tp.RunInterrupted as stop:
        r = stop.result
        print("RunInterrupted", r.status, len(r.t), r.summary["simulated_time"])
        print("metrics", np.all(np.isfinite(r.summary["metrics"]["rms_error"])))
        simulator._score = real_score
        again = tp.simulate(robot, tp.TDEFxFSMC(), duration=0.05)
        print("same", np.array_equal(again.arrays["error"], r.arrays["error"]),
              again.summary["metrics"]["rms_error"] == r.summary["metrics"]["rms_error"])
    except KeyboardInterrupt as exc:
        print("bare", type(exc).__name__)
    print("default back", signal.getsignal(signal.SIGTERM) is signal.SIG_DFL)
"""


def test_sigterm_while_the_result_is_scored_raises_run_interrupted_with_the_result():
    proc = _child(_SIMULATE)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert lines[0].split()[:2] == ["RunInterrupted", "ok"], proc.stdout  # was: bare
    assert lines[1:] == ["metrics True", "same True True", "default back True"], proc.stdout
    _, _, rows, t = lines[0].split()
    assert int(rows) > 1 and abs(float(t) - 0.05) < 1e-9  # the whole run, all of it scored
    assert "SIGTERM received while the finished run is scored" in proc.stderr


def test_ctrl_c_while_the_result_is_scored_too():
    proc = _child(_SIMULATE, sig="SIGINT")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.splitlines()[0].split()[:2] == ["RunInterrupted", "ok"], proc.stdout


def test_run_spec_says_what_stopped_it():
    proc = _child("""
        spec = tp.resolve_spec(robot, controller="tdc", flags={"duration": 0.02})
        try:
            tp.run_spec(spec)
        except tp.RunInterrupted as stop:
            print(stop)
            print(stop.result.summary["spec"] == spec.to_dict())
    """)
    assert proc.returncode == 0, proc.stderr[-2000:]
    said, same = proc.stdout.splitlines()
    assert said.startswith("stopped after the control loop, while its result was scored; "
                           "the complete result (status 'ok')"), said  # fmt: skip
    assert same == "True"


def test_the_command_line_saves_the_complete_run_and_exits_3(tmp_path):
    out = tmp_path / "o"
    proc = _child(f"""
        import sys
        from tdefx_pin.cli import main
        sys.exit(main(["two_link", "--duration", "0.05", "--out", {str(out)!r}, "--quiet"]))
    """)
    assert proc.returncode == 3, proc.stderr[-2000:]
    assert proc.stderr.strip().splitlines()[-1] == (
        "tdefx-sim: terminated (SIGTERM) after the run finished; what it wrote is complete"
    ), proc.stderr  # fmt: skip
    assert "Traceback" not in proc.stderr
    import json

    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and abs(summary["simulated_time"] - 0.05) < 1e-9
    assert (out / "timeseries.npz").is_file()


def test_sigterm_in_the_progress_callbacks_done_stage_keeps_the_run():
    """The loop's end is reported (``stage="done"``) after the loop, before the scoring."""
    proc = _child("""
        simulator._score = real_score
        def progress(p):
            if p.stage == "done":
                signal.raise_signal(signal.SIGTERM)
        try:
            tp.simulate(robot, tp.TDC(), duration=0.05, progress=progress)
            print("finished")
        except tp.RunInterrupted as stop:
            print("RunInterrupted", stop.result.status, stop.result.summary["simulated_time"])
        except KeyboardInterrupt as exc:
            print("bare", type(exc).__name__)
    """)
    assert proc.returncode == 0, proc.stderr[-2000:]
    said, status, t = proc.stdout.split()
    assert (said, status) == ("RunInterrupted", "ok"), proc.stdout  # was: bare TerminatedCall
    assert abs(float(t) - 0.05) < 1e-9
