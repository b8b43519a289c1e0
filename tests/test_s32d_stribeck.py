"""The plant's resolution check sees the friction's Stribeck curve (its negative damping).

A sharp curve (small ``stribeck_velocity``) has a slope up to 0.858 F_s/v_s that RK4 must
resolve at h_rk = dt/substeps; before, the run said ``ok`` while 1 substep left the TDE RMS
error after the transient 9.5 % off the 32-substep run (two_link, F_s = 3 N·m, v_s = 1e-4).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pinocchio as pin
import pytest

import tdefx_pin as tp
from tdefx_pin import integrity
from tdefx_pin.engine import friction as fr
from tdefx_pin.plant import Plant

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARP = {"stribeck": 3.0, "stribeck_velocity": 1e-4}


def two_link_robot():
    return tp.load_robot(os.path.join(ROOT, "robots", "two_link.urdf"))


def sampled_poses(robot, count=12):
    rng = np.random.default_rng(3)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    return [np.zeros(robot.model.nq)] + [rng.uniform(lo, hi) for _ in range(count)]


def _plant(robot, substeps=1, **params):
    scenario = tp.make_scenario("friction", robot.model.nv, params)
    return Plant(robot.model, scenario, substeps)


@pytest.mark.parametrize(("f_s", "v_s", "b", "f_c"), [
    (3.0, 1e-4, 0.0, 0.0), (0.3, 0.1, 0.2, 0.5), (7.5, 2.0, 1.0, 0.0), (1e-3, 1e-6, 0.0, 2.0),
])  # fmt: skip
def test_slope_is_the_steepest_finite_difference_of_the_engines_own_curve(f_s, v_s, b, f_c):
    fb = fr.pack_friction(1, np.array([b]), np.array([f_c]), np.array([f_s]), np.array([v_s]),
                          np.zeros(1))  # fmt: skip
    expected = float(fr.stribeck_slope(np.array([f_s]), np.array([v_s]))[0])
    assert expected == pytest.approx(math.sqrt(2.0 / math.e) * f_s / v_s, rel=1e-15)
    step = 1e-5 * v_s
    for d in (1.0, -1.0):  # either side of rest: the same negative damping
        v = d * np.linspace(step, 4.0 * v_s, 40001)
        tau = np.array([fr.sliding_torque(fb, 0, x, d) for x in v])
        slope = np.gradient(tau, v) - b  # the Stribeck part of ∂τ/∂q̇
        assert np.all(slope <= 1e-9 * expected)  # never a positive damping
        k = int(np.argmin(slope))
        assert -slope[k] == pytest.approx(expected, rel=1e-6)
        assert abs(v[k]) == pytest.approx(v_s / math.sqrt(2.0), rel=1e-3)


def test_no_stribeck_term_no_slope():
    assert fr.stribeck_slope(np.array([0.0, 2.0]), np.array([0.0, 0.5])).tolist() == [
        0.0, 2.0 * fr.STRIBECK_SLOPE / 0.5]  # fmt: skip


def test_sharp_curve_is_unresolved_with_the_substeps_that_fit_never_refused():
    robot = two_link_robot()
    poses, dt = sampled_poses(robot), 1e-4
    found = integrity.check_stability(_plant(robot, 1, **SHARP), dt, poses)
    assert found is not None and found.marks_untrusted and not found.oscillates
    assert found.stribeck_slope == pytest.approx(fr.STRIBECK_SLOPE * 3.0 / 1e-4, rel=1e-12)
    assert found.stribeck_joint == 1
    # Independently: the largest |eigenvalue| of M⁻¹ diag(b + s) over the poses bounds the rate.
    plant = _plant(robot, 1, **SHARP)
    terms = plant.friction_terms()
    rate_per_joint = terms["damping"] + terms["viscous"] + fr.stribeck_slope(
        terms["stribeck"], terms["stribeck_velocity"])  # fmt: skip
    data = robot.model.createData()
    rate = 0.0
    for q in poses:
        upper = np.triu(pin.crba(robot.model, data, q))  # CRBA fills the upper triangle
        minv = np.linalg.inv(upper + np.triu(upper, 1).T)
        rate = max(rate, float(np.max(np.abs(np.linalg.eigvals(minv * rate_per_joint)))))
    assert found.h_mu == pytest.approx(dt * rate, rel=1e-9)
    fit = found.substeps
    assert fit is not None and dt / fit * rate <= integrity.RK4_ACCURACY_LIMIT
    fewest = math.ceil(dt * rate / integrity.RK4_ACCURACY_LIMIT)  # 17: the search steps by 10 %
    assert fewest <= fit <= math.ceil(1.1 * fewest)  # beyond 16 substeps
    cause = integrity.unresolved_cause(found, 1, dt)
    assert "Stribeck term on joint 1" in cause and f"substeps={fit}" in cause
    assert integrity.check_stability(_plant(robot, fit, **SHARP), dt, poses) is None
    # A curve so sharp that no substeps fit is still a warning, not a refusal: the Stribeck
    # term only lowers the damping, and RK4 under-resolves a growing mode, never amplifies it.
    razor = integrity.check_stability(
        _plant(robot, 1, stribeck=3.0, stribeck_velocity=1e-12), dt, poses)  # fmt: skip
    assert razor is not None and razor.substeps is None and razor.stribeck_slope > 0


def test_default_friction_is_resolved_and_the_viscous_cause_stays_when_it_is_the_fastest():
    robot = two_link_robot()
    poses = sampled_poses(robot)
    assert integrity.check_stability(_plant(robot, 1), 1e-4, poses) is None
    # a viscous friction beyond the Stribeck slope: the damped-mode cause, as before
    found = integrity.check_stability(_plant(robot, 1, viscous_friction=8000.0), 1e-4, poses)
    assert found is not None and found.stribeck_slope == 0.0 and found.stribeck_joint == 0
    assert "fastest damped mode" in integrity.unresolved_cause(found, 1, 1e-4)


def _metrics(robot, substeps):
    result = tp.simulate(robot, tp.make_controller("tdefxfsmc"), "friction",
                         scenario_params=SHARP, duration=2.0, substeps=substeps)  # fmt: skip
    m = result.summary["metrics"]
    keys = ("tde_rms_error_after_transient", "torque_total_variation_after_transient")
    return result.summary, np.array([m[k][0] for k in keys])


@pytest.mark.slow
def test_sharp_curve_run_is_untrusted_and_the_fitting_substeps_match_a_finer_reference():
    robot = two_link_robot()
    coarse, off = _metrics(robot, 1)
    assert coarse["status"] == "untrusted"
    mode = coarse["unresolved_mode"]
    assert mode["fitting_substeps"] == 18 and "Stribeck" in mode["cause"]
    _, reference = _metrics(robot, 32)
    fine, close = _metrics(robot, mode["fitting_substeps"])
    assert fine["status"] == "ok" and "unresolved_mode" not in fine
    # 1 substep: the stick–slip after the transient is materially off (9.5 %, 3.9 % measured);
    # the substeps that fit: within 1 % (0.54 %, 0.27 %) of 32 (which is 0.02 % off 64).
    assert np.max(np.abs(off / reference - 1.0)) > 0.05
    assert np.all(np.abs(close / reference - 1.0) < 0.01)
