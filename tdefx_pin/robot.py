"""Loading a fixed-base robot arm: a URDF path or an example-robot-data name.

The :class:`Robot` holds the *true* Pinocchio model of the plant (with the gravity and rotor
armature that URDF cannot carry, from a TOML sidecar ``<urdf stem>.toml`` beside the URDF) and
the sidecar's experiment defaults (initial state, reference, gains). Only the plant and the
model-based parts of the tool (truth, metrics, references) read it; controllers never do.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .exceptions import RobotLoadError, unknown_choice
from .toml_files import check_keys, read_toml

__all__ = ["Robot", "available_robots", "load_robot"]

log = logging.getLogger(__name__)

_ROBOT_KEYS = ("gravity", "armature")


@dataclass
class Robot:
    """A fixed-base arm ready for simulation.

    Attributes:
        name: Short name (URDF stem or example-robot-data name).
        source: What the user asked for (path or name).
        urdf_path: The URDF file the model was built from.
        model: The true plant model (gravity and armature applied). Not for controllers.
        settings: Sidecar sections other than ``[robot]`` (initial, reference, simulation,
            controller, scenario), used as defaults by :func:`tdefx_pin.simulate`.
        q_home: A home configuration (example-robot-data reference posture, or neutral).
    """

    name: str
    source: str
    urdf_path: Path
    model: pin.Model
    settings: dict[str, dict[str, Any]] = field(default_factory=dict)
    q_home: np.ndarray | None = None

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
        """Names of the actuated joints, in velocity order."""
        return [str(n) for n in self.model.names[1:]]

    @property
    def gravity(self) -> float:
        """Gravity magnitude [m/s²]."""
        return float(np.linalg.norm(self.model.gravity.linear))


def available_robots() -> list[str]:
    """Names of the example-robot-data robots (fixed-base or not) known to the loader."""
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError:  # pragma: no cover - core dependency
        return []
    return sorted(ROBOTS)


def load_robot(spec: str | Path, *, gravity: float | None = None, armature: Any = None) -> Robot:
    """Load a robot from a URDF path or an example-robot-data name.

    Args:
        spec: Path to a ``.urdf`` file, or a name such as ``"ur5"``.
        gravity: Gravity magnitude [m/s²]; default: the sidecar's, else 9.81.
        armature: Rotor inertia per joint [kg·m²] (scalar or list); default: the sidecar's,
            else what the model has.

    Raises:
        RobotLoadError: The file or name cannot be loaded, or is not a fixed-base arm.
    """
    text = str(spec)
    path = Path(text)
    if path.suffix.lower() == ".urdf" or path.exists() or "/" in text:
        robot = _load_urdf_file(path)
    else:
        robot = _load_example_robot(text)
    sidecar = robot.urdf_path.with_suffix(".toml") if path.suffix.lower() == ".urdf" else None
    robot_section: dict[str, Any] = {}
    if sidecar is not None and sidecar.is_file():
        data = read_toml(sidecar)
        robot_section = data.pop("robot", {})
        check_keys(robot_section, _ROBOT_KEYS, f"[robot] key in {sidecar.name}")
        robot.settings = data
        log.info("read robot sidecar %s", sidecar)
    _apply_physics(
        robot,
        gravity if gravity is not None else robot_section.get("gravity"),
        armature if armature is not None else robot_section.get("armature"),
    )
    return robot


def _apply_physics(robot: Robot, gravity: Any, armature: Any) -> None:
    model = robot.model
    g = 9.81 if gravity is None else gravity
    if isinstance(g, bool) or not isinstance(g, (int, float)) or not np.isfinite(g) or g < 0:
        raise RobotLoadError(f"gravity must be a finite number >= 0 [m/s^2], got {g!r}")
    model.gravity.linear = np.array([0.0, 0.0, -float(g)])
    if armature is not None:
        arm = np.atleast_1d(np.asarray(armature, dtype=float))
        if arm.size == 1:
            arm = np.full(model.nv, arm[0])
        if arm.shape != (model.nv,) or not np.all(np.isfinite(arm)) or np.any(arm < 0):
            raise RobotLoadError(
                f"armature must be one number or {model.nv} numbers >= 0 [kg m^2], got {armature!r}"
            )
        model.armature = arm


def _validate_urdf(path: Path) -> None:
    """Let yourdfpy read the file first: it reports broken URDFs more clearly than Pinocchio."""
    import yourdfpy

    try:
        urdf = yourdfpy.URDF.load(
            str(path),
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy/lxml raise many types for broken files
        raise RobotLoadError(f"{path} is not a readable URDF: {exc}") from None
    if not urdf.validate():
        raise RobotLoadError(
            f"{path} is not a valid URDF (yourdfpy validation failed; run with --debug for details)"
        )


def _load_urdf_file(path: Path) -> Robot:
    if not path.is_file():
        raise RobotLoadError(
            f"URDF file {str(path)!r} does not exist. Give a path to a .urdf file or an "
            f"example-robot-data name (tdefx-sim --list shows them)"
        )
    _validate_urdf(path)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (ValueError, RuntimeError) as exc:
        raise RobotLoadError(f"Pinocchio cannot build a model from {path}: {exc}") from None
    _check_fixed_base(model, str(path))
    return Robot(name=path.stem, source=str(path), urdf_path=path.resolve(), model=model)


def _load_example_robot(name: str) -> Robot:
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError as exc:  # pragma: no cover - core dependency
        raise RobotLoadError(
            "example-robot-data is not importable; install it with "
            "`pip install example-robot-data-loaders`"
        ) from exc
    if name not in ROBOTS:
        raise RobotLoadError(unknown_choice("robot", name, ROBOTS) + " (or give a .urdf path)")
    loader_cls = ROBOTS[name]
    if getattr(loader_cls, "free_flyer", False):
        raise RobotLoadError(
            f"robot {name!r} has a floating base, which is not supported yet: "
            "choose a fixed-base arm (e.g. ur5, panda, kinova)"
        )
    loader = loader_cls()
    urdf_path = Path(loader.df_path)
    _validate_urdf(urdf_path)
    model = pin.Model(loader.robot.model)
    _check_fixed_base(model, name)
    q0 = getattr(loader.robot, "q0", None)
    return Robot(
        name=name,
        source=name,
        urdf_path=urdf_path,
        model=model,
        q_home=None if q0 is None else np.array(q0, dtype=float),
    )


def _check_fixed_base(model: pin.Model, what: str) -> None:
    if model.nv == 0:
        raise RobotLoadError(
            f"{what} has no movable joints (only fixed joints): nothing to control"
        )
    for j in model.joints[1:]:
        kind = j.shortname().removeprefix("JointModel")
        if kind == "FreeFlyer":
            raise RobotLoadError(
                f"{what} has a floating base, which is not supported yet: give a fixed-base arm"
            )
        if j.nv != 1:
            raise RobotLoadError(
                f"{what} has a {kind} joint with {j.nv} degrees of freedom; only 1-DOF joints "
                "(revolute, continuous, prismatic) are supported"
            )
