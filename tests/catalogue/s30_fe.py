"""Session 30 (outside tester 30b's G1): Ctrl-C at a terminal during a Dask sweep."""

from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import time
from pathlib import Path

from . import PROGRAMS, TWO_LINK, Case, Outcome
from .sweeps import WAIT_S, csv_rows, wait_for


def _group_sigint_driver(case: Case, tmp: Path) -> Outcome:
    """Ctrl-C at a terminal: SIGINT to the whole foreground process group (the sweep and the
    local cluster's worker processes) once the first row is written and other runs are going.

    The runs are not held by the test hook (a held run never ends, and the cluster's close then
    kills its worker after 4 s, which logs): six 1 s runs on two workers, the sweep ~6 s.
    """
    argv = [*PROGRAMS["tdefx-sweep"], str(TWO_LINK), "--vary", "initial_error_scale=0.3,0.6,1",
            "--samples", "2", "--seed", "3", "--duration", "1", "--scenario", "uncertain",
            "--backend", "dask", "--workers", "2", "--out", str(tmp / "o")]  # fmt: skip
    start = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=tmp, env={**os.environ, "COLUMNS": "200"},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    try:
        wait_for("the first row", lambda: len(csv_rows(tmp / "o" / "summary.csv")) >= 1,
                 timeout=WAIT_S)  # fmt: skip
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=WAIT_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            out, err = proc.communicate()
    (tmp / "stderr.txt").write_text(err)
    return Outcome(proc.returncode, out, err, time.perf_counter() - start)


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
