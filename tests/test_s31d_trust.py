"""Trust of runs whose error the energy balance cannot see (outside test 31, F1b and F1).

F1b: a position-periodic disturbance a·sin(w q) faster than the RK4 step (two_link
``position_amp=20, position_freq=1e4``, 1 substep) left the TDE RMS error 17 % off the
converged value with ``status: ok``. The run now measures w·max|q̇|·h_rk along the run and is
``untrusted`` above :data:`~tdefx_pin.integrity.FORCING_PHASE_LIMIT`, naming the substeps.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.integrity import (
    FORCING_PHASE_LIMIT,
    forcing_cause,
    forcing_phase,
    forcing_substeps,
)
from tdefx_pin.settings import MAX_SUBSTEPS

FAST = {"position_amp": 20.0, "position_freq": 1e4}


def _run(two_link, substeps, duration=0.05, **params):
    return tp.simulate(two_link, tp.TDEFxFSMC(), duration=duration, substeps=substeps,
                       log_every=1, scenario_params=params or FAST)  # fmt: skip


def test_the_phase_is_w_times_the_peak_speed_times_the_step_on_forced_joints():
    phase, joint = forcing_phase(np.array([1e4, 3e4]), np.array([1.0, 0.0]),
                                 np.array([2.0, 5.0]), 1e-4)  # fmt: skip
    assert phase == pytest.approx(2.0) and joint == 0  # joint 2 has a = 0: no forcing
    assert forcing_phase(np.array([2.0]), np.array([0.0]), np.array([9.0]), 1e-4) == (0.0, -1)


@pytest.mark.parametrize("phase,substeps", [(18.3, 1), (1.01, 3), (250.0, 7)])
def test_the_advised_substeps_bring_the_phase_under_the_limit(phase, substeps):
    fit = forcing_substeps(phase, substeps)
    assert fit > substeps and phase * substeps / fit <= FORCING_PHASE_LIMIT
    cause = forcing_cause(phase, 0, substeps, 1e-4)
    if fit <= MAX_SUBSTEPS:
        assert f"substeps={fit}" in cause  # from Python
    else:  # more than a run takes: the finer dt alone, as fine a step
        (dt,) = re.findall(r"\bdt=([0-9.e+-]+)", cause)
        assert float(dt) <= 1e-4 / fit * substeps * (1 + 1e-9) and "substeps=" not in cause


def test_a_forcing_faster_than_the_step_is_untrusted_and_the_advice_is_ok(two_link):
    coarse = _run(two_link, 1)
    assert coarse.status == "untrusted"
    record = coarse.summary["unresolved_forcing"]
    assert record["joint"] == 1 and "a sin(w q)" in record["cause"]
    # the run's phase is measured at every control step: at least what the logged rows show
    logged = 1e4 * np.max(np.abs(coarse.arrays["dq"][:, 0])) * 1e-4
    assert record["phase"] >= logged and record["phase"] == pytest.approx(logged, rel=1e-3)
    assert record["phase"] > 10.0
    fit = record["fitting_substeps"]
    assert f"substeps={fit}" in record["cause"]  # the advice as a Python caller types it
    fine = _run(two_link, fit)
    assert fine.status == "ok" and "unresolved_forcing" not in fine.summary
    # the reason (1 s runs, docs/guide/outputs.md): 1 substep leaves the TDE RMS error 17 %
    # off; here at 0.05 s the coarse metric is off by more than 1 %, the advised one is not
    ref = _run(two_link, 4 * fit)
    tde = {k: np.array(r.metrics["tde_rms_error"]) for k, r in
           (("coarse", coarse), ("fine", fine), ("ref", ref))}  # fmt: skip
    assert np.max(np.abs(tde["coarse"] / tde["ref"] - 1.0)) > 1e-2
    assert np.max(np.abs(tde["fine"] / tde["ref"] - 1.0)) < 1e-4


def test_a_slow_forcing_and_the_paper_scenario_stay_ok(two_link):
    slow = _run(two_link, 2, position_amp=20.0, position_freq=1000.0)  # phase 0.92
    assert slow.status == "ok" and "unresolved_forcing" not in slow.summary
    paper = tp.simulate(two_link, tp.TDEFxFSMC(), duration=0.05)  # w = [1.5, 2]
    assert paper.status == "ok" and "unresolved_forcing" not in paper.summary


def test_both_engines_measure_the_same_phase(tmp_path):
    argv = ["two_link", "--duration", "0.04", "--set", "position_amp=20", "--set",
            "position_freq=1e4", "--quiet"]  # fmt: skip
    env = {**os.environ, "TDEFX_PIN_FAST": "0"}
    for mode, extra in (("compiled", None), ("plain", env)):
        cmd = [sys.executable, "-m", "tdefx_pin", *argv, "--out", str(tmp_path / mode)]
        done = subprocess.run(cmd, env=extra, timeout=600, capture_output=True, text=True)
        assert done.returncode == 3, done.stderr
        assert "untrusted (the position-periodic disturbance a sin(w q) on joint 1" in done.stderr
    fast, plain = (json.loads((tmp_path / m / "summary.json").read_text()) for m in
                   ("compiled", "plain"))  # fmt: skip
    assert fast["status"] == plain["status"] == "untrusted"
    assert fast["unresolved_forcing"]["phase"] == pytest.approx(
        plain["unresolved_forcing"]["phase"], rel=1e-12
    )


ELASTIC = {"joint_stiffness": 67000.0, "motor_inertia": 0.5, "measure_side": "motor"}


def _elastic_q(two_link, substeps, **extra):
    res = tp.simulate(two_link, tp.TDEFxFSMC(), duration=0.3, substeps=substeps, log_every=1,
                      scenario_params={**ELASTIC, **extra})  # fmt: skip
    return res, res.arrays["q"]


def test_a_backlash_run_says_its_balance_does_not_check_convergence(two_link, caplog):
    with caplog.at_level("WARNING", logger="tdefx_pin"):
        lashed, q2 = _elastic_q(two_link, 2, backlash=0.01)
    assert caplog.text.count("does not check the convergence") == 1
    _, q64 = _elastic_q(two_link, 64, backlash=0.01)
    rigid_lash, r2 = _elastic_q(two_link, 2)
    _, r64 = _elastic_q(two_link, 64)
    # the reason (F1): the balance closes on both, but only the dead band's trajectory is off
    for res in (lashed, rigid_lash):
        assert res.status == "ok" and res.metrics["energy_balance_residual_relative"] < 1e-6
    assert np.max(np.abs(q2 - q64)) > 1e-4 > 1e4 * np.max(np.abs(r2 - r64))
    caveat = lashed.summary["convergence_caveat"]
    assert "joints [1, 2]" in caveat and "does not check the convergence" in caveat
    assert "convergence_caveat" not in rigid_lash.summary
