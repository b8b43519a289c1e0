"""Routing of ``key=value`` overrides to the controller, scenario or simulation section.

``tdefx-sim --set`` and ``tdefx-sweep --set/--vary`` share this: a key is looked up among the
controller's parameters, then the scenario's, then the simulation settings, then the robot's
properties (:data:`tdefx_pin.robot.ROBOT_PARAMS`, e.g. ``armature``), and an unknown key
is an error that lists the valid ones. Values may be strings (from the command line) or
already-parsed numbers and tuples (from a sweep); controller and scenario values are validated
later by their :class:`~tdefx_pin.parameters.ParamSpec`, simulation values by
:class:`~tdefx_pin.settings.SimulationSettings`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from .exceptions import ConfigError, unknown_choice
from .parameters import parse_value
from .robot import ROBOT_PARAMS
from .scenarios import SCENARIO_PARAMS
from .settings import SimulationSettings, integer_setting

__all__ = [
    "LOCK_HELP",
    "SECTIONS",
    "ascii_float",
    "lock_names",
    "parse_assignment",
    "route_overrides",
    "split_sets",
    "valid_keys",
]

#: The help of ``--lock`` (tdefx-sim and tdefx-sweep).
LOCK_HELP = (
    "lock these joints at their home value (reduced model); repeatable, each J1,J2 or one name "
    "(write a comma inside a name as \\, and a backslash as \\\\); --lock '' unlocks the "
    "default locks (e.g. panda's fingers)"
)

#: The sections an override can land in, in lookup order.
SECTIONS: tuple[str, ...] = ("controller", "scenario", "simulation", "robot")


def valid_keys(controller_keys: Iterable[str]) -> dict[str, str]:
    """Every key an override may name, mapped to its section (controller keys win)."""
    out: dict[str, str] = {}
    for section, keys in (
        ("controller", controller_keys),
        ("scenario", (s.name for s in SCENARIO_PARAMS)),
        ("simulation", SimulationSettings.__dataclass_fields__),
        ("robot", (s.name for s in ROBOT_PARAMS)),
    ):
        for key in keys:
            out.setdefault(key, section)
    return out


def setting_section(key: str) -> str | None:
    """The section other than the controller's whose setting is named ``key``, or None.

    A law's parameter of that name would capture the setting's flag and ``--set`` key (a
    controller's keys win, :func:`valid_keys`), so a declaration of one is refused
    (:meth:`tdefx_pin.controllers.Controller.__init__`).
    """
    return valid_keys(()).get(key)


def ascii_float(text: str, what: str = "value") -> float:
    """``float(text)`` for ASCII numerals only (``float`` also reads ``"١"`` and ``"１"``).

    Raises:
        ConfigError: Not a number written in ASCII.
    """
    return float(_ascii_number(text, what, float, "a number"))


def _ascii_number(text: str, what: str, kind: type[float], noun: str) -> float:
    if not text.isascii():
        raise ConfigError(f"{what}: {text!r} is not {noun}; write numbers with ASCII digits 0-9")
    try:
        return kind(text)
    except ValueError:
        raise ConfigError(f"{what}: {text!r} is not {noun}") from None


def parse_assignment(item: str, flag: str = "--set") -> tuple[str, str]:
    """Split ``"key=value"`` into its stripped key and its value text."""
    if not isinstance(item, str):
        raise ConfigError(f"{flag} expects KEY=VALUE text, got {type(item).__name__} {item!r:.60}")
    key, sep, value = item.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError(f"{flag} expects KEY=VALUE, got {item!r}")
    return key, value


def route_overrides(
    pairs: Iterable[tuple[str, Any]], controller_keys: Sequence[str], flag: str = "--set"
) -> dict[str, dict[str, Any]]:
    """Sort ``(key, value)`` pairs into the sections of :data:`SECTIONS` (``{"controller": ...}``).

    Simulation values given as text are parsed here (one number each, an ``int`` for integer
    settings, read by :func:`~tdefx_pin.settings.integer_setting` as ``--seed`` and
    ``--config`` are); other values are passed on as given.

    Raises:
        ConfigError: For an unknown key (naming the valid ones) or a malformed simulation value.
    """
    sections = valid_keys(controller_keys)
    out: dict[str, dict[str, Any]] = {s: {} for s in SECTIONS}
    for key, value in pairs:
        section = sections.get(key)
        if section is None:
            raise ConfigError(unknown_choice(f"{flag} key", key, sections))
        if section == "simulation":
            value = _simulation_value(key, value, flag)
        out[section][key] = value
    return out


def _simulation_value(key: str, value: Any, flag: str) -> Any:
    field_type = SimulationSettings.__dataclass_fields__[key].type
    if field_type == "str":
        return str(value)
    if field_type == "int":  # text or a sweep's number: the one reading of integer settings
        return integer_setting(key, value)
    v = parse_value(value, f"{flag} {key}") if isinstance(value, str) else value
    if isinstance(v, (tuple, list)):
        raise ConfigError(f"{flag} {key} takes one value, got {value!r}")
    return v


def split_sets(
    items: Sequence[str], controller_keys: Sequence[str], flag: str = "--set"
) -> dict[str, dict[str, Any]]:
    """Route ``["key=value", ...]`` command-line items (see :func:`route_overrides`)."""
    return route_overrides((parse_assignment(i, flag) for i in items), controller_keys, flag)


def lock_names(values: Sequence[str] | None) -> tuple[str, ...] | None:
    r"""The joint names of the ``--lock`` flags given (``None``: no ``--lock``, the defaults).

    Each value is a comma-separated list of names, stripped; ``\,`` is a comma inside a name
    and ``\\`` a backslash (``--lock 'arm\,left'`` locks the joint ``arm,left``). Empty
    names are dropped, so ``--lock ''`` gives ``()``: no joint locked, not even the defaults.

    Raises:
        ConfigError: A backslash before anything but a comma or a backslash.
    """
    if values is None:
        return None
    names: list[str] = []
    for value in values:
        name, chars = "", iter(value)
        for ch in chars:
            if ch == "\\":
                nxt = next(chars, "")
                if nxt not in (",", "\\"):
                    raise ConfigError(
                        f"--lock {value!r}: a backslash escapes a comma or a backslash only "
                        "(write a comma inside a joint name as \\,)"
                    )
                name += nxt
            elif ch == ",":
                names.append(name)
                name = ""
            else:
                name += ch
        names.append(name)
    return tuple(n.strip() for n in names if n.strip())
