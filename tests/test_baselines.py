"""The baseline laws against independent computations: the plant's ABA, closed forms, GL sums."""

from __future__ import annotations

import importlib

import numpy as np
import pinocchio as pin
import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError, ParameterError
from tdefx_pin.fractional import gl_weights
from tdefx_pin.measurement import Measurement, ReferenceSample

H = 1e-4
RNG = np.random.default_rng(7)


def sig(x, p):
    return np.sign(x) * np.abs(x) ** p


def sample_state():
    q = RNG.uniform(-2, 2, 2)
    dq = RNG.uniform(-3, 3, 2)
    ref = ReferenceSample(
        q - RNG.uniform(-0.5, 0.5, 2), RNG.uniform(-1, 1, 2), RNG.uniform(-2, 2, 2)
    )
    meas = Measurement(
        t=0.0, q=q, dq=dq, ddq=RNG.uniform(-5, 5, 2), error=q - ref.q, derror=dq - ref.dq,
        u_prev=RNG.uniform(-10, 10, 2),
    )  # fmt: skip
    return meas, ref


def bound(ctrl, robot, model=None):
    if ctrl.needs_model:
        ctrl.bind_nominal_model(model or tp.build_nominal_model(robot))
    ctrl.reset(2, H, 100)
    return ctrl


def true_acceleration(robot, q, dq, u):
    """The plant without f~, d~ (nominal scenario): ABA of the true model."""
    data = robot.model.createData()
    return pin.aba(robot.model, data, q, dq, u)


def closed_form_pd(t, e0, de0, w):
    """Solution of e'' + 2 w e' + w^2 e = 0 (critically damped target dynamics)."""
    return (e0 + (de0 + w * e0) * t[:, None]) * np.exp(-w * t[:, None])


# --- TDE laws: the closed loop they promise, with the plant's true acceleration ------------


def test_tdc_law_gives_target_dynamics_plus_tde_error(two_link):
    ctrl = bound(tp.TDC(kp=300.0, kd=30.0, alpha=0.6), two_link)
    for _ in range(5):
        meas, ref = sample_state()
        out = ctrl.compute(meas, ref)
        ddq = true_acceleration(two_link, meas.q, meas.dq, out.u)
        psi = ddq - out.u / 0.6  # truth in the same convention, at the applied torque
        ddeps = ddq - ref.ddq
        target = -30.0 * meas.derror - 300.0 * meas.error
        np.testing.assert_allclose(ddeps, target + psi - out.psi_hat, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(out.psi_hat, meas.ddq - meas.u_prev / 0.6)


def test_tde_nftsmc_sliding_derivative_identity(two_link):
    """ṡ = K2 λ2 |ε̇|^(λ2−1) (u_r + Ψ − Ψ̂) with u_r = −K3 sig^½(s) + ζ (ζ = 0 at the start)."""
    p = dict(k1=1.3, lambda1=2.2, k2=0.2, lambda2=1.4, k3=7.0, k4=11.0, alpha=0.6)
    ctrl = bound(tp.TDENFTSMC(**p), two_link)
    meas, ref = sample_state()
    out = ctrl.compute(meas, ref)
    e, de = meas.error, meas.derror
    s = e + p["k1"] * sig(e, p["lambda1"]) + p["k2"] * sig(de, p["lambda2"])
    np.testing.assert_allclose(out.s, s)
    ddq = true_acceleration(two_link, meas.q, meas.dq, out.u)
    psi = ddq - out.u / p["alpha"]
    dde = ddq - ref.ddq
    s_dot = (
        de * (1 + p["k1"] * p["lambda1"] * np.abs(e) ** (p["lambda1"] - 1))
        + p["k2"] * p["lambda2"] * np.abs(de) ** (p["lambda2"] - 1) * dde
    )
    u_r = -p["k3"] * sig(s, 0.5)
    gain = p["k2"] * p["lambda2"] * np.abs(de) ** (p["lambda2"] - 1)
    np.testing.assert_allclose(s_dot, gain * (u_r + psi - out.psi_hat), rtol=1e-9, atol=1e-9)


def test_tde_nftsmc_integrates_the_super_twisting_term(two_link):
    ctrl = bound(tp.TDENFTSMC(k4=50.0, phi=1e-3), two_link)
    meas, ref = sample_state()
    first = ctrl.compute(meas, ref)
    second = ctrl.compute(meas, ref)  # same input: only ζ has changed, by −h K4 sat(s/φ)
    zeta = -H * 50.0 * np.clip(first.s / 1e-3, -1, 1)
    np.testing.assert_allclose(second.u - first.u, 0.6 * zeta, rtol=1e-8)


def test_tde_nftsmc_needs_lambda1_above_lambda2():
    with pytest.raises(ParameterError, match="lambda1 > lambda2"):
        tp.TDENFTSMC(lambda1=1.2, lambda2=1.5)


# --- model-based laws: with the exact model, the reaching law holds exactly ---------------


def test_afxsmc_reaching_law_with_exact_model(two_link):
    """ṡ = −K3 sig^b1(s) − K4 sig^b2(s) − ρ̂ sat(s/φ) on the true plant (nominal scenario)."""
    p = dict(k1=2.0, a1=1.5, k2=3.0, a2=0.6, eps_s=0.05, k3=4.0, b1=1.3, k4=6.0, b2=0.7,
             phi=0.1, rho0=2.5)  # fmt: skip
    ctrl = bound(tp.AFxSMC(**p), two_link)
    for _ in range(5):
        meas, ref = sample_state()
        rho = ctrl.rho_hat.copy()
        out = ctrl.compute(meas, ref)
        e, de = meas.error, meas.derror
        beta_prime = np.where(
            np.abs(e) >= p["eps_s"],
            p["a2"] * np.abs(e) ** (p["a2"] - 1),
            (2 - p["a2"]) * p["eps_s"] ** (p["a2"] - 1)
            + 2 * (p["a2"] - 1) * p["eps_s"] ** (p["a2"] - 2) * np.abs(e),
        )
        dde = true_acceleration(two_link, meas.q, meas.dq, out.u) - ref.ddq
        s_dot = (
            dde + p["k1"] * p["a1"] * np.abs(e) ** (p["a1"] - 1) * de + p["k2"] * beta_prime * de
        )
        s = out.s
        reach = (
            -p["k3"] * sig(s, p["b1"])
            - p["k4"] * sig(s, p["b2"])
            - rho * np.clip(s / p["phi"], -1, 1)
        )
        np.testing.assert_allclose(s_dot, reach, rtol=1e-9, atol=1e-8)
        np.testing.assert_allclose(ctrl.rho_hat, np.maximum(rho + H * 20.0 * np.abs(s), 0))


def test_afxsmc_patch_is_c1_at_the_band_edge():
    from tdefx_pin.laws._math import c1_patch, patch_coefficients

    a2, es = 0.6, 0.02
    l1, l2 = patch_coefficients(a2, es)

    def beta(x):
        return np.array([c1_patch(xi, a2, es, l1, l2) for xi in x]).T

    inside = np.array([es * (1 - 1e-9), -es * (1 - 1e-9)])
    outside = np.array([es * (1 + 1e-9), -es * (1 + 1e-9)])
    (b_in, db_in), (b_out, db_out) = beta(inside), beta(outside)
    np.testing.assert_allclose(b_in, b_out, rtol=1e-7)
    np.testing.assert_allclose(db_in, db_out, rtol=1e-7)
    b0, db0 = beta(np.zeros(2))
    assert np.all(b0 == 0) and np.all(np.isfinite(db0))


def test_aftfosmc_reaching_law_with_exact_model_and_full_memory_gl(two_link):
    """ṡ identity with D^ν computed independently by the full-memory GL sum of the history."""
    p = dict(fo_order=0.7, power=0.8, k1=3.0, k2=2.0, k3=4.0, k4=1.5, phi=0.2)
    ctrl = bound(tp.AFtFoSMC(**p), two_link)
    history = []
    for k in range(40):
        meas, ref = sample_state()
        rho = ctrl.rho_hat.copy()
        out = ctrl.compute(meas, ref)
        history.append(sig(meas.error, p["power"]))
        x = np.array(history)
        w_d = gl_weights(p["fo_order"], k + 1)
        w_i = gl_weights(p["fo_order"] - 1, k + 1)
        d_nu = H ** -p["fo_order"] * (w_d[:, None] * x[::-1]).sum(0)
        i_nu = H ** (1 - p["fo_order"]) * (w_i[:, None] * x[::-1]).sum(0)
        s = meas.derror + p["k1"] * meas.error + p["k2"] * i_nu
        np.testing.assert_allclose(out.s, s, rtol=1e-6, atol=1e-9)
        dde = true_acceleration(two_link, meas.q, meas.dq, out.u) - ref.ddq
        s_dot = dde + p["k1"] * meas.derror + p["k2"] * d_nu
        reach = -p["k3"] * s - (rho + p["k4"]) * np.clip(s / p["phi"], -1, 1)
        np.testing.assert_allclose(s_dot, reach, rtol=1e-6, atol=1e-6 * np.abs(d_nu).max())


def test_ctc_model_error_scales_the_torque_exactly(two_link):
    """M, C, g are linear in the inertial parameters: model_error = 0.2 gives 1.2 × u."""
    exact = bound(tp.CTC(), two_link)
    wrong = bound(tp.CTC(model_error=0.2), two_link)
    meas, ref = sample_state()
    np.testing.assert_allclose(wrong.compute(meas, ref).u, 1.2 * exact.compute(meas, ref).u)


def test_nominal_model_is_rebuilt_not_shared(two_link):
    ctrl = bound(tp.CTC(model_error=-0.3), two_link)
    assert ctrl.nominal_model is not two_link.model
    data = two_link.model.createData()
    q, v, a = np.array([0.3, -1.0]), np.array([0.5, 2.0]), np.array([1.0, -2.0])
    truth = pin.rnea(two_link.model, data, q, v, a)
    np.testing.assert_allclose(ctrl.nominal.inverse_dynamics(q, v, a), 0.7 * truth, rtol=1e-12)
    np.testing.assert_allclose(two_link.model.armature, [0.5, 0.5])  # the plant is untouched
    fresh = tp.build_nominal_model(two_link)
    np.testing.assert_allclose(pin.rnea(fresh, fresh.createData(), q, v, a), truth, rtol=1e-12)


def test_model_based_law_without_a_model_says_how_to_fix_it():
    with pytest.raises(ConfigError, match="bind_nominal_model"):
        tp.CTC().reset(2, H, 10)


# --- whole runs: the closed loop the laws promise ------------------------------------------


@pytest.mark.parametrize("name,scenario", [("ctc", "nominal"), ("tdc", "uncertain")])
def test_pd_target_dynamics_hold_to_first_order_in_h(two_link, name, scenario):
    """CTC (oracle) and TDC make ε follow ε̈ + 2ω ε̇ + ω² ε = 0; the gap shrinks like h."""
    w = 20.0
    gaps = []
    for h in (2e-4, 4e-4):
        ctrl = tp.make_controller(name, kp=w * w, kd=2 * w)
        r = tp.simulate(two_link, ctrl, scenario, duration=0.4, dt=h, log_every=1)
        a = r.arrays
        pred = closed_form_pd(a["t"], a["error"][0], a["dq"][0] - a["dq_ref"][0], w)
        gaps.append(np.abs(a["error"] - pred).max(axis=0))
    assert np.all(gaps[0] < 2e-3 * np.array([1.9, 0.7]))
    assert np.all((gaps[1] / gaps[0] > 1.8) & (gaps[1] / gaps[0] < 2.2))


def test_ctc_oracle_is_exact_on_the_nominal_plant_after_the_transient(two_link):
    r = tp.simulate(two_link, tp.CTC(), "nominal", duration=1.5)
    assert max(r.metrics["max_abs_error_after_transient"]) < 1e-6
    wrong = tp.simulate(two_link, tp.CTC(model_error=0.3), "nominal", duration=1.5)
    assert min(wrong.metrics["max_abs_error_after_transient"]) > 1e-5  # the model error shows


def test_tde_truth_is_logged_in_each_laws_convention(two_link):
    r = tp.simulate(two_link, tp.TDC(alpha=0.5), "uncertain", duration=0.2)
    a = r.arrays
    np.testing.assert_allclose(a["psi"], a["ddq"] - a["u"] / 0.5, rtol=1e-9, atol=1e-6)
    assert r.summary["controller_provides"] == {"psi_hat": True, "s": False}
    m = tp.simulate(two_link, tp.AFxSMC(), "uncertain", duration=0.05)
    assert m.summary["controller_provides"] == {"psi_hat": False, "s": True}
    assert np.all(m.arrays["psi_hat"] == 0)


def test_simulate_uses_a_given_nominal_model(two_link):
    model = tp.scaled_inertia(tp.build_nominal_model(two_link), 1.5)
    ctrl = tp.CTC()
    tp.simulate(two_link, ctrl, "nominal", duration=0.01, nominal_model=model)
    assert ctrl.nominal_model is model


def test_registry_lists_every_law_with_reconstructions_marked():
    assert list(tp.CONTROLLERS) == ["tdefxfsmc", "afxsmc", "aftfosmc", "tdc", "tde-nftsmc", "ctc"]
    for name in ("afxsmc", "aftfosmc"):
        cls = tp.CONTROLLERS[name]
        assert "RECONSTRUCTION" in importlib.import_module(cls.__module__).__doc__
        assert "Reconstruction" in cls.__doc__
    needs = {n: c.needs_model for n, c in tp.CONTROLLERS.items()}
    assert needs == {"tdefxfsmc": False, "afxsmc": True, "aftfosmc": True, "tdc": False,
                     "tde-nftsmc": False, "ctc": True}  # fmt: skip
