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

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from ..measurement import Measurement, ReferenceSample
from ..parameters import ParamSpec
from ._adaptive import ADAPTIVE_PARAMS, adapt, gains_per_joint
from ._math import sat, sig
from .base import ControlOutput
from .model_based import MODEL_ERROR, ModelBasedController

__all__ = ["AFxSMC"]


class AFxSMC(ModelBasedController):
    """Reconstruction of the family of [41]: adaptive non-singular fixed-time SMC, model-based.

    Defaults: exponents and boundary layers are this package's choices; the rate gains K1..K4
    scaled together to the common settling-time target (docs/guide/controllers.md, "How the
    baselines are tuned"). The adaptive gain starts at ``rho0``.

    Example:
        >>> ctrl = AFxSMC(eta=10.0, model_error=0.2)
    """

    name: ClassVar[str] = "afxsmc"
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
        """Check the nominal model, broadcast the gains, start ρ̂ at ``rho0``."""
        self._check_bound(n_dof)
        (self._k1, self._k2, self._k3, self._k4, self._eta, self._sigma, self._phi,
         self._rho0) = gains_per_joint(self.params, n_dof, self.name)  # fmt: skip
        self._dt = dt
        self.rho_hat = self._rho0.copy()

    def _beta(self, eps: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """β(ε) and β′(ε), the C¹ patch of sig^a2 inside |ε| < ε_s."""
        a2, es = self.scalar("a2"), self.scalar("eps_s")
        l1, l2 = (2.0 - a2) * es ** (a2 - 1.0), (a2 - 1.0) * es ** (a2 - 2.0)
        abs_e = np.abs(eps)
        outside = abs_e >= es
        safe = np.where(outside, abs_e, es)  # no negative power of a small |ε|
        beta = np.where(outside, sig(eps, a2), l1 * eps + l2 * abs_e * eps)
        dbeta = np.where(outside, a2 * safe ** (a2 - 1.0), l1 + 2.0 * l2 * abs_e)
        return beta, dbeta

    def compute(self, meas: Measurement, ref: ReferenceSample) -> ControlOutput:
        """One step of the law; ρ̂ is advanced by one period after use."""
        a1 = self.scalar("a1")
        eps, deps = meas.error, meas.derror
        beta, dbeta = self._beta(eps)
        s = deps + self._k1 * sig(eps, a1) + self._k2 * beta
        accel = (
            ref.ddq
            - self._k1 * a1 * np.abs(eps) ** (a1 - 1.0) * deps
            - self._k2 * dbeta * deps
            - self._k3 * sig(s, self.scalar("b1"))
            - self._k4 * sig(s, self.scalar("b2"))
            - self.rho_hat * sat(s / self._phi)
        )
        u = self._equivalent_torque(meas.q, meas.dq, accel)
        self.rho_hat = adapt(self.rho_hat, s, self._eta, self._sigma, self._dt)
        return ControlOutput(u=u, s=s)

    def diagnostics(self) -> dict[str, list[float]]:
        """``adaptive_gain_final``: ρ̂ per joint at the end of the run."""
        return {"adaptive_gain_final": [float(x) for x in getattr(self, "rho_hat", ())]}
