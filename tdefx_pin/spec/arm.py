"""The arm of a run: load it with its ``[robot]`` table and locks, and name it for a spec."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError, unknown_choice
from ..robot import Robot, load_robot
from ..sidecar import ROBOT_KEYS
from ..wording import label
from .data import RobotSpec, RunSpec

__all__ = ["load_run_robot", "load_spec_robot", "parse_lock", "robot_spec_of"]


def parse_lock(text: str | Sequence[str] | None, what: str = "--lock") -> tuple[str, ...] | None:
    """``"j1,j2"`` (or a list of names) as a tuple; ``None`` stays ``None`` (the default locks).

    Raises:
        ConfigError: A name that is not text, or a joint named twice.
    """
    if text is None:
        return None
    items = text.split(",") if isinstance(text, str) else list(text)
    names = []
    for item in items:
        if not isinstance(item, str):
            raise ConfigError(f"{what} takes joint names, got {item!r}")
        if item.strip():
            names.append(item.strip())
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ConfigError(f"{what} names joint {twice[0]!r} twice; name each joint once")
    return tuple(names)


def load_run_robot(
    source: str | Path,
    config: Mapping[str, Mapping[str, Any]] | None = None,
    lock: Sequence[str] | None = None,
) -> Robot:
    """Load the arm with the ``--config`` file's ``[robot]`` table and ``--lock`` applied.

    ``lock`` (the flag) wins over the config's ``lock``, which wins over the sidecar's.

    Raises:
        ConfigError: An unknown ``[robot]`` key or a malformed lock list.
        RobotLoadError: The robot cannot be loaded (or a bad gravity/armature value).
    """
    table = dict((config or {}).get("robot", {}))
    for key in table:
        if key not in ROBOT_KEYS:
            what = label("[robot] key in --config", "config= [robot] key")
            raise ConfigError(unknown_choice(what, key, ROBOT_KEYS))
    if lock is None and "lock" in table:
        lock = parse_lock(_lock_list(table["lock"]), "[robot] lock")
    elif lock is not None:
        lock = parse_lock(_lock_names(lock), label("--lock", "lock="))
    return load_robot(source, gravity=table.get("gravity"), armature=table.get("armature"),
                      lock=lock)  # fmt: skip


def _lock_names(lock: Any) -> list[Any]:
    """``lock=`` as a list: one name alone is one joint (as ``load_robot`` takes it).

    Its items are checked by :func:`parse_lock`.

    Raises:
        ConfigError: Neither a name nor a list or tuple of them.
    """
    if isinstance(lock, str):
        return [lock]
    if not isinstance(lock, (list, tuple)):
        what = label("--lock", "lock=")
        raise ConfigError(f"{what} takes joint names (e.g. ['joint1']), got {lock!r:.60}")
    return list(lock)


def _lock_list(value: Any) -> list[Any]:
    if isinstance(value, str) or not isinstance(value, (list, tuple)):
        raise ConfigError(f"[robot] lock must be a list of joint names, got {value!r}")
    return list(value)


def robot_spec_of(robot: Robot) -> RobotSpec:
    """What ``robot`` is, in a form :func:`load_spec_robot` rebuilds exactly."""
    source = str(robot.source)
    if Path(source).expanduser().resolve() == Path(robot.urdf_path).resolve():
        source = str(Path(robot.urdf_path).resolve())
    full = robot.full_model if robot.full_model is not None else robot.model
    return RobotSpec(
        source=source,
        lock=tuple(robot.locked),
        gravity=float(-robot.model.gravity.linear[2]),
        armature=tuple(float(a) for a in full.armature),
    )


def load_spec_robot(spec: RunSpec | RobotSpec, urdf_bytes: bytes | None = None) -> Robot:
    """Load the arm of ``spec`` with its recorded locks, gravity and armature.

    ``urdf_bytes``: the URDF's text, read and checked by the caller (``--rerun``), parsed
    instead of reading the file again (:func:`~tdefx_pin.robot.load_robot`).
    """
    r = spec.robot if isinstance(spec, RunSpec) else spec
    return load_robot(r.source, gravity=r.gravity, armature=list(r.armature), lock=r.lock,
                      urdf_bytes=urdf_bytes)  # fmt: skip
