"""The true plant: Pinocchio rigid-body dynamics plus the scenario's f̃ and d̃ (theory §1).

Only the plant (and the engine's plant and truth kernels beside it) touches the true model.
Forward dynamics by ABA (by CRBA and a Cholesky solve for mimic joints, :mod:`.mimic`),
integration by RK4 on the configuration manifold (``pin.integrate``),
zero-order hold of the torque over one control period (:mod:`tdefx_pin.engine.rk4`). Inverse
dynamics by RNEA gives the ground truth of the lumped TDE term Ψ (:mod:`tdefx_pin.engine.truth`,
theory §4). The :class:`Plant` holds the model, its ``Data``, the state and the payload's model.

The plant integrates its own copy of the model it is given, taken when it is built (as a run
starts): nothing done to the caller's model afterwards (a controller or a callback that holds
the :class:`~tdefx_pin.robot.Robot` and edits ``robot.model`` during a run) reaches the truth.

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
from functools import cached_property
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .mimic import forward_dynamics
from .model_digest import model_key
from .scenarios import Scenario

__all__ = ["Plant", "model_key", "payload_frame", "with_payload"]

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
        model: The true Pinocchio model (gravity and armature set). The plant integrates its
            own copy of it, taken here (:attr:`model`), and owns one ``Data`` for that copy;
            use one plant per thread.
        scenario: Uncertainty and disturbance model.
        substeps: RK4 steps per control period (>= 1).
    """

    def __init__(self, model: pin.Model, scenario: Scenario, substeps: int = 1) -> None:
        #: The plant's own copy of the true model: later edits of the caller's do not reach it.
        self.model = model = pin.Model(model)
        self.data = model.createData()
        self.scenario = scenario
        self.substeps = int(substeps)
        #: Forward dynamics and M⁻¹ with Pinocchio's signatures: ``pin.aba`` and
        #: ``pin.computeMinverse``, or their forms for mimic joints (:mod:`tdefx_pin.mimic`).
        self.aba, self.minverse = forward_dynamics(model)
        self._q_neutral = pin.neutral(model)
        self._angles_are_q = model.nq == model.nv
        self.q = self._q_neutral.copy()
        self.v = np.zeros(model.nv)
        self._friction: NDArray[np.float64] | None = None  # the friction block between steps
        self._elastic: NDArray[np.float64] | None = None  # the motors' state between steps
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

    @cached_property
    def model_key(self) -> str:
        """:func:`model_key` of the plant's model (its copy never changes)."""
        return model_key(self.model)

    @property
    def payload(self) -> tuple[float, pin.Model, pin.Data] | None:
        """(switch time [s], loaded model, its Data) of the scenario's payload, or None."""
        return self._payload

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

    def reset(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        friction: NDArray[np.float64] | None = None,
        elastic: NDArray[np.float64] | None = None,
    ) -> None:
        """Set the state (configuration ``q`` (nq), velocity ``v`` (nv)).

        Args:
            q: Configuration (nq).
            v: Velocity (nv) [rad/s or m/s].
            friction: The joint friction block to continue from (what :meth:`step` leaves);
                None starts it afresh, as a run starts.
            elastic: The elastic joints' block (motor state θ, θ̇) to continue from; None:
                the springs relaxed at (q, v) (``tdefx_pin.engine.drive.elastic``).
        """
        self.q = np.array(q, dtype=float)
        self.v = np.array(v, dtype=float)
        self._friction = None if friction is None else np.array(friction, dtype=float)
        self._elastic = None if elastic is None else np.array(elastic, dtype=float)

    def elastic_state(self) -> NDArray[np.float64]:
        """A copy of the elastic-joint block :meth:`step` continues from (empty: rigid joints).

        Fresh (after :meth:`reset` without one): motors at θ = q, θ̇ = q̇, springs relaxed.
        """
        if self._elastic is None:
            from .engine.runner import elastic_block

            return elastic_block(self.scenario, self.model, self.q, self.v)
        return self._elastic.copy()

    def friction_state(self) -> NDArray[np.float64]:
        """A copy of the joint friction block :meth:`step` continues from (empty: no friction).

        The block of ``tdefx_pin.engine.friction``: the stuck joints' holding torque and the
        counters of stops, breakaways and stuck joint-steps since the last :meth:`reset`.
        """
        if self._friction is None:
            from .engine.period import friction_block

            return friction_block(self)
        return self._friction.copy()

    def step(self, u: NDArray[np.float64], t: float, h: float) -> NDArray[np.float64]:
        """Advance the state by one control period ``h`` [s] holding the applied torque ``u``.

        Integrated by the engine's kernels (:mod:`tdefx_pin.engine.period`), exactly as a run
        integrates a control period: RK4 with ``substeps`` steps, ABA(q, v, u − f̃ − d̃ − τ_f)
        of the model in force at ``t`` (a payload switches only at control instants), the
        joint friction τ_f with stick–slip (:meth:`friction_terms`).

        Args:
            u: Applied torque (nv) [N·m], held over the period.
            t: Time at the start of the period [s].
            h: Control period [s].

        Returns:
            The true acceleration at the start of the period (time ``t``, torque ``u``)
            [rad/s²].
        """
        from .engine.period import plant_period

        return plant_period(self, np.asarray(u, dtype=float), t, h)
