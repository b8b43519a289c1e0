r"""Real-arm profiles shipped with the package: sourced values that make a URDF arm a real one.

A profile is a TOML file ``<arm>_<name>.toml`` in this folder. ``[profile]`` names the arm it
is for (``robot``, an example-robot-data name), its ``name`` (``tdefx-sim panda --profile
real``), a one-line ``description`` and the scenario ``components`` its values need (e.g.
``friction``, added to the run's scenario) and the ``joints`` its per-joint lists are for, in
order (a list's values are mapped onto a run's joints by these names; a file with a per-joint
list needs them, and each list has one value per joint named). Every other table is a
section of run settings (``[robot]``, ``[scenario]``, ``[simulation]``) whose keys are tables of
a ``value`` and its ``source`` ("assumed: why" where nothing is published)::

    [robot.armature]
    value = 0.1
    source = "MuJoCo Menagerie franka_emika_panda/panda.xml: <joint armature=\\"0.1\\">"

An entry whose value counts control periods of the profile's own ``simulation.dt`` (a
latency, ``sensor_delay``) says ``per_period = true``: it stands for a duration, so a run at
another ``dt`` takes :func:`periods_at` of it (the same duration in that run's periods) and
records the conversion (``spec.profile.values``: ``converted``, ``used``).

In :func:`tdefx_pin.spec.resolve_spec` a profile is the layer just above the built-in
defaults: the sidecar, ``--config``, ``--set`` and ``--vary`` override any of its values. The
values are checked by the declarations (ParamSpec) of the keys they set, like any other layer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError
from ..toml_files import parse_toml_bytes, read_bounded
from ..wording import label

__all__ = ["PROFILE_DIR", "Profile", "list_profiles", "load_profile", "periods_at"]

#: Where the shipped profiles are.
PROFILE_DIR = Path(__file__).resolve().parent
#: Sections a profile may set.
_SECTIONS = ("robot", "scenario", "simulation")
_MAX_BYTES = 100_000


def periods_at(value: float, profile_dt: float, dt: float) -> int:
    """A profile's ``value`` control periods of ``profile_dt`` [s] as periods of ``dt`` [s].

    The nearest whole number of periods of ``dt`` to the duration ``value·profile_dt``
    (halves up), and at least one if ``value`` > 0: a latency stays a latency. ``value`` itself
    when the periods are equal.
    """
    if dt == profile_dt or value <= 0:
        return int(value)
    return max(1, math.floor(value * profile_dt / dt + 0.5))


@dataclass(frozen=True)
class Profile:
    """One real-arm profile.

    Attributes:
        robot: The arm it is for (example-robot-data name).
        name: Its name (``--profile NAME``).
        description: One line.
        components: Scenario components its values need (added to the run's scenario).
        joints: The joints its per-joint lists are for, in their order.
        sections: ``{section: {key: value}}``, the run settings it sets.
        sources: ``{section.key: source}``, where each value comes from.
        per_period: The ``section.key`` whose values count periods of the profile's
            ``simulation.dt`` (``per_period = true``, converted by :func:`periods_at`).
    """

    robot: str
    name: str
    description: str
    components: tuple[str, ...]
    joints: tuple[str, ...]
    sections: dict[str, dict[str, Any]]
    sources: dict[str, str]
    per_period: frozenset[str] = frozenset()

    def record(self) -> dict[str, Any]:
        """What ``summary.json`` records under ``spec.profile``: every value with its source."""
        values = {f"{s}.{k}": {"value": v, "source": self.sources[f"{s}.{k}"]}
                  for s, table in self.sections.items() for k, v in table.items()}  # fmt: skip
        for key in self.per_period:
            values[key]["per_period"] = True
        return {"name": self.name, "robot": self.robot, "description": self.description,
                "components": list(self.components), "values": values}  # fmt: skip


def _files() -> list[Path]:
    return sorted(p for p in PROFILE_DIR.glob("*.toml") if p.is_file() and not p.is_symlink())


def _read(path: Path) -> Profile:
    """Parse one profile file (the shipped files are checked by the tests)."""
    data = parse_toml_bytes(read_bounded(path, _MAX_BYTES, "profile"), path.name, "profile")
    head = data.pop("profile", {})
    sections: dict[str, dict[str, Any]] = {}
    sources: dict[str, str] = {}
    per_period: set[str] = set()
    for section, table in data.items():
        if section not in _SECTIONS or not isinstance(table, dict):
            raise ConfigError(f"profile {path.name}: unknown section [{section}]")
        for key, entry in table.items():
            if not (isinstance(entry, dict) and {"value", "source"} <= set(entry)
                    and set(entry) <= {"value", "source", "per_period"}
                    and entry.get("per_period", True) is True
                    and isinstance(entry["source"], str) and entry["source"].strip()):  # fmt: skip
                raise ConfigError(f"profile {path.name}: [{section}.{key}] needs a value and "
                                  "a non-empty source (per_period: true, if given)")  # fmt: skip
            if entry.get("per_period"):
                per_period.add(f"{section}.{key}")
            sections.setdefault(section, {})[key] = entry["value"]
            sources[f"{section}.{key}"] = entry["source"]
    if per_period and "dt" not in sections.get("simulation", {}):
        raise ConfigError(f"profile {path.name}: per_period values count periods of its "
                          "[simulation.dt], which it does not give")  # fmt: skip
    joints = tuple(str(j) for j in head.get("joints", ()))
    _check_per_joint_lists(path.name, sections, joints)
    return Profile(str(head.get("robot", "")), str(head.get("name", "")),
                   str(head.get("description", "")), tuple(head.get("components", ())),
                   joints, sections, sources, frozenset(per_period))  # fmt: skip


def _check_per_joint_lists(
    file: str, sections: dict[str, dict[str, Any]], joints: tuple[str, ...]
) -> None:
    """Refuse a per-joint list without ``[profile] joints`` or of another length than it.

    A list is mapped onto a run's joints by the names of ``[profile] joints``; without them
    a list would fall on whichever joints the run moves, in their order, and a run with
    other joints locked would take another joint's values.

    Raises:
        ConfigError: Naming the file, the entry and ``[profile] joints``.
    """
    for section, table in sections.items():
        for key, value in table.items():
            if not isinstance(value, list):
                continue
            if not joints:
                raise ConfigError(
                    f"profile {file}: [{section}.{key}] is a per-joint list ({len(value)} "
                    'values) but [profile] has no joints: add joints = ["...", ...] naming '
                    "the joints its lists are for, in order (lists are mapped onto a run's "
                    "joints by these names), or give one number for every joint"
                )
            if len(value) != len(joints):
                raise ConfigError(
                    f"profile {file}: [{section}.{key}] has {len(value)} values but "
                    f"[profile] joints names {len(joints)}: give one value per joint named "
                    "there, in that order, or one number for every joint"
                )


def list_profiles() -> list[Profile]:
    """Every shipped profile, by arm then name."""
    return [_read(p) for p in _files()]


def load_profile(name: str, robot: str) -> Profile:
    """The profile ``name`` (``real``, or its file stem ``panda_real``) of the arm ``robot``.

    Raises:
        ConfigError: No such profile, or one for another arm (the message lists them).
    """
    profiles = list_profiles()
    matching = [p for p in profiles if name in (p.name, f"{p.robot}_{p.name}")]
    for p in matching:
        if p.robot == robot:
            return p
    if matching:
        arms = ", ".join(sorted({p.robot for p in matching}))
        raise ConfigError(f"profile {name!r} is for {arms}, not {robot!r}; give one of those arms "
                          f"or drop {label('--profile', 'profile=')} ({_see_list()})")  # fmt: skip
    names = {p.name for p in profiles} | {f"{p.robot}_{p.name}" for p in profiles}
    known = ", ".join(sorted(names))
    raise ConfigError(f"unknown profile {name!r}. Valid choices: {known} "
                      f"({_see_list()})")  # fmt: skip


def _see_list() -> str:
    """Where the profiles are listed: ``tdefx-sim --list-profiles`` or ``list_profiles()``."""
    return label("see tdefx-sim --list-profiles", "see tdefx_pin.profiles.list_profiles()")
