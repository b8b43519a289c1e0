"""What a controller is allowed to see: measurements, the reference, its own past torque.

The engine's sensor (:mod:`tdefx_pin.engine.sensing`) turns the plant's state into the
measurement a law sees; a controller's Python ``compute()`` gets it as a :class:`Measurement`.
It uses the robot's configuration-space *geometry* (the tangent-space tracking error, wrapped on
continuous joints, as an encoder driver would) but never its dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

__all__ = ["ACCELERATION_SOURCES", "Measurement", "ReferenceSample"]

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

    Built by the engine from its sensor (:mod:`tdefx_pin.engine.sensing`, whose docstring and
    theory §2 define every option); the defaults are described here.

    Attributes:
        t: Time [s].
        q: Measured configuration (nq), noisy under the ``noise`` scenario; with
            ``sensor_delay`` d the reading of step k − d; with ``encoder_counts`` its angles
            are on the encoder's grid.
        dq: Measured velocity (nv) [rad/s], noisy under the ``noise`` scenario (delayed like
            ``q``; on quantised joints the backward difference of the quantised angle).
        ddq: Measured acceleration over the last control period (nv) [rad/s²]: by default the
            backward difference ``(dq(t) − dq(t−h)) / h`` of the measured q̇, i.e. the mean
            acceleration under the torque ``u_prev``; zero at the first step; low-passed if
            ``accel_filter_hz`` > 0. This is the ``q̈(t−z)`` of TDE (2.14): with ``tde_delay``
            z > 1 the one measured z − 1 steps earlier.
        error: Tracking error ``ε = q ⊖ q_d`` of the measured q, in the tangent space (nv) [rad],
            against the reference of ``t``.
        derror: ``ε̇ = dq − dq_d`` of the measured q̇ (nv) [rad/s].
        u_prev: The torque the drives report for the previous step (zero at the first): the
            controller's command, or under ``saturation`` the clipped torque actually applied;
            with ``tde_delay`` z the one reported z steps ago (the ``u(t−z)`` of TDE).
    """

    t: float
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    ddq: NDArray[np.float64]
    error: NDArray[np.float64]
    derror: NDArray[np.float64]
    u_prev: NDArray[np.float64]
