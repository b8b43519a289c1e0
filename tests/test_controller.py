"""TDEFxFSMC against an independent, literal implementation of (2.5), (2.9)–(2.11), (2.14)."""

from __future__ import annotations

import dataclasses
import inspect
import itertools

import numpy as np
import pinocchio as pin
import pytest

import tdefx_pin as tp
from tdefx_pin.controllers import tdefxfsmc
from tdefx_pin.fractional import gl_weights
from tdefx_pin.measurement import Measurement, ReferenceSample

from .paper import GAINS

H = 1e-4
PAPER = GAINS  # the paper's gains, transcribed once in tests/paper.py


def sig(x, p):
    return np.sign(x) * np.abs(x) ** p


def gl(history, order):
    """Direct full-memory GL sum of the samples so far (newest last)."""
    x = np.array(history)
    w = gl_weights(order, len(x))
    return H**-order * (w[:, None] * x[::-1]).sum(axis=0)


def reference_law(seq, p, floor=1e-6):
    """Literal transcription of the paper's equations, full-memory operators."""
    g = p["gamma"]
    e_hist, sl1, sl2, sm1, sm2, out = [], [], [], [], [], []
    for eps, deps, ddq, u_prev, ddq_d in seq:
        e = deps + p["kappa1"] * sig(eps, p["varsigma1"]) + p["kappa2"] * sig(eps, p["varsigma2"])
        e_hist.append(e)
        sl1.append(sig(e, p["lambda1"]))
        sl2.append(sig(e, p["lambda2"]))
        s = gl(e_hist, g) + p["k1"] * gl(sl1, g - 1) + p["k2"] * gl(sl2, g - 1)
        sm1.append(sig(s, p["mu1"]))
        sm2.append(sig(s, p["mu2"]))
        psi_hat = ddq - u_prev / p["alpha"]
        ae = np.maximum(np.abs(eps), floor)
        un = -p["alpha"] * (
            -ddq_d
            + p["kappa1"] * p["varsigma1"] * ae ** (p["varsigma1"] - 1) * deps
            + p["kappa2"] * p["varsigma2"] * np.abs(eps) ** (p["varsigma2"] - 1) * deps
            + p["k1"] * sig(e, p["lambda1"])
            + p["k2"] * sig(e, p["lambda2"])
        )
        ue = -p["alpha"] * (psi_hat + p["kbar1"] * gl(sm1, -g) + p["kbar2"] * gl(sm2, -g))
        out.append(un + ue)
    return np.array(out)


def synthetic_sequence(n=400, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * H
    seq = []
    for k, tk in enumerate(t):
        eps = np.array([1.9 * np.exp(-30 * tk), -0.7 * np.cos(50 * tk)]) + 1e-3 * rng.normal(size=2)
        deps = np.array([-57 * np.exp(-30 * tk), 35 * np.sin(50 * tk)])
        ddq = rng.normal(size=2) * 10 if k else np.zeros(2)
        u_prev = rng.normal(size=2) * 100 if k else np.zeros(2)
        seq.append((eps, deps, ddq, u_prev, rng.normal(size=2)))
    return seq


def run_controller(ctrl, seq):
    ctrl.reset(2, H, len(seq))
    out = []
    for k, (eps, deps, ddq, u_prev, ddq_d) in enumerate(seq):
        meas = Measurement(k * H, eps, deps, ddq, eps, deps, u_prev)
        ref = ReferenceSample(np.zeros(2), np.zeros(2), ddq_d)
        out.append(ctrl.compute(meas, ref).u)
    return np.array(out)


@pytest.mark.parametrize("method,rtol", [("exact", 1e-10), ("soe", 1e-7)])
def test_matches_literal_implementation(method, rtol):
    seq = synthetic_sequence()
    expected = reference_law(seq, PAPER)
    got = run_controller(tp.TDEFxFSMC(fractional_method=method), seq)
    np.testing.assert_allclose(got, expected, rtol=rtol, atol=rtol * np.abs(expected).max())


def test_paper_gains_are_the_defaults():
    assert {k: tp.TDEFxFSMC().params[k] for k in PAPER} == PAPER
    assert tp.TDEFxFSMC().params["error_floor"] == 1e-6  # [rad], the README's documented floor


def test_first_step_closed_form():
    """At t = 0 every GL operator returns h^-a x_0 and Ψ̂ = 0."""
    eps, deps, ddq_d = np.array([1.9, -0.7]), np.array([0.0, -1.25]), np.array([-2.2, 6.25])
    p = PAPER
    e = deps + p["kappa1"] * sig(eps, 0.7) + p["kappa2"] * sig(eps, 1.1)
    g = p["gamma"]
    s = H**-g * e + H ** (1 - g) * (p["k1"] * sig(e, 0.7) + p["k2"] * sig(e, 1.1))
    un = -0.6 * (
        -ddq_d
        + p["kappa1"] * 0.7 * np.abs(eps) ** -0.3 * deps
        + p["kappa2"] * 1.1 * np.abs(eps) ** 0.1 * deps
        + p["k1"] * sig(e, 0.7)
        + p["k2"] * sig(e, 1.1)
    )
    ue = -0.6 * H**g * (p["kbar1"] * sig(s, 0.9) + p["kbar2"] * sig(s, 1.1))
    ctrl = tp.TDEFxFSMC()
    ctrl.reset(2, H, 10)
    z = np.zeros(2)
    out = ctrl.compute(Measurement(0.0, eps, deps, z, eps, deps, z), ReferenceSample(z, z, ddq_d))
    np.testing.assert_allclose(out.u, un + ue, rtol=1e-9)
    np.testing.assert_allclose(out.s, s, rtol=1e-9)
    np.testing.assert_array_equal(out.psi_hat, z)


def test_singular_term_is_guarded_and_counted():
    ctrl = tp.TDEFxFSMC()
    ctrl.reset(2, H, 10)
    z = np.zeros(2)
    for k in range(3):
        eps = np.array([0.0, 1e-9]) if k < 2 else np.array([0.1, 0.1])
        meas = Measurement(k * H, eps, np.ones(2), z, eps, np.ones(2), z)
        u = ctrl.compute(meas, ReferenceSample(z, z, z)).u
        assert np.all(np.isfinite(u))
    assert ctrl.diagnostics() == {"guard_activations": 2}


def test_per_joint_alpha_and_validation():
    ctrl = tp.TDEFxFSMC(alpha=(0.5, 0.7))
    ctrl.reset(2, H, 10)
    np.testing.assert_array_equal(ctrl.alpha, [0.5, 0.7])
    with pytest.raises(tp.ParameterError, match="3 joints"):
        tp.TDEFxFSMC(alpha=(0.5, 0.7)).reset(3, H, 10)
    for key, bad, text in [("varsigma1", 1.0, r"\(0, 1\)"), ("mu2", 0.9, "> 1"),
                           ("gamma", 0.0, r"\(0, 1\)"), ("kbar1", -1.0, "> 0")]:  # fmt: skip
        with pytest.raises(tp.ParameterError, match=text):
            tp.TDEFxFSMC(**{key: bad})
    with pytest.raises(tp.ConfigError, match="kappa1"):
        tp.TDEFxFSMC(kapa1=1.0)


def test_controller_sees_only_measurements(two_link):
    """No model in the constructor, none in its state, and only Measurement fields in."""
    assert "model" not in inspect.signature(tp.TDEFxFSMC).parameters
    assert not hasattr(tdefxfsmc, "pin") and "pinocchio" not in inspect.getsource(tdefxfsmc)

    seen: list[Measurement] = []
    sent: list[np.ndarray] = []

    class Spy(tp.TDEFxFSMC):
        def compute(self, meas, ref):
            seen.append(meas)
            out = super().compute(meas, ref)
            sent.append(out.u)
            return out

    ctrl = Spy()
    tp.simulate(two_link, ctrl, "uncertain", duration=0.01)
    forbidden = (pin.Model, pin.Data, tp.Robot)
    for value in vars(ctrl).values():
        assert not isinstance(value, forbidden)
    assert {f.name for f in dataclasses.fields(Measurement)} == {
        "t", "q", "dq", "ddq", "error", "derror", "u_prev"
    }  # fmt: skip
    assert len(seen) == 100
    # the controller's q̈ is the backward difference of measured q̇, its u_prev its own output
    for prev, cur in itertools.pairwise(seen):
        np.testing.assert_allclose(cur.ddq, (cur.dq - prev.dq) / H, rtol=1e-12)
    for k in range(1, len(seen)):
        np.testing.assert_array_equal(seen[k].u_prev, sent[k - 1])
