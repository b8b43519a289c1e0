"""Classic time-delay control (Youcef-Toumi & Ito 1990; Hsia & Gao 1990): TDE + PD target dynamics.

With a constant diagonal inertia M̄ = ᾱ, the robot is written ᾱ q̈ + H = u and the lumped term
is estimated from the previous control period (the paper's Ψ = −ᾱ⁻¹H convention, theory §4)::

    Ψ̂  = q̈(t−z) − ᾱ⁻¹ u(t−z)
    u   = ᾱ ( q̈_d − K_D ε̇ − K_P ε − Ψ̂ )

With a perfect estimate the tracking error obeys the target dynamics ε̈ + K_D ε̇ + K_P ε = 0.
There is no switching, no adaptation and no model: ᾱ must satisfy ‖I − M(q)⁻¹ᾱ‖ < 1.
"""

from __future__ import annotations

from typing import ClassVar

from ..parameters import ParamSpec
from ._kernel import KernelController

__all__ = ["TDC"]


class TDC(KernelController):
    """Time-delay control with PD target dynamics (model-free).

    Defaults: ᾱ = 0.6 kg·m² (the paper's TDE gain, so every TDE law here has the same TDE
    error), critically damped target dynamics K_P = ω², K_D = 2ω with ω tuned to the common
    settling-time target (docs/guide/controllers.md, "How the baselines are tuned").

    Example:
        >>> ctrl = TDC(kp=400.0, kd=40.0)
    """

    name: ClassVar[str] = "tdc"
    LAW: ClassVar[str] = "tdc"
    alpha_key: ClassVar[str | None] = "alpha"
    PARAMS: ClassVar[tuple[ParamSpec, ...]] = (
        ParamSpec("alpha", 0.6, 0.0, None, per_joint=True, unit="kg m^2",
                  doc="ᾱ = M̄ > 0, constant TDE inertia (scalar or per joint)"),
        ParamSpec("kp", 625.0, 0.0, None, per_joint=True, unit="1/s^2",
                  doc="K_P > 0, target stiffness"),
        ParamSpec("kd", 50.0, 0.0, None, per_joint=True, unit="1/s",
                  doc="K_D > 0, target damping"),
    )  # fmt: skip

    def reset(self, n_dof: int, dt: float, horizon: int) -> None:
        """Pack the gains for ``n_dof`` joints (:mod:`tdefx_pin.laws.tdc`)."""
        self._pack(n_dof, dt, horizon)
