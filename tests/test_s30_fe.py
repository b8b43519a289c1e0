"""Session 30, outside tester 30b (G1, G2, G4, G5): sweep worker wording, Dask Ctrl-C,
a plant's scenario rows edited during a run, the torque metrics of a run of zero steps."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

_RAISES = """
import numpy as np
import tdefx_pin as tp


class Raises(tp.Controller):
    name = "fe-raises"

    def reset(self, n_dof, dt, horizon):
        self.n_dof = n_dof

    def compute(self, meas, ref):
        if meas.t > 0.004:
            raise RuntimeError("boom")
        return tp.ControlOutput(u=np.zeros(self.n_dof))
"""


def test_a_plugin_raising_in_a_process_sweep_points_at_debug_and_keeps_no_rows(tmp_path):
    """G2: the worker process words the line for tdefx-sweep (its --debug), not for Python,
    and a sweep run without --keep-series keeps no logged rows, so the line claims none."""
    (tmp_path / "plug.py").write_text(_RAISES)
    argv = [sys.executable, "-m", "tdefx_pin.sweep.cli", str(ROOT / "robots" / "two_link.urdf"),
            "--controller", "plug.py:Raises", "--vary", "initial_error_scale=1,2",
            "--duration", "0.02", "--backend", "process", "--workers", "2",
            "--out", str(tmp_path / "pr")]  # fmt: skip
    proc = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          check=False, env={**os.environ, "COLUMNS": "200"})  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if "raised RuntimeError" in ln]
    assert len(lines) == 2, proc.stderr
    for line in lines:
        assert line.endswith("the run stops as failed (--debug shows the controller's traceback)")
    assert "logging.getLogger" not in proc.stderr and "logged rows" not in proc.stderr


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs /proc")
def test_local_dask_workers_ignore_sigint():
    """G1: Ctrl-C at a terminal reaches the local cluster's workers too; their event loop's
    SIGINT handler printed a traceback each. They ignore it (the sweep answers it)."""
    pytest.importorskip("dask.distributed")
    from tdefx_pin.sweep.backends import DaskBackend

    with DaskBackend(workers=1) as backend:
        client = backend._client
        (pid,) = client.run(os.getpid).values()
        with open(f"/proc/{pid}/status") as f:
            mask = int(next(ln for ln in f if ln.startswith("SigIgn:")).split()[1], 16)
        assert mask & (1 << (signal.SIGINT - 1)), "SIGINT is not ignored by the worker"
        os.kill(pid, signal.SIGINT)
        time.sleep(1.0)
        assert list(client.run(os.getpid).values()) == [pid]  # the same worker, alive
