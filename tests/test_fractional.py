"""Fractional operators against the exact GL sum, the GL weights' closed form, and D^a t^p."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdefx_pin.exceptions import ConfigError
from tdefx_pin.fractional import FractionalOperator, gl_weights, grunwald_letnikov

H = 1e-4
ORDERS = (0.01, -0.01, -0.99)


def run_online(op: FractionalOperator, x: np.ndarray) -> np.ndarray:
    return np.array([op.step(xi) for xi in x])


def test_gl_weights_closed_form():
    for a in (*ORDERS, 0.5, -0.5):
        k = np.arange(1, 60)
        gamma = np.array([math.gamma(kk - a) / (math.gamma(-a) * math.gamma(kk + 1)) for kk in k])
        np.testing.assert_allclose(gl_weights(a, 60)[1:], gamma, rtol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_soe_matches_exact_gl_over_1e5_steps(order):
    n = 100_000
    t = np.arange(n) * H
    x = np.stack([t**2 + 0.1, np.sin(3 * t) + np.exp(-t) * np.cos(40 * t)], axis=1)
    exact = grunwald_letnikov(x, order, H)
    soe = run_online(FractionalOperator(order, H, 2, horizon=n), x)
    deviation = np.max(np.abs(soe - exact), axis=0) / np.max(np.abs(exact), axis=0)
    assert np.all(deviation < 1e-7), deviation
    assert FractionalOperator(order, H, 2, horizon=n).n_exponentials < 80


@pytest.mark.parametrize("order", ORDERS)
def test_streaming_exact_equals_offline_gl(order):
    rng = np.random.default_rng(0)
    x = rng.normal(size=(3000, 3))  # longer than the initial 1024-row history buffer
    online = run_online(FractionalOperator(order, H, 3, method="exact"), x)
    np.testing.assert_allclose(online, grunwald_letnikov(x, order, H), rtol=1e-9, atol=1e-9)


def test_offline_gl_equals_direct_sum():
    rng = np.random.default_rng(3)
    x = rng.normal(size=200)
    a = -0.3
    w = gl_weights(a, 200)
    direct = np.array([H**-a * np.dot(w[: n + 1], x[n::-1]) for n in range(200)])
    np.testing.assert_allclose(grunwald_letnikov(x, a, H), direct, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("power", [2.0, 3.0])
def test_gl_converges_to_closed_form_at_first_order(order, power):
    """D^a t^p = Γ(p+1)/Γ(p+1−a) t^(p−a); the GL error at t = 1 s halves with h."""
    errors = []
    for h in (2e-3, 1e-3):
        n = round(1.0 / h) + 1
        t = np.arange(n) * h
        y = run_online(FractionalOperator(order, h, 1, horizon=n), t[:, None] ** power)[-1, 0]
        exact = math.gamma(power + 1) / math.gamma(power + 1 - order) * t[-1] ** (power - order)
        errors.append(abs(y - exact) / abs(exact))
    assert errors[1] < 5e-3
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.05)


def test_reset_restarts_the_lower_terminal():
    op = FractionalOperator(-0.5, H, 1)
    first = [op.step(np.array([1.0]))[0] for _ in range(10)]
    op.reset()
    again = [op.step(np.array([1.0]))[0] for _ in range(10)]
    assert first == again


def test_invalid_arguments_raise_config_error():
    with pytest.raises(ConfigError, match=r"\(-1, 1\)"):
        FractionalOperator(1.2, H, 1)
    with pytest.raises(ConfigError, match="soe, exact"):
        FractionalOperator(0.1, H, 1, method="fft")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="dt"):
        FractionalOperator(0.1, 0.0, 1)
