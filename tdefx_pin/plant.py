"""The true plant: Pinocchio rigid-body dynamics plus the scenario's f̃ and d̃ (theory §1).

Only the plant (and the truth/metrics code beside it) touches the true model. Forward dynamics
by ABA, integration by RK4 on the configuration manifold (``pin.integrate``), zero-order hold of
the torque over one control period. Inverse dynamics by RNEA gives the ground truth of the
lumped TDE term Ψ (theory §4).

Joint friction (theory §1, :mod:`tdefx_pin.engine.friction`): the URDF's ``<dynamics damping
friction>`` (unless the scenario's ``urdf_dynamics`` is false) plus the ``friction`` scenario's
Coulomb, Stribeck and viscous terms, with stick–slip; :meth:`Plant.friction_terms` gives the
per-joint coefficients the engine packs.

With a ``payload`` scenario the plant holds a second model, the arm with the point mass
appended to its last link (:func:`with_payload`), and switches to it at a control instant:
dynamics, RNEA truth and the TDE condition always use the model in force
(:meth:`Plant.dynamics_at`).
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .arm_defaults import tde_condition
from .scenarios import Scenario

__all__ = ["Plant", "payload_frame", "with_payload"]

log = logging.getLogger(__name__)

#: Tolerance on switch times [s]: t_k = k h is a float product, so an event at T starts at the
#: first control instant t_k >= T - _TIME_TOL.
_TIME_TOL = 1e-9


def payload_frame(model: pin.Model) -> int:
    """Index of the frame a payload is attached to: the tool frame of the arm.

    The carrying joint is the deepest joint on the way to every end of the kinematic tree
    (the last joint of a serial arm; the wrist of an arm whose gripper fingers are joints),
    or the last joint if the tree has several independent chains. The frame is the last one
    fixed to that joint (``tip`` of the paper's arm, ``tool0`` of a UR arm, ``panda_hand_tcp``
    of the Panda); without one, the joint's own frame.
    """
    parents = list(model.parents)
    leaves = set(range(1, model.njoints)) - set(parents)

    def chain(j: int) -> list[int]:
        out = []
        while j > 0:
            out.append(j)
            j = parents[j]
        return out

    common = set.intersection(*(set(chain(j)) for j in leaves)) if leaves else set()
    joint = max(common, key=lambda j: len(chain(j))) if common else model.njoints - 1
    return [i for i, f in enumerate(model.frames) if f.parentJoint == joint][-1]


def with_payload(model: pin.Model, mass: float) -> pin.Model:
    """Return a copy of ``model`` with a point mass ``mass`` [kg] at :func:`payload_frame`."""
    out = pin.Model(model)
    frame = model.frames[payload_frame(model)]
    point_mass = pin.Inertia(float(mass), np.zeros(3), np.zeros((3, 3)))
    out.appendBodyToJoint(frame.parentJoint, point_mass, frame.placement)
    return out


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
        self._payload: tuple[float, pin.Model, pin.Data] | None = None
        payload = scenario.payload
        if payload is not None and payload.mass > 0:
            loaded = with_payload(model, payload.mass)
            self._payload = (payload.time, loaded, loaded.createData())
            log.info(
                "payload %.4g kg attached at frame %r from t = %g s",
                payload.mass,
                model.frames[payload_frame(model)].name,
                payload.time,
            )

    def describe(self) -> dict[str, Any]:
        """What the plant resolved from the scenario, for the summary.

        The URDF damping [N·m·s/rad] and friction [N·m] per joint that act in the plant (zeros
        with ``urdf_dynamics`` false), and the payload's frame if there is a payload.
        """
        damping, friction = self.urdf_dynamics()
        out: dict[str, Any] = {"urdf_damping": damping.tolist(), "urdf_friction": friction.tolist()}
        if self._payload is not None:
            out["payload_frame"] = str(self.model.frames[payload_frame(self.model)].name)
        return out

    def urdf_dynamics(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """URDF ``<dynamics>`` damping [N·m·s/rad] and friction [N·m] per joint in force."""
        if not self.scenario.urdf_dynamics:
            return np.zeros(self.model.nv), np.zeros(self.model.nv)
        return np.array(self.model.damping, dtype=float), np.array(self.model.friction, dtype=float)

    def friction_terms(self) -> dict[str, NDArray[np.float64]]:
        """Per-joint friction coefficients, the arguments of ``engine.friction.pack_friction``.

        ``damping`` = URDF damping [N·m·s/rad], ``coulomb`` = URDF friction + the scenario's F_c
        [N·m], ``stribeck`` F_s [N·m], ``stribeck_velocity`` v_s [rad/s], ``viscous`` = the
        scenario's b [N·m·s/rad] (zeros for what is absent).
        """
        n = self.model.nv
        damping, coulomb = self.urdf_dynamics()
        extra = self.scenario.friction
        out = {"damping": damping, "coulomb": coulomb, "stribeck": np.zeros(n),
               "stribeck_velocity": np.ones(n), "viscous": np.zeros(n)}  # fmt: skip
        if extra is not None:
            out["coulomb"] = coulomb + extra.coulomb
            out["stribeck"] = extra.stribeck.copy()
            out["stribeck_velocity"] = extra.stribeck_velocity.copy()
            out["viscous"] = extra.viscous.copy()
        return out

    @property
    def has_friction(self) -> bool:
        """Whether any joint friction acts (URDF terms in force or the ``friction`` scenario)."""
        return any(bool(np.any(v > 0)) for k, v in self.friction_terms().items()
                   if k != "stribeck_velocity")  # fmt: skip

    def dynamics_at(self, t: float) -> tuple[pin.Model, pin.Data]:
        """The model in force over the control period starting at ``t``, and its ``Data``."""
        if self._payload is not None and t >= self._payload[0] - _TIME_TOL:
            return self._payload[1], self._payload[2]
        return self.model, self.data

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
        """True q̈ under applied torque ``u``: ABA(q, v, u − f̃ − d̃), model in force at ``t``."""
        model, data = self.dynamics_at(t)
        return pin.aba(model, data, q, v, u - self.uncertainty(q, v, t))

    def step(self, u: NDArray[np.float64], t: float, h: float) -> NDArray[np.float64]:
        """Advance the state by one control period ``h`` holding torque ``u``.

        The model in force at ``t`` holds over the whole period (a payload switches only at
        control instants).

        Returns:
            The true acceleration at the start of the period (time ``t``, torque ``u``).
        """
        model, data = self.dynamics_at(t)
        dt = h / self.substeps
        q, v = self.q, self.v
        a_start = None

        def accel(q: NDArray[np.float64], v: NDArray[np.float64], ts: float) -> NDArray[np.float64]:
            return pin.aba(model, data, q, v, u - self.uncertainty(q, v, ts))

        for i in range(self.substeps):
            ts = t + i * dt
            a1 = accel(q, v, ts)
            if a_start is None:
                a_start = a1
            v2 = v + 0.5 * dt * a1
            q2 = pin.integrate(model, q, 0.5 * dt * v)
            a2 = accel(q2, v2, ts + 0.5 * dt)
            v3 = v + 0.5 * dt * a2
            q3 = pin.integrate(model, q, 0.5 * dt * v2)
            a3 = accel(q3, v3, ts + 0.5 * dt)
            v4 = v + dt * a3
            q4 = pin.integrate(model, q, dt * v3)
            a4 = accel(q4, v4, ts + dt)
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
        u_known: NDArray[np.float64] | None = None,
    ) -> tuple[NDArray[np.float64], float]:
        """Ground truth of Ψ by RNEA (model in force at ``t``), and the consistency residual.

        ``Ψ = −ᾱ⁻¹ [RNEA(q, v, a) + f̃ + d̃ + (u_known − u) − ᾱ a]`` with the true acceleration
        ``a`` under the applied torque ``u`` (theory §4), i.e. ``Ψ = a − ᾱ⁻¹ u_known``:
        ``u_known`` is the torque the controller is told it applied (its next ``u_prev``;
        default ``u``). An actuator fault's lost torque ``u_known − u`` is then part of the
        lumped unknown term, as it is for the controller. The residual is
        ``max |RNEA(q, v, a) + f̃ + d̃ − u|`` [N·m].
        """
        model, data = self.dynamics_at(t)
        tau = pin.rnea(model, data, q, v, a) + self.uncertainty(q, v, t)
        lumped = tau if u_known is None else tau + (u_known - u)
        psi = -(lumped - alpha * a) / alpha
        return psi, float(np.max(np.abs(tau - u)))

    def tde_operator(
        self, q: NDArray[np.float64], alpha: NDArray[np.float64], t: float = 0.0
    ) -> NDArray[np.float64]:
        """B = ᾱ^½ M(q)⁻¹ ᾱ^½ (upper triangle; the lower one is not set), M in force at ``t``.

        ρ(I − B) is :meth:`tde_condition`; :class:`tdefx_pin.metrics.ConditionMax` takes B.
        """
        model, data = self.dynamics_at(t)
        root = np.sqrt(alpha)
        return np.outer(root, root) * pin.computeMinverse(model, data, q)

    def tde_condition(
        self, q: NDArray[np.float64], alpha: NDArray[np.float64], t: float = 0.0
    ) -> float:
        """TDE stability condition ρ(I − M(q)⁻¹ ᾱ) < 1 (see :func:`arm_defaults.tde_condition`).

        ``M`` is the model in force at ``t``; pass ``ᾱ`` times the actuators' effectiveness
        under a fault (the loop gain of TDE is ``M⁻¹ B ᾱ`` with ``B`` the effectiveness).
        """
        return tde_condition(*self.dynamics_at(t), q, alpha)
