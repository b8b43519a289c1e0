"""TDEFxFSMC: time-delay estimation with fractional-order fixed-time sliding mode control.

The law of the paper, §2 (equation numbers are the paper's; theory §3)::

    e   = ε̇ + κ1 sig^ς1(ε) + κ2 sig^ς2(ε)
    S   = D^γ e + K1 D^{γ−1}[sig^λ1(e)] + K2 D^{γ−1}[sig^λ2(e)]                     (2.5)
    Ψ̂   = q̈(t−z) − ᾱ⁻¹ u(t−z)                                                       (2.14)
    u_n = −ᾱ( −q̈_d + κ1 ς1 |ε|^{ς1−1} ε̇ + κ2 ς2 |ε|^{ς2−1} ε̇ + K1 sig^λ1(e) + K2 sig^λ2(e) )  (2.10)
    u_e = −ᾱ( Ψ̂ + K̄1 D^{−γ}[sig^μ1(S)] + K̄2 D^{−γ}[sig^μ2(S)] )                     (2.11)
    u   = u_n + u_e                                                                   (2.9)

with ``sig^p(x) = |x|^p sign(x)`` element-wise. The fractional operators are online
Grünwald–Letnikov operators (:mod:`tdefx_pin.fractional`) started at t = 0. The law is the
kernel :func:`tdefx_pin.laws.tdefxfsmc.law`: :meth:`TDEFxFSMC.compute` and the engine run it.

Singular term: ``|ε|^{ς1−1}`` (ς1 < 1) is unbounded at ε = 0; the paper sets it to 0 at ε = 0
exactly. Here ``|ε|`` is floored at ``error_floor`` [rad] in that factor only, which keeps the
term finite and continuous in ε̇; every step in which the floor acted on some joint is counted
(``guard_activations`` in the results). With exponents > 1 a diverging state could overflow
``sig^p`` to inf, so its magnitude is capped at 1e100 (``tdefx_pin.laws._math.CEILING``):
the run is then stopped as diverged by the simulator's torque bound, never fed NaN/Inf.
"""

from __future__ import annotations

from typing import Any, ClassVar

from ..fractional import Method
from ..parameters import ParamSpec
from ._kernel import KernelController, check_method

__all__ = ["TDEFxFSMC"]


def _gain(name: str, default: float, doc: str) -> ParamSpec:
    return ParamSpec(name, default, 0.0, None, doc=doc)


def _exponent(name: str, default: float, below_one: bool, doc: str) -> ParamSpec:
    if below_one:
        return ParamSpec(name, default, 0.0, 1.0, doc=doc)
    return ParamSpec(name, default, 1.0, None, doc=doc)


class TDEFxFSMC(KernelController):
    """The paper's model-free controller; defaults are the paper's gains (its §4).

    Example:
        >>> ctrl = TDEFxFSMC(alpha=0.6, kappa1=5.05)
    """

    name: ClassVar[str] = "tdefxfsmc"
    LAW: ClassVar[str] = "tdefxfsmc"
    NO_RUN_DIAGNOSTICS: ClassVar[dict[str, Any]] = {"guard_activations": 0}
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

    def __init__(self, *args: Any, fractional_method: Method = "soe", **params: Any) -> None:
        """Create the controller.

        Args:
            *args: None (parameters are keywords; a positional one is refused).
            fractional_method: ``"soe"`` (O(1) per step, default) or ``"exact"`` (the
                full-memory GL sums, the reference; O(k) per step, k steps of history).
            **params: Overrides of :attr:`PARAMS` by name.

        Raises:
            ConfigError: For an unknown ``fractional_method`` or parameter.
        """
        super().__init__(*args, **params)  # a positional argument is refused there
        self.fractional_method: Method = check_method(fractional_method)

    def reset(self, n_dof: int, dt: float, horizon: int) -> None:
        """Pack gains, ᾱ and the three fractional operators for ``n_dof`` joints, period ``dt``.

        The operators' lower terminal is the next step (:mod:`tdefx_pin.laws.tdefxfsmc`).
        """
        self.alpha = self.per_joint("alpha", n_dof)
        self._pack(n_dof, dt, horizon, method=self.fractional_method)
