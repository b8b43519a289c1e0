"""A run's files: --out directories that are taken, shared, stale, or cut off mid-save."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

from . import Case, Outcome, ends_before_the_engine, run_command

OUT_ARGS = ("{two_link}", "--duration", "0.01", "--quiet", "--out", "{tmp}/o")
LONGER = ("{two_link}", "--duration", "0.02", "--quiet", "--out", "{tmp}/o")


def start_paused(
    argv: list[str], point: str, flag: Path, cwd: Path | None = None
) -> subprocess.Popen:
    """Start ``argv`` with the writer's test hook set to wait at ``point`` (see run_dir).

    Returns once the process waits there (``flag`` exists); it continues when ``flag`` is
    removed. No sleep decides anything: the process cannot pass the point before that.
    """
    env = {**os.environ, "TDEFX_PIN_PAUSE": f"{point}:{flag}", "COLUMNS": "200"}
    proc = subprocess.Popen(
        argv, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 300
    while not flag.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    if not flag.exists():
        _, err = proc.communicate(timeout=60)
        raise AssertionError(f"never reached {point!r} (exit {proc.returncode}): {err[-2000:]}")
    return proc


def signal_held(proc: subprocess.Popen, sig: int) -> str:
    """Send ``sig`` to a paused writer and read stderr until it says it holds the signal."""
    proc.send_signal(sig)
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if "received while the results are written" in line:
            return "".join(seen)
    raise AssertionError(f"the writer did not hold {sig!r}: {''.join(seen)[-2000:]}")


def _temporaries(tmp: Path) -> list[str]:
    return sorted(p.name for p in tmp.iterdir() if ".tdefx-" in p.name)


def _summary(path: Path) -> dict:
    return json.loads((path / "summary.json").read_text())


def held_lock(case: Case, tmp: Path) -> Outcome:
    """Run the case while this process holds the lock of ``{tmp}/o`` (a run writing there)."""
    from tdefx_pin.run_dir import OutLock

    with OutLock(tmp / "o"):
        return run_command(case, tmp)


def ctrl_c_in_save(case: Case, tmp: Path) -> Outcome:
    """Ctrl-C while the results are written (the writer waits between its two files)."""
    start = time.perf_counter()
    proc = start_paused(case.argv(tmp), "between-files", tmp / "flag", cwd=tmp)
    err = signal_held(proc, signal.SIGINT)
    (tmp / "flag").unlink()
    out, rest = proc.communicate(timeout=120)
    return Outcome(proc.returncode, out, err + rest, time.perf_counter() - start)


def killed_then_rerun(case: Case, tmp: Path) -> Outcome:
    """SIGKILL between the two files of a --force run, then the same run again."""
    run_command(Case(id="first", what="", args=OUT_ARGS), tmp)
    proc = start_paused([*case.argv(tmp), "--force"], "between-files", tmp / "flag", cwd=tmp)
    proc.kill()
    proc.communicate(timeout=60)
    (tmp / "flag").unlink()
    assert _temporaries(tmp) and _summary(tmp / "o")["duration"] == 0.01, _temporaries(tmp)
    return run_command(Case(id="again", what="", args=(*case.args, "--force")), tmp)


def compare_then_fewer(case: Case, tmp: Path) -> Outcome:
    """``--compare`` of tdc and ctc, then the case (one controller, ``--force``)."""
    first = (*OUT_ARGS, "--controllers", "tdc,ctc")
    done = run_command(Case(id="first", what="", args=first), tmp)
    assert done.returncode == 0, done.stderr
    return run_command(case, tmp)


def _only_tdc(tmp: Path) -> None:
    names = sorted(p.name for p in (tmp / "o").iterdir())
    assert names == ["compare.csv", "tdc"], names


def _untouched_notes(tmp: Path) -> None:
    assert (tmp / "o" / "notes.txt").read_bytes() == b"mine"
    assert not (tmp / "o" / "summary.json").exists()


def _new_whole_result(tmp: Path) -> None:
    from tdefx_pin import SimulationResult

    assert SimulationResult.load(tmp / "o").summary["duration"] == 0.02
    assert _temporaries(tmp) == [], _temporaries(tmp)


def _cleaned(tmp: Path) -> None:
    from tdefx_pin import SimulationResult

    SimulationResult.load(tmp / "o")
    assert _temporaries(tmp) == [], _temporaries(tmp)
    assert sorted(p.name for p in (tmp / "o").iterdir()) == ["summary.json", "timeseries.npz"]


STALE = {
    ".o.tdefx-tmp/new/timeseries.npz": b"half a file",
    ".o.tdefx-lock": b"4242\n",
    "o/.timeseries.npz.k3j2h1g0": b"half a file of an older version",
}

CASES = [
    Case(id="out-other-files", what="--out (with --force) names a folder holding other files",
         args=(*OUT_ARGS, "--force"), files={"o/notes.txt": b"mine"},
         message="holds files that are not a run's results (notes.txt)",
         kept="the folder and its files are left as they are", check=_untouched_notes),
    Case(id="out-is-cwd", what="--out . (the current directory)", args=(*OUT_ARGS[:-1], "."),
         message="is (or contains) the current directory", kept="nothing is written"),
    Case(id="out-plot-inside", what="--plot names a file inside --out",
         args=(*OUT_ARGS, "--plot", "{tmp}/o/fig.png"), message="is inside --out",
         kept="nothing is written"),
    Case(id="out-locked", what="a second run on an --out that a running run holds",
         args=OUT_ARGS, message="another run is writing to", driver=held_lock,
         kept="the running run's files are untouched; nothing is computed"),
    Case(id="out-stale-temporaries",
         what="--out beside temporaries and a lock file that a SIGKILLed run left",
         args=OUT_ARGS, files=STALE, exit=0,
         kept="the temporaries are recognised and removed; the run is written",
         check=_cleaned),
    Case(id="out-compare-force-fewer",
         what="--compare --force with fewer controllers than the comparison in --out",
         args=(*OUT_ARGS, "--controllers", "tdc", "--force"), exit=0,
         driver=compare_then_fewer, check=_only_tdc,
         kept="the whole earlier comparison is replaced (no stale controller folder)"),
    Case(id="out-ctrl-c-during-save", what="Ctrl-C while the results are being written",
         args=LONGER, exit=3,
         message="received while the results are written", driver=ctrl_c_in_save,
         kept="every row: the files are completed, then the run stops (exit 3)",
         check=_new_whole_result),
    Case(id="out-sigkill-between-files",
         what="SIGKILL of a --force run between its two files, then the run again",
         args=LONGER, exit=0,
         driver=killed_then_rerun, check=_new_whole_result,
         kept="the old result stays whole; the rerun removes the killed run's temporaries"),
]  # fmt: skip
# The cases found before any kernel loads (the plain suite skips them), but these, which load it:
CASES = ends_before_the_engine(
    CASES,
    but=("out-stale-temporaries",),
)
