"""Loading a fixed-base robot arm: a URDF path or an example-robot-data name.

The :class:`Robot` holds the *true* Pinocchio model of the plant (with the gravity and rotor
armature that URDF cannot carry, from the ``[robot]`` table of a TOML sidecar ``<urdf stem>.toml``
beside the URDF), its names, limits and files. It carries no run configuration: the sidecar's
other tables (initial state, reference, simulation, gains) are run settings, read by
:mod:`tdefx_pin.spec` into the run specification. Only the plant and the model-based parts of
the tool (truth, metrics, references) read the robot; controllers never do.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from os.path import join
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ._mass import mass_matrix
from .exceptions import ConfigError, RobotLoadError, unknown_choice
from .mimic import (
    MimicJoint,
    check_mimic_joints,
    controlled_joints,
    fixed_mimic_joints,
    read_mimic_joints,
    without_mimic,
)
from .model_edits import fingerprint
from .packaged import packaged_robot, packaged_robots
from .parameters import ParamSpec
from .reprs import robot_text
from .scenarios import rotor_inertia_refusal
from .sidecar import SidecarContents, read_sidecar, sidecar_file
from .urdf_check import (
    check_input_file,
    check_urdf_complete,
    check_urdf_tree,
    looks_like_xacro,
    read_input_file,
    xacro_message,
)
from .wording import command_line, lock_hint, robot_list_hint

__all__ = [
    "Robot",
    "available_robots",
    "effort_limits",
    "gravity_magnitude",
    "is_urdf_path",
    "joint_tree_kind",
    "load_robot",
    "robot_kind",
    "robot_statuses",
]

log = logging.getLogger(__name__)

#: example-robot-data arms whose loader adds a free flyer although they are table-mounted arms.
_TABLE_MOUNTED = frozenset({"so100", "so101"})

#: example-robot-data 5.0 registers "ur3" with the UR5 loader; use the UR3 loader class instead.
_LOADER_FIXES = {"ur3": "UR3Loader"}

#: Joints locked by default (grippers), per example-robot-data name; ``--lock ""`` unlocks.
DEFAULT_LOCKS: dict[str, tuple[str, ...]] = {
    "panda": ("panda_finger_joint1", "panda_finger_joint2"),
    "panda_collision": ("panda_finger_joint1", "panda_finger_joint2"),
}


def gravity_magnitude(model: pin.Model) -> float:
    """``model``'s gravity magnitude [m/s²]."""
    return float(np.linalg.norm(model.gravity.linear))


def effort_limits(model: pin.Model) -> list[float | None]:
    """``model``'s effort limit per joint [N·m or N]; ``None`` where it has none (0 or inf)."""
    return [float(e) if 0 < e < 1e300 else None for e in model.effortLimit]


@dataclass(repr=False)
class Robot:
    """A fixed-base arm ready for simulation.

    Attributes:
        name: Short name (URDF stem or example-robot-data name).
        source: What the user asked for (path or name).
        urdf_path: The URDF file the model was built from.
        model: The true plant model (gravity and armature applied, locked joints removed).
            Not for controllers.
        sidecar: The TOML sidecar beside the URDF, if there is one (its ``[robot]`` table is
            applied to ``model``; its other tables are run settings, given by
            :func:`tdefx_pin.spec.robot_sidecar` when a run is resolved).
        sidecar_contents: What the loader read of the sidecar, once: its tables and the
            SHA-256 of its bytes (what runs use and record; the file is not read again).
        q_home: A home configuration of ``model`` (example-robot-data reference posture, or
            neutral).
        locked: Locked joints of the URDF and the value each is locked at [rad or m].
        full_model: The model before locking (for viewers; ``model`` when nothing is locked).
        loaded_fingerprint: :func:`tdefx_pin.model_edits.fingerprint` of ``model`` as loaded:
            a run says which parts were changed in place since (its spec cannot record them).
    """

    name: str
    source: str
    urdf_path: Path
    model: pin.Model
    sidecar: Path | None = None
    q_home: np.ndarray | None = None
    locked: dict[str, float] = field(default_factory=dict)
    full_model: pin.Model | None = None
    loaded_fingerprint: dict[str, str] = field(default_factory=dict, repr=False)
    sidecar_contents: SidecarContents | None = field(default=None, repr=False)

    def __repr__(self) -> str:
        return robot_text(self.name, self.source, self.model, self.locked)

    @property
    def nq(self) -> int:
        """Configuration size."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Tangent (velocity/torque) size = number of actuated degrees of freedom."""
        return self.model.nv

    @property
    def joint_names(self) -> list[str]:
        """Names of the actuated joints, in velocity order (never a mimic joint)."""
        return [str(self.model.names[i]) for i, _ in controlled_joints(self.model)]

    @property
    def gravity(self) -> float:
        """Gravity magnitude [m/s²]."""
        return gravity_magnitude(self.model)

    @property
    def effort_limit(self) -> list[float | None]:
        """URDF effort limit per joint [N·m or N]; ``None`` where the URDF gives none (0 or inf)."""
        return effort_limits(self.model)

    def full_configuration(self, q: np.ndarray) -> np.ndarray:
        """Configuration of :attr:`full_model` for ``q`` of :attr:`model` (locked joints filled)."""
        full = self.full_model if self.full_model is not None else self.model
        if full is self.model:
            return np.asarray(q, dtype=float)
        out = pin.neutral(full)
        for jid, j in controlled_joints(self.model):
            fj = full.joints[full.getJointId(self.model.names[jid])]
            out[fj.idx_q : fj.idx_q + fj.nq] = q[j.idx_q : j.idx_q + j.nq]
        for name, value in self.locked.items():
            fj = full.joints[full.getJointId(name)]
            out[fj.idx_q : fj.idx_q + fj.nq] = _joint_config(fj, value)
        return out


def available_robots(*, arms_only: bool = False) -> list[str]:
    """Names :func:`load_robot` loads as given, as ``tdefx-sim --list`` shows them.

    The shipped robots, then example-robot-data's names that the record of
    ``scripts/check_robots.py`` says run without flags (or that it did not check, with another
    example-robot-data version). Names that need flags (mimic joints whose leader the URDF
    lacks, to lock: alex_psyonic_hands; a massless joint: bravo7_gripper; substeps for damped
    joints RK4 does not resolve at one, else the run is untrusted: z1, xarm7, tiago) or do
    not load are left out; :func:`robot_statuses` says what they need.

    Args:
        arms_only: Only the arms: a fixed base and one serial chain of joints (no hands,
            no two-armed or mobile robots, whose joint trees branch; see :func:`robot_kind`).
    """
    if not isinstance(arms_only, bool):
        raise ConfigError(f"available_robots() takes arms_only as True or False, got {arms_only!r}")
    rows, _ = robot_statuses()
    if arms_only:  # a name not checked with this example-robot-data is not known to be one
        return [name for name, status, _, _ in rows if status == "runs" and _is_arm(name)]
    return [name for name, status, _, _ in rows if status in ("runs", "unchecked")]


def _is_arm(name: str) -> bool:
    return robot_kind(name)[0] == "arm"


def joint_tree_kind(model: pin.Model) -> str:
    """``"arm"`` when the model's joints form one serial chain from the base, else ``"tree"``.

    A tree branches: a hand's fingers, a two-armed robot, a mobile base with a torso, arms
    and a head. (Fixed joints are merged away by Pinocchio, so a fixed gripper is no branch.)
    """
    children: dict[int, int] = {}
    for i in range(1, model.njoints):
        children[model.parents[i]] = children.get(model.parents[i], 0) + 1
    return "arm" if max(children.values(), default=0) <= 1 else "tree"


def robot_kind(name: str) -> tuple[str, int]:
    """``(kind, degrees of freedom)`` of a listed name, as recorded by ``scripts/check_robots.py``.

    kind is ``"arm"`` or ``"tree"`` (:func:`joint_tree_kind`) of the model that runs (with the
    flags it needs); ``("", 0)`` for a name the record lacks or that does not load.
    """
    from ._robot_status import KIND

    return KIND.get(name, ("", 0))


def _listed_names() -> list[str]:
    """Every name ``--list`` considers: the shipped robots, then example-robot-data's arms."""
    return packaged_robots() + _example_robot_names()


def _example_robot_names() -> list[str]:
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError:  # pragma: no cover - core dependency
        return []
    return sorted(
        name
        for name, loader in ROBOTS.items()
        if getattr(loader, "urdf_filename", "")
        and (not getattr(loader, "free_flyer", False) or name in _TABLE_MOUNTED)
    )


def robot_statuses() -> tuple[list[tuple[str, str, str, str]], str]:
    """What each name ``--list`` considers needs to run, as checked by a script.

    ``scripts/check_robots.py`` loads every name and runs it briefly, and writes the result
    into ``tdefx_pin/_robot_status.py``; this reads that record (instant).

    Returns:
        ``(name, status, flags, note)`` per name: status ``"runs"``, ``"needs"`` (the flags, with
        the reason in the note), ``"fails"`` (the note says why) or ``"unchecked"`` (a name the
        record lacks); and a caveat, empty unless the record was made with another
        example-robot-data version than the installed one.
    """
    from importlib.metadata import PackageNotFoundError, version

    from ._robot_status import CHECKED_VERSION, STATUS

    try:
        installed = version("example-robot-data")
    except PackageNotFoundError:  # pragma: no cover - core dependency
        installed = "?"
    caveat = (
        f"what each name needs was checked with example-robot-data {CHECKED_VERSION}; "
        f"{installed} is installed"
        if installed != CHECKED_VERSION
        else ""
    )
    unchecked = ("unchecked", "", f"not checked with example-robot-data {installed}")
    rows = [(name, *STATUS.get(name, unchecked)) for name in _listed_names()]
    return rows, caveat


def _erd_names() -> frozenset[str]:
    """Every name example-robot-data registers (also those ``load_robot`` then refuses)."""
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError:  # pragma: no cover - core dependency
        return frozenset()
    return frozenset(ROBOTS)


def is_urdf_path(spec: str | Path) -> bool:
    """Whether :func:`load_robot` reads ``spec`` as a URDF file, not an example-robot-data name.

    A :class:`~pathlib.Path`, a text with a ``/`` or a ``.urdf``/``.xacro`` suffix is a path,
    and so is the name of a robot shipped with the package (``two_link``: its URDF). A name
    example-robot-data knows is that robot even when a file or folder of that name is in the
    current directory (write ``./ur5`` for the file). Any other existing entry is a path (and
    must then be a regular file); any other text is looked up as a robot name.
    """
    if isinstance(spec, Path):
        return True
    text = str(spec)
    if "/" in text or Path(text).suffix.lower() in (".urdf", ".xacro"):
        return True
    if packaged_robot(text) is not None:
        return True
    if text in _erd_names():
        return False
    return os.path.lexists(text)


def load_robot(
    spec: str | Path,
    *,
    gravity: float | None = None,
    armature: Any = None,
    lock: Sequence[str] | None = None,
    urdf_bytes: bytes | None = None,
) -> Robot:
    """Load a robot from a URDF path or an example-robot-data name.

    Args:
        spec: Path to a ``.urdf`` file, or a name such as ``"ur5"``.
        gravity: Gravity magnitude [m/s²]; default: the sidecar's, else 9.81.
        armature: Rotor inertia per joint [kg·m²; kg on a prismatic joint] (scalar or list),
            at most :data:`~tdefx_pin.scenarios.MAX_ROTOR_INERTIA`; default: the sidecar's,
            else what the model has.
        lock: Joints to lock at their home value (reduced model), by name (one name alone is
            one joint); default: the sidecar's ``lock``, else :data:`DEFAULT_LOCKS` for the
            name (e.g. panda's fingers); ``()`` locks none.
        urdf_bytes: The URDF file's text, already read (bounded) and checked by the caller
            (``--rerun`` checks its SHA-256): parsed instead of reading ``spec`` again, so
            that the file parsed is the file checked. ``spec`` still names it (messages, the
            sidecar beside it, then never read through a symbolic link). Only for a URDF path.

    Raises:
        RobotLoadError: The file or name cannot be loaded, or is not a fixed-base arm; a
            ``lock`` that is not a list of distinct joint names of the robot.
    """
    text = str(spec)
    packaged = None if isinstance(spec, Path) else packaged_robot(text)
    path = packaged or Path(text)
    if packaged is not None or is_urdf_path(spec):
        name, urdf_path, model, q_home, mimic, root = _load_urdf_file(path, urdf_bytes)
        default_lock: tuple[str, ...] = ()
    else:
        name, urdf_path, model, q_home, mimic, root = _load_example_robot(text)
        default_lock = DEFAULT_LOCKS.get(text, ())
    if (packaged is not None or not is_urdf_path(spec)) and Path(text).is_file():
        log.warning(
            "loading the robot named %r, not the file ./%s in this folder (give ./%s to load "
            "the file)",
            text, text, text,
        )  # fmt: skip
    sidecar = sidecar_file(urdf_path) if path.suffix.lower() == ".urdf" else None
    # bytes checked by a caller (--rerun): the URDF is from outside, so is its sidecar: no link
    contents = None if sidecar is None else read_sidecar(sidecar, follow=urdf_bytes is None)
    robot_section = {} if contents is None else contents.robot
    lock_names = (
        _lock_argument(lock) if lock is not None else tuple(robot_section.get("lock", default_lock))
    )
    model, q_home = _with_mimic(model, q_home, root, mimic, lock_names, text)
    # Gravity and armature refer to the URDF's joints: apply them before locking any.
    _apply_physics(
        model,
        gravity if gravity is not None else robot_section.get("gravity"),
        armature if armature is not None else robot_section.get("armature"),
    )
    full_model = model
    model, q_home, locked = _lock_joints(model, q_home, lock_names, text)
    model.gravity = full_model.gravity
    _check_fixed_base(model, text)
    _check_inertias(model, text, q_home)
    _check_dynamics(model, text)
    robot = Robot(
        name=name,
        source=text,
        urdf_path=urdf_path,
        model=model,
        sidecar=sidecar,
        q_home=q_home,
        locked=locked,
        full_model=full_model if locked else model,
        loaded_fingerprint=fingerprint(model),
        sidecar_contents=contents,
    )
    for jname, effort in zip(robot.joint_names, model.effortLimit, strict=True):
        if effort == 0:
            log.warning(
                "joint %s has a zero effort limit in the URDF (unactuated?); it is actuated "
                "here and its torque is not limited",
                jname,
            )
    return robot


def _lock_argument(lock: Any) -> tuple[str, ...]:
    """``load_robot(lock=...)`` as names: text only, each joint once (``"j1"`` is one joint)."""
    if isinstance(lock, str):
        lock = [lock]
    try:
        names = list(lock)
    except TypeError:
        raise RobotLoadError(
            f"lock={lock!r} is not a list of joint names; give e.g. lock=['joint1'], or lock=() "
            "to lock none"
        ) from None
    for name in names:
        if not isinstance(name, str):
            raise RobotLoadError(f"lock= takes joint names (text), got {name!r}")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise RobotLoadError(f"lock= names joint {twice[0]!r} twice; name each joint once")
    return tuple(names)


def _joint_config(joint: Any, value: float) -> np.ndarray:
    """Configuration vector of a 1-DOF joint at angle/position ``value``."""
    if joint.nq == 2:  # unbounded revolute: (cos, sin)
        return np.array([np.cos(value), np.sin(value)])
    return np.array([value])


def _lock_joints(
    model: pin.Model,
    q_home: np.ndarray,
    names: Sequence[str],
    what: str,
) -> tuple[pin.Model, np.ndarray, dict[str, float]]:
    movable = [str(n) for n in model.names[1:]]
    for name in names:
        if name not in movable:
            commas = [m for m in movable if "," in m]
            escaped = commas[0].replace(",", "\\,") if commas else ""
            hint = (
                f" (--lock splits at commas: write {commas[0]} as {escaped})"
                if commas and command_line()
                else ""
            )
            raise RobotLoadError(unknown_choice(f"joint to lock in {what}", name, movable) + hint)
    if not names:
        return model, q_home, {}
    if set(movable) <= set(names):
        raise RobotLoadError(
            f"locking every joint of {what} ({', '.join(movable)}) leaves nothing to move or "
            "control; keep at least one joint unlocked"
        )
    ids = [model.getJointId(n) for n in names]
    neutral = pin.neutral(model)
    locked = {}
    for name, jid in zip(names, ids, strict=True):
        j = model.joints[jid]
        locked[name] = float(pin.difference(model, neutral, q_home)[j.idx_v])
    reduced = pin.buildReducedModel(model, ids, q_home)
    keep = [i for i, _ in controlled_joints(model) if i not in ids]
    q_red = np.concatenate(
        [q_home[model.joints[i].idx_q : model.joints[i].idx_q + model.joints[i].nq] for i in keep]
    )
    return reduced, q_red, locked


#: Robot properties a run may set by name (``--set``, ``--vary``, a profile); the sidecar's and
#: ``--config``'s ``[robot]`` tables set them too. Applied to the URDF's joints before locking.
ROBOT_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("armature", 0.0, 0.0, None, lower_open=False, per_joint=True, unit="kg m^2",
              doc="rotor inertia reflected through the gear (N^2 J_rotor; kg on a prismatic "
                  "joint), added to the diagonal of M(q) in the plant, its RNEA truth, the TDE "
                  "check and the alpha proposal; at most 1e5 kg m^2 per revolute joint, 1e6 kg "
                  "per prismatic one; one value, one per joint or one per URDF joint (default: "
                  "the sidecar's [robot] armature, else 0)"),
)  # fmt: skip


def _apply_physics(model: pin.Model, gravity: Any, armature: Any) -> None:
    g = 9.81 if gravity is None else gravity
    if isinstance(g, (np.floating, np.integer)):  # a numpy number is a number (np.float32(9.8))
        g = float(g)
    if isinstance(g, bool) or not isinstance(g, (int, float)) or not np.isfinite(g) or g < 0:
        raise RobotLoadError(f"gravity must be a finite number >= 0 [m/s^2], got {g!r}")
    model.gravity.linear = np.array([0.0, 0.0, -float(g)])
    if armature is not None:
        try:
            raw = np.asarray(armature)
        except (TypeError, ValueError):  # a ragged list
            raw = np.asarray(None)
        if raw.dtype.kind not in "iuf":  # true/false and text are never numbers
            raise RobotLoadError(f"armature must be one number or {model.nv} numbers >= 0 "
                                 f"[kg m^2], got {armature!r}")  # fmt: skip
        arm = np.atleast_1d(raw.astype(float))
        if arm.size == 1:
            arm = np.full(model.nv, arm[0])
        if arm.shape != (model.nv,) or not np.all(np.isfinite(arm)) or np.any(arm < 0):
            raise RobotLoadError(
                f"armature must be one number or {model.nv} numbers >= 0 [kg m^2], got {armature!r}"
            )
        _check_armature_ceiling(model, arm)
        model.armature = arm


def _check_armature_ceiling(model: pin.Model, arm: np.ndarray) -> None:
    """Refuse an armature above its joint kind's :data:`~.scenarios.MAX_ROTOR_INERTIA`.

    Raises:
        RobotLoadError: Naming the joint, its kind, the value and the ceiling, with its unit.
    """
    from .frames import joint_units

    for (jid, joint), unit in zip(controlled_joints(model), joint_units(model), strict=True):
        for value in arm[joint.idx_v : joint.idx_v + joint.nv]:
            refusal = rotor_inertia_refusal("armature", value, unit, str(model.names[jid]))
            if refusal:
                raise RobotLoadError(refusal)


def _check_xml(path: Path, data: bytes | None = None) -> Any:
    """Reject what is not URDF XML before any parser expands it (bounded time and memory).

    Entity declarations are refused outright: URDF never needs them, and nested entities
    ("billion laughs") would expand to gigabytes.

    Returns:
        The parsed ``<robot>`` element (lxml).
    """
    from lxml import etree

    if data is not None and looks_like_xacro(path):
        raise RobotLoadError(xacro_message(path))
    head = read_input_file(path) if data is None else data
    if not head.strip():
        raise RobotLoadError(f"{path} is empty; give a URDF file")
    if b"\x00" in head[:4096]:
        raise RobotLoadError(f"{path} is a binary file, not a URDF (XML text)")
    parser = etree.XMLParser(
        resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False
    )
    try:
        root = etree.fromstring(head, parser)
    except etree.XMLSyntaxError as exc:
        if "xacro" in str(exc).lower() or b"xacro:" in head:
            raise RobotLoadError(xacro_message(path, "holds xacro macros")) from None
        if "external entity" in str(exc).lower():
            raise RobotLoadError(_external_entity_message(path)) from None
        if "entit" in str(exc).lower():
            raise RobotLoadError(
                f"{path} uses XML entities that expand too much (an entity expansion attack?); "
                "URDF does not need entities: remove the <!DOCTYPE ...> block"
            ) from None
        raise RobotLoadError(f"{path} is not well-formed XML: {exc}") from None
    tree = root.getroottree()
    dtd = tree.docinfo.internalDTD
    entities = list(dtd.iterentities()) if dtd is not None else []
    if any(getattr(e, "system_url", None) for e in entities):
        raise RobotLoadError(_external_entity_message(path))
    if entities:
        raise RobotLoadError(
            f"{path} declares XML entities, which URDF does not use (an entity expansion "
            "attack?); remove the <!DOCTYPE ...> block"
        )
    if root.tag != "robot":
        raise RobotLoadError(f"{path} is XML but not a URDF: its root element is <{root.tag}>, "
                             "expected <robot>")  # fmt: skip
    return root


def _external_entity_message(path: Path) -> str:
    """The refusal of a URDF whose DOCTYPE declares an external entity (``SYSTEM "file:..."``)."""
    return (
        f"{path} declares an external XML entity (refused: a URDF may not read other files "
        "through XML entities); remove the <!DOCTYPE ...> block"
    )


def _validate_urdf(path: Path, data: bytes | None = None) -> tuple[dict[str, MimicJoint], Any]:
    """Check the file in Python before Pinocchio reads it: Pinocchio reports broken URDFs badly.

    The checks are :func:`check_urdf_tree`, :func:`check_urdf_complete` (the rules of
    yourdfpy's validation, without its ~1 s import of trimesh and scipy) and the dynamics'
    signs.

    Returns:
        The mimic joints of the file, and the checked ``<robot>`` element: Pinocchio builds
        the model from its text, not from the file, so that what the checks saw is what
        Pinocchio reads (attribute values as an XML parser normalises them, and never a file
        changed since). ``data``: the file's bytes, read by the caller (else read here).
    """
    root = _check_xml(path, data)
    check_urdf_tree(root, path)
    check_urdf_complete(root, path)
    _check_tree_dynamics(root, path)
    moot = fixed_mimic_joints(root)
    if moot:  # a joint that cannot move follows nothing
        log.debug("%s: <mimic> of fixed joints %s ignored", path, ", ".join(moot))
        root = without_mimic(root, moot)
    return read_mimic_joints(root), root


def _build_model(root: Any, what: str, mimic: bool = False) -> pin.Model:
    """Pinocchio's model of the checked URDF element ``root`` (see :func:`_validate_urdf`).

    ``mimic``: mimic joints as Pinocchio's ``JointModelMimic`` (else independent joints: the
    loaders first build that model without the ``<mimic>`` elements, which urdfdom would parse
    and, naming no joint, refuse with lines of its own on stderr).
    """
    from lxml import etree

    xml = etree.tostring(root, encoding="unicode")
    try:
        return pin.buildModelFromXML(xml, mimic=mimic)
    except (ValueError, RuntimeError) as exc:
        if mimic and "not in the kinematic tree" in str(exc):  # the leaders exist (checked)
            raise RobotLoadError(
                f"Pinocchio cannot build the mimic joints of {what}: a leader must come before "
                "its mimic joint in the tree (an ancestor, or a branch listed earlier); reorder "
                f"the joints or lock the mimic joints with {lock_hint(['NAME'])}"
            ) from None
        raise RobotLoadError(f"Pinocchio cannot build a model from {what}: {exc}") from None


def _with_mimic(model: pin.Model, q_home: np.ndarray, root: Any,
                mimic: Mapping[str, MimicJoint], lock: Sequence[str],
                what: str) -> tuple[pin.Model, np.ndarray]:  # fmt: skip
    """The model with its unlocked mimic joints as Pinocchio's mimic joints, and its home.

    Without mimic joints left unlocked: ``model`` and ``q_home`` as they are (each joint
    independent). Else the model is rebuilt with ``mimic=True`` (the locked mimic joints stay
    independent joints, to be locked at home), and the home of each independent joint is
    copied from ``q_home``.
    """
    if not set(mimic) - set(lock):
        return model, q_home
    check_mimic_joints(mimic, lock, what)
    out = _build_model(without_mimic(root, set(lock) & set(mimic)), what, mimic=True)
    home = pin.neutral(out)
    for jid, j in controlled_joints(out):
        src = model.joints[model.getJointId(out.names[jid])]
        home[j.idx_q : j.idx_q + j.nq] = q_home[src.idx_q : src.idx_q + src.nq]
    return out, home


#: What a loader returns: name, URDF file, model, home, mimic joints, the checked <robot> element.
_Loaded = tuple[str, Path, pin.Model, np.ndarray, dict[str, MimicJoint], Any]


def _load_urdf_file(path: Path, data: bytes | None = None) -> _Loaded:
    mimic, root = _validate_urdf(path, data)
    model = _build_model(without_mimic(root, mimic), str(path))
    return path.stem, path.resolve(), model, pin.neutral(model), mimic, root


def _load_example_robot(name: str) -> _Loaded:
    """Build the model straight from the loader's URDF (no meshes: fast), with its SRDF."""
    try:
        from example_robot_data import robots_loader
        from example_robot_data.robots_loader import ROBOTS, getModelPath, readParamsFromSrdf
    except ImportError as exc:  # pragma: no cover - core dependency
        raise RobotLoadError(
            "example-robot-data is not importable; install it with "
            "`pip install example-robot-data-loaders`"
        ) from exc
    if name not in ROBOTS:
        choices = available_robots()
        raise RobotLoadError(unknown_choice("robot", name, choices) + " (or give a .urdf path)")
    loader = ROBOTS[name]
    if name in _LOADER_FIXES:
        loader = getattr(robots_loader, _LOADER_FIXES[name], loader)
    if getattr(loader, "free_flyer", False) and name not in _TABLE_MOUNTED:
        raise RobotLoadError(
            f"robot {name!r} has a floating base, which is not supported yet: "
            f"choose a fixed-base arm ({robot_list_hint()})"
        )
    if not getattr(loader, "urdf_filename", ""):
        raise RobotLoadError(f"robot {name!r} is described by SDF only; give a URDF arm")
    rel = join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    root = loader.model_path or getModelPath(rel)
    urdf_path = Path(root) / rel
    if not urdf_path.is_file():
        raise RobotLoadError(
            f"example-robot-data names {urdf_path} as the URDF of robot {name!r}, which is not a "
            "file; reinstall example-robot-data"
        )
    mimic, tree = _validate_urdf(urdf_path)
    model = _build_model(without_mimic(tree, mimic), name)
    q_home = pin.neutral(model)
    if loader.srdf_filename:
        srdf = Path(root) / loader.path / loader.srdf_subpath / loader.srdf_filename
        check_input_file(srdf, "SRDF file of example-robot-data")
        q_home = np.array(
            readParamsFromSrdf(
                model, str(srdf), False, loader.has_rotor_parameters, loader.ref_posture
            ),
            dtype=float,
        )
    return name, urdf_path, model, q_home, mimic, tree


def _check_inertias(model: pin.Model, what: str, q_home: np.ndarray) -> None:
    """Check that the model describes physical bodies.

    Masses finite and >= 0, rotational inertias PSD with the triangle inequality, no rotational
    inertia without mass, and a positive-definite mass matrix (massless links are fine if
    something else carries inertia, e.g. a child link or the armature).
    """
    for i in range(1, model.njoints):
        body = model.inertias[i]
        joint = model.names[i]
        mass, inertia = float(body.mass), np.asarray(body.inertia, dtype=float)
        if not np.isfinite(mass) or mass < 0:
            raise RobotLoadError(
                f"{what}: the link(s) moved by joint {joint!r} have mass {mass:g} kg; masses "
                "must be finite and >= 0"
            )
        if not np.all(np.isfinite(inertia)):
            raise RobotLoadError(f"{what}: the link(s) moved by joint {joint!r} have a non-finite "
                                 "inertia tensor")  # fmt: skip
        moments = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
        if mass == 0 and np.max(np.abs(moments)) > 0:
            raise RobotLoadError(
                f"{what}: the link(s) moved by joint {joint!r} have zero mass but a non-zero "
                "inertia tensor, which is not physical; give the mass or zero the inertia"
            )
        tol = 1e-9 * max(1.0, float(np.max(np.abs(moments))))
        if moments[0] < -tol or moments[2] > moments[0] + moments[1] + tol:
            raise RobotLoadError(
                f"{what}: the link(s) moved by joint {joint!r} have a non-physical inertia tensor "
                f"(principal moments {', '.join(f'{m:.4g}' for m in moments)} kg m^2 must be >= 0 "
                "and each at most the sum of the other two)"
            )
    data = model.createData()
    m = mass_matrix(model, data, q_home)
    eig = np.linalg.eigvalsh(m)
    if not eig[0] > 1e-12 * max(1.0, eig[-1]):
        weakest = model.names[controlled_joints(model)[int(np.argmin(np.diag(m)))][0]]
        massless = _massless_joints(model, m, 1e-12 * max(1.0, eig[-1])) or [weakest]
        raise RobotLoadError(
            f"{what}: the mass matrix is singular at the home pose (joint {weakest!r} moves no "
            "mass or inertia); add inertia to its links or a rotor armature in the sidecar, "
            f"or lock {'it' if len(massless) == 1 else 'them'} with {lock_hint(massless)}"
        )


def _massless_joints(model: pin.Model, m: np.ndarray, tol: float) -> list[str]:
    """The joints whose every diagonal entry of the mass matrix ``m`` is at most ``tol``."""
    diag = np.diag(m)
    return [str(model.names[i]) for i, joint in controlled_joints(model)
            if np.max(diag[joint.idx_v:joint.idx_v + joint.nv]) <= tol]  # fmt: skip


#: The ``<dynamics>`` attributes of a joint and their units.
_DYNAMICS_UNITS = {"damping": "N m s/rad", "friction": "N m"}


def _dynamics_error(name: str, what: str, key: str, text: str) -> RobotLoadError:
    return RobotLoadError(
        f'joint {name!r} of {what} has <dynamics {key}="{text}">; give a finite value >= 0 '
        f"[{_DYNAMICS_UNITS[key]}] (friction never injects energy)"
    )


def _check_tree_dynamics(root: Any, path: Path) -> None:
    """Refuse a negative ``<dynamics damping friction>`` before Pinocchio reads the file.

    (Pinocchio refuses a negative friction with a message about "dry friction" bounds and takes
    a negative damping; the numbers are already known to be finite by ``check_urdf_tree``.)
    """
    for joint in root.findall("joint"):
        for dynamics in joint.findall("dynamics"):
            for key in _DYNAMICS_UNITS:
                text = dynamics.get(key)
                if text is not None and float(text) < 0:
                    raise _dynamics_error(str(joint.get("name")), str(path), key, text.strip())


def _check_dynamics(model: pin.Model, what: str) -> None:
    """Refuse a negative or non-finite ``<dynamics damping friction>`` (it would inject energy).

    Pinocchio's URDF parser fills ``model.damping`` and ``model.friction`` per joint; the plant
    applies them as viscous and Coulomb friction (``urdf_dynamics``).
    """
    for key in _DYNAMICS_UNITS:
        values = np.asarray(getattr(model, key), dtype=float)
        for j in model.joints[1:]:
            for value in values[j.idx_v : j.idx_v + j.nv]:
                if not np.isfinite(value) or value < 0:
                    raise _dynamics_error(str(model.names[j.id]), what, key, f"{value:g}")


def _check_fixed_base(model: pin.Model, what: str) -> None:
    if model.nv == 0:
        raise RobotLoadError(
            f"{what} has no movable joints (only fixed joints): nothing to control"
        )
    for j in model.joints[1:]:
        kind = j.shortname().removeprefix("JointModel")
        if kind == "Mimic":  # follows its leader: no coordinates of its own
            continue
        if kind == "FreeFlyer":
            raise RobotLoadError(
                f"{what} has a floating base, which is not supported yet: give a fixed-base arm"
            )
        if j.nv != 1:
            raise RobotLoadError(
                f"{what} has a {kind} joint with {j.nv} degrees of freedom; only 1-DOF joints "
                "(revolute, continuous, prismatic) are supported"
            )
