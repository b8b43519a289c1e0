"""TDEFxFSMC: time-delay estimation with fractional-order fixed-time sliding mode control.

The law of the paper, §2 (equation numbers are the paper's; theory §3)::

    e   = ε̇ + κ1 sig^ς1(ε) + κ2 sig^ς2(ε)
    S   = D^γ e + K1 D^{γ−1}[sig^λ1(e)] + K2 D^{γ−1}[sig^λ2(e)]                     (2.5)
    Ψ̂   = q̈(t−z) − ᾱ⁻¹ u(t−z)                                                       (2.14)
    u_n = −ᾱ( −q̈_d + κ1 ς1 |ε|^{ς1−1} ε̇ + κ2 ς2 |ε|^{ς2−1} ε̇ + K1 sig^λ1(e) + K2 sig^λ2(e) )  (2.10)
    u_e = −ᾱ( Ψ̂ + K̄1 D^{−γ}[sig^μ1(S)] + K̄2 D^{−γ}[sig^μ2(S)] )                     (2.11)
    u   = u_n + u_e                                                                   (2.9)

with sig^p(x) = |x|^p sign(x) element-wise. The fractional operators are online
Grünwald–Letnikov operators (:mod:`tdefx_pin.fractional`) started at t = 0.

Singular term: ``|ε|^{ς1−1}`` (ς1 < 1) is unbounded at ε = 0; the paper sets it to 0 at ε = 0
exactly. Here ``|ε|`` is floored at ``error_floor`` [rad] in that factor only, which keeps the
term finite and continuous in ε̇; every step in which the floor acted on some joint is counted
(``guard_activations`` in the results). With exponents > 1 a diverging state could overflow
``sig^p`` to inf, so its magnitude is capped at ``SIG_CEILING`` (1e100): the run is then stopped
as diverged by the simulator's torque bound, never fed NaN/Inf.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..fractional import FractionalOperator, Method
from ..laws import EngineLaw
from ..measurement import Measurement, ReferenceSample
from ..parameters import ParamSpec
from ._math import SIG_CEILING, sig
from .base import Controller, ControlOutput

__all__ = ["TDEFxFSMC"]


def _gain(name: str, default: float, doc: str) -> ParamSpec:
    return ParamSpec(name, default, 0.0, None, doc=doc)


def _exponent(name: str, default: float, below_one: bool, doc: str) -> ParamSpec:
    if below_one:
        return ParamSpec(name, default, 0.0, 1.0, doc=doc)
    return ParamSpec(name, default, 1.0, None, doc=doc)


class TDEFxFSMC(Controller):
    """The paper's model-free controller; defaults are the paper's gains (its §4).

    Example:
        >>> ctrl = TDEFxFSMC(alpha=0.6, kappa1=5.05)
    """

    name: ClassVar[str] = "tdefxfsmc"
    alpha_key: ClassVar[str | None] = "alpha"
    PARAMS: ClassVar[tuple[ParamSpec, ...]] = (
        _exponent("varsigma1", 0.7, True, "ς1, 0 < ς1 < 1"),
        _exponent("varsigma2", 1.1, False, "ς2 > 1"),
        _exponent("lambda1", 0.7, True, "λ1, 0 < λ1 < 1"),
        _exponent("lambda2", 1.1, False, "λ2 > 1"),
        _exponent("mu1", 0.9, True, "μ1, 0 < μ1 < 1"),
        _exponent("mu2", 1.1, False, "μ2 > 1"),
        _gain("k1", 0.09, "K1 > 0, sliding-surface gain"),
        _gain("k2", 0.09, "K2 > 0, sliding-surface gain"),
        _gain("kbar1", 30.5, "K̄1 > 0, reaching-law gain"),
        _gain("kbar2", 30.5, "K̄2 > 0, reaching-law gain"),
        _gain("kappa1", 5.05, "κ1 > 0, error-surface gain"),
        _gain("kappa2", 10.3, "κ2 > 0, error-surface gain"),
        ParamSpec("alpha", 0.6, 0.0, None, per_joint=True, unit="kg m^2",
                  doc="ᾱ > 0, TDE gain (scalar or per joint)"),
        ParamSpec("gamma", 0.01, 0.0, 1.0, doc="γ, fractional order, 0 < γ < 1"),
        ParamSpec("error_floor", 1e-6, 0.0, None, unit="rad",
                  doc="floor on |ε| in the singular factor |ε|^(ς1−1)"),
    )  # fmt: skip

    def __init__(self, fractional_method: Method = "soe", **params: Any) -> None:
        """Create the controller.

        Args:
            fractional_method: ``"soe"`` (O(1) per step, default) or ``"exact"`` (full memory,
                the reference; O(n) per step).
            **params: Overrides of :attr:`PARAMS` by name.
        """
        super().__init__(**params)
        self.fractional_method = fractional_method
        self._guard_steps = 0

    def reset(self, n_dof: int, dt: float, horizon: int) -> None:
        """Create the fractional operators for ``n_dof`` joints and period ``dt`` [s]."""
        self.n = n_dof
        self.alpha = self.per_joint("alpha", n_dof)
        g = self.scalar("gamma")
        method, steps = self.fractional_method, max(horizon, 1)
        # D^γ e, D^{γ−1}[sig^λ(e)] and D^{−γ}[sig^μ(S)]
        self._d_gamma = FractionalOperator(g, dt, n_dof, method=method, horizon=steps)
        self._d_gamma_m1 = FractionalOperator(g - 1.0, dt, 2 * n_dof, method=method, horizon=steps)
        self._d_m_gamma = FractionalOperator(-g, dt, 2 * n_dof, method=method, horizon=steps)
        self._guard_steps = 0

    def compute(self, meas: Measurement, ref: ReferenceSample) -> ControlOutput:
        """One step of (2.9)–(2.11)."""
        n, alpha = self.n, self.alpha
        kappa1, kappa2 = self.scalar("kappa1"), self.scalar("kappa2")
        varsigma1, varsigma2 = self.scalar("varsigma1"), self.scalar("varsigma2")
        lambda1, lambda2 = self.scalar("lambda1"), self.scalar("lambda2")
        mu1, mu2 = self.scalar("mu1"), self.scalar("mu2")
        k1, k2 = self.scalar("k1"), self.scalar("k2")
        kbar1, kbar2 = self.scalar("kbar1"), self.scalar("kbar2")
        error_floor = self.scalar("error_floor")
        eps, deps = meas.error, meas.derror
        abs_eps = np.abs(eps)

        e = deps + kappa1 * sig(eps, varsigma1) + kappa2 * sig(eps, varsigma2)
        sig_e1, sig_e2 = sig(e, lambda1), sig(e, lambda2)
        integral_e = self._d_gamma_m1.step(np.concatenate((sig_e1, sig_e2)))
        s = self._d_gamma.step(e) + k1 * integral_e[:n] + k2 * integral_e[n:]  # (2.5)

        psi_hat = meas.ddq - meas.u_prev / alpha  # (2.14)

        floored = abs_eps < error_floor
        if floored.any():
            self._guard_steps += 1
        abs_eps_g = np.maximum(abs_eps, error_floor)
        u_n = -alpha * (
            -ref.ddq
            + kappa1 * varsigma1 * abs_eps_g ** (varsigma1 - 1.0) * deps
            + kappa2 * varsigma2 * np.minimum(abs_eps ** (varsigma2 - 1.0), SIG_CEILING) * deps
            + k1 * sig_e1
            + k2 * sig_e2
        )  # (2.10)
        reach = self._d_m_gamma.step(np.concatenate((sig(s, mu1), sig(s, mu2))))
        u_e = -alpha * (psi_hat + kbar1 * reach[:n] + kbar2 * reach[n:])  # (2.11)
        return ControlOutput(u=u_n + u_e, psi_hat=psi_hat, s=s)  # (2.9)

    def engine_law(self) -> EngineLaw | None:
        """This law as an engine kernel (:func:`tdefx_pin.laws.tdefxfsmc.law`), packed for a run.

        The kernel computes what :meth:`compute` computes, from the same inputs, over a packed
        copy of gains, ᾱ and operator states (:meth:`reset` first); :meth:`absorb_engine_state`
        takes back the guard count. None with ``fractional_method="exact"`` or in a subclass
        that overrides :meth:`compute` (the engine then calls ``compute()``).
        """
        from ..laws import TORQUE
        from ..laws import tdefxfsmc as kernels

        if self.fractional_method != "soe" or type(self).compute is not TDEFxFSMC.compute:
            return None
        ops = (self._d_gamma, self._d_gamma_m1, self._d_m_gamma)
        coefficients = [op.soe_coefficients() for op in ops]
        state = kernels.pack(self.params, self.alpha, coefficients, SIG_CEILING)
        state[kernels.GUARD_STEPS] = self._guard_steps
        return EngineLaw(kernels.law, state, TORQUE, provides_psi_hat=True, provides_s=True)

    def absorb_engine_state(self, state: NDArray[np.float64]) -> None:
        """Take the guard count back from a state returned by :meth:`engine_law`."""
        from ..laws.tdefxfsmc import GUARD_STEPS

        self._guard_steps = int(state[GUARD_STEPS])

    def diagnostics(self) -> dict[str, Any]:
        """``guard_activations``: steps in which the |ε| floor acted on at least one joint."""
        return {"guard_activations": self._guard_steps}
