"""The robot's sidecar ``<stem>.toml``: read here and nowhere else.

Its ``[robot]`` table (``gravity``, ``armature``, ``lock``) is applied by
:func:`tdefx_pin.load_robot` when the arm loads; its other sections are run settings, layer 2
of :func:`tdefx_pin.spec.resolve_spec` (:func:`robot_sidecar`). The loader reads the file once
(:func:`read_sidecar`) and the robot keeps what it read (:class:`SidecarContents`): the run
settings, the ``[robot]`` table and the SHA-256 a run records are those of the bytes the arm
was built from, never of a second read of a file that may have changed (or become a link)
since. Below the robot and the run specification: it imports neither.
"""

from __future__ import annotations

import copy
import hashlib
import logging
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .toml_files import MAX_TOML_BYTES, check_keys, read_bounded, toml_tables

if TYPE_CHECKING:
    from .robot import Robot

__all__ = [
    "ROBOT_KEYS",
    "SidecarContents",
    "kept_contents",
    "read_sidecar",
    "robot_sidecar",
    "robot_table",
    "sidecar_file",
    "sidecar_robot_table",
]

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


@dataclass(frozen=True)
class SidecarContents:
    """What :func:`read_sidecar` read of a sidecar, in one read of its bytes.

    Attributes:
        path: The file read.
        robot: Its ``[robot]`` table (keys checked; ``{}`` without one).
        sections: Its other sections (run settings), as written.
        sha256: SHA-256 (hex) of the bytes parsed.
    """

    path: Path
    robot: dict[str, Any]
    sections: dict[str, dict[str, Any]]
    sha256: str


def read_sidecar(path: Path, follow: bool = True) -> SidecarContents:
    """Read the sidecar ``path`` once (bounded): its tables and the digest of its bytes.

    ``follow=False``: a sidecar that is a symbolic link is refused (beside a URDF from outside:
    a ``--rerun``'s).

    Raises:
        ConfigError: Not a regular file, too large, not valid TOML, or an unknown section or
            ``[robot]`` key.
    """
    raw = read_bounded(path, MAX_TOML_BYTES, "robot sidecar", follow)
    sections = toml_tables(raw, path, "robot sidecar")
    table = sections.pop("robot", {})
    check_keys(table, ROBOT_KEYS, f"[robot] key in {path.name}")
    log.info("read robot sidecar %s", path)
    return SidecarContents(Path(path), table, sections, hashlib.sha256(raw).hexdigest())


def sidecar_robot_table(path: Path | None, follow: bool = True) -> dict[str, Any]:
    """The ``[robot]`` table (``gravity``, ``armature``, ``lock``) of a sidecar; ``{}`` if none.

    :func:`tdefx_pin.load_robot` applies it to the model; every other section is a run setting,
    read by :func:`robot_sidecar` into the run specification. ``follow``: as
    :func:`read_sidecar`.

    Raises:
        ConfigError: The file is not valid TOML, or has an unknown section or ``[robot]`` key.
    """
    return {} if path is None else read_sidecar(path, follow).robot


def kept_contents(robot: Robot) -> SidecarContents | None:
    """What the loader read of ``robot``'s sidecar, if it is of the file ``robot.sidecar`` names.

    ``None`` without a sidecar, for a robot built otherwise, or for one whose ``sidecar`` names
    another file than its loader read (a copy made with :func:`dataclasses.replace`).
    """
    contents = getattr(robot, "sidecar_contents", None)
    path = getattr(robot, "sidecar", None)
    if contents is None or path is None or contents.path != Path(path):
        return None
    return contents


def _contents(robot: Robot) -> SidecarContents | None:
    """What the loader read of ``robot``'s sidecar (:func:`kept_contents`), else read now."""
    path = getattr(robot, "sidecar", None)
    if path is None:
        return None
    return kept_contents(robot) or read_sidecar(Path(path))


def robot_table(robot: Robot) -> dict[str, Any]:
    """The ``[robot]`` table of ``robot``'s sidecar as the loader read it (a copy; ``{}``)."""
    contents = _contents(robot)
    return {} if contents is None else copy.deepcopy(contents.robot)


def robot_sidecar(robot: Robot) -> dict[str, dict[str, Any]]:
    """The sidecar's run settings for ``robot`` (a fresh dict; ``{}`` without a sidecar).

    From what the loader read (:attr:`tdefx_pin.robot.Robot.sidecar_contents`), not a new read.

    Every section but ``[robot]`` (``initial``, ``reference``, ``simulation``, ``controller``,
    ``scenario``), with each per-joint list of the URDF's length reduced to the joints left
    unlocked. This is layer 2 of :func:`tdefx_pin.spec.resolve_spec`, and what
    :func:`tdefx_pin.simulate` and :func:`tdefx_pin.make_controller` use for what their caller
    does not give.

    Raises:
        ConfigError: The sidecar is not valid TOML or has an unknown section.
    """
    contents = _contents(robot)
    if contents is None:
        return {}
    sections = copy.deepcopy(contents.sections)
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
