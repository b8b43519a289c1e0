"""AFxSMC: a RECONSTRUCTION of the family of ref. [41]; not the published law.

Family: adaptive non-singular fixed-time terminal SMC (model-based).

The published equations of [41] (Ahmed, Azar, Tounsi, *Actuators* 11:353, 2022) could not be
read; only the abstract could (non-singular fixed-time terminal SMC + an adaptive law, for
uncertainty, disturbance and actuator faults). This is a representative law of that family,
from docs/theory.md §6, with every gain a parameter and
defaults of our own (no "paper values" are known)::

    s   = ε̇ + K1 sig^a1(ε) + K2 β(ε)                            a1 > 1, 0 < a2 < 1
    β(ε) = sig^a2(ε) if |ε| ≥ ε_s,  else l1 ε + l2 sig²(ε)          (C¹ non-singular patch)
         l1 = (2 − a2) ε_s^(a2−1),  l2 = (a2 − 1) ε_s^(a2−2)
    u   = M₀(q) [ q̈_d − K1 a1 |ε|^(a1−1) ε̇ − K2 β′(ε) ε̇ − K3 sig^b1(s) − K4 sig^b2(s)
                  − ρ̂ sat(s/φ) ] + C₀(q, q̇) q̇ + g₀(q)           b1 > 1, 0 < b2 < 1
    ρ̂̇  = η |s| − σ η ρ̂,  ρ̂ ≥ 0                                   (adaptive robust gain)

With an exact model, ṡ = −K3 sig^b1(s) − K4 sig^b2(s) − ρ̂ sat(s/φ) + Δ, where Δ collects the
model error, friction and disturbance (as accelerations). On s = 0 outside the band each joint
obeys the fixed-time dynamics ε̇ = −K1 sig^a1(ε) − K2 sig^a2(ε). ρ̂ is integrated by explicit
Euler over the control period, after it is used.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..parameters import ParamSpec
from ._adaptive import ADAPTIVE_PARAMS, adaptive_gain
from ._kernel import KernelController
from .model_based import MODEL_ERROR, ModelBasedController

__all__ = ["AFxSMC"]


class AFxSMC(KernelController, ModelBasedController):
    """Reconstruction of the family of [41]: adaptive non-singular fixed-time SMC, model-based.

    Defaults: exponents and boundary layers are this package's choices; the rate gains K1..K4
    scaled together to the common settling-time target (docs/guide/controllers.md, "How the
    baselines are tuned"). The adaptive gain starts at ``rho0``.

    Example:
        >>> ctrl = AFxSMC(eta=10.0, model_error=0.2)
    """

    name: ClassVar[str] = "afxsmc"
    LAW: ClassVar[str] = "afxsmc"
    NO_RUN_DIAGNOSTICS: ClassVar[dict[str, Any]] = {"adaptive_gain_final": []}
    PARAMS: ClassVar[tuple[ParamSpec, ...]] = (
        ParamSpec("k1", 7.24, 0.0, None, per_joint=True, doc="K1 > 0, gain of sig^a1(ε) in s"),
        ParamSpec("a1", 1.5, 1.0, None, doc="a1 > 1, exponent of the fast term"),
        ParamSpec("k2", 7.24, 0.0, None, per_joint=True, doc="K2 > 0, gain of β(ε) in s"),
        ParamSpec("a2", 0.6, 0.0, 1.0, doc="a2, 0 < a2 < 1, exponent of the terminal term"),
        ParamSpec("eps_s", 0.01, 0.0, None, unit="rad",
                  doc="ε_s > 0, half-width of the non-singular patch of sig^a2"),
        ParamSpec("k3", 9.513, 0.0, None, per_joint=True, doc="K3 > 0, gain of sig^b1(s)"),
        ParamSpec("b1", 1.5, 1.0, None, doc="b1 > 1, reaching-law exponent"),
        ParamSpec("k4", 30.28, 0.0, None, per_joint=True, doc="K4 > 0, gain of sig^b2(s)"),
        ParamSpec("b2", 0.6, 0.0, 1.0, doc="b2, 0 < b2 < 1, reaching-law exponent"),
        *ADAPTIVE_PARAMS,
        MODEL_ERROR,
    )  # fmt: skip

    def reset(self, n_dof: int, dt: float, horizon: int) -> None:
        """Check the nominal model, pack the gains, start ρ̂ at ``rho0``."""
        self._check_bound(n_dof)
        self._pack(n_dof, dt, horizon)

    @property
    def rho_hat(self) -> NDArray[np.float64]:
        """The adaptive gain ρ̂ per joint now [rad/s²] (a copy)."""
        return adaptive_gain(self.law_buffer, self.LAW)
