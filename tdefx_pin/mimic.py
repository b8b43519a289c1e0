"""Mimic joints (URDF ``<mimic joint= multiplier= offset=>``): checks, joints, dynamics.

A mimic joint follows another joint, its *leader*: ``q_mimic = multiplier · q_leader + offset``
[rad or m]. Pinocchio (built with ``mimic=True``) models it as a ``JointModelMimic`` with
nq = nv = 0: the model's configuration and velocity hold only the independent joints, and
the mimic joint's link moves with its leader (forward kinematics places it). The arm is then
simulated in its independent coordinates: with the constant Jacobian G of
``q_full = G q + offset``, the mass matrix is ``Gᵀ M_full G``, the bias ``Gᵀ h_full``, and a
torque on an independent joint is the actuator's torque plus what the transmission carries
to its mimic joints.

Pinocchio 4.1 computes RNEA, CRBA, the nonlinear effects, forward kinematics and
``integrate`` of such a model, but not ABA, ``computeMinverse`` or the energies. The plant
therefore chooses its forward dynamics once per model (:func:`forward_dynamics`): a plain tree
keeps ``pin.aba`` and ``pin.computeMinverse``; a model with mimic joints takes
:func:`mimic_aba` (CRBA + nonlinear effects + a Cholesky solve: the joint-space form of what
ABA computes for a tree) and :func:`mimic_minverse` (the inverse of CRBA).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .exceptions import RobotLoadError
from .wording import lock_hint

__all__ = [
    "MimicJoint",
    "check_mimic_joints",
    "controlled_joints",
    "fixed_mimic_joints",
    "forward_dynamics",
    "has_mimic",
    "is_mimic",
    "mimic_aba",
    "mimic_minverse",
    "potential_energy",
    "read_mimic_joints",
    "without_mimic",
]

#: Joint types a mimic joint and its leader may have (Pinocchio mimics a 1-coordinate joint
#: by a 1-coordinate joint: a continuous joint's (cos, sin) cannot follow an angle).
_MIMIC_TYPES = ("revolute", "prismatic")


@dataclass(frozen=True)
class MimicJoint:
    """One ``<mimic>`` element of a URDF.

    Attributes:
        name: The mimic joint.
        kind: Its URDF type (``revolute``, ...).
        leader: The joint it follows (``""`` when the element names none).
        leader_kind: The leader's URDF type, ``""`` when the file has no joint of that name.
        multiplier: q_mimic = multiplier · q_leader + offset [1].
        offset: [rad or m].
    """

    name: str
    kind: str
    leader: str
    leader_kind: str
    multiplier: float
    offset: float


def fixed_mimic_joints(root: Any) -> list[str]:
    """The ``type="fixed"`` joints of a URDF that carry a ``<mimic>`` element.

    A fixed joint cannot move, so its ``<mimic>`` is moot (Pinocchio merges the joint into its
    parent link): the loaders drop the element (:func:`without_mimic`) rather than refuse the
    arm (talos_arm's gripper has six such joints).
    """
    return [str(j.get("name")) for j in root.findall("joint")
            if j.get("type") == "fixed" and j.find("mimic") is not None]  # fmt: skip


def read_mimic_joints(root: Any) -> dict[str, MimicJoint]:
    """The mimic joints of a URDF (the lxml ``<robot>`` element, numbers already checked)."""
    kinds = {str(j.get("name")): str(j.get("type")) for j in root.findall("joint")}
    out: dict[str, MimicJoint] = {}
    for joint in root.findall("joint"):
        for element in joint.findall("mimic"):
            name, leader = str(joint.get("name")), str(element.get("joint") or "")
            out[name] = MimicJoint(name, kinds[name], leader, kinds.get(leader, ""),
                                   float(element.get("multiplier") or 1.0),
                                   float(element.get("offset") or 0.0))  # fmt: skip
    return out


#: Largest ``|multiplier|`` of a mimic joint [1]. The follower's inertia enters the leader's
#: entry of M(q) times multiplier²: above 1e6 (a factor 1e12) M is so ill-conditioned that
#: solving it loses the digits the run's checks need, and the singular-mass check would blame
#: another joint. No real gearing is near it (a 1e6 : 1 reduction).
MAX_MIMIC_MULTIPLIER = 1e6


def check_mimic_joints(mimic: Mapping[str, MimicJoint], locked: Collection[str], what: str) -> None:
    """Refuse a mimic joint (not locked) that Pinocchio cannot or should not model.

    Raises:
        RobotLoadError: In one line, for the first of: a mimic naming no joint or a joint the
            file lacks, a mimic of a mimic joint (a chain or a loop), of a joint that does not
            move, a continuous joint on either side, a zero multiplier, one of magnitude
            above :data:`MAX_MIMIC_MULTIPLIER` (or not finite), a locked leader.
    """
    for m in mimic.values():
        if m.name in locked:
            continue
        fix = f"or lock {m.name!r} with {lock_hint([m.name])}"
        if not m.leader:
            raise RobotLoadError(f"joint {m.name!r} of {what} has a <mimic> that names no joint; "
                                 f'give <mimic joint="LEADER"> {fix}')  # fmt: skip
        if not m.leader_kind:
            orphans = [o.name for o in mimic.values() if o.name not in locked and not o.leader_kind]
            raise RobotLoadError(
                f"joint {m.name!r} of {what} mimics {m.leader!r}, which is not a joint of the "
                f"file; name an existing joint, or lock the mimic joints without a leader with "
                f"{lock_hint(orphans)}"
            )
        if m.leader == m.name:
            raise RobotLoadError(f"joint {m.name!r} of {what} mimics itself; name the joint it "
                                 f"follows in <mimic joint=...> {fix}")  # fmt: skip
        if m.leader in mimic:
            raise RobotLoadError(
                f"joint {m.name!r} of {what} mimics {m.leader!r}, which is itself a mimic joint "
                f"(of {mimic[m.leader].leader!r}): a chain or loop of mimics is not supported; "
                f"make every mimic follow an independent joint {fix}"
            )
        for joint, kind in ((m.name, m.kind), (m.leader, m.leader_kind)):
            if kind not in _MIMIC_TYPES:
                raise RobotLoadError(
                    f"joint {m.name!r} of {what} mimics {m.leader!r}, and {joint!r} is a {kind} "
                    f"joint; mimic joints and their leaders must be revolute or prismatic {fix}"
                )
        if m.multiplier == 0:
            raise RobotLoadError(
                f'joint {m.name!r} of {what} has <mimic multiplier="0">: it would never move; '
                f'give a non-zero multiplier, make it type="fixed" {fix}'
            )
        if not math.isfinite(m.multiplier) or abs(m.multiplier) > MAX_MIMIC_MULTIPLIER:
            raise RobotLoadError(
                f'joint {m.name!r} of {what} has <mimic multiplier="{m.multiplier:g}"> of '
                f"{m.leader!r}: above {MAX_MIMIC_MULTIPLIER:g} in magnitude a multiplier weighs "
                f"the follower's inertia into the leader's mass-matrix entry by multiplier^2 "
                f"({m.multiplier**2:.3g}), which makes M(q) too ill-conditioned to solve; give "
                f"|multiplier| <= {MAX_MIMIC_MULTIPLIER:g} {fix}"
            )
        if m.leader in locked:
            raise RobotLoadError(
                f"joint {m.leader!r} of {what} is locked but its mimic joint {m.name!r} is not; "
                f"lock both with {lock_hint([*locked, m.name])}"
            )


def without_mimic(root: Any, names: Collection[str]) -> Any:
    """A copy of the URDF element ``root`` whose joints ``names`` have no ``<mimic>`` element.

    (``root`` itself when ``names`` is empty.) A locked mimic joint is locked as an independent
    joint at its home value (its leader stays free), so its ``<mimic>`` is dropped before
    Pinocchio reads the file; the model of independent joints is built without any.
    """
    from copy import deepcopy

    if not names:
        return root
    out = deepcopy(root)
    for joint in out.findall("joint"):
        if joint.get("name") in names:
            for element in joint.findall("mimic"):
                joint.remove(element)
    return out


def is_mimic(joint: Any) -> bool:
    """Whether a Pinocchio joint model is a mimic joint (no coordinates of its own)."""
    return bool(joint.shortname() == "JointModelMimic")


def has_mimic(model: pin.Model) -> bool:
    """Whether ``model`` has a mimic joint."""
    return any(is_mimic(j) for j in model.joints[1:])


def controlled_joints(model: pin.Model) -> list[tuple[int, Any]]:
    """``(joint id, joint model)`` of the joints with coordinates, in velocity order.

    Every joint of ``model.joints[1:]`` but the mimic joints (nv = 0: they follow a leader and
    are neither sensed nor actuated).
    """
    return [(i, j) for i, j in enumerate(model.joints) if i > 0 and j.nv > 0]


def _symmetric_mass(model: pin.Model, data: pin.Data, q: NDArray[np.float64]) -> Any:
    upper = pin.crba(model, data, q)
    return np.triu(upper) + np.triu(upper, 1).T


def mimic_aba(model: pin.Model, data: pin.Data, q: NDArray[np.float64], v: NDArray[np.float64],
              tau: NDArray[np.float64], convention: Any = None) -> NDArray[np.float64]:  # fmt: skip
    """q̈ = M(q)⁻¹ (τ − h(q, q̇)) [rad/s² or m/s²] of a model with mimic joints.

    M by CRBA (armature included) and h by ``nonLinearEffects``, both of the independent
    coordinates; solved by Cholesky. The signature is ``pin.aba``'s (``convention`` is
    accepted and has no effect). ``data.M`` keeps M(q) for :func:`mimic_minverse`.
    """
    m = _symmetric_mass(model, data, q)
    b = np.asarray(tau, dtype=float) - pin.nonLinearEffects(model, data, q, v)
    try:
        low = np.linalg.cholesky(m)
    except np.linalg.LinAlgError:  # a state gone non-finite: NaN, as pin.aba gives (a stop)
        return np.full(model.nv, np.nan)
    return np.linalg.solve(low.T, np.linalg.solve(low, b))


def mimic_minverse(
    model: pin.Model, data: pin.Data, q: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """M(q)⁻¹ of a model with mimic joints (symmetric); ``q`` None: of the last ``mimic_aba``.

    The signature is ``pin.computeMinverse``'s (without ``q`` it reuses the forward pass).
    """
    upper = pin.crba(model, data, q) if q is not None else data.M
    m = np.triu(upper) + np.triu(upper, 1).T
    try:
        return np.linalg.inv(m)
    except np.linalg.LinAlgError:  # a state gone non-finite: NaN, as computeMinverse gives
        return np.full((model.nv, model.nv), np.nan)


def forward_dynamics(model: pin.Model) -> tuple[Any, Any]:
    """``(aba, minverse)`` for ``model``: Pinocchio's own, or the mimic joints' forms.

    Both take Pinocchio's arguments (``aba(model, data, q, v, tau[, convention])``,
    ``minverse(model, data[, q])``), so the plant's loop calls either unchanged.
    """
    if has_mimic(model):
        return mimic_aba, mimic_minverse
    return pin.aba, pin.computeMinverse


def potential_energy(model: pin.Model, data: pin.Data, q: NDArray[np.float64]) -> float:
    """V(q) = −Σ m_i g·c_i [J], c_i the centre of mass of body i in the world.

    ``pin.computePotentialEnergy`` for a plain tree; the same sum over forward kinematics for
    a model with mimic joints (which Pinocchio 4.1's function refuses).
    """
    if not has_mimic(model):
        return float(pin.computePotentialEnergy(model, data, q))
    pin.forwardKinematics(model, data, q)
    g = np.asarray(model.gravity.linear, dtype=float)
    total = 0.0
    for i in range(1, model.njoints):
        body = model.inertias[i]
        total -= float(body.mass) * float(g @ data.oMi[i].act(body.lever))
    return total
