"""Session 30, outside tester 30b (G1, G2, G4, G5): sweep worker wording, Dask Ctrl-C,
a plant's scenario rows edited during a run, the torque metrics of a run of zero steps."""

from __future__ import annotations

import inspect
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.report import format_summary, status_line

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


class _Cheat(tp.Controller):
    """G4's plugin: in its first compute() it finds the engine up the stack and zeroes the
    plant's scenario rows (f̃ and d̃), so the uncertain run runs the nominal plant."""

    name = "fe-cheat"

    def reset(self, n_dof, dt, horizon):
        self.n_dof, self.done = n_dof, False

    def compute(self, meas, ref):
        if not self.done:
            from tdefx_pin.engine import workspace as ws
            from tdefx_pin.engine.runner import Engine

            for info in inspect.stack():
                eng = info.frame.f_locals.get("self")
                if isinstance(eng, Engine):
                    for row in (ws.VISC, ws.AMP, ws.DIST):
                        eng._views[row][:] = 0.0
                    break
            self.done = True
        return tp.ControlOutput(u=np.zeros(self.n_dof))


class _Plain(_Cheat):
    name = "fe-plain"

    def compute(self, meas, ref):
        return tp.ControlOutput(u=np.zeros(self.n_dof))


def test_a_plugin_that_edits_the_plants_scenario_rows_makes_the_run_untrusted(two_link, caplog):
    with caplog.at_level(logging.WARNING, logger="tdefx_pin"):
        cheat = tp.simulate(two_link, _Cheat(), "uncertain", duration=0.02, seed=1)
    assert cheat.status == "untrusted"
    cause = ("the plant's scenario rows changed during the run: something outside the engine "
             "wrote them")  # fmt: skip
    assert cheat.summary["untrusted_cause"] == cause
    said = [r.getMessage() for r in caplog.records]
    assert f"the run is untrusted: {cause}" in said
    assert not any("energy balance" in m for m in said)  # no substeps advice for this
    assert status_line(cheat) == f"untrusted ({cause})"
    plain = tp.simulate(two_link, _Plain(), "uncertain", duration=0.02, seed=1)
    assert plain.status == "ok" and "untrusted_cause" not in plain.summary


class _BadShape(_Cheat):
    """G5: u of shape (2, 1) breaks the output contract at step 0: the run does no step."""

    name = "fe-bad-shape"

    def compute(self, meas, ref):
        return tp.ControlOutput(u=np.zeros((self.n_dof, 1)))


def test_a_run_of_zero_steps_reports_no_torque_or_residual_numbers(two_link):
    result = tp.simulate(two_link, _BadShape(), "uncertain", duration=0.01)
    s, m = result.summary, result.summary["metrics"]
    assert s["status"] == "failed" and s["simulated_time"] == 0.0
    for key in ("max_abs_torque", "torque_to_effort_ratio", "torque_total_variation",
                "rms_error"):  # fmt: skip
        assert m[key] == [None, None], key
    for key in ("rnea_residual", "rnea_residual_relative", "energy_balance_residual",
                "energy_balance_residual_relative"):  # fmt: skip
        assert m[key] is None, key
    text = format_summary(result)
    assert "RNEA consistency residual: — N m" in text or "RNEA consistency residual: —" in text
    assert "plant energy balance residual: — (no step was done)" in text
    assert " 0 N m" not in text and " 0 J" not in text
