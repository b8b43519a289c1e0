"""Session 30 (outside tester 30b's G1): Ctrl-C at a terminal during a Dask sweep."""

from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import time
from pathlib import Path

from . import PROGRAMS, TWO_LINK, Case, Outcome
from .sweeps import HOLD_ENV, WAIT_S, csv_rows, wait_for


def _group_sigint_driver(case: Case, tmp: Path) -> Outcome:
    """Ctrl-C at a terminal: SIGINT to the whole foreground process group (the sweep and the
    local cluster's worker processes) once the first row is written and both workers are busy.

    The test hook holds every run but r0000, so at the Ctrl-C both workers are inside a run they
    cannot leave and the cluster's close kills them after 4 s (distributed logs that as a
    warning, which the sweep keeps off the terminal). CI once caught this case with 1 s runs
    that were still going on a loaded machine; holding them makes it the case every time.
    """
    hold = tmp / "hold"
    hold.mkdir()
    argv = [*PROGRAMS["tdefx-sweep"], str(TWO_LINK), "--vary", "initial_error_scale=0.3,0.6,1",
            "--samples", "2", "--seed", "3", "--duration", "0.05", "--scenario", "uncertain",
            "--backend", "dask", "--workers", "2", "--out", str(tmp / "o")]  # fmt: skip
    start = time.perf_counter()
    env = {**os.environ, "COLUMNS": "200", HOLD_ENV: str(hold)}
    proc = subprocess.Popen(argv, cwd=tmp, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)  # fmt: skip
    try:
        (hold / "r0000.go").touch()
        wait_for("the first row", lambda: len(csv_rows(tmp / "o" / "summary.csv")) >= 1,
                 timeout=WAIT_S)  # fmt: skip
        wait_for("both workers in a held run", lambda: len(_held_pids(hold)) == 2, timeout=WAIT_S)
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=WAIT_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            out, err = proc.communicate()
    (tmp / "stderr.txt").write_text(err)
    return Outcome(proc.returncode, out, err, time.perf_counter() - start)


def _held_pids(hold: Path) -> set[str]:
    """The worker processes now waiting in a run other than r0000."""
    return {p.stem.rsplit("-", 1)[1] for p in hold.glob("*.started") if p.name[:5] != "r0000"}


def _one_line_and_the_first_row(tmp: Path) -> None:
    err = (tmp / "stderr.txt").read_text()
    # a Dask worker's lines (the process name, the nanny's log); another cluster on the machine
    # may make distributed warn that its default dashboard port is taken: not the worker's
    worker = ("Dask Worker process", "distributed.nanny", "KeyboardInterrupt", "CancelledError")
    assert not any(w in err for w in worker), err
    assert err.strip().splitlines()[-1].startswith("tdefx-sweep: interrupted after "), err
    rows = csv_rows(tmp / "o" / "summary.csv")
    assert 1 <= len(rows) < 6 and {r["status"] for r in rows} == {"ok"}, rows


_DASK = importlib.util.find_spec("distributed") is not None
CASES = [
    Case(id="s30_fe-dask-group-sigint", program="tdefx-sweep",
         what="Ctrl-C at a terminal (SIGINT to the whole process group) during a local Dask sweep",
         exit=3, message="rerun with --resume to finish", driver=_group_sigint_driver,
         check=_one_line_and_the_first_row, kept="the rows written; one line, no worker traceback",
         timeout=WAIT_S + 60),
] if _DASK else []  # fmt: skip
