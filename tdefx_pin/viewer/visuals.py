"""The robot's visual geometry for display, and the frame whose path is traced.

Display never blocks a run: a mesh that is missing or cannot be loaded is dropped (and
reported once by the caller), and the arm is drawn with what loaded.
"""

from __future__ import annotations

import logging
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError, unknown_choice
from ..robot import Robot

__all__ = ["end_effector_frame", "load_visual_model", "package_dirs"]

log = logging.getLogger(__name__)


def package_dirs(urdf_path: Path) -> list[str]:
    """Folders where ``package://NAME/...`` may resolve: the URDF's ancestors, ROS_PACKAGE_PATH."""
    dirs = [str(p) for p in Path(urdf_path).resolve().parents]
    dirs += [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    return dirs


def load_visual_model(robot: Robot) -> tuple[pin.GeometryModel, list[str]]:
    """Build the visual GeometryModel of ``robot`` from its URDF, dropping meshes that fail.

    Args:
        robot: The loaded robot (its ``urdf_path`` and ``model``).

    Returns:
        The geometry model and one line per dropped mesh (``"FILE (not found)"`` or
        ``"FILE (unreadable: ...)"``); the list is empty when everything loaded.
    """
    urdf = Path(robot.urdf_path)
    dirs = package_dirs(urdf)
    try:
        return pin.buildGeomFromUrdf(
            robot.model, str(urdf), pin.GeometryType.VISUAL, None, dirs
        ), []
    except (ValueError, RuntimeError) as exc:
        log.debug("full visual model of %s failed (%s); loading mesh by mesh", urdf, exc)
    try:
        root = ET.parse(urdf).getroot()
    except (OSError, ET.ParseError) as exc:
        return pin.GeometryModel(), [f"{urdf} ({exc})"]
    problems: list[str] = []
    for link in root.iter("link"):
        for visual in list(link.findall("visual")):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            name = mesh.get("filename", "")
            path = _resolve(name, urdf.parent, dirs)
            problem = "not found" if path is None else _unloadable(path, mesh.get("scale"))
            if problem:
                link.remove(visual)
                problems.append(f"{name} ({problem})")
            else:
                mesh.set("filename", str(path))
    text = ET.tostring(root, encoding="unicode")
    try:
        geom = pin.buildGeomFromUrdfString(robot.model, text, pin.GeometryType.VISUAL, None, dirs)
    except (ValueError, RuntimeError) as exc:
        return pin.GeometryModel(), [*problems, f"{urdf} visuals ({exc})"]
    return geom, problems


def _resolve(filename: str, base: Path, dirs: list[str]) -> Path | None:
    """Where a URDF mesh filename points, or None if no such file exists."""
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        for d in dirs:
            candidate = Path(d) / rest
            if candidate.is_file():
                return candidate
        return None
    path = Path(filename.removeprefix("file://"))
    path = path if path.is_absolute() else base / path
    return path if path.is_file() else None


def _unloadable(path: Path, scale: str | None) -> str | None:
    """Why Pinocchio's mesh loader (coal/assimp) cannot load ``path``, or None if it can."""
    import coal

    try:
        values = [float(v) for v in scale.split()] if scale else []
        coal.MeshLoader().load(str(path), np.array(values if len(values) == 3 else [1.0] * 3))
    except Exception as exc:  # assimp reports many kinds of failures
        first = str(exc).strip().splitlines()
        return "unreadable" + (f": {first[-1]}" if first else "")
    return None


def end_effector_frame(model: pin.Model, name: str | None = None) -> int:
    """Index of the frame whose path is traced.

    Args:
        model: The robot model.
        name: A frame name; default: the last body or operational frame of the model (the tip of
            the last chain in URDF order: ``tip`` for robots/two_link.urdf, ``tool0`` for ur5,
            ``panda_hand_tcp`` for panda).

    Raises:
        ConfigError: ``name`` is not a frame of the model.
    """
    if name is not None:
        if not model.existFrame(name):
            names = [str(f.name) for f in model.frames]
            raise ConfigError(unknown_choice("end-effector frame", name, names))
        return int(model.getFrameId(name))
    kinds = (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
    candidates = [i for i, f in enumerate(model.frames) if i > 0 and f.type in kinds]
    return candidates[-1] if candidates else len(model.frames) - 1
