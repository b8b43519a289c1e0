"""Batched sweeps (tdefx-sweep --backend batch): bad options, diverged runs, fallbacks, crashes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

from . import PROGRAMS, TWO_LINK, Case, Outcome, ends_before_the_engine
from .sweeps import WAIT_S, csv_rows, held_sweep, started, wait_for

_SWEEP = ("{two_link}", "--duration", "0.02", "--out", "{tmp}/o")


def _diverged_row_kept(tmp: Path) -> None:
    """r0000 (alpha 0.6) ran to the end; r0001 (alpha 5) diverged early and has its row."""
    rows = {r["run_id"]: r for r in csv_rows(tmp / "o" / "summary.csv")}
    assert rows["r0000"]["status"] == "ok", rows["r0000"]
    div = rows["r0001"]
    assert div["status"] == "diverged" and float(div["simulated_time"]) < 0.05, div
    assert div["error"].startswith("diverged at t = "), div["error"]
    summary = json.loads((tmp / "o" / "runs" / "r0001" / "summary.json").read_text())
    assert summary["status"] == "diverged" and summary["divergence"]["cause"], summary


def _all_ok(count: int):
    def check(tmp: Path) -> None:
        rows = csv_rows(tmp / "o" / "summary.csv")
        assert sorted(r["status"] for r in rows) == ["ok"] * count, rows

    return check


def _shard_kill_driver(case: Case, tmp: Path) -> Outcome:
    """SIGKILL the worker holding the batch r0000..r0001 (while r0002..r0003 runs), then go."""
    start = time.perf_counter()
    proc, hold = held_sweep(tmp, "--workers", "2", "--backend", "batch", runs="0.5,1,2,3")
    try:
        victim = wait_for("the first batch to start", lambda: started(hold, "r0000..r0001"))
        wait_for("the second batch to start", lambda: started(hold, "r0002..r0003"))
        os.kill(victim, signal.SIGKILL)
        again = wait_for("the first batch to start again",
                         lambda: started(hold, "r0000..r0001", {victim}))  # fmt: skip
        (tmp / "pids.json").write_text(json.dumps({"victim": victim, "again": again}))
        (hold / "all.go").touch()
        out, err = proc.communicate(timeout=240)
    finally:
        if proc.poll() is None:
            proc.kill()
            out, err = proc.communicate()
    return Outcome(proc.returncode, out, err, time.perf_counter() - start)


#: Runs the command line after it with SIGINT ignored, as a shell script's background job
#: (``tdefx-sweep ... &``) starts: the ignored signal is inherited through exec.
SIGINT_IGNORED = (
    sys.executable,
    "-c",
    "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); "
    "os.execv(sys.argv[1], sys.argv[1:])",
)


def interrupt_driver(
    sig: signal.Signals = signal.SIGINT, ignored_at_start: bool = False
) -> Callable[[Case, Path], Outcome]:
    """Send ``sig`` to the sweep while its one in-process batch is running.

    A short batch sweep first fills numba's cache, so that the signal lands in the lock-step
    loop and not in the one-off compile of a fresh install (a signal there is not measured
    by this case). ``ignored_at_start``: the sweep starts with SIGINT ignored, as
    ``tdefx-sweep ... &`` in a script (and a test suite run that way) starts it; Python then
    turns no SIGINT into ``KeyboardInterrupt`` unless the program installs its own handler.
    """

    def drive(case: Case, tmp: Path) -> Outcome:
        warm = tmp / "warm"
        warm.mkdir()
        subprocess.run([*PROGRAMS["tdefx-sweep"], str(TWO_LINK), "--vary",
                        "initial_error_scale=1,2", "--duration", "0.002", "--backend", "batch",
                        "--out", str(warm / "o")],
                       cwd=warm, capture_output=True, timeout=600, check=True)  # fmt: skip
        start = time.perf_counter()
        launcher = SIGINT_IGNORED if ignored_at_start else ()
        proc, hold = held_sweep(tmp, "--backend", "batch", "--duration", "20", launcher=launcher)

        def ready() -> None:
            wait_for("the batch to start", lambda: started(hold, "r0000..r0002"))
            (hold / "all.go").touch()
            time.sleep(1.0)  # inside the lock-step loop (3 runs x 200000 steps take far longer)

        return signal_when(proc, start, ready, sig)

    return drive


def signal_when(
    proc: subprocess.Popen, start: float, ready: Callable[[], object], sig: signal.Signals
) -> Outcome:
    """``ready()`` (the driver's waits), then ``sig`` to the sweep; its outcome once it ends.

    The sweep is killed if a wait fails or it outlives :data:`~.sweeps.WAIT_S` after the signal.
    """
    try:
        ready()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=WAIT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            out, err = proc.communicate()
    return Outcome(proc.returncode, out, err, time.perf_counter() - start)


def _no_row_yet(tmp: Path) -> None:
    """The batch ended before any of its runs finished: the header only, --resume runs all."""
    assert (tmp / "o" / "summary.csv").exists()
    assert csv_rows(tmp / "o" / "summary.csv") == []


def _rerun_batch(tmp: Path) -> None:
    """Every run is ok; r0000 and r0001 come from the worker that ran their batch again."""
    pids = json.loads((tmp / "pids.json").read_text())
    rows = {r["run_id"]: r for r in csv_rows(tmp / "o" / "summary.csv")}
    assert {k: r["status"] for k, r in rows.items()} == dict.fromkeys(
        ("r0000", "r0001", "r0002", "r0003"), "ok"
    ), rows
    for rid in ("r0000", "r0001"):
        assert rows[rid]["worker"].endswith(f":{pids['again']}"), rows[rid]["worker"]


CASES = [
    Case(id="batch-backend-typo", program="tdefx-sweep",
         what="--backend batchh (a typo of batch)",
         args=(*_SWEEP, "--backend", "batchh"), message="Did you mean 'batch'?"),
    Case(id="batch-with-scheduler", program="tdefx-sweep",
         what="--backend batch with a Dask --scheduler address",
         args=(*_SWEEP, "--backend", "batch", "--scheduler", "tcp://127.0.0.1:8786"),
         message="--scheduler is for --backend dask"),
    Case(id="batch-zero-workers", program="tdefx-sweep",
         what="--backend batch --workers 0",
         args=(*_SWEEP, "--backend", "batch", "--workers", "0"),
         message="--workers must be an integer >= 1 and <= 100000, got 0"),
    Case(id="batch-diverged-run", program="tdefx-sweep", exit=0,
         what="a run of a batch diverges early (alpha = 5 violates the TDE condition)",
         args=("{two_link}", "--vary", "alpha=0.6,5", "--duration", "0.05", "--backend",
               "batch", "--out", "{tmp}/o"),
         kept="the diverged run leaves the batch and keeps its row and summary.json; the "
              "other runs go on to the end", check=_diverged_row_kept),
    Case(id="batch-unbatchable-controller", program="tdefx-sweep", exit=0,
         what="--backend batch with runs it cannot batch (--set substeps=2)",
         args=(*_SWEEP, "--vary", "initial_error_scale=0.5,2", "--set", "substeps=2",
               "--backend", "batch"),
         message="2 runs not batched (substeps > 1): on the process backend",
         kept="every run has its row, run on the process backend", check=_all_ok(2),
         compiled_only=True),
    Case(id="batch-interrupted", program="tdefx-sweep", exit=3,
         what="Ctrl-C while the runs advance in one in-process batch",
         message="interrupted after", driver=interrupt_driver(), check=_no_row_yet,
         kept="summary.csv (no row: no run of the batch had finished); --resume runs them",
         timeout=300),
    Case(id="batch-killed-worker", program="tdefx-sweep", exit=0,
         what="the worker process of one batch is killed (SIGKILL) mid-sweep",
         message="running it again", driver=_shard_kill_driver, check=_rerun_batch,
         kept="that batch runs again on a new worker; every run has one row", timeout=300,
         compiled_only=True),
]  # fmt: skip
# The cases found before any kernel loads (the plain suite skips them), but these, which load it:
CASES = ends_before_the_engine(
    CASES,
    but=(
        "batch-diverged-run",
        "batch-unbatchable-controller",
    ),
)
