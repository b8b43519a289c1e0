"""With motor-side sensors the TDE metrics score the Ψ the law estimates (θ̈ − ᾱ⁻¹u_reported).

An outside tester's report: with elastic joints and ``measure_side = "motor"`` the law's Ψ̂ is
formed from θ̈ (what its sensors read), but ``tde_rms_error`` compared it with the link's
q̈ − ᾱ⁻¹u_reported, so it measured the spring ([198, 124] rad/s² on a run whose estimate is
good to a few rad/s²). The scored truth and the logged ``psi`` now follow the sensors' side;
the link side is unchanged. The independent computation here uses the logged series only:
θ̈ = (u − τ_s)/B (the motor equation), and a finite difference of the logged θ̇.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.report import format_summary

from .oracle_metrics import logged_metrics, tde_truth

ROOT = Path(__file__).resolve().parents[1]
B = 0.5
PARAMS = {"joint_stiffness": 1e5, "motor_inertia": B}


def _run(side: str, duration: float = 1.5):
    robot = tp.load_robot("two_link", armature=[0, 0])
    return tp.simulate(robot, tp.TDEFxFSMC(), duration=duration, log_every=1,
                       scenario_params={**PARAMS, "measure_side": side})  # fmt: skip


def _independent_tde_rms(a, alpha: float, motor: bool) -> np.ndarray:
    """RMS over t > 0 of Ψ − Ψ̂, Ψ from the logged series (not the logged ``psi``)."""
    acc = (a["u"] - a["tau_spring"]) / B if motor else a["ddq"]
    psi = acc - a["u_reported"] / alpha
    rows = a["t"] > 0
    return np.sqrt(np.mean((psi[rows] - a["psi_hat"][rows]) ** 2, axis=0))


def test_motor_side_tde_error_is_the_estimators_not_the_springs():
    res = _run("motor")
    m, a = res.metrics, res.arrays
    assert res.status == "ok"
    alpha = res.summary["tde_stability"]["alpha"][0]
    want = _independent_tde_rms(a, alpha, motor=True)
    np.testing.assert_allclose(m["tde_rms_error"], want, rtol=1e-9)
    # the reported numbers of the repro: a few rad/s², not the spring's ~[198, 124]
    assert max(m["tde_rms_error"]) < 10.0
    link_view = _independent_tde_rms(a, alpha, motor=False)
    assert min(link_view) > 50.0  # what the old metric measured: the spring, not the estimate
    # the motor equation's θ̈ is the logged θ̇'s: over step k (u_k held) the forward difference
    # of θ̇ is (u_k − τ̄_s)/B, τ̄_s the trapezoid of the logged τ_s at both ends (O(h²))
    fd = np.diff(a["dq_motor"], axis=0) / res.summary["dt"]
    trapezoid = (a["u"][:-1] - 0.5 * (a["tau_spring"][:-1] + a["tau_spring"][1:])) / B
    scale = np.max(np.abs(fd), axis=0)
    assert np.all(np.max(np.abs(fd - trapezoid), axis=0) < 1e-3 * scale), scale
    # the logged psi is the same truth (by the motor equation's lumped form), and the
    # log-row oracle of the metrics with the one rule of tests/oracle_metrics.py agrees
    np.testing.assert_allclose(a["psi"], tde_truth(a, alpha, [True, True], [B, B]),
                               rtol=1e-12, atol=1e-9)  # fmt: skip
    for key in ("tde_rms_error", "tde_max_abs_error", "tde_rms_error_after_transient",
                "tde_max_abs_error_after_transient", "tde_relative_error"):  # fmt: skip
        np.testing.assert_allclose(m[key], _oracle(res)[key], rtol=1e-9, err_msg=key)
    # the link's RNEA check of the plant is kept: it still compares with τ_s
    assert np.max(a["rnea_residual"]) < 1e-6
    # and the report says which Ψ its TDE rows compare with
    assert "TDE errors above: Psi-hat against the motors' Psi = theta''" in format_summary(res)


def _oracle(res):
    a, m = res.arrays, res.metrics
    return logged_metrics(a, dt=res.summary["dt"], transient=1.0, settling_tolerance=0.01,
                          torque_peak=np.asarray(m["max_abs_torque"]),
                          torque_total_variation=np.asarray(m["torque_total_variation"]),
                          wall_time_s=1.0, steps=res.summary["steps"])  # fmt: skip


def test_link_side_tde_error_stays_the_links():
    res = _run("link", duration=0.3)
    m, a = res.metrics, res.arrays
    alpha = res.summary["tde_stability"]["alpha"][0]
    want = _independent_tde_rms(a, alpha, motor=False)
    np.testing.assert_allclose(m["tde_rms_error"], want, rtol=1e-9)
    np.testing.assert_allclose(a["psi"], tde_truth(a, alpha, [False, False], [B, B]),
                               rtol=1e-9, atol=1e-6)  # fmt: skip
    assert "TDE errors above" not in format_summary(res)  # the link's Ψ: nothing to say


def test_a_rigid_joint_beside_a_motor_sensed_one_keeps_its_link_truth():
    """Joint 2 rigid (K = 0) in a motor-side run: its sensors read the link, so does its Ψ."""
    robot = tp.load_robot("two_link", armature=[0, 0.5])
    res = tp.simulate(robot, tp.TDEFxFSMC(), duration=0.3, log_every=1,
                      scenario_params={"joint_stiffness": [1e5, 0.0], "motor_inertia": [B, 0.0],
                                       "measure_side": "motor"})  # fmt: skip
    a, m = res.arrays, res.metrics
    alpha = res.summary["tde_stability"]["alpha"][0]
    psi = tde_truth(a, alpha, [True, False], [B, 0.0])
    np.testing.assert_allclose(a["psi"], psi, rtol=1e-9, atol=1e-6)
    rows = a["t"] > 0
    want = np.sqrt(np.mean((psi[rows] - a["psi_hat"][rows]) ** 2, axis=0))
    np.testing.assert_allclose(m["tde_rms_error"], want, rtol=1e-8)


@pytest.mark.slow
def test_plain_python_scores_the_same_motor_side_truth():
    """The kernels as plain Python (TDEFX_PIN_FAST=0) apply the same rule."""
    code = (
        "import json, tdefx_pin as tp\n"
        "from tdefx_pin.engine import truth\n"
        "assert not hasattr(truth.psi_acceleration, 'py_func')\n"
        "from tests.test_s32e_motor_side_tde import _run\n"
        "r = _run('motor', duration=0.05)\n"
        "print(json.dumps(r.metrics['tde_rms_error']))\n"
    )
    env = {**os.environ, "TDEFX_PIN_FAST": "0", "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, check=True,
                         timeout=600, capture_output=True, text=True)  # fmt: skip
    import json

    plain = json.loads(out.stdout.strip().splitlines()[-1])
    np.testing.assert_allclose(plain, _run("motor", duration=0.05).metrics["tde_rms_error"],
                               rtol=1e-9)  # fmt: skip
