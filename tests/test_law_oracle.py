"""Every law against a literal transcription of its equations, with DISTINCT values for every gain.

The paper's gains have K1 = K2 and K̄1 = K̄2, so a law that swapped them would pass any test run
with the defaults. Here every gain, exponent and per-joint value differs from every other one
(and joint 1 from joint 2), so a swapped, dropped or mis-signed term changes the torque. The
transcriptions are written from the module docstrings (SPEC §3 for TDEFxFSMC) without calling
the package's law code; the measurements include exact zeros and errors below the |ε| floor.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import tdefx_pin as tp
from tdefx_pin.controllers._adaptive import adapt as package_adapt
from tdefx_pin.controllers._math import SIG_CEILING, sat
from tdefx_pin.controllers._math import sig as package_sig
from tdefx_pin.measurement import Measurement, ReferenceSample

from .test_controller import H, reference_law, run_controller

N = 2

#: TDEFxFSMC with every gain and exponent different (and still valid).
DISTINCT = dict(
    varsigma1=0.62, varsigma2=1.23, lambda1=0.74, lambda2=1.37, mu1=0.83, mu2=1.17,
    k1=0.07, k2=0.13, kbar1=21.0, kbar2=37.0, kappa1=4.1, kappa2=11.9, alpha=(0.55, 0.8),
    gamma=0.03, error_floor=3e-6,
)  # fmt: skip


def sig(x, p):
    return np.sign(x) * np.abs(x) ** p


def sequence(steps=120, seed=3):
    """(ε, ε̇, q̈, u_prev, q̈_d) per step: smooth decay, exact zeros, errors under the floor."""
    rng = np.random.default_rng(seed)
    seq = []
    for k in range(steps):
        t = k * H
        eps = np.array([1.3 * np.exp(-40 * t), -0.4 * np.cos(60 * t)]) + 1e-3 * rng.normal(size=2)
        if k % 17 == 5:
            eps[0] = 0.0  # exactly on the reference: the guarded factor
        if k % 23 == 7:
            eps[1] = 2e-6  # between 1e-6 (the default floor) and 3e-6 (DISTINCT's)
        if k % 29 == 11:
            eps[0] = -3e-6  # exactly on DISTINCT's floor: not below it, not counted
        deps = np.array([-52 * np.exp(-40 * t), 24 * np.sin(60 * t)]) + rng.normal(size=2)
        ddq = rng.normal(size=2) * 8 if k else np.zeros(2)
        u_prev = rng.normal(size=2) * 60 if k else np.zeros(2)
        seq.append((eps, deps, ddq, u_prev, rng.normal(size=2)))
    return seq


def literal_guard_count(seq, floor):
    return sum(bool(np.any(np.abs(eps) < floor)) for eps, *_ in seq)


# --- TDEFxFSMC: numpy law (both operators) and the compiled kernel ----------------------------


@pytest.mark.parametrize(("method", "rtol"), [("exact", 1e-10), ("soe", 1e-7)])
def test_tdefxfsmc_with_distinct_gains_matches_the_literal_law(method, rtol):
    seq = sequence()
    params = {**DISTINCT, "alpha": np.array(DISTINCT["alpha"])}
    expected = reference_law(seq, params, floor=DISTINCT["error_floor"])
    ctrl = tp.TDEFxFSMC(fractional_method=method, **DISTINCT)
    got = run_controller(ctrl, seq)
    np.testing.assert_allclose(got, expected, rtol=rtol, atol=rtol * np.abs(expected).max())
    assert ctrl.diagnostics()["guard_activations"] == literal_guard_count(seq, 3e-6)


def test_every_gain_of_tdefxfsmc_moves_the_torque():
    """Each parameter of DISTINCT, nudged by 1 % alone, moves the literal law by far more than
    the 1e-10 the exact-operator comparison allows: no gain is invisible to that test."""
    seq = sequence(40)
    params = {**DISTINCT, "alpha": np.array(DISTINCT["alpha"])}
    base = reference_law(seq, params, floor=3e-6)
    for key in DISTINCT:
        if key in ("error_floor", "alpha"):
            continue
        nudged = reference_law(seq, {**params, key: params[key] * 1.01}, floor=3e-6)
        assert np.max(np.abs(nudged - base)) > 1e-8 * np.max(np.abs(base)), key


def compiled_run(seq, params):
    from tdefx_pin.laws import tdefxfsmc as _tdefxfsmc

    ctrl = tp.TDEFxFSMC(**params)
    ctrl.reset(N, H, len(seq))
    state = ctrl.engine_law().buf
    out = np.zeros(3 * N)
    rows = []
    for eps, deps, ddq, u_prev, ddq_d in seq:
        _tdefxfsmc.law(state, np.concatenate([eps, deps, ddq, u_prev, ddq_d]), out)
        rows.append(out.copy())
    ctrl.absorb_engine_state(state)
    return np.array(rows), ctrl


def test_compiled_law_with_distinct_gains_matches_the_literal_law():
    seq = sequence()
    params = {**DISTINCT, "alpha": np.array(DISTINCT["alpha"])}
    expected = reference_law(seq, params, floor=3e-6)
    rows, ctrl = compiled_run(seq, DISTINCT)
    u = rows[:, :N]
    np.testing.assert_allclose(u, expected, rtol=1e-7, atol=1e-7 * np.abs(expected).max())
    numpy_u = run_controller(tp.TDEFxFSMC(**DISTINCT), seq)  # same operators: to rounding
    np.testing.assert_allclose(u, numpy_u, rtol=1e-11, atol=1e-11 * np.abs(numpy_u).max())
    psi_hat = np.array([ddq - u_prev / np.array(DISTINCT["alpha"]) for _, _, ddq, u_prev, _ in seq])
    np.testing.assert_allclose(rows[:, N : 2 * N], psi_hat, rtol=1e-14, atol=1e-12)
    assert ctrl.diagnostics()["guard_activations"] == literal_guard_count(seq, 3e-6)


# --- baselines ------------------------------------------------------------------------------


def states(steps=30, seed=11):
    """Measurements and references of a 2-joint arm with distinct joints, incl. exact zeros."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(steps):
        q = rng.uniform(-2, 2, N)
        dq = rng.uniform(-3, 3, N)
        ref = ReferenceSample(q - rng.uniform(-0.5, 0.5, N), rng.uniform(-1, 1, N),
                              rng.uniform(-2, 2, N))  # fmt: skip
        if k % 7 == 3:
            ref = ReferenceSample(q.copy(), dq.copy(), ref.ddq)  # ε = ε̇ = 0 exactly
        meas = Measurement(
            t=k * H, q=q, dq=dq, ddq=rng.uniform(-5, 5, N) if k else np.zeros(N),
            error=q - ref.q, derror=dq - ref.dq,
            u_prev=rng.uniform(-10, 10, N) if k else np.zeros(N),
        )  # fmt: skip
        out.append((meas, ref))
    return out


def run(ctrl, robot, seq):
    if ctrl.needs_model:
        ctrl.bind_nominal_model(tp.build_nominal_model(robot))
    ctrl.reset(N, H, len(seq))
    return [ctrl.compute(m, r) for m, r in seq]


def nominal_torque(robot, factor, q, dq, accel):
    """M₀ accel + C₀ q̇ + g₀ of a model whose masses, inertias, armature are times ``factor``."""
    model = tp.build_nominal_model(robot)
    for i in range(1, model.njoints):
        old = model.inertias[i]
        model.inertias[i] = pin.Inertia(factor * old.mass, old.lever, factor * old.inertia)
    model.armature = factor * np.array(model.armature)
    return pin.rnea(model, model.createData(), q, dq, accel)


def test_tdc_with_distinct_gains(two_link):
    p = dict(alpha=(0.45, 0.9), kp=(310.0, 520.0), kd=(27.0, 41.0))
    a, kp, kd = (np.array(p[k]) for k in ("alpha", "kp", "kd"))
    seq = states()
    for (m, r), out in zip(seq, run(tp.TDC(**p), two_link, seq), strict=True):
        psi_hat = m.ddq - m.u_prev / a
        expected = a * (r.ddq - kd * m.derror - kp * m.error - psi_hat)
        np.testing.assert_allclose(out.u, expected, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(out.psi_hat, psi_hat, rtol=1e-13, atol=1e-12)


def test_ctc_with_distinct_gains(two_link):
    p = dict(kp=(610.0, 280.0), kd=(47.0, 33.0), model_error=0.17)
    kp, kd = np.array(p["kp"]), np.array(p["kd"])
    seq = states()
    for (m, r), out in zip(seq, run(tp.CTC(**p), two_link, seq), strict=True):
        accel = r.ddq - kd * m.derror - kp * m.error
        expected = nominal_torque(two_link, 1.17, m.q, m.dq, accel)
        np.testing.assert_allclose(out.u, expected, rtol=1e-12, atol=1e-10)


def test_tde_nftsmc_with_distinct_gains(two_link):
    p = dict(alpha=(0.5, 0.7), k1=(1.3, 0.8), lambda1=2.3, k2=(0.21, 0.37), lambda2=1.45,
             k3=(7.0, 9.5), k4=(11.0, 15.0), phi=(0.3, 0.7))  # fmt: skip
    a, k1, k2, k3, k4, phi = (np.array(p[k]) for k in ("alpha", "k1", "k2", "k3", "k4", "phi"))
    l1, l2 = p["lambda1"], p["lambda2"]
    seq = states()
    zeta = np.zeros(N)
    for (m, r), out in zip(seq, run(tp.TDENFTSMC(**p), two_link, seq), strict=True):
        e, de = m.error, m.derror
        s = e + k1 * sig(e, l1) + k2 * sig(de, l2)
        psi_hat = m.ddq - m.u_prev / a
        u_r = -k3 * sig(s, 0.5) + zeta
        eq = (1 + k1 * l1 * np.abs(e) ** (l1 - 1)) * sig(de, 2 - l2) / (k2 * l2)
        expected = a * (r.ddq - eq + u_r - psi_hat)
        zeta = zeta - H * k4 * np.clip(s / phi, -1, 1)
        np.testing.assert_allclose(out.u, expected, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(out.s, s, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(out.psi_hat, psi_hat, rtol=1e-13, atol=1e-12)


def adapt(rho, s, eta, sigma):
    return np.maximum(rho + H * eta * (np.abs(s) - sigma * rho), 0.0)


def test_afxsmc_with_distinct_gains(two_link):
    p = dict(k1=(2.0, 2.6), a1=1.55, k2=(3.1, 3.7), a2=0.64, eps_s=0.05, k3=(4.2, 4.9), b1=1.3,
             k4=(6.1, 6.8), b2=0.71, eta=(12.0, 17.0), sigma=(0.2, 0.45), phi=(0.3, 0.6),
             rho0=(0.8, 1.4), model_error=-0.12)  # fmt: skip
    g = {k: np.array(v) for k, v in p.items() if isinstance(v, tuple)}
    a1, a2, es, b1, b2 = p["a1"], p["a2"], p["eps_s"], p["b1"], p["b2"]
    l1, l2 = (2 - a2) * es ** (a2 - 1), (a2 - 1) * es ** (a2 - 2)
    seq = states()
    rho = g["rho0"].copy()
    ctrl = tp.AFxSMC(**p)
    for (m, r), out in zip(seq, run(ctrl, two_link, seq), strict=True):
        e, de = m.error, m.derror
        inside = np.abs(e) < es
        beta = np.where(inside, l1 * e + l2 * e * np.abs(e), sig(e, a2))
        dbeta = np.where(
            inside, l1 + 2 * l2 * np.abs(e), a2 * np.abs(np.where(inside, 1, e)) ** (a2 - 1)
        )
        s = de + g["k1"] * sig(e, a1) + g["k2"] * beta
        accel = (r.ddq - g["k1"] * a1 * np.abs(e) ** (a1 - 1) * de - g["k2"] * dbeta * de
                 - g["k3"] * sig(s, b1) - g["k4"] * sig(s, b2)
                 - rho * np.clip(s / g["phi"], -1, 1))  # fmt: skip
        expected = nominal_torque(two_link, 0.88, m.q, m.dq, accel)
        rho = adapt(rho, s, g["eta"], g["sigma"])
        np.testing.assert_allclose(out.s, s, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(out.u, expected, rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose(ctrl.diagnostics()["adaptive_gain_final"], rho, rtol=1e-12)


def test_aftfosmc_with_distinct_gains_and_full_memory_gl(two_link):
    from tdefx_pin.fractional import gl_weights

    p = dict(fo_order=0.72, power=0.66, k1=(30.0, 41.0), k2=(50.0, 58.0), k3=(33.0, 39.0),
             k4=(47.0, 55.0), eta=(14.0, 22.0), sigma=(0.1, 0.3), phi=(0.04, 0.07),
             rho0=(0.5, 0.9), model_error=0.23)  # fmt: skip
    g = {k: np.array(v) for k, v in p.items() if isinstance(v, tuple)}
    nu, gam = p["fo_order"], p["power"]
    seq = states()
    xs, rho = [], g["rho0"].copy()
    ctrl = tp.AFtFoSMC(fractional_method="exact", **p)

    def gl(order):
        w = gl_weights(order, len(xs))
        return H**-order * (w[:, None] * np.array(xs)[::-1]).sum(axis=0)

    for (m, r), out in zip(seq, run(ctrl, two_link, seq), strict=True):
        e, de = m.error, m.derror
        xs.append(sig(e, gam))
        s = de + g["k1"] * e + g["k2"] * gl(nu - 1)
        accel = (r.ddq - g["k1"] * de - g["k2"] * gl(nu) - g["k3"] * s
                 - (rho + g["k4"]) * np.clip(s / g["phi"], -1, 1))  # fmt: skip
        expected = nominal_torque(two_link, 1.23, m.q, m.dq, accel)
        rho = adapt(rho, s, g["eta"], g["sigma"])
        np.testing.assert_allclose(out.s, s, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(out.u, expected, rtol=1e-10, atol=1e-8)
    np.testing.assert_allclose(ctrl.diagnostics()["adaptive_gain_final"], rho, rtol=1e-12)


def test_compiled_law_takes_over_the_guard_count_of_earlier_numpy_steps():
    seq = sequence(40)
    ctrl = tp.TDEFxFSMC(**DISTINCT)
    run_controller(ctrl, seq[:20])  # the numpy law for 20 steps (resets the controller)
    before = ctrl.diagnostics()["guard_activations"]
    assert before == literal_guard_count(seq[:20], 3e-6) > 0
    state = ctrl.engine_law().buf
    from tdefx_pin.laws import tdefxfsmc as _tdefxfsmc

    out = np.zeros(3 * N)
    for eps, deps, ddq, u_prev, ddq_d in seq[20:]:
        _tdefxfsmc.law(state, np.concatenate([eps, deps, ddq, u_prev, ddq_d]), out)
    ctrl.absorb_engine_state(state)
    assert ctrl.diagnostics()["guard_activations"] == literal_guard_count(seq, 3e-6)


# --- shared helpers of the laws -------------------------------------------------------------


def test_sig_is_signed_power_capped_at_the_ceiling():
    x = np.array([-8.0, -0.25, 0.0, 0.25, 8.0])
    np.testing.assert_array_equal(package_sig(x, 1.5), np.sign(x) * np.abs(x) ** 1.5)
    assert SIG_CEILING == 1e100
    np.testing.assert_array_equal(package_sig(np.array([1e60, -1e60]), 2.0), [1e100, -1e100])
    np.testing.assert_array_equal(sat(np.array([-3.0, -1.0, -0.5, 0.0, 0.5, 1.0, 3.0])),
                                  [-1.0, -1.0, -0.5, 0.0, 0.5, 1.0, 1.0])  # fmt: skip


def test_adaptive_gain_is_euler_of_its_law_and_never_negative():
    rho, s = np.array([0.0, 2.0, 0.5]), np.array([0.3, -0.1, 0.0])
    eta, sigma = np.array([10.0, 4.0, 7.0]), np.array([0.0, 0.5, 3.0])
    dt = 0.01
    np.testing.assert_allclose(
        package_adapt(rho, s, eta, sigma, dt), rho + dt * eta * (np.abs(s) - sigma * rho),
        rtol=1e-15,
    )  # fmt: skip
    # at rest on s = 0 from zero, it stays exactly zero; a large leak stops at zero
    np.testing.assert_array_equal(
        package_adapt(np.zeros(2), np.zeros(2), eta[:2], sigma[:2], dt), 0
    )
    assert package_adapt(np.array([1.0]), np.zeros(1), np.array([50.0]), np.array([5.0]), 0.01) == 0
