"""Online Grünwald–Letnikov fractional operators (derivatives for a > 0, integrals for a < 0).

The GL operator of order ``a`` with step ``h`` and lower terminal t = 0 is (theory §5)::

    D^a x(t_n) ≈ h^(-a) Σ_{k=0..n} w_k x_{n-k},   w_0 = 1,  w_k = w_{k-1} (1 - (a+1)/k)

``method="exact"`` evaluates this sum with the whole history: O(n) work and memory per step,
the reference. ``method="soe"`` (the default) reproduces the same discretisation with O(1) work
and memory per step, from the integral representation of the weights (valid for -1 < a < 1, k ≥ 1)::

    w_k = -(sin πa / π) ∫_0^∞ e^{-s(k-a)} (1 - e^{-s})^a ds      (= Γ(k-a) / (Γ(-a) Γ(k+1)))

discretised by the trapezoid rule in u = ln s. That turns the weights into a sum of
exponentials ``w_k ≈ Σ_j c_j x_j^(k-1)`` and the convolution into one first-order recursion per
exponential. Nodes below the smallest one that matters for the horizon are lumped into one
extra exponential that keeps their zeroth and first moments; the coefficients are then
refitted to the exact transfer function ``(1 - z)^a``. A derivative (a > 0) is built from the
SOE of its partial sums (the weights of order a - 1) and differenced exactly, so that its
weights sum to zero as the exact ones do (:func:`soe_weights`). Over 1e5 steps the result is
within 6e-9 of the exact GL sum, relative to the output's peak, for every order in
[-0.99, 0.99] (tests/test_fractional.py), with about 51 exponentials.
"""

from __future__ import annotations

import functools
import logging
import math
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import engine
from .exceptions import ConfigError

__all__ = ["FractionalOperator", "gl_weights", "grunwald_letnikov", "soe_weights"]

log = logging.getLogger(__name__)

Method = Literal["soe", "exact"]
METHODS: tuple[str, ...] = ("soe", "exact")


def gl_weights(order: float, n: int) -> NDArray[np.float64]:
    """Return the first ``n`` Grünwald–Letnikov weights ``w_0 .. w_{n-1}`` of ``order``."""
    k = np.arange(1, n, dtype=float)
    factors = 1.0 - (order + 1.0) / k
    return np.concatenate(([1.0], np.cumprod(factors)))


def grunwald_letnikov(x: ArrayLike, order: float, dt: float) -> NDArray[np.float64]:
    """Offline full-memory GL operator of a whole signal (the reference for tests).

    Args:
        x: Samples ``x_0 .. x_{N-1}`` along axis 0 (shape ``(N,)`` or ``(N, m)``).
        order: Order ``a`` (> 0 derivative, < 0 Riemann–Liouville integral).
        dt: Sampling period h [s].

    Returns:
        ``y`` with the shape of ``x``, ``y_n = h^-a Σ_{k≤n} w_k x_{n-k}``, computed by a
        zero-padded FFT convolution.
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    w = gl_weights(order, n)
    size = 1 << (2 * n - 1).bit_length()
    wf = np.fft.rfft(w, size)
    xf = np.fft.rfft(x, size, axis=0)
    if x.ndim > 1:
        wf = wf.reshape((-1,) + (1,) * (x.ndim - 1))
    y = np.fft.irfft(wf * xf, size, axis=0)[:n]
    return dt ** (-order) * y


def _trapezoid(
    order: float, horizon: int, resolution: float, eta: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Trapezoid-rule SOE ``w_k ≈ Σ_j c_j x_j^(k-1)`` (k ≥ 1) of the GL weights of ``order``.

    The nodes are ``s_j = s_lo e^{j du}`` up to where ``e^{-s (1 - a)}`` is below e^-40; the
    nodes below ``s_lo = eta / horizon`` (a geometric series) are lumped into one last
    exponential that keeps their zeroth and first moments in ``s``.
    """
    a = float(order)
    scale = -math.sin(math.pi * a) / math.pi
    s_lo = eta / max(int(horizon), 1)
    s_hi = 40.0 / (1.0 - max(a, 0.0))  # e^{-s (k - a)} < e^{-40} beyond this for every k >= 1
    u_lo, u_hi = math.log(s_lo), math.log(s_hi)
    m = math.ceil((u_hi - u_lo) / resolution)
    s = np.exp(u_lo + resolution * np.arange(m + 1))
    # c_j x_j^(k-1): the k = 1 factor e^{-s(1-a)} is folded into c_j so nothing overflows.
    c = scale * resolution * s * np.exp(-s * (1.0 - a)) * (-np.expm1(-s)) ** a
    x = np.exp(-s)
    # Lumped tail: nodes s_lo e^{-m du}, m >= 1, where the integrand is C du s^{1+a}.
    r1 = math.exp(-resolution * (1.0 + a))
    r2 = math.exp(-resolution * (2.0 + a))
    w0 = scale * resolution * s_lo ** (1.0 + a) * r1 / (1.0 - r1)
    w1 = scale * resolution * s_lo ** (2.0 + a) * r2 / (1.0 - r2)
    return np.append(c, w0), np.append(x, math.exp(-w1 / w0))


def _ridge_lstsq(a: NDArray[np.float64], b: NDArray[np.float64], lam: float) -> NDArray[np.float64]:
    """``argmin |a x - b|² + lam² |x|²`` by Householder QR of ``[a; lam I]``.

    Written with element-wise numpy only: LAPACK's lstsq on this ~600 x 50 problem goes
    through multithreaded BLAS, which on a loaded machine took up to 2 s per operator
    (measured); this takes ~2 ms whatever the load.
    """
    n = a.shape[1]
    r = np.vstack((a, lam * np.eye(n)))
    y = np.concatenate((b, np.zeros(n)))
    for j in range(n):
        v = r[j:, j].copy()
        norm = math.sqrt(float(np.sum(v * v)))
        if norm == 0.0:
            continue
        v[0] += math.copysign(norm, v[0])
        f = 2.0 / float(np.sum(v * v))
        r[j:, j:] -= np.multiply.outer(v, f * np.sum(v[:, None] * r[j:, j:], axis=0))
        y[j:] -= v * (f * float(np.sum(v * y[j:])))
    x = np.zeros(n)
    for j in range(n - 1, -1, -1):
        x[j] = (y[j] - float(np.sum(r[j, j + 1 : n] * x[j + 1 :]))) / r[j, j]
    return x


def _refit(
    e: NDArray[np.float64], x: NDArray[np.float64], order: float, horizon: int, shift: int
) -> NDArray[np.float64]:
    """Refit the coefficients ``e`` of fixed nodes ``x`` to the transfer function.

    The SOE ``v_k ≈ Σ_j e_j x_j^(k-1+shift)`` (k ≥ 1, ``v_0 = 1``) has the transfer function
    ``1 + Σ_j e_j x_j^shift z/(1 - x_j z)`` (z = e^{-iω}); the exact one is ``(1 - z)^order``.
    This solves for relative corrections θ (``e_j ← e_j (1 + θ_j)``) that minimise the relative
    error on a log grid of ω in [0.1/horizon, π] by least squares, with a small ridge
    (``RIDGE`` |θ|²) so that a column the fit can hardly see keeps its trapezoid value. It
    removes the part of the trapezoid rule's error that these nodes can represent (mostly
    in the first few weights): 2-3x on step inputs.
    """
    omega = np.geomspace(0.1 / max(int(horizon), 1), math.pi, 300)
    z = np.exp(-1j * omega)[:, None]
    target = (1.0 - z[:, 0]) ** order
    columns = x**shift * z / (1.0 - x * z)
    design = e * columns / target[:, None]
    residual = (target - 1.0 - np.sum(columns * e, axis=1)) / target
    theta = _ridge_lstsq(
        np.vstack((design.real, design.imag)),
        np.concatenate((residual.real, residual.imag)),
        RIDGE,
    )
    return e * (1.0 + theta)


#: Weight of |θ|² in :func:`_refit` (the residuals are relative errors, ~1e-8).
RIDGE = 1e-9


def soe_weights(
    order: float, horizon: int, resolution: float = 0.5, eta: float = 1e-4
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Sum-of-exponentials form of the GL weights: ``w_k ≈ Σ_j c_j x_j^(k-1)`` for k ≥ 1.

    For ``order < 0`` this is the trapezoid rule of the weights' integral representation,
    refitted (:func:`_refit`). For ``order > 0`` the weights of a derivative sum to zero and
    their partial sums are the weights ``v`` of order ``order - 1``; fitting ``w`` itself
    leaves the error of the large, cancelling terms in every output (h^-a times the input's
    size, against an output that is h^-a times smaller). So the SOE is built for ``v`` (an
    integral, ``v_K ≈ Σ_j e_j x_j^K``) and differenced exactly: ``w_k = v_k - v_{k-1}`` gives
    ``c_j = -e_j (1 - x_j)`` plus one exponential with ``x = 0`` (it weights only the previous
    sample) and ``c = Σ_j e_j - 1``. Then ``Σ_k w_k = 0`` holds exactly and the error of the
    output is the (small) error of ``v`` applied to the increments of the input.

    Args:
        order: Order ``a``, -1 < a < 1.
        horizon: Number of steps over which the approximation must hold.
        resolution: Node spacing ``du`` in u = ln s (smaller is more accurate, more nodes).
        eta: ``s_min · horizon``; nodes below ``s_min`` are lumped into one exponential.

    Returns:
        ``(c, x)``: weights and decay factors, one per exponential (P = 51 at 1e5 steps and
        du = 0.5, about ln(10)/du more per decade of horizon; one more for a > 0).
    """
    c, x = _soe_weights(float(order), int(horizon), float(resolution), float(eta))
    return c.copy(), x.copy()


#: |a| (or 1 + a) below which the GL weights of order a are those of a = 0 (the identity:
#: w_k = 0 for k >= 1) or of a = −1 (the running sum: w_k = 1) to rounding. For |a| = ε,
#: |w_k| <= ε / k (sum < 2e-14 up to k = 1e6); for a = −1 + ε, w_k = Γ(k + 1 − ε) / (Γ(1 −
#: ε) Γ(k + 1)) = 1 − ε (ln k + 0.58) + O(ε²), within 2e-14 of 1 up to k = 1e6. The
#: trapezoid cannot be built there: its lumped tail divides by 1 − e^{−du (1 + a)}, which is
#: 0 in floating point from 1 + a ≈ 1.1e-16, and by sin(πa) terms that underflow near 0. A
#: law's orders γ, γ − 1, −γ reach both for γ within 1.1e-16 of 0 or 1 (γ − 1 is −1.0 in
#: floating point for γ < 1.1e-16): the documented range 0 < γ < 1 works to its ends.
_NEAR = 1e-15


@functools.lru_cache(maxsize=64)
def _soe_weights(
    a: float, horizon: int, resolution: float, eta: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`soe_weights`, cached: a sweep builds the same operators for every run (~3 ms each)."""
    if abs(a) < _NEAR:  # the identity to rounding: every w_k (k >= 1) is 0 (see _NEAR)
        return np.zeros(1), np.zeros(1)
    if 1.0 + a < _NEAR:  # the running sum to rounding: every w_k is 1 (see _NEAR)
        return np.ones(1), np.ones(1)
    if a < 0.0:
        c, x = _trapezoid(a, horizon, resolution, eta)
        return _refit(c, x, a, horizon, shift=0), x
    if a < _NEAR:  # v of order a − 1 ≈ −1 (see _NEAR): D^a is the identity to rounding
        return np.zeros(1), np.zeros(1)
    cv, x = _trapezoid(a - 1.0, horizon, resolution, eta)  # v_k = Σ cv_j x_j^(k-1)
    e = _refit(cv / x, x, a - 1.0, horizon, shift=1)  # v_k = Σ e_j x_j^k
    return np.append(-e * (1.0 - x), e.sum() - 1.0), np.append(x, 0.0)


def _compiled_soe() -> Any:
    """The compiled SOE kernel module, compiled (or loaded) and tried once; None for numpy."""
    kernels = engine.kernels("soe")
    if kernels is None or _COMPILED_SOE_OK.get("ok") is False:
        return None
    if "ok" not in _COMPILED_SOE_OK:
        try:
            kernels.soe_step(kernels.pack(np.ones(1), np.ones(1), 1.0, 1), np.ones(1), np.ones(1))
            _COMPILED_SOE_OK["ok"] = True
        except Exception as exc:  # e.g. a numba version that cannot compile it
            log.warning("compiled SOE step unavailable (%s); using numpy", exc)
            _COMPILED_SOE_OK["ok"] = False
            return None
    return kernels


_COMPILED_SOE_OK: dict[str, bool] = {}


class FractionalOperator:
    """Causal online GL operator ``D^order`` on a vector signal sampled every ``dt``.

    Call :meth:`step` once per sample, in order; it returns ``D^order x`` at the current
    sample. The lower terminal is the first sample after construction or :meth:`reset`.

    Example:
        >>> op = FractionalOperator(-0.99, 1e-4, size=2)
        >>> y = op.step(np.array([1.0, 2.0]))
    """

    def __init__(
        self,
        order: float,
        dt: float,
        size: int,
        method: Method = "soe",
        horizon: int = 1_000_000,
        resolution: float = 0.5,
    ) -> None:
        """Create the operator.

        Args:
            order: Order ``a``; -1 < a < 1 (derivative for a > 0, integral for a < 0).
            dt: Sampling period h [s], > 0.
            size: Length of the vector signal.
            method: ``"soe"`` (O(1) per step, default) or ``"exact"`` (full memory).
            horizon: Steps over which ``"soe"`` is accurate (beyond it, it degrades slowly).
            resolution: ``"soe"`` node spacing in ln s; 0.5 gives <= 6e-9 of peak vs exact.

        A ``"soe"`` step is the engine's (:func:`tdefx_pin.engine.soe.advance`, the one the
        control laws run): compiled with numba installed (``pip install 'tdefx-pin[fast]'``),
        else (or with ``TDEFX_PIN_FAST=0``) its numpy body, which matches it to rounding.
        """
        if not -1.0 < order < 1.0:
            raise ConfigError(f"fractional order must be in (-1, 1), got {order}")
        if not dt > 0.0:
            raise ConfigError(f"fractional operator dt must be > 0, got {dt}")
        if method not in METHODS:
            raise ConfigError(
                f"unknown fractional method {method!r}. Valid choices: {', '.join(METHODS)}"
            )
        whole = isinstance(size, (int, np.integer)) and not isinstance(size, bool)
        if not whole or size < 1:
            raise ConfigError(f"fractional operator size must be a whole number >= 1 (the "
                              f"signal's length), got {size!r}")  # fmt: skip
        for name, value in (("horizon", horizon), ("resolution", resolution)):
            number = isinstance(value, (int, float, np.integer, np.floating))
            if not (number and math.isfinite(value) and value > 0):
                raise ConfigError(f"fractional operator {name} must be finite and > 0, got "
                                  f"{value!r}")  # fmt: skip
        self.order = float(order)
        self.dt = float(dt)
        self.size = int(size)
        self.method: Method = method
        self._scale = self.dt ** (-self.order)  # h^-a
        if method == "soe":
            self._c, self._x = soe_weights(self.order, horizon, resolution)
        self._kernel = _compiled_soe() if method == "soe" else None
        self._soe_step = self._plain_soe_step if self._kernel is None else self._kernel.soe_step
        self.reset()

    def _plain_soe_step(self, buf: Any, x: Any, y: Any) -> Any:
        """The engine's vectorised SOE step on this operator's views: where nothing is compiled.

        That is :func:`tdefx_pin.engine.soe.update`, the arithmetic of the kernel's plain body.
        """
        from .engine.soe import update

        return update(*self._views, x, y)

    @property
    def n_exponentials(self) -> int:
        """Number of exponentials (state vectors) of the ``"soe"`` method; 0 for ``"exact"``."""
        return len(self._c) if self.method == "soe" else 0

    def soe_coefficients(self) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        """``(c, d, h^-a)`` of the ``"soe"`` method, for callers that keep their own state.

        One step is ``y_n = h^-a (x_n + Σ_j c_j S_j)``, then ``S_j ← d_j S_j + x_n``.
        """
        if self.method != "soe":
            raise ConfigError("soe_coefficients() needs method='soe'")
        return self._c, self._x, self._scale

    def reset(self) -> None:
        """Forget the history: the next sample becomes the lower terminal t = 0."""
        if self.method == "soe":  # coefficients and state packed for the engine's SOE step
            from .engine.soe import pack, views

            self._packed = pack(self._c, self._x, self._scale, self.size)
            self._views = views(self._packed, 0)  # the plain step's (engine.soe.update)
        else:
            self._hist = np.zeros((1024, self.size))
            self._w = gl_weights(self.order, 1024)
        self._n = 0

    def step(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Feed sample ``x`` (shape ``(size,)``) and return ``D^order x`` at this sample."""
        if self.method == "soe":
            # state_j = Σ_{k≥1} d_j^(k-1) x_{n-k};  y_n = h^-a (x_n + Σ_j c_j state_j): the
            # engine's step (tdefx_pin.engine.soe.advance), compiled or its numpy body
            x = np.ascontiguousarray(x, dtype=np.float64)
            if x.shape != (self.size,):
                raise ValueError(f"expected a sample of shape ({self.size},), got {x.shape}")
            y = np.empty(self.size)
            self._soe_step(self._packed, x, y)
            self._n += 1
            return y
        return self._step_exact(x)

    def _step_exact(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        n = self._n
        if n == len(self._hist):
            self._hist = np.concatenate((self._hist, np.zeros_like(self._hist)))
            self._w = gl_weights(self.order, len(self._hist))
        self._hist[n] = x
        self._n = n + 1
        # Σ_{k=0..n} w_k x_{n-k}
        return self._scale * (self._w[: n + 1] @ self._hist[n::-1])
