"""The true plant: Pinocchio rigid-body dynamics plus the scenario's f̃ and d̃ (SPEC §1).

Only the plant (and the truth/metrics code beside it) touches the true model. Forward dynamics
by ABA, integration by RK4 on the configuration manifold (``pin.integrate``), zero-order hold of
the torque over one control period. Inverse dynamics by RNEA gives the ground truth of the
lumped TDE term Ψ (SPEC §4).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .arm_defaults import tde_condition
from .scenarios import Scenario

__all__ = ["Plant"]


class Plant:
    """Simulated robot arm.

    Args:
        model: The true Pinocchio model (gravity and armature set). The plant owns one
            ``Data`` for it; use one plant per thread.
        scenario: Uncertainty and disturbance model.
        substeps: RK4 steps per control period (>= 1).
    """

    def __init__(self, model: pin.Model, scenario: Scenario, substeps: int = 1) -> None:
        self.model = model
        self.data = model.createData()
        self.scenario = scenario
        self.substeps = int(substeps)
        self._q_neutral = pin.neutral(model)
        self._angles_are_q = model.nq == model.nv
        self.q = self._q_neutral.copy()
        self.v = np.zeros(model.nv)

    def reset(self, q: NDArray[np.float64], v: NDArray[np.float64]) -> None:
        """Set the state (configuration ``q`` (nq), velocity ``v`` (nv))."""
        self.q = np.array(q, dtype=float)
        self.v = np.array(v, dtype=float)

    def joint_coordinates(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Tangent coordinates of ``q`` from neutral (joint angles / positions, nv)."""
        return q if self._angles_are_q else pin.difference(self.model, self._q_neutral, q)

    def uncertainty(
        self, q: NDArray[np.float64], v: NDArray[np.float64], t: float
    ) -> NDArray[np.float64]:
        """f̃ + d̃ [N·m] at state (q, v) and time t."""
        return self.scenario.uncertainty(self.joint_coordinates(q), v, t)

    def acceleration(
        self, q: NDArray[np.float64], v: NDArray[np.float64], u: NDArray[np.float64], t: float
    ) -> NDArray[np.float64]:
        """True q̈ under applied torque ``u``: ABA(q, v, u − f̃ − d̃)."""
        return pin.aba(self.model, self.data, q, v, u - self.uncertainty(q, v, t))

    def step(self, u: NDArray[np.float64], t: float, h: float) -> NDArray[np.float64]:
        """Advance the state by one control period ``h`` holding torque ``u``.

        Returns:
            The true acceleration at the start of the period (time ``t``, torque ``u``).
        """
        model, dt = self.model, h / self.substeps
        q, v = self.q, self.v
        a_start = None
        for i in range(self.substeps):
            ts = t + i * dt
            a1 = self.acceleration(q, v, u, ts)
            if a_start is None:
                a_start = a1
            v2 = v + 0.5 * dt * a1
            q2 = pin.integrate(model, q, 0.5 * dt * v)
            a2 = self.acceleration(q2, v2, u, ts + 0.5 * dt)
            v3 = v + 0.5 * dt * a2
            q3 = pin.integrate(model, q, 0.5 * dt * v2)
            a3 = self.acceleration(q3, v3, u, ts + 0.5 * dt)
            v4 = v + dt * a3
            q4 = pin.integrate(model, q, dt * v3)
            a4 = self.acceleration(q4, v4, u, ts + dt)
            q = pin.integrate(model, q, (dt / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4))
            v = v + (dt / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        self.q, self.v = q, v
        assert a_start is not None
        return a_start

    def lumped_truth(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        a: NDArray[np.float64],
        u: NDArray[np.float64],
        t: float,
        alpha: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], float]:
        """Ground truth of Ψ by RNEA, and the ABA/RNEA consistency residual.

        ``Ψ = −ᾱ⁻¹ [RNEA(q, v, a) + f̃ + d̃ − ᾱ a]`` with the true acceleration ``a`` under ``u``
        (SPEC §4). The residual is ``max |RNEA(q, v, a) + f̃ + d̃ − u|`` [N·m].
        """
        tau = pin.rnea(self.model, self.data, q, v, a) + self.uncertainty(q, v, t)
        psi = -(tau - alpha * a) / alpha
        return psi, float(np.max(np.abs(tau - u)))

    def tde_condition(self, q: NDArray[np.float64], alpha: NDArray[np.float64]) -> float:
        """TDE stability condition ρ(I − M(q)⁻¹ ᾱ) < 1 (see :func:`arm_defaults.tde_condition`)."""
        return tde_condition(self.model, self.data, q, alpha)
