"""The resolution check judges the viscous and Stribeck terms together when only the sum is fast.

Before: two_link at dt = 1e-4 with a viscous friction alone at h_rk·|μ| ≈ 0.25 and a Stribeck
slope alone at ≈ 0.12 (together ≈ 0.37) warned "h_rk·|μ| = 0.25 … will be marked untrusted"
but returned ``Unresolved(h_mu=0.25)``, whose ``marks_untrusted`` is False: the run said ok.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin import integrity
from tdefx_pin.plant import Plant

from .test_s32d_stribeck import sampled_poses, two_link_robot

BOTH = {"viscous_friction": 1300.0, "stribeck": 3.0, "stribeck_velocity": 4e-3}
DT = 1e-4


def _plant(robot, **params):
    return Plant(robot.model, tp.make_scenario("friction", robot.model.nv, params), 1)


def _rate(robot, poses, damping):
    """Independently: max |eig(M⁻¹ diag(damping))| over the poses [1/s]."""
    data, rate = robot.model.createData(), 0.0
    for q in poses:
        m = tp.integrity.mass_matrix(robot.model, data, q)
        rate = max(rate, float(np.max(np.abs(np.linalg.eigvals(np.linalg.inv(m) * damping)))))
    return rate


def test_each_term_resolved_alone_but_their_sum_is_not_marks_the_run_untrusted(caplog):
    robot = two_link_robot()
    poses, plant = sampled_poses(robot), _plant(robot, **BOTH)
    viscous, _ = integrity.plant_rates(plant)
    slope = integrity.stribeck_rates(plant)
    alone_viscous = DT * _rate(robot, poses, viscous)
    alone_stribeck = DT * _rate(robot, poses, slope)
    together = DT * _rate(robot, poses, viscous + slope)
    limit = integrity.RK4_ACCURACY_LIMIT
    assert alone_viscous < limit and alone_stribeck < limit < together  # the case itself
    with caplog.at_level(logging.WARNING, logger="tdefx_pin.integrity"):
        found = integrity.check_stability(plant, DT, poses)
    assert found is not None and found.marks_untrusted
    assert found.h_mu == pytest.approx(together, rel=1e-9)
    warned = " ".join(r.getMessage() for r in caplog.records)
    assert f"h_rk·|μ| = {together:.3g}" in warned and f"{alone_viscous:.3g}" not in warned
    cause = integrity.unresolved_cause(found, 1, DT)
    assert f"h_rk·|μ| = {together:.3g}" in cause
    assert "Stribeck term" in cause and "viscous" in cause  # both terms are named
    fit = found.substeps
    assert fit is not None and integrity.check_stability(
        Plant(robot.model, plant.scenario, fit), DT, poses) is None  # fmt: skip


def test_the_run_of_such_a_plant_says_untrusted_with_the_sum_as_its_cause():
    result = tp.simulate(two_link_robot(), tp.make_controller("tdefxfsmc"), "friction",
                         scenario_params=BOTH, duration=0.05)  # fmt: skip
    summary = result.summary
    assert summary["status"] == "untrusted"
    cause = summary["unresolved_mode"]["cause"]
    assert "Stribeck term on joint" in cause and "together with the viscous" in cause
