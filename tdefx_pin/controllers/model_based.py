"""Base of model-based laws: a nominal model (optionally wrong by ``model_error``) per run."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import ConfigError
from ..nominal import NominalDynamics, scaled_inertia
from ..parameters import ParamSpec
from .base import Controller

__all__ = ["MODEL_ERROR", "ModelBasedController"]

#: The ``model_error`` parameter every model-based law declares.
MODEL_ERROR = ParamSpec(
    "model_error", 0.0, -1.0, None, unit="-",
    doc="relative error of the nominal masses, inertias and armature: nominal = (1 + model_error)"
    " x true; 0 = exact model (oracle)",
)  # fmt: skip


class ModelBasedController(Controller):
    """A controller that uses M₀(q), C₀(q, q̇)q̇ and g₀(q) of a nominal model.

    Subclasses add :data:`MODEL_ERROR` to their ``PARAMS`` and use :attr:`nominal` (a
    :class:`~tdefx_pin.nominal.NominalDynamics`) in :meth:`compute`. The model they get through
    :meth:`bind_nominal_model` is built from the URDF for them; ``model_error`` scales its
    inertial parameters by ``1 + model_error``.
    """

    needs_model: ClassVar[bool] = True

    def bind_nominal_model(self, model: pin.Model) -> None:
        """Keep ``model`` with its inertial parameters scaled by ``1 + model_error``."""
        factor = 1.0 + (self.scalar("model_error") if "model_error" in self.params else 0.0)
        self.nominal_model = scaled_inertia(model, factor) if factor != 1.0 else model
        self.nominal = NominalDynamics(self.nominal_model)

    def _check_bound(self, n_dof: int) -> None:
        """Raise unless a nominal model with ``n_dof`` velocities was bound (call in reset)."""
        nominal = getattr(self, "nominal", None)
        if nominal is None:
            raise ConfigError(
                f"controller {self.name!r} is model-based: call "
                "bind_nominal_model(tdefx_pin.build_nominal_model(robot)) before running it, "
                "or run it through tdefx_pin.simulate(), which does"
            )
        if nominal.nv != n_dof:
            raise ConfigError(
                f"controller {self.name!r}: nominal model has {nominal.nv} joints, "
                f"the robot {n_dof}"
            )

    def _equivalent_torque(
        self, q: NDArray[np.float64], dq: NDArray[np.float64], accel: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``M₀(q) accel + C₀(q, q̇) q̇ + g₀(q)`` (by RNEA of the nominal model)."""
        return self.nominal.inverse_dynamics(q, dq, accel)
