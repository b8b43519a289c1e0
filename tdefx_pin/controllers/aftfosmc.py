"""AFtFoSMC: a RECONSTRUCTION of the family of ref. [42]; not the published law.

Family: adaptive finite-time fractional-order terminal SMC (model-based variant).

The text of [42] (Ahmed, Wang, Tian, *Stud. Inform. Control* 27:55–64, 2018) is not stored
anywhere we could read; its surface, fractional order, operator definition, adaptive law and
values are unknown. This is a representative law of the family its acronym names, from the
docs/theory.md §6, with every gain a parameter and
defaults of our own::

    s   = ε̇ + K1 ε + K2 D^(ν−1)[sig^γ(ε)]                       0 < ν < 1, 0 < γ < 1
    u   = M₀(q) [ q̈_d − K1 ε̇ − K2 D^ν[sig^γ(ε)] − K3 s − (ρ̂ + K4) sat(s/φ) ]
          + C₀(q, q̇) q̇ + g₀(q)
    ρ̂̇  = η |s| − σ η ρ̂,  ρ̂ ≥ 0

D^(ν−1) is a Riemann–Liouville integral of order 1 − ν and D^ν its time derivative, both by
online Grünwald–Letnikov operators started at t = 0 (:mod:`tdefx_pin.fractional`); the two GL
weight sequences are consistent, so the discrete ṡ matches the law. With an exact model,
ṡ = −K3 s − (ρ̂ + K4) sat(s/φ) + Δ. As ν → 1 the surface becomes the fast terminal surface
ε̇ + K1 ε + K2 sig^γ(ε). Because the initial error is not zero, D^ν[sig^γ(ε)] starts with the
Riemann–Liouville term sig^γ(ε(0)) t^(−ν)/Γ(1−ν): a large torque in the first steps, which is
part of this law (and reported in max |u|), not a bug. ``fo_order`` is ν; it is called that to
keep it apart from the TDE gain ``alpha`` of the TDE laws.
"""

from __future__ import annotations

from typing import Any, ClassVar

from ..fractional import FractionalOperator, Method
from ..measurement import Measurement, ReferenceSample
from ..parameters import ParamSpec
from ._adaptive import ADAPTIVE_PARAMS, adapt, gains_per_joint
from ._math import sat, sig
from .base import ControlOutput
from .model_based import MODEL_ERROR, ModelBasedController

__all__ = ["AFtFoSMC"]


class AFtFoSMC(ModelBasedController):
    """Reconstruction of the family of [42]: adaptive fractional-order terminal SMC, model-based.

    Defaults: orders and boundary layer are this package's choices; the rate gains K1..K4 scaled
    together to the common settling-time target (docs/guide/controllers.md, "How the baselines
    are tuned").

    Example:
        >>> ctrl = AFtFoSMC(fo_order=0.8, power=0.8)
    """

    name: ClassVar[str] = "aftfosmc"
    PARAMS: ClassVar[tuple[ParamSpec, ...]] = (
        ParamSpec("fo_order", 0.8, 0.0, 1.0, doc="ν, 0 < ν < 1, fractional order of the surface"),
        ParamSpec("power", 0.8, 0.0, 1.0, doc="γ, 0 < γ < 1, terminal exponent sig^γ(ε)"),
        ParamSpec("k1", 36.75, 0.0, None, per_joint=True, doc="K1 > 0, linear surface gain"),
        ParamSpec("k2", 54.77, 0.0, None, per_joint=True,
                  doc="K2 > 0, gain of the fractional terminal term"),
        ParamSpec("k3", 36.75, 0.0, None, per_joint=True, doc="K3 > 0, linear reaching gain"),
        ParamSpec("k4", 54.02, 0.0, None, per_joint=True, doc="K4 > 0, fixed switching gain"),
        *ADAPTIVE_PARAMS,
        MODEL_ERROR,
    )  # fmt: skip

    def __init__(self, fractional_method: Method = "soe", **params: Any) -> None:
        """Create the controller.

        Args:
            fractional_method: ``"soe"`` (O(1) per step, default) or ``"exact"``.
            **params: Overrides of :attr:`PARAMS` by name.
        """
        super().__init__(**params)
        self.fractional_method = fractional_method

    def reset(self, n_dof: int, dt: float, horizon: int) -> None:
        """Check the nominal model, create the two GL operators, start ρ̂ at ``rho0``."""
        self._check_bound(n_dof)
        (self._k1, self._k2, self._k3, self._k4, self._eta, self._sigma, self._phi,
         self._rho0) = gains_per_joint(self.params, n_dof, self.name)  # fmt: skip
        nu = self.scalar("fo_order")
        method, steps = self.fractional_method, max(horizon, 1)
        # D^(ν−1) and D^ν
        self._integral = FractionalOperator(nu - 1.0, dt, n_dof, method=method, horizon=steps)
        self._derivative = FractionalOperator(nu, dt, n_dof, method=method, horizon=steps)
        self._dt = dt
        self.rho_hat = self._rho0.copy()

    def compute(self, meas: Measurement, ref: ReferenceSample) -> ControlOutput:
        """One step of the law; ρ̂ is advanced by one period after use."""
        eps, deps = meas.error, meas.derror
        x = sig(eps, self.scalar("power"))
        s = deps + self._k1 * eps + self._k2 * self._integral.step(x)
        accel = (
            ref.ddq
            - self._k1 * deps
            - self._k2 * self._derivative.step(x)
            - self._k3 * s
            - (self.rho_hat + self._k4) * sat(s / self._phi)
        )
        u = self._equivalent_torque(meas.q, meas.dq, accel)
        self.rho_hat = adapt(self.rho_hat, s, self._eta, self._sigma, self._dt)
        return ControlOutput(u=u, s=s)

    def diagnostics(self) -> dict[str, list[float]]:
        """``adaptive_gain_final``: ρ̂ per joint at the end of the run."""
        return {"adaptive_gain_final": [float(x) for x in getattr(self, "rho_hat", ())]}
