"""The drives between controller and plant: torque saturation and actuator faults.

Three torques per control step, all [N·m]:

- ``u_cmd``: what the controller commands;
- ``u_reported = clip(u_cmd, ±limit)``: what the drives deliver to the motors and report back
  (the controller's ``u_prev`` at the next step); ``u_cmd`` itself without ``saturation``;
- ``u_applied = B(t) u_reported``: what acts on the plant, with ``B(t)`` the diagonal of actuator
  effectiveness (1, or ``1 − λ`` on the faulty joint once the fault is active). The drives do not
  know of the fault, so they report ``u_reported``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .exceptions import ConfigError
from .scenarios import Scenario

__all__ = ["Actuation", "Actuators", "resolve_torque_limit"]

#: Tolerance on event times [s] (the fault starts at the first t_k >= fault_time - _TIME_TOL).
_TIME_TOL = 1e-9


@dataclass(frozen=True)
class Actuation:
    """One control step's torques (nv each) [N·m]: see the module docstring."""

    commanded: NDArray[np.float64]
    reported: NDArray[np.float64]
    applied: NDArray[np.float64]


def resolve_torque_limit(
    limit: NDArray[np.float64], model: pin.Model, joint_names: list[str]
) -> NDArray[np.float64]:
    """Replace zeros in ``limit`` by the URDF effort limits ``model.effortLimit``.

    Raises:
        ConfigError: If a joint needs its URDF limit but the URDF gives none (0, infinite, or
            Pinocchio's float-max default).
    """
    urdf = np.asarray(model.effortLimit, dtype=float)
    out = np.where(limit > 0, limit, urdf)
    for j in np.flatnonzero(~((out > 0) & (out < 1e300))):  # no limit: 0, inf or float max
        raise ConfigError(
            f"joint {joint_names[j]!r} has no usable URDF effort limit (effort = {urdf[j]:g}); "
            "give a limit with --set torque_limit=VALUE (one value or one per joint) [N m]"
        )
    return out


class Actuators:
    """Saturation and loss of effectiveness of the robot's actuators.

    Args:
        scenario: Supplies ``torque_limit`` (saturation) and ``fault``; without either, the
            actuators are ideal (applied = reported = commanded).
        model: The plant model, for the URDF effort limits.
        joint_names: For messages.
    """

    def __init__(self, scenario: Scenario, model: pin.Model, joint_names: list[str]) -> None:
        n = model.nv
        self.limit: NDArray[np.float64] | None = None
        if scenario.torque_limit is not None:
            self.limit = resolve_torque_limit(scenario.torque_limit, model, joint_names)
        self.fault = scenario.fault
        self._healthy = np.ones(n)
        self._faulty = np.ones(n)
        if self.fault is not None:
            self._faulty[self.fault.joint] = 1.0 - self.fault.loss
        self.saturated_steps = np.zeros(n, dtype=int)
        self.peak_commanded = np.zeros(n)

    def effectiveness(self, t: float) -> NDArray[np.float64]:
        """Diagonal of ``B(t)``: the fraction of the reported torque that acts at ``t``."""
        if self.fault is not None and t >= self.fault.time - _TIME_TOL:
            return self._faulty
        return self._healthy

    def apply(self, u_cmd: NDArray[np.float64], t: float) -> Actuation:
        """Turn the command at control instant ``t`` into reported and applied torques."""
        np.maximum(self.peak_commanded, np.abs(u_cmd), out=self.peak_commanded)
        reported = u_cmd
        if self.limit is not None:
            reported = np.clip(u_cmd, -self.limit, self.limit)
            self.saturated_steps += reported != u_cmd
        return Actuation(u_cmd, reported, reported * self.effectiveness(t))

    def diagnostics(self) -> dict[str, Any]:
        """Per joint: control steps in which the limit clipped the command, peak |u_cmd|."""
        return {
            "saturated_steps": [int(v) for v in self.saturated_steps],
            "max_abs_torque_commanded": [float(v) for v in self.peak_commanded],
            "torque_limit": None if self.limit is None else [float(v) for v in self.limit],
        }
