"""Stopping sweeps (tdefx-sweep): Ctrl-C and SIGTERM on every backend, however it was started."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

from . import Case, Outcome
from .batch import SIGINT_IGNORED, _no_row_yet, interrupt_driver, signal_when
from .sweeps import WAIT_S, assert_gone, csv_rows, held_sweep, started, wait_for


def _pool_interrupt_driver(case: Case, tmp: Path) -> Outcome:
    """Process pool started with SIGINT ignored: r0000 finishes, then SIGINT to the sweep."""
    start = time.perf_counter()
    proc, hold = held_sweep(tmp, "--workers", "2", launcher=SIGINT_IGNORED)

    def ready() -> None:
        (hold / "r0000.go").touch()
        wait_for("r0000's row", lambda: len(csv_rows(tmp / "o" / "summary.csv")) == 1)
        for run in ("r0001", "r0002"):
            wait_for(f"{run} to start", lambda run=run: started(hold, run))

    return signal_when(proc, start, ready, signal.SIGINT)


def _workers_sigterm_driver(case: Case, tmp: Path) -> Outcome:
    """SIGTERM to a ``--workers 2`` batch sweep while both of its worker processes hold a shard.

    The sweep's process runs no other thread, so its workers are forked (they start with the
    sweep's own signal handlers, which each worker must drop: the pool ends busy workers with
    SIGTERM).
    """
    start = time.perf_counter()
    proc, hold = held_sweep(tmp, "--backend", "batch", "--workers", "2", runs="0.5,1,2,3")

    def ready() -> None:
        pids = [wait_for(f"the batch {r} to start", lambda r=r: started(hold, r))
                for r in ("r0000..r0001", "r0002..r0003")]  # fmt: skip
        (tmp / "pids.json").write_text(json.dumps(pids))

    return signal_when(proc, start, ready, signal.SIGTERM)


def _workers_gone_no_row(tmp: Path) -> None:
    """Both workers are gone within a few seconds; no batch had finished, so no row."""
    assert_gone(json.loads((tmp / "pids.json").read_text()))
    _no_row_yet(tmp)


def _only_the_first_row(tmp: Path) -> None:
    """The run that finished before the signal has its row; the held ones have none."""
    rows = csv_rows(tmp / "o" / "summary.csv")
    assert [(r["run_id"], r["status"]) for r in rows] == [("r0000", "ok")], rows


_IN_A_SCRIPT = "started as a shell script's background job (`tdefx-sweep ... &`: SIGINT ignored)"

CASES = [
    Case(id="batch-interrupted-sigint-ignored", program="tdefx-sweep", exit=3,
         what=f"Ctrl-C (kill -INT) while one in-process batch runs, the sweep {_IN_A_SCRIPT}",
         message="interrupted after", driver=interrupt_driver(ignored_at_start=True),
         check=_no_row_yet, timeout=300,
         kept="summary.csv (no row: no run of the batch had finished); --resume runs them"),
    Case(id="batch-terminated", program="tdefx-sweep", exit=3,
         what="SIGTERM while the runs advance in one in-process batch",
         message="terminated (SIGTERM)", driver=interrupt_driver(signal.SIGTERM),
         check=_no_row_yet, timeout=300,
         kept="summary.csv (no row: no run of the batch had finished); --resume runs them"),
    Case(id="sweep-interrupted-sigint-ignored", program="tdefx-sweep", exit=3,
         what=f"Ctrl-C (kill -INT) to a process-pool sweep {_IN_A_SCRIPT}, one run recorded",
         message="interrupted after", driver=_pool_interrupt_driver,
         check=_only_the_first_row, timeout=WAIT_S,
         kept="the finished run's row; --resume runs the others"),
    Case(id="batch-workers-sigterm", program="tdefx-sweep", exit=3,
         what="SIGTERM to a --workers 2 batch sweep while both worker processes hold a batch",
         message="terminated (SIGTERM)", driver=_workers_sigterm_driver,
         check=_workers_gone_no_row, timeout=WAIT_S, compiled_only=True,
         kept="summary.csv (no row); both workers end with the sweep, without a traceback"),
]  # fmt: skip
