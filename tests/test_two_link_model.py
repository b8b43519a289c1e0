"""The URDF plant of the paper's arm equals the paper's closed form (theory §1)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

M1 = M2 = 0.15  # [kg]
L1 = L2 = 1.0  # [m]
INERTIA = 0.5  # [kg m^2]
G = 9.8  # [m/s^2]


def closed_form(q: np.ndarray, dq: np.ndarray):
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    m11 = (M1 + M2) * L1**2 + M2 * L2**2 + 2 * M2 * L1 * L2 * c2 + INERTIA
    m12 = M2 * L2**2 + M2 * L1 * L2 * c2
    m22 = M2 * L2**2 + INERTIA
    mass = np.array([[m11, m12], [m12, m22]])
    # consistent Coriolis (the paper's printed vector swaps dq1^2 and dq2^2)
    coriolis = np.array(
        [
            -M2 * L1 * L2 * s2 * (2 * dq[0] * dq[1] + dq[1] ** 2),
            M2 * L1 * L2 * s2 * dq[0] ** 2,
        ]
    )
    g1 = np.cos(q[0]) * (M1 * L1 + M2 * L2) * G + np.cos(q[0] + q[1]) * M2 * L2 * G
    gravity = np.array([g1, np.cos(q[0] + q[1]) * M2 * L2 * G])
    return mass, coriolis, gravity


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(1)
    return [(rng.uniform(-np.pi, np.pi, 2), rng.uniform(-5, 5, 2)) for _ in range(50)]


def test_mass_gravity_coriolis_match_closed_form(two_link, states):
    model = two_link.model
    data = model.createData()
    for q, dq in states:
        mass, coriolis, gravity = closed_form(q, dq)
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        np.testing.assert_allclose(m, mass, atol=1e-12, rtol=0)
        np.testing.assert_allclose(
            pin.computeGeneralizedGravity(model, data, q), gravity, atol=1e-12, rtol=0
        )
        nle = pin.nonLinearEffects(model, data, q, dq)
        np.testing.assert_allclose(nle - gravity, coriolis, atol=1e-12, rtol=0)


def test_aba_matches_closed_form_and_rnea(two_link, states):
    model = two_link.model
    data = model.createData()
    rng = np.random.default_rng(2)
    for q, dq in states:
        tau = rng.uniform(-20, 20, 2)
        mass, coriolis, gravity = closed_form(q, dq)
        expected = np.linalg.solve(mass, tau - coriolis - gravity)
        a = pin.aba(model, data, q, dq, tau)
        np.testing.assert_allclose(a, expected, atol=1e-12, rtol=0)
        np.testing.assert_allclose(pin.rnea(model, data, q, dq, a), tau, atol=1e-12, rtol=0)


def test_q_zero_is_horizontal_and_positive_q_lifts(two_link):
    model = two_link.model
    data = model.createData()
    tip = model.getFrameId("tip")
    pin.framesForwardKinematics(model, data, np.zeros(2))
    np.testing.assert_allclose(data.oMf[tip].translation, [2.0, 0.0, 0.0], atol=1e-12)
    pin.framesForwardKinematics(model, data, np.array([0.3, 0.0]))
    assert data.oMf[tip].translation[2] > 0.5
    assert two_link.gravity == pytest.approx(9.8)
    np.testing.assert_array_equal(two_link.model.armature, [0.5, 0.5])
