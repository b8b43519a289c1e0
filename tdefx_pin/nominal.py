"""Nominal models for model-based controllers: built from the URDF, never the plant's objects.

A model-based controller (computed torque, the reconstructed AFxSMC/AFtFoSMC) needs M₀, C₀q̇ and
g₀. It gets them from a *separate* Pinocchio model, built again from the robot's URDF file with
the robot's gravity and rotor armature (which URDF cannot carry), and optionally perturbed by
:func:`scaled_inertia`. The plant keeps its own model and data; nothing here aliases them.
"""

from __future__ import annotations

import logging

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ._mass import mass_matrix
from .exceptions import ConfigError, RobotLoadError
from .robot import Robot

__all__ = ["NominalDynamics", "build_nominal_model", "scaled_inertia"]

log = logging.getLogger(__name__)


def build_nominal_model(robot: Robot) -> pin.Model:
    """A fresh Pinocchio model of ``robot`` from its URDF, with its gravity and armature.

    If the URDF does not rebuild the robot's joint structure (e.g. an example-robot-data
    loader that edits its model after parsing), a deep copy of the robot's model is used
    instead; either way the result shares no object with the plant.

    Raises:
        RobotLoadError: The URDF cannot be read any more.
    """
    try:
        model = pin.buildModelFromUrdf(str(robot.urdf_path))
    except (ValueError, RuntimeError) as exc:
        raise RobotLoadError(
            f"cannot build the nominal model from {robot.urdf_path}: {exc}"
        ) from None
    if list(model.names) != list(robot.model.names) or model.nv != robot.nv:
        log.info("URDF joints differ from the robot model's; nominal model is a copy of it")
        model = pin.Model(robot.model)
    model.gravity = pin.Motion(robot.model.gravity)
    model.armature = np.array(robot.model.armature, dtype=float)
    return model


def scaled_inertia(model: pin.Model, factor: float) -> pin.Model:
    """A copy of ``model`` with every body mass, rotational inertia and armature times ``factor``.

    Centres of mass stay where they are, so ``factor`` scales M(q) and g(q) (and C(q, q̇))
    by exactly ``factor``: a model error of ``factor − 1`` on every inertial parameter.

    Raises:
        ConfigError: ``factor`` is not a positive finite number.
    """
    if not (np.isfinite(factor) and factor > 0):
        raise ConfigError(f"inertia scale factor must be > 0, got {factor!r}")
    out = pin.Model(model)
    for i in range(1, out.njoints):
        inertia = out.inertias[i]
        out.inertias[i] = pin.Inertia(
            factor * inertia.mass, inertia.lever.copy(), factor * inertia.inertia
        )
    out.armature = factor * np.array(model.armature, dtype=float)
    return out


class NominalDynamics:
    """The rigid-body terms of a nominal model, as a model-based control law uses them.

    Args:
        model: The nominal model (owned by the controller; one ``Data`` is created for it).
    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self.data = model.createData()

    @property
    def nv(self) -> int:
        """Velocity dimension."""
        return int(self.model.nv)

    def mass_matrix(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """M₀(q) (symmetric, armature included)."""
        return mass_matrix(self.model, self.data, q)

    def nonlinear_effects(
        self, q: NDArray[np.float64], v: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """C₀(q, q̇) q̇ + g₀(q)."""
        return pin.nonLinearEffects(self.model, self.data, q, v).copy()

    def inverse_dynamics(
        self, q: NDArray[np.float64], v: NDArray[np.float64], a: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """M₀(q) a + C₀(q, q̇) q̇ + g₀(q), by RNEA."""
        return pin.rnea(self.model, self.data, q, v, a).copy()
