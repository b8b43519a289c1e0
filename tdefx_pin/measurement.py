"""What a controller is allowed to see: measurements, the reference, its own past torque.

The :class:`Sensor` turns the plant's state into a :class:`Measurement`. It uses the robot's
configuration-space *geometry* (``pin.difference`` for the tangent-space tracking error, as
an encoder driver would wrap angles) but never its dynamics. Optionally it adds Gaussian noise
to q and q̇ (seeded NumPy Generator) and low-passes q̈; both act on every controller alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .exceptions import ConfigError
from .scenarios import Noise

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


class Sensor:
    """Measures the plant once per control period.

    Args:
        model: Used only for ``pin.difference`` (configuration-space geometry).
        dt: Control period h [s].
        acceleration: ``"fd"`` (default, backward difference of measured q̇) or ``"exact"``
            (the plant's true acceleration at ``t − h`` under ``u_prev``).
        noise: Standard deviations of Gaussian noise on q (added in the tangent space with
            ``pin.integrate``) and q̇; ``None`` for exact measurements.
        seed: Seed of the noise generator (``numpy.random.default_rng``); :meth:`reset`
            restarts it, so a run is reproducible.
        accel_filter_hz: Cut-off f_c of a first-order low-pass on q̈ [Hz], 0 = off. Discrete
            form ``y_k = y_{k−1} + β (x_k − y_{k−1})``, ``β = 1 − exp(−2π f_c h)``, started at
            the first difference sample (no start-up lag from zero).
    """

    def __init__(
        self,
        model: pin.Model,
        dt: float,
        acceleration: AccelerationSource = "fd",
        *,
        noise: Noise | None = None,
        seed: int = 0,
        accel_filter_hz: float = 0.0,
    ):
        if acceleration not in ACCELERATION_SOURCES:
            raise ConfigError(
                f"unknown acceleration source {acceleration!r}. "
                f"Valid choices: {', '.join(ACCELERATION_SOURCES)}"
            )
        if not (math.isfinite(accel_filter_hz) and accel_filter_hz >= 0):
            raise ConfigError(f"accel_filter_hz must be >= 0 [Hz], got {accel_filter_hz!r}")
        self._model = model
        self.dt = dt
        self.acceleration = acceleration
        self.noise = noise
        self.seed = seed
        self._beta = 1.0 - math.exp(-2.0 * math.pi * accel_filter_hz * dt)
        self._filtered = accel_filter_hz > 0
        self.reset()

    def reset(self) -> None:
        """Forget the previous sample (the next measurement has zero acceleration)."""
        self._dq_prev: NDArray[np.float64] | None = None
        self._ddq_lp: NDArray[np.float64] | None = None
        self._u_prev = np.zeros(self._model.nv)
        self._rng = np.random.default_rng(self.seed)

    def measure(
        self,
        t: float,
        q: NDArray[np.float64],
        dq: NDArray[np.float64],
        ref: ReferenceSample,
        ddq_prev_true: NDArray[np.float64] | None,
    ) -> Measurement:
        """Build the measurement at ``t`` from the plant's true state and the reference."""
        if self.noise is not None:
            nv = self._model.nv
            q = pin.integrate(self._model, q, self.noise.q * self._rng.standard_normal(nv))
            dq = dq + self.noise.dq * self._rng.standard_normal(nv)
        if self._dq_prev is None or ddq_prev_true is None:
            ddq = np.zeros_like(dq)
        else:
            if self.acceleration == "fd":
                ddq = (dq - self._dq_prev) / self.dt
            else:
                ddq = ddq_prev_true.copy()
            if self._filtered:
                if self._ddq_lp is None:
                    self._ddq_lp = ddq
                else:
                    self._ddq_lp = self._ddq_lp + self._beta * (ddq - self._ddq_lp)
                ddq = self._ddq_lp.copy()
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
        """Remember the torque the drives report for this step (the controller's next u_prev)."""
        self._u_prev = u.copy()
