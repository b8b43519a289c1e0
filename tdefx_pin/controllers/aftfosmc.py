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
part of this law (and reported in max ``|u|``), not a bug. ``fo_order`` is ν; it is called that to
keep it apart from the TDE gain ``alpha`` of the TDE laws.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..fractional import Method
from ..parameters import ParamSpec
from ._adaptive import ADAPTIVE_PARAMS, adaptive_gain
from ._kernel import KernelController, check_method
from .model_based import MODEL_ERROR, ModelBasedController

__all__ = ["AFtFoSMC"]


class AFtFoSMC(KernelController, ModelBasedController):
    """Reconstruction of the family of [42]: adaptive fractional-order terminal SMC, model-based.

    Defaults: orders and boundary layer are this package's choices; the rate gains K1..K4 scaled
    together to the common settling-time target (docs/guide/controllers.md, "How the baselines
    are tuned").

    Example:
        >>> ctrl = AFtFoSMC(fo_order=0.8, power=0.8)
    """

    name: ClassVar[str] = "aftfosmc"
    LAW: ClassVar[str] = "aftfosmc"
    NO_RUN_DIAGNOSTICS: ClassVar[dict[str, Any]] = {"adaptive_gain_final": []}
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

    def __init__(self, *args: Any, fractional_method: Method = "soe", **params: Any) -> None:
        """Create the controller.

        Args:
            *args: None (parameters are keywords; a positional one is refused).
            fractional_method: ``"soe"`` (O(1) per step, default) or ``"exact"`` (the
                full-memory GL sums, the reference; O(k) per step).
            **params: Overrides of :attr:`PARAMS` by name.

        Raises:
            ConfigError: For an unknown ``fractional_method`` or parameter.
        """
        super().__init__(*args, **params)  # a positional argument is refused there
        self.fractional_method: Method = check_method(fractional_method)

    def reset(self, n_dof: int, dt: float, horizon: int) -> None:
        """Check the nominal model, pack the gains and two fresh GL operators, ρ̂ = ``rho0``."""
        self._check_bound(n_dof)
        self._pack(n_dof, dt, horizon, method=self.fractional_method)

    @property
    def rho_hat(self) -> NDArray[np.float64]:
        """The adaptive gain ρ̂ per joint now [rad/s²] (a copy)."""
        return adaptive_gain(self.law_buffer, self.LAW)
