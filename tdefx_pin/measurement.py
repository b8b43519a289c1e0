"""What a controller is allowed to see: measurements, the reference, its own past torque.

The :class:`Sensor` turns the plant's state into a :class:`Measurement`. It uses the robot's
configuration-space *geometry* (``pin.difference`` for the tangent-space tracking error, as
an encoder driver would wrap angles) but never its dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .exceptions import ConfigError

__all__ = ["ACCELERATION_SOURCES", "Measurement", "ReferenceSample", "Sensor"]

AccelerationSource = Literal["fd", "exact"]
ACCELERATION_SOURCES: tuple[str, ...] = ("fd", "exact")


@dataclass(frozen=True)
class ReferenceSample:
    """Desired motion at one instant: ``q`` (nq), ``dq`` and ``ddq`` (nv)."""

    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    ddq: NDArray[np.float64]


@dataclass(frozen=True)
class Measurement:
    """Everything a model-free controller gets at control instant ``t``.

    Attributes:
        t: Time [s].
        q: Measured configuration (nq).
        dq: Measured velocity (nv) [rad/s].
        ddq: Measured acceleration over the last control period (nv) [rad/s²]: by default the
            backward difference ``(dq(t) − dq(t−h)) / h``, i.e. the mean acceleration under the
            torque ``u_prev``; zero at the first step. This is the ``q̈(t−z)`` of TDE (2.14).
        error: Tracking error ``ε = q ⊖ q_d`` in the tangent space (nv) [rad].
        derror: ``ε̇ = dq − dq_d`` (nv) [rad/s].
        u_prev: The torque this controller commanded at the previous step (zero at the first).
    """

    t: float
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    ddq: NDArray[np.float64]
    error: NDArray[np.float64]
    derror: NDArray[np.float64]
    u_prev: NDArray[np.float64]


class Sensor:
    """Measures the plant once per control period.

    Args:
        model: Used only for ``pin.difference`` (configuration-space geometry).
        dt: Control period h [s].
        acceleration: ``"fd"`` (default, backward difference of measured q̇) or ``"exact"``
            (the plant's true acceleration at ``t − h`` under ``u_prev``).
    """

    def __init__(self, model: pin.Model, dt: float, acceleration: AccelerationSource = "fd"):
        if acceleration not in ACCELERATION_SOURCES:
            raise ConfigError(
                f"unknown acceleration source {acceleration!r}. "
                f"Valid choices: {', '.join(ACCELERATION_SOURCES)}"
            )
        self._model = model
        self.dt = dt
        self.acceleration = acceleration
        self.reset()

    def reset(self) -> None:
        """Forget the previous sample (the next measurement has zero acceleration)."""
        self._dq_prev: NDArray[np.float64] | None = None
        self._u_prev = np.zeros(self._model.nv)

    def measure(
        self,
        t: float,
        q: NDArray[np.float64],
        dq: NDArray[np.float64],
        ref: ReferenceSample,
        ddq_prev_true: NDArray[np.float64] | None,
    ) -> Measurement:
        """Build the measurement at ``t`` from the plant state and the reference."""
        if self._dq_prev is None or ddq_prev_true is None:
            ddq = np.zeros_like(dq)
        elif self.acceleration == "fd":
            ddq = (dq - self._dq_prev) / self.dt
        else:
            ddq = ddq_prev_true.copy()
        self._dq_prev = dq.copy()
        return Measurement(
            t=t,
            q=q.copy(),
            dq=dq.copy(),
            ddq=ddq,
            error=pin.difference(self._model, ref.q, q),
            derror=dq - ref.dq,
            u_prev=self._u_prev.copy(),
        )

    def record_command(self, u: NDArray[np.float64]) -> None:
        """Remember the torque just commanded (the controller's own past output)."""
        self._u_prev = u.copy()
