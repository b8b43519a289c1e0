"""Every law against a literal transcription of its equations, with DISTINCT values for every gain.

The paper's gains have K1 = K2 and K̄1 = K̄2, so a law that swapped them would pass any test run
with the defaults. Here every gain, exponent and per-joint value differs from every other one
(and joint 1 from joint 2), so a swapped, dropped or mis-signed term changes the torque. The
transcriptions are written from the module docstrings (docs/theory.md §3 for TDEFxFSMC)
without calling the package's law code; the measurements include exact zeros and errors below
the |ε| floor.

Each law is written once, as a kernel (tdefx_pin/laws/*.py); a controller's ``compute`` runs
that kernel. The kernel section below holds every law's kernel against its oracle over several
steps (fractional and adaptive state), for n = 2 and 7, compiled in this process and as plain
Python in a subprocess (``TDEFX_PIN_FAST=0``: the mode is fixed per process), to 1e-12.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import tdefx_pin as tp
from tdefx_pin.engine.jit import compiled
from tdefx_pin.fractional import gl_weights, soe_weights
from tdefx_pin.laws import ACCELERATION, LAWS, TORQUE, EngineLaw, load
from tdefx_pin.laws import _math as km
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


def engine_run(seq, params):
    """The engine's way: the kernel of engine_law() on its buffer, then absorb_engine_state."""
    ctrl = tp.TDEFxFSMC(**params)
    ctrl.reset(N, H, len(seq))
    law = ctrl.engine_law()
    assert isinstance(law, EngineLaw) and law.kind == TORQUE
    buf = law.buf.copy()  # the engine may advance a copy: absorb_engine_state takes it back
    out = np.zeros(3 * N)
    rows = []
    for eps, deps, ddq, u_prev, ddq_d in seq:
        law.kernel(buf, np.concatenate([eps, deps, ddq, u_prev, ddq_d]), out)
        rows.append(out.copy())
    assert ctrl.diagnostics()["guard_activations"] == 0  # its own buffer did not move
    ctrl.absorb_engine_state(buf)
    return np.array(rows), ctrl


def test_engine_law_with_distinct_gains_matches_the_literal_law():
    seq = sequence()
    params = {**DISTINCT, "alpha": np.array(DISTINCT["alpha"])}
    expected = reference_law(seq, params, floor=3e-6)
    rows, ctrl = engine_run(seq, DISTINCT)
    u = rows[:, :N]
    np.testing.assert_allclose(u, expected, rtol=1e-7, atol=1e-7 * np.abs(expected).max())
    compute_u = run_controller(tp.TDEFxFSMC(**DISTINCT), seq)  # the same kernel: bit for bit
    np.testing.assert_array_equal(u, compute_u)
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


def test_engine_steps_continue_the_state_of_earlier_compute_steps():
    """20 steps of compute(), then 20 of the engine's kernel on the same buffer: the guard
    count and the operators' memory run on, as in one 40-step run of compute()."""
    seq = sequence(40)
    ctrl = tp.TDEFxFSMC(**DISTINCT)
    run_controller(ctrl, seq[:20])  # resets, with a horizon of 20 steps
    before = ctrl.diagnostics()["guard_activations"]
    assert before == literal_guard_count(seq[:20], 3e-6) > 0
    law = ctrl.engine_law()
    out, rows = np.zeros(3 * N), []
    for eps, deps, ddq, u_prev, ddq_d in seq[20:]:
        law.kernel(law.buf, np.concatenate([eps, deps, ddq, u_prev, ddq_d]), out)
        rows.append(out[:N].copy())
    ctrl.absorb_engine_state(law.buf)
    assert ctrl.diagnostics()["guard_activations"] == literal_guard_count(seq, 3e-6)
    whole = tp.TDEFxFSMC(**DISTINCT)
    whole.reset(N, H, 20)  # the same operators (horizon 20), one run of 40 steps
    z = np.zeros(N)
    for k, (eps, deps, ddq, u_prev, ddq_d) in enumerate(seq):
        u = whole.compute(Measurement(k * H, eps, deps, ddq, eps, deps, u_prev),
                          ReferenceSample(z, z, ddq_d)).u  # fmt: skip
        if k >= 20:
            np.testing.assert_array_equal(rows[k - 20], u)


def test_engine_law_is_only_offered_where_it_is_the_same_law():
    ctrl = tp.TDEFxFSMC()
    assert ctrl.engine_law() is None  # before reset: nothing packed
    assert ctrl.diagnostics() == {"guard_activations": 0}

    class Changed(tp.TDEFxFSMC):
        def compute(self, meas, ref):
            return super().compute(meas, ref)

    changed = Changed()
    changed.reset(2, H, 10)
    assert changed.engine_law() is None  # the engine must call its compute
    assert tp.Controller.engine_law(changed) is None  # the base: plugins default to compute


def test_absorb_engine_state_checks_the_buffer():
    ctrl = tp.TDC()
    ctrl.reset(2, H, 10)
    with pytest.raises(ValueError, match="shape"):
        ctrl.absorb_engine_state(np.zeros(3))


def test_compute_before_reset_says_what_to_do():
    with pytest.raises(tp.ConfigError, match=r"call reset\(n_dof, dt, horizon\)"):
        tp.TDC().compute(*states(1)[0])


def test_unknown_fractional_method_is_refused_with_the_choices():
    for cls in (tp.TDEFxFSMC, tp.AFtFoSMC):
        with pytest.raises(
            tp.ConfigError, match=r"Did you mean 'exact'.*Valid choices: exact, soe"
        ):
            cls(fractional_method="exakt")


def test_exact_operator_refuses_steps_beyond_its_horizon():
    ctrl = tp.TDEFxFSMC(fractional_method="exact")
    ctrl.reset(2, H, 3)
    meas, ref = states(1)[0]
    for _ in range(3):
        ctrl.compute(meas, ref)
    with pytest.raises(ValueError, match="more steps than its horizon"):
        ctrl.compute(meas, ref)


# --- shared kernel helpers of the laws --------------------------------------------------------


def plain(fn):
    """The Python function of a kernel (numba's py_func; the function itself when plain)."""
    return getattr(fn, "py_func", fn)


@pytest.mark.parametrize("mode", [lambda f: f, plain], ids=["kernel", "python"])
def test_sig_is_signed_power_capped_at_the_ceiling(mode):
    for x in (-8.0, -0.25, 0.0, 0.25, 8.0):
        assert mode(km.sig)(x, 1.5) == np.sign(x) * abs(x) ** 1.5
    assert km.CEILING == 1e100
    assert mode(km.sig)(1e60, 2.0) == 1e100 and mode(km.sig)(-1e60, 2.0) == -1e100
    # where x**p overflows (Python's float pow raises OverflowError), inf, capped by sig
    assert mode(km.power)(1e250, 1.5) == math.inf and mode(km.power)(1e5, 80.0) == math.inf
    assert mode(km.power)(1e5, 61.0) == 1e5**61.0  # just below the overflow
    assert mode(km.sig)(-1e250, 1.7) == -1e100
    assert math.isnan(mode(km.sig)(math.nan, 1.5))
    for x, y in ((-3.0, -1.0), (-1.0, -1.0), (-0.5, -0.5), (0.0, 0.0), (0.5, 0.5), (3.0, 1.0)):
        assert mode(km.sat)(x) == y


@pytest.mark.parametrize("mode", [lambda f: f, plain], ids=["kernel", "python"])
def test_adaptive_gain_is_euler_of_its_law_and_never_negative(mode):
    dt = 0.01
    for rho, s, eta, sigma in ((0.0, 0.3, 10.0, 0.0), (2.0, -0.1, 4.0, 0.5), (0.5, 0.0, 7.0, 3.0)):
        assert mode(km.adapt)(rho, s, eta, sigma, dt) == max(
            rho + dt * eta * (abs(s) - sigma * rho), 0.0
        )
    # at rest on s = 0 from zero, it stays exactly zero; a large leak stops at zero
    assert mode(km.adapt)(0.0, 0.0, 10.0, 0.5, dt) == 0.0
    assert mode(km.adapt)(1.0, 0.0, 50.0, 5.0, 0.01) == 0.0


# --- every law's kernel against its oracle, compiled and plain ----------------------------------

ROOT = Path(__file__).resolve().parents[1]
STEPS = 60
SIZES = (2, 7)


def spread(base, n, step=0.11):
    """n distinct positive per-joint values around ``base``."""
    return tuple(base * (1.0 + step * j + 0.013 * j * j) for j in range(n))


def case_params(law, n):
    """Valid parameters with distinct gains, per joint where the law allows it."""
    if law == "tdefxfsmc":
        return {**DISTINCT, "alpha": spread(0.55, n)}
    if law == "tdc":
        return dict(alpha=spread(0.45, n), kp=spread(310.0, n, 0.3), kd=spread(27.0, n, 0.2))
    if law == "ctc":
        return dict(kp=spread(610.0, n, -0.07), kd=spread(47.0, n, 0.13), model_error=0.17)
    if law == "tde_nftsmc":
        return dict(alpha=spread(0.5, n), k1=spread(1.3, n, -0.05), lambda1=2.3,
                    k2=spread(0.21, n), lambda2=1.45, k3=spread(7.0, n), k4=spread(11.0, n),
                    phi=spread(0.3, n))  # fmt: skip
    adaptive = dict(eta=spread(12.0, n), sigma=spread(0.2, n), phi=spread(0.3, n),
                    rho0=spread(0.8, n), model_error=-0.12)  # fmt: skip
    if law == "afxsmc":
        return dict(k1=spread(2.0, n), a1=1.55, k2=spread(3.1, n), a2=0.64, eps_s=0.05,
                    k3=spread(4.2, n), b1=1.3, k4=spread(6.1, n), b2=0.71, **adaptive)  # fmt: skip
    assert law == "aftfosmc"
    return dict(fo_order=0.72, power=0.66, k1=spread(30.0, n), k2=spread(50.0, n),
                k3=spread(33.0, n), k4=spread(47.0, n), **adaptive)  # fmt: skip


CLASSES = {"tdefxfsmc": tp.TDEFxFSMC, "tdc": tp.TDC, "ctc": tp.CTC, "tde_nftsmc": tp.TDENFTSMC,
           "afxsmc": tp.AFxSMC, "aftfosmc": tp.AFtFoSMC}  # fmt: skip
#: (law, fractional method or None) for every kernel configuration.
CASES = [("tdefxfsmc", "soe"), ("tdefxfsmc", "exact"), ("tdc", None), ("ctc", None),
         ("tde_nftsmc", None), ("afxsmc", None), ("aftfosmc", "soe"),
         ("aftfosmc", "exact")]  # fmt: skip


def case_id(law, method, n):
    return f"{law}-{method}-{n}" if method else f"{law}-{n}"


def measurements(n, steps=STEPS, seed=0):
    """Rows of the 5n block [ε, ε̇, q̈, u(t − z), q̈_d]: exact zeros, errors at the |ε| floors,
    inside and outside AFxSMC's patch band."""
    rng = np.random.default_rng(seed + n)
    rows = []
    for k in range(steps):
        eps = rng.uniform(-0.3, 0.3, n) * np.exp(-k / 40)
        if k % 7 == 3:
            eps[k % n] = 0.0
        if k % 11 == 5:
            eps[(k + 1) % n] = 2e-6  # below DISTINCT's floor 3e-6
        deps = rng.uniform(-4, 4, n)
        if k % 13 == 6:
            deps[k % n] = 0.0
        ddq = rng.uniform(-8, 8, n) if k else np.zeros(n)
        u_prev = rng.uniform(-60, 60, n) if k else np.zeros(n)
        rows.append(np.concatenate([eps, deps, ddq, u_prev, rng.uniform(-2, 2, n)]))
    return np.array(rows)


def kernel_outputs(law, method, n):
    """The law module's pack + kernel over measurements(n): (outputs (steps, 3n), diagnostics)."""
    module = load(law)
    options = {"method": method} if method else {}
    buf = module.pack(CLASSES[law](**case_params(law, n)).params, n, H, STEPS, **options)
    rows = []
    for block in measurements(n):
        out = np.full(3 * n, np.nan)  # the kernel must write every entry
        module.law(buf, block, out)
        rows.append(out)
    return np.array(rows), module.diagnostics(buf)


def dump_all(path):
    """Every case's kernel outputs into an npz (run by the plain-Python subprocess)."""
    arrays, diags = {}, {}
    for law, method in CASES:
        for n in SIZES:
            key = case_id(law, method, n)
            arrays[key], diags[key] = kernel_outputs(law, method, n)
    np.savez(path, **arrays)
    Path(str(path) + ".json").write_text(json.dumps({"compiled": compiled(), "diag": diags}))


class SoeOracle:
    """D^a by the SOE recursion on its coefficients: y = h^-a (x + c·S), S ← d S + x."""

    def __init__(self, order, m):
        self.c, self.d = soe_weights(order, STEPS)
        self.scale, self.state = H**-order, np.zeros((len(self.c), m))

    def step(self, x):
        y = self.scale * (x + self.c @ self.state)
        self.state = self.d[:, None] * self.state + x
        return y


class GlOracle:
    """D^a by the full-memory Grünwald–Letnikov sum of the samples so far."""

    def __init__(self, order, m):
        self.order, self.hist = order, []

    def step(self, x):
        self.hist.append(x)
        w = gl_weights(self.order, len(self.hist))
        return H**-self.order * (w[:, None] * np.array(self.hist)[::-1]).sum(axis=0)


def oracle_outputs(law, method, n, params=None):
    """The literal law (numpy, from the docstrings) over measurements(n)."""
    given = case_params(law, n) if params is None else params
    p = {k: np.array(v) if isinstance(v, tuple) else v for k, v in given.items()}
    op = {"soe": SoeOracle, "exact": GlOracle}.get(method)
    rows, zero = [], np.zeros(n)
    state = {"rho": p.get("rho0"), "zeta": np.zeros(n), "guard": 0}
    ops = {}
    if law == "tdefxfsmc":
        g = p["gamma"]
        ops = {"d": op(g, n), "i": op(g - 1, 2 * n), "r": op(-g, 2 * n)}
    elif law == "aftfosmc":
        ops = {"i": op(p["fo_order"] - 1, n), "d": op(p["fo_order"], n)}
    for block in measurements(n):
        eps, deps, ddq, u_prev, ddq_d = block.reshape(5, n)
        first, psi, s = ORACLES[law](p, eps, deps, ddq, u_prev, ddq_d, ops, state)
        rows.append(np.concatenate([first, zero if psi is None else psi, zero if s is None else s]))
    diag = {"tdefxfsmc": {"guard_activations": state["guard"]},
            "afxsmc": {"adaptive_gain_final": state["rho"]},
            "aftfosmc": {"adaptive_gain_final": state["rho"]}}.get(law, {})  # fmt: skip
    return np.array(rows), diag


def oracle_tdefxfsmc(p, eps, deps, ddq, u_prev, ddq_d, ops, state):
    a, n = p["alpha"], len(eps)
    e = deps + p["kappa1"] * sig(eps, p["varsigma1"]) + p["kappa2"] * sig(eps, p["varsigma2"])
    se1, se2 = sig(e, p["lambda1"]), sig(e, p["lambda2"])
    integral = ops["i"].step(np.concatenate([se1, se2]))
    s = ops["d"].step(e) + p["k1"] * integral[:n] + p["k2"] * integral[n:]
    reach = ops["r"].step(np.concatenate([sig(s, p["mu1"]), sig(s, p["mu2"])]))
    psi = ddq - u_prev / a
    state["guard"] += bool(np.any(np.abs(eps) < p["error_floor"]))
    ae = np.maximum(np.abs(eps), p["error_floor"])
    u_n = -a * (-ddq_d + p["kappa1"] * p["varsigma1"] * ae ** (p["varsigma1"] - 1) * deps
                + p["kappa2"] * p["varsigma2"] * np.abs(eps) ** (p["varsigma2"] - 1) * deps
                + p["k1"] * se1 + p["k2"] * se2)  # fmt: skip
    u_e = -a * (psi + p["kbar1"] * reach[:n] + p["kbar2"] * reach[n:])
    return u_n + u_e, psi, s


def oracle_tdc(p, eps, deps, ddq, u_prev, ddq_d, ops, state):
    psi = ddq - u_prev / p["alpha"]
    return p["alpha"] * (ddq_d - p["kd"] * deps - p["kp"] * eps - psi), psi, None


def oracle_ctc(p, eps, deps, ddq, u_prev, ddq_d, ops, state):
    return ddq_d - p["kd"] * deps - p["kp"] * eps, None, None


def oracle_tde_nftsmc(p, eps, deps, ddq, u_prev, ddq_d, ops, state):
    l1, l2, k1, k2 = p["lambda1"], p["lambda2"], p["k1"], p["k2"]
    s = eps + k1 * sig(eps, l1) + k2 * sig(deps, l2)
    psi = ddq - u_prev / p["alpha"]
    u_r = -p["k3"] * sig(s, 0.5) + state["zeta"]
    eq = (1 + k1 * l1 * np.abs(eps) ** (l1 - 1)) * sig(deps, 2 - l2) / (k2 * l2)
    state["zeta"] = state["zeta"] - H * p["k4"] * np.clip(s / p["phi"], -1, 1)
    return p["alpha"] * (ddq_d - eq + u_r - psi), psi, s


def oracle_afxsmc(p, eps, deps, ddq, u_prev, ddq_d, ops, state):
    a1, a2, es, rho = p["a1"], p["a2"], p["eps_s"], state["rho"]
    l1, l2 = (2 - a2) * es ** (a2 - 1), (a2 - 1) * es ** (a2 - 2)
    inside = np.abs(eps) < es
    beta = np.where(inside, l1 * eps + l2 * eps * np.abs(eps), sig(eps, a2))
    dbeta = np.where(inside, l1 + 2 * l2 * np.abs(eps),
                     a2 * np.abs(np.where(inside, 1, eps)) ** (a2 - 1))  # fmt: skip
    s = deps + p["k1"] * sig(eps, a1) + p["k2"] * beta
    accel = (ddq_d - p["k1"] * a1 * np.abs(eps) ** (a1 - 1) * deps - p["k2"] * dbeta * deps
             - p["k3"] * sig(s, p["b1"]) - p["k4"] * sig(s, p["b2"])
             - rho * np.clip(s / p["phi"], -1, 1))  # fmt: skip
    state["rho"] = np.maximum(rho + H * p["eta"] * (np.abs(s) - p["sigma"] * rho), 0.0)
    return accel, None, s


def oracle_aftfosmc(p, eps, deps, ddq, u_prev, ddq_d, ops, state):
    x, rho = sig(eps, p["power"]), state["rho"]
    s = deps + p["k1"] * eps + p["k2"] * ops["i"].step(x)
    accel = (ddq_d - p["k1"] * deps - p["k2"] * ops["d"].step(x) - p["k3"] * s
             - (rho + p["k4"]) * np.clip(s / p["phi"], -1, 1))  # fmt: skip
    state["rho"] = np.maximum(rho + H * p["eta"] * (np.abs(s) - p["sigma"] * rho), 0.0)
    return accel, None, s


ORACLES = {"tdefxfsmc": oracle_tdefxfsmc, "tdc": oracle_tdc, "ctc": oracle_ctc,
           "tde_nftsmc": oracle_tde_nftsmc, "afxsmc": oracle_afxsmc,
           "aftfosmc": oracle_aftfosmc}  # fmt: skip


def assert_same(got, expected, n, rtol=1e-12):
    """Per output column, max |got − expected| <= rtol max |expected| (exact zeros stay zero)."""
    assert not np.isnan(got).any(), "the kernel left an output entry unwritten"
    scale = np.abs(expected).max(axis=0)
    dev = np.abs(got - expected).max(axis=0)
    bad = dev > rtol * scale
    assert not bad.any(), (
        f"columns {np.flatnonzero(bad).tolist()} of [u, psi, s] (n = {n}) off by "
        f"{(dev[bad] / np.where(scale[bad] > 0, scale[bad], 1)).tolist()} relative"
    )


def assert_same_diagnostics(got, expected):
    assert got.keys() == expected.keys()
    for key, value in expected.items():
        np.testing.assert_allclose(got[key], value, rtol=1e-12, atol=0)


def subprocess_env(**extra):
    """This environment, with this checkout first on the path, and ``extra``."""
    path_var = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    return {**os.environ, "PYTHONPATH": path_var, **extra}


@pytest.fixture(scope="module")
def plain_outputs(tmp_path_factory):
    """dump_all run as plain Python (TDEFX_PIN_FAST=0) in a fresh interpreter."""
    path = tmp_path_factory.mktemp("plain") / "kernels.npz"
    env = subprocess_env(TDEFX_PIN_FAST="0")
    code = f"from tests.test_law_oracle import dump_all; dump_all({str(path)!r})"
    subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, check=True, timeout=900)
    meta = json.loads(Path(str(path) + ".json").read_text())
    assert meta["compiled"] is False  # the subprocess really ran the plain functions
    with np.load(path) as data:
        return {key: data[key] for key in data.files}, meta["diag"]


PARAMS = [pytest.param(law, method, n, id=case_id(law, method, n))
          for law, method in CASES for n in SIZES]  # fmt: skip


@pytest.mark.parametrize(("law", "method", "n"), PARAMS)
def test_kernel_matches_its_oracle_in_process(law, method, n):
    got, diag = kernel_outputs(law, method, n)
    expected, expected_diag = oracle_outputs(law, method, n)
    assert_same(got, expected, n)
    assert_same_diagnostics(diag, expected_diag)


@pytest.mark.parametrize(("law", "method", "n"), PARAMS)
def test_plain_python_kernel_matches_its_oracle_and_the_compiled_one(law, method, n, plain_outputs):
    arrays, diags = plain_outputs
    key = case_id(law, method, n)
    expected, expected_diag = oracle_outputs(law, method, n)
    assert_same(arrays[key], expected, n)
    assert_same_diagnostics(diags[key], expected_diag)
    assert_same(arrays[key], kernel_outputs(law, method, n)[0], n)


def test_every_law_module_follows_the_protocol():
    for name in LAWS:
        module = load(name)
        assert module.KIND in (TORQUE, ACCELERATION), name
        assert isinstance(module.PROVIDES_PSI_HAT, bool) and isinstance(module.PROVIDES_S, bool)
        cls = CLASSES[name]
        assert (module.KIND == ACCELERATION) == cls.needs_model, name
        assert module.PROVIDES_PSI_HAT == (cls.alpha_key is not None), name
        assert module.pack(cls().params, 3, H, 10)[0] == 3, name


def test_oracle_cases_cover_every_law():
    assert {law for law, _ in CASES} == set(LAWS) == set(CLASSES)
    # and the oracles see every gain: nudging any per-joint gain of any law moves its output
    for law, method in CASES:
        base = oracle_outputs(law, method, 2)[0]
        for key, value in case_params(law, 2).items():
            if not isinstance(value, tuple) or key == "model_error":
                continue
            nudged = {**case_params(law, 2), key: tuple(v * 1.01 for v in value)}
            moved = oracle_outputs(law, method, 2, nudged)[0]
            assert np.abs(moved - base).max() > 1e-9 * np.abs(base).max(), (law, key)


def test_example_plugin_kernel_is_the_same_law_as_its_compute():
    """scripts/example_controller.py: PDTDE (Python compute) and PDTDEKernel (engine_law)."""
    example = ROOT / "scripts" / "example_controller.py"
    python_cls = tp.load_controller_class(f"{example}:PDTDE")
    kernel_cls = tp.load_controller_class(f"{example}:PDTDEKernel")
    p = dict(alpha=(0.45, 0.9), kp=310.0, kd=27.0)
    by_python, by_kernel = python_cls(**p), kernel_cls(**p)
    seq = states()
    for ctrl in (by_python, by_kernel):
        ctrl.reset(N, H, len(seq))
    law = by_kernel.engine_law()
    assert law.kind == TORQUE and law.provides_psi_hat and not law.provides_s
    out = np.empty(3 * N)
    for m, r in seq:
        a, b = by_python.compute(m, r), by_kernel.compute(m, r)
        np.testing.assert_allclose(b.u, a.u, rtol=1e-14, atol=1e-12)
        np.testing.assert_allclose(b.psi_hat, a.psi_hat, rtol=1e-14, atol=1e-12)
        law.kernel(law.buf, np.concatenate([m.error, m.derror, m.ddq, m.u_prev, r.ddq]), out)
        np.testing.assert_array_equal(out, np.concatenate([b.u, b.psi_hat, np.zeros(N)]))


def test_a_plugin_kernel_loads_from_numbas_cache_in_a_later_process(tmp_path):
    """The plugin's module gets the same name in every process, so the second process can load
    the kernel numba cached in the first (it re-imports the module by that name)."""
    plugin = tmp_path / "my_plugin.py"
    plugin.write_text((ROOT / "scripts" / "example_controller.py").read_text())
    code = (
        "import numpy as np, tdefx_pin as tp\n"
        f"cls = tp.load_controller_class({str(plugin)!r} + ':PDTDEKernel')\n"
        "c = cls(); c.reset(2, 1e-4, 10); law = c.engine_law(); out = np.zeros(6)\n"
        "law.kernel(law.buf, np.arange(10.0), out); print(cls.__module__, out[0])\n"
    )
    runs = []
    for seed in ("1", "2"):  # str hashes differ between these two processes
        env = subprocess_env(PYTHONHASHSEED=seed)
        proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, timeout=600)  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-2000:]
        runs.append(proc.stdout.split())
    assert runs[0] == runs[1]


def test_a_reset_controller_pickles_and_its_copy_continues_the_same(two_link):
    import pickle

    seq = states(12)
    for cls in (tp.TDEFxFSMC, tp.AFtFoSMC, tp.TDENFTSMC):
        ctrl = cls()
        if ctrl.needs_model:
            ctrl.bind_nominal_model(tp.build_nominal_model(two_link))
        ctrl.reset(N, H, len(seq))
        for m, r in seq[:6]:
            ctrl.compute(m, r)
        twin = pickle.loads(pickle.dumps(ctrl))
        for m, r in seq[6:]:
            np.testing.assert_array_equal(twin.compute(m, r).u, ctrl.compute(m, r).u)
        assert twin.diagnostics() == ctrl.diagnostics()


def test_engine_law_check_names_what_is_wrong_in_one_line():
    ctrl = tp.TDC()
    ctrl.reset(2, H, 10)
    law = ctrl.engine_law()
    law.check("tdc", 2, needs_model=False)  # a built-in's law passes
    for built_in in (tp.TDEFxFSMC(), tp.TDENFTSMC()):
        built_in.reset(3, H, 10)
        built_in.engine_law().check(built_in.name, 3, needs_model=False)
    cases = [
        (dict(kernel=None), "kernel is not callable"),
        (dict(buf=law.buf.astype(np.float32)), "contiguous 1-D float64"),
        (dict(buf=np.zeros((2, 3))), "contiguous 1-D float64"),
        (dict(buf=law.buf[::2]), "contiguous 1-D float64"),
        (dict(buf=np.zeros(0)), "contiguous 1-D float64"),
        (dict(kind=2), "use tdefx_pin.laws.TORQUE (0) or ACCELERATION (1)"),
        (dict(kind=ACCELERATION), "needs_model = True"),
    ]
    for change, message in cases:
        bad = EngineLaw(**{**vars(law), **change})
        with pytest.raises(tp.ConfigError, match=re.escape(message)) as info:
            bad.check("mine", 2, needs_model=False)
        assert "\n" not in str(info.value) and "'mine'" in str(info.value)
    with pytest.raises(tp.ConfigError, match="buf\\[0\\] is 2, the robot has 7 joints"):
        law.check("mine", 7, needs_model=False)
