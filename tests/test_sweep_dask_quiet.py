"""``tdefx-sweep --backend dask --quiet`` prints only errors, as the process pool does.

A Dask worker ran each run at its own log level (WARNING), so a run's warning (here: the
transient after the last control step) was printed once per run by the workers, under
``--quiet`` ("print only errors") and without it, while the process and batch backends
print none: the sweep records such warnings in the row, not on the terminal.
"""

from __future__ import annotations

import contextlib
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import TWO_LINK

pytest.importorskip("distributed")

SWEEP_MODULE = [sys.executable, "-m", "tdefx_pin.sweep"]
#: A duration of 0.3 s is below the default transient (1 s): each run warns about it.
WARNED = "is after the run's last control step"


def _args(out: Path) -> list[str]:
    return [str(TWO_LINK), "--vary", "kappa1=1,2", "--duration", "0.3", "--backend", "dask",
            "--out", str(out), "--quiet"]  # fmt: skip


def test_a_local_dask_cluster_sweep_with_quiet_prints_nothing(tmp_path):
    """Each of the two local workers printed the transient warning of its run, and the sweep
    distributed's "Port 8787 is already in use" when another cluster held that port."""
    with contextlib.ExitStack() as held:
        port = held.enter_context(socket.socket())
        with contextlib.suppress(OSError):  # if it is taken already, so much the better
            port.bind(("", 8787))
            port.listen()
        proc = subprocess.run([*SWEEP_MODULE, *_args(tmp_path / "o"), "--workers", "2"],
                              capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert len((tmp_path / "o" / "summary.csv").read_text().splitlines()) == 3


def test_a_scheduler_s_workers_run_at_the_sweep_s_log_level(tmp_path, capfd):
    """A worker reached via --scheduler (started here: its stderr is this test's) printed it."""
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:  # fmt: skip
        capfd.readouterr()  # the cluster's start-up lines
        args = [*_args(tmp_path / "o"), "--scheduler", cluster.scheduler_address]
        proc = subprocess.run([*SWEEP_MODULE, *args], capture_output=True, text=True,
                              timeout=300, check=False)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        assert proc.stderr == ""
        assert WARNED not in capfd.readouterr().err  # the worker's own stderr
    assert len((tmp_path / "o" / "summary.csv").read_text().splitlines()) == 3
