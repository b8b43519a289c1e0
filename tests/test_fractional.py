"""Fractional operators against the exact GL sum, the GL weights' closed form, and D^a t^p.

The reference is the full-memory GL sum, computed offline by a zero-padded FFT convolution
(:func:`grunwald_letnikov`, exact to rounding: checked against the direct sum below), so the
SOE operator can be held to it over 1e5 steps in well under a second per order.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdefx_pin import engine as _fast
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.fractional import FractionalOperator, gl_weights, grunwald_letnikov, soe_weights

H = 1e-4
ORDERS = (0.01, -0.01, -0.99)
N_LONG = 100_000
# Max |SOE - exact GL| / max |exact GL| over 1e5 steps, per order: about twice what the code
# reaches on SIGNALS (printed by the test on failure), so that a relative change of 1e-6 in
# the weight of the exponential that carries most of the output fails it (checked by hand).
TOLERANCE = {
    0.01: 1e-9, -0.01: 1e-9, -0.99: 3e-10, 0.3: 1e-8, 0.7: 1e-8, 0.8: 8e-9, 0.9: 3e-9, -0.3: 1e-8,
}  # fmt: skip


def signals(n: int) -> tuple[np.ndarray, list[str]]:
    """Smooth inputs, step inputs and a random walk, one per column, sampled every H."""
    t = np.arange(n) * H
    walk = np.cumsum(np.random.default_rng(0).normal(size=n)) * math.sqrt(H)
    columns = {
        "t^2 + 0.1": t**2 + 0.1,
        "t^1.5": t**1.5,
        "sin 3t + e^-t cos 40t": np.sin(3 * t) + np.exp(-t) * np.cos(40 * t),
        "cos(t/2) e^(-t/10)": np.cos(0.5 * t) * np.exp(-0.1 * t),
        "step at 0": np.ones(n),
        "step at 1 s": (t >= 1.0).astype(float),
        "square wave 7 rad/s": np.sign(np.sin(7 * t)),
        "random walk": walk,
    }
    return np.stack(list(columns.values()), axis=1), list(columns)


def run_online(op: FractionalOperator, x: np.ndarray) -> np.ndarray:
    return np.array([op.step(xi) for xi in x])


def deviation(y: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """max |y - exact| / max |exact| per column."""
    return np.max(np.abs(y - exact), axis=0) / np.max(np.abs(exact), axis=0)


@pytest.fixture(scope="module")
def long_signals() -> tuple[np.ndarray, list[str]]:
    return signals(N_LONG)


def test_gl_weights_closed_form():
    for a in (*ORDERS, 0.5, -0.5):
        k = np.arange(1, 60)
        gamma = np.array([math.gamma(kk - a) / (math.gamma(-a) * math.gamma(kk + 1)) for kk in k])
        np.testing.assert_allclose(gl_weights(a, 60)[1:], gamma, rtol=1e-12)


@pytest.mark.parametrize("order", [0.9, -0.3])
def test_fft_reference_is_the_direct_sum_to_rounding(order, long_signals):
    """The FFT convolution equals Σ_k w_k x_{n-k} (in extended precision) at sampled n.

    FFT rounding is spread evenly over the output (~1e-12 of peak for t^1.5 at a = 0.9, where
    the sum cancels), 1000x below the SOE tolerances it is used for.
    """
    x, _ = long_signals
    exact = grunwald_letnikov(x, order, H)
    w = gl_weights(order, N_LONG).astype(np.longdouble)
    for n in (0, 1, 7, 999, 54_321, N_LONG - 1):
        direct = H**-order * (w[: n + 1] @ x[n::-1].astype(np.longdouble))
        err = np.abs(direct.astype(float) - exact[n]) / np.max(np.abs(exact), axis=0)
        assert np.all(err < 1e-11), (n, err)


@pytest.mark.parametrize("order", sorted(TOLERANCE))
def test_soe_matches_exact_gl_over_1e5_steps(order, long_signals):
    """Every order a law uses, on smooth and step inputs, within TOLERANCE of peak."""
    x, names = long_signals
    op = FractionalOperator(order, H, x.shape[1], horizon=N_LONG)
    dev = deviation(run_online(op, x), grunwald_letnikov(x, order, H))
    report = {name: f"{d:.2e}" for name, d in zip(names, dev, strict=True)}
    assert np.all(dev <= TOLERANCE[order]), report
    assert op.n_exponentials <= 53  # the per-step cost: as many exponentials as before


@pytest.mark.parametrize("order", np.round(np.linspace(-0.99, 0.99, 12), 2).tolist())
def test_soe_within_1e_8_of_exact_gl_for_any_order(order):
    """The whole range -0.99 .. 0.99 (1e5-step runs: <= 5.8e-9), here on 1e4 steps."""
    n = 10_000
    x, _ = signals(n)
    x = x[:, [0, 2, 4, 6]]  # t^2 + 0.1, sin + chirp, step at 0, square wave
    op = FractionalOperator(order, H, x.shape[1], horizon=n)
    dev = deviation(run_online(op, x), grunwald_letnikov(x, order, H))
    assert np.all(dev <= 1e-8), dev


@pytest.mark.parametrize("order", [0.01, 0.3, 0.8, 0.99])
def test_soe_weights_of_a_derivative_sum_to_zero(order):
    """Σ_k w_k = 0 for a > 0 (D^a of a constant decays to 0): the SOE keeps it to rounding.

    Σ_{k≥0} ŵ_k = 1 + Σ_j c_j / (1 - x_j). Fitting w directly leaves this at ~1e-8, which
    h^-a turns into an error of the output's size on smooth inputs.
    """
    c, x = soe_weights(order, N_LONG)
    assert abs(1.0 + np.sum(c / (1.0 - x))) < 1e-13
    assert np.all((x >= 0.0) & (x < 1.0))


@pytest.mark.parametrize("horizon", [1, 10, 300])
@pytest.mark.parametrize("order", [0.8, -0.3])
def test_short_horizons_are_accurate(order, horizon):
    x = np.stack([np.ones(horizon), np.sin(np.arange(horizon) * 0.01)], axis=1)
    op = FractionalOperator(order, H, 2, horizon=horizon)
    exact = grunwald_letnikov(x, order, H)
    err = np.max(np.abs(run_online(op, x) - exact)) / np.max(np.abs(exact))
    assert np.all(np.isfinite(op.soe_coefficients()[0]))
    assert err < 1e-8


@pytest.mark.parametrize("order", [1e-9, -1e-9, 0.999, -0.999])
def test_orders_near_the_ends_of_the_range(order):
    """Near 0 (sin πa → 0) and near ±1 (the lumped tail's 1 - r → 0) nothing degenerates."""
    n = 3000
    x, _ = signals(n)
    x = x[:, [0, 4, 6]]
    op = FractionalOperator(order, H, x.shape[1], horizon=n)
    assert np.all(np.isfinite(op.soe_coefficients()[0]))
    dev = deviation(run_online(op, x), grunwald_letnikov(x, order, H))
    assert np.all(dev <= 1e-10), dev


@pytest.mark.skipif(_fast.kernels("soe") is None, reason="needs numba (tdefx-pin[fast])")
@pytest.mark.parametrize("order", [0.01, 0.3, 0.8, 0.9, 0.99, -0.3, -0.99])
def test_numpy_and_compiled_steps_agree_to_rounding(order, monkeypatch):
    rng = np.random.default_rng(1)
    x = np.cumsum(rng.normal(size=(5000, 3)), axis=0) + 5 * rng.normal(size=(5000, 3))
    fast = FractionalOperator(order, H, 3, horizon=5000)
    assert fast._kernel is not None
    monkeypatch.setenv(_fast.ENV_VAR, "0")
    ref = FractionalOperator(order, H, 3, horizon=5000)
    assert ref._kernel is None
    y_fast, y_ref = run_online(fast, x), run_online(ref, x)
    # rounding: the sum Σ_j c_j S_j in another order, against the size of its terms
    c, d, scale = ref.soe_coefficients()
    size = scale * (np.abs(x).max() * (1.0 + np.sum(np.abs(c) / (1.0 - d))))
    assert np.max(np.abs(y_fast - y_ref)) < 1e-14 * size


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


@pytest.mark.parametrize("order", (*ORDERS, 0.3, 0.7, 0.8, 0.9, -0.3))
@pytest.mark.parametrize("power", [2.0, 3.0])
def test_gl_converges_to_closed_form_at_first_order(order, power):
    """D^a t^p = Γ(p+1)/Γ(p+1−a) t^(p−a); the GL error at t = 1 s is its leading term.

    GL's error is -(a h / 2) D^(a+1) t^p + O(h²) = -(a h / 2) Γ(p+1)/Γ(p−a) t^(p−a−1): the
    operator (SOE) must reproduce it within 3 % at h = 1e-3, and it halves with h.
    """
    errors = []
    for h in (2e-3, 1e-3):
        n = round(1.0 / h) + 1
        t = np.arange(n) * h
        y = run_online(FractionalOperator(order, h, 1, horizon=n), t[:, None] ** power)[-1, 0]
        exact = math.gamma(power + 1) / math.gamma(power + 1 - order) * t[-1] ** (power - order)
        leading = -order * h / 2 * math.gamma(power + 1) / math.gamma(power - order)
        errors.append((y - exact) / exact)
    assert abs(errors[1]) < 5e-3
    assert errors[1] * exact == pytest.approx(leading, rel=0.03)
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


@pytest.mark.parametrize("numpy_mode", [False, True])
@pytest.mark.parametrize("order", [0.4, -0.7])
def test_the_operator_steps_with_the_engines_soe_kernel(order, numpy_mode, monkeypatch):
    """One source: FractionalOperator.step is the engine's SOE step (compiled, or its numpy
    body), to the bit, on the operator's own coefficients."""
    from tdefx_pin.engine import soe

    if numpy_mode:
        monkeypatch.setenv(_fast.ENV_VAR, "0")
    op = FractionalOperator(order, H, 3, horizon=2000)
    c, d, scale = op.soe_coefficients()
    buf = soe.pack(c, d, scale, 3)
    compiled_step = op._kernel is not None
    assert compiled_step is (not numpy_mode and _fast.kernels("soe") is not None)
    rng = np.random.default_rng(3)
    for x in rng.normal(size=(300, 3)):
        y = np.empty(3)
        if compiled_step:
            soe.soe_step(buf, x, y)
        else:
            soe._advance_vectorised(buf, 0, x, 0, y, 0)
        np.testing.assert_array_equal(op.step(x), y)


def test_the_numpy_step_is_the_engines_plain_body(monkeypatch):
    """Without the compiled kernel every step goes through engine.soe's numpy arithmetic
    (``update``, what the kernel's plain body runs), on views of the operator's own buffer."""
    from tdefx_pin.engine import soe

    calls = []
    real = soe.update

    def counted(s, c, d, scale, x, y):
        calls.append(s.base is not None and np.shares_memory(s, op._packed))
        real(s, c, d, scale, x, y)

    monkeypatch.setenv(_fast.ENV_VAR, "0")
    monkeypatch.setattr(soe, "update", counted)
    op = FractionalOperator(-0.5, H, 2)
    for _ in range(5):
        op.step(np.array([1.0, 2.0]))
    assert calls == [True] * 5
