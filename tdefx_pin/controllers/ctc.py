"""Computed-torque control with a nominal model: the model-based reference a user compares with.

::

    u = M₀(q) ( q̈_d − K_D ε̇ − K_P ε ) + C₀(q, q̇) q̇ + g₀(q)

M₀, C₀, g₀ come from a nominal Pinocchio model built from the URDF (``model_error`` scales its
masses, inertias and armature by ``1 + model_error``). With ``model_error = 0`` on the nominal
scenario it is an oracle: the error obeys ε̈ + K_D ε̇ + K_P ε = 0 exactly (up to the zero-order
hold); the friction and disturbance of the uncertain scenario are not compensated at all.
"""

from __future__ import annotations

from typing import ClassVar

from ..parameters import ParamSpec
from ._kernel import KernelController
from .model_based import MODEL_ERROR, ModelBasedController

__all__ = ["CTC"]


class CTC(KernelController, ModelBasedController):
    """Computed torque (inverse dynamics + PD) on a nominal model.

    Defaults: critically damped K_P = ω², K_D = 2ω with ω tuned to the common settling-time
    target (docs/guide/controllers.md, "How the baselines are tuned").

    Example:
        >>> ctrl = CTC(kp=400.0, kd=40.0, model_error=0.2)
    """

    name: ClassVar[str] = "ctc"
    LAW: ClassVar[str] = "ctc"
    PARAMS: ClassVar[tuple[ParamSpec, ...]] = (
        ParamSpec("kp", 707.6, 0.0, None, per_joint=True, unit="1/s^2",
                  doc="K_P > 0, target stiffness"),
        ParamSpec("kd", 53.2, 0.0, None, per_joint=True, unit="1/s",
                  doc="K_D > 0, target damping"),
        MODEL_ERROR,
    )  # fmt: skip

    def reset(self, n_dof: int, dt: float, horizon: int) -> None:
        """Check the nominal model and pack the gains (:mod:`tdefx_pin.laws.ctc`)."""
        self._check_bound(n_dof)
        self._pack(n_dof, dt, horizon)
