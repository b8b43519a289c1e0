"""The robot's sidecar ``<stem>.toml``: read here and nowhere else.

Its ``[robot]`` table (``gravity``, ``armature``, ``lock``) is applied by
:func:`tdefx_pin.load_robot` when the arm loads (:func:`sidecar_robot_table`); its other
sections are run settings, layer 2 of :func:`tdefx_pin.spec.resolve_spec`
(:func:`robot_sidecar`). Below the robot and the run specification: it imports neither.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .toml_files import check_keys, read_toml

if TYPE_CHECKING:
    from .robot import Robot

__all__ = ["ROBOT_KEYS", "robot_sidecar", "sidecar_file", "sidecar_robot_table"]

log = logging.getLogger(__name__)

#: Keys of a ``[robot]`` table (sidecar or ``--config``).
ROBOT_KEYS: tuple[str, ...] = ("gravity", "armature", "lock")


def sidecar_file(urdf_path: str | Path) -> Path | None:
    """The sidecar ``<stem>.toml`` beside a ``.urdf`` file, or ``None`` (nothing by that name).

    Anything at that name counts, a dangling link included (``lstat``, which opens nothing):
    a FIFO, device, directory or broken link there is then refused when the sidecar is read
    (:func:`tdefx_pin.toml_files.read_bounded`), never skipped without a word, since the
    sidecar carries the arm's gravity, armature and initial state.
    """
    path = Path(urdf_path)
    if path.suffix.lower() != ".urdf":
        return None
    toml = path.with_suffix(".toml")
    try:
        os.lstat(toml)
    except FileNotFoundError:
        return None
    except OSError:
        pass  # e.g. a folder that cannot be searched: reading it says why
    return toml


def _read_sidecar(
    path: Path, follow: bool = True
) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """A sidecar's ``[robot]`` table (keys checked) and its other sections, as written."""
    sections = read_toml(path, "robot sidecar", follow)
    table = sections.pop("robot", {})
    check_keys(table, ROBOT_KEYS, f"[robot] key in {path.name}")
    return table, sections


def sidecar_robot_table(path: Path | None, follow: bool = True) -> dict[str, Any]:
    """The ``[robot]`` table (``gravity``, ``armature``, ``lock``) of a sidecar; ``{}`` if none.

    :func:`tdefx_pin.load_robot` applies it to the model; every other section is a run setting,
    read by :func:`robot_sidecar` into the run specification. ``follow=False``: a sidecar that
    is a symbolic link is refused (beside a URDF from outside: a ``--rerun``'s).

    Raises:
        ConfigError: The file is not valid TOML, or has an unknown section or ``[robot]`` key.
    """
    if path is None:
        return {}
    table, _ = _read_sidecar(path, follow)
    log.info("read robot sidecar %s", path)
    return table


def robot_sidecar(robot: Robot) -> dict[str, dict[str, Any]]:
    """The sidecar's run settings for ``robot`` (a fresh dict; ``{}`` without a sidecar).

    Every section but ``[robot]`` (``initial``, ``reference``, ``simulation``, ``controller``,
    ``scenario``), with each per-joint list of the URDF's length reduced to the joints left
    unlocked. This is layer 2 of :func:`tdefx_pin.spec.resolve_spec`, and what
    :func:`tdefx_pin.simulate` and :func:`tdefx_pin.make_controller` use for what their caller
    does not give.

    Raises:
        ConfigError: The sidecar is not valid TOML or has an unknown section.
    """
    path = getattr(robot, "sidecar", None)
    if path is None:
        return {}
    _, sections = _read_sidecar(Path(path))
    full = robot.full_model if robot.full_model is not None else robot.model
    if full is robot.model or not robot.locked:
        return sections
    kept = [full.joints[full.getJointId(n)].idx_v for n in robot.joint_names]
    return {k: _drop_locked(v, kept, full.nv) for k, v in sections.items()}


def _drop_locked(obj: Any, kept: Sequence[int], n_full: int) -> Any:
    """Reduce every per-joint list of a sidecar (length = URDF DOF) to the unlocked joints."""
    if isinstance(obj, dict):
        return {k: _drop_locked(v, kept, n_full) for k, v in obj.items()}
    if isinstance(obj, list):
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in obj)
        if numeric and len(obj) == n_full:
            return [obj[i] for i in kept]
        return [_drop_locked(v, kept, n_full) for v in obj]
    return obj
