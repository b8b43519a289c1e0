"""The robot's visual geometry for display, and the frame whose path is traced.

Display never blocks a run: a mesh that is missing, cannot be loaded or lies outside the
robot's folders (``mesh_files``) is dropped (and reported once by the caller), and the arm is
drawn with what loaded.
"""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError, unknown_choice
from ..robot import Robot
from .mesh_files import MeshCopies, RefusedFileError, Trees

__all__ = ["end_effector_frame", "load_visual_model"]

log = logging.getLogger(__name__)


def load_visual_model(robot: Robot, folder: Path) -> tuple[pin.GeometryModel, list[str]]:
    """Build the visual GeometryModel of ``robot`` from checked copies of its meshes.

    Every mesh the URDF names, and every file a mesh names, goes through
    :class:`~tdefx_pin.viewer.mesh_files.MeshCopies` first: only files inside the robot's
    folders are copied into ``folder``, and the model is built from those copies alone (the
    caller keeps ``folder`` until the scene is recorded). URDF material textures, which the
    viewer never shows, are left out.

    Args:
        robot: The loaded robot (its ``urdf_path`` and ``model``).
        folder: An empty private folder for the copies.

    Returns:
        The geometry model and one line per dropped mesh or reference (``"FILE (not found)"``,
        ``"FILE (outside ...)"``, ``"FILE (unreadable: ...)"``, ``"FILE: texture ... dropped
        (...)"``); the list is empty when everything loaded.
    """
    urdf = Path(robot.urdf_path)
    try:
        root = ET.parse(urdf).getroot()
    except (OSError, ET.ParseError) as exc:
        return pin.GeometryModel(), [f"{urdf} ({exc})"]
    for parent in list(root.iter()):
        for child in [c for c in parent if c.tag == "texture"]:
            parent.remove(child)
    trees = Trees.of(urdf)
    copies = MeshCopies(folder)
    problems: list[str] = []
    shown: list[tuple[ET.Element, ET.Element, str, Path, str | None]] = []
    for link in root.iter("link"):
        for visual in list(link.findall("visual")):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            name = mesh.get("filename", "")
            try:
                path, notes = copies.add(name, trees)
            except RefusedFileError as why:
                link.remove(visual)
                problems.append(f"{name} ({why})")
                continue
            problems += [f"{name}: {note}" for note in notes]
            mesh.set("filename", str(path))
            shown.append((link, visual, name, path, mesh.get("scale")))
    try:
        return _build(robot, root), problems
    except (ValueError, RuntimeError) as exc:
        log.debug("visual model of %s failed (%s); checking mesh by mesh", urdf, exc)
    for link, visual, name, path, scale in shown:
        problem = _unloadable(path, scale)
        if problem:
            link.remove(visual)
            problems.append(f"{name} ({problem})")
    try:
        return _build(robot, root), problems
    except (ValueError, RuntimeError) as exc:
        return pin.GeometryModel(), [*problems, f"{urdf} visuals ({exc})"]


def _build(robot: Robot, root: ET.Element) -> pin.GeometryModel:
    """Pinocchio's visual model of a URDF tree whose mesh names are absolute paths."""
    text = ET.tostring(root, encoding="unicode")
    return pin.buildGeomFromUrdfString(robot.model, text, pin.GeometryType.VISUAL, None, [])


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
