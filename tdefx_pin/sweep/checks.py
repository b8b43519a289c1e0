"""The checks a :class:`~tdefx_pin.sweep.SweepSpec` passes when it is built (before any run).

Types first (a notebook's ``SweepSpec("two_link", "alpha=1,2")`` is one
:class:`~tdefx_pin.exceptions.ConfigError` saying what fits, not an ``AttributeError`` later),
then every key: an axis, ``sets`` or ``simulation`` key that no run could take is refused here,
once, with "Did you mean", not per run once the sweep is planned. ``simulation`` takes the
simulation settings only (and lists only those as choices). The messages name the keyword
arguments from Python and the flags under ``tdefx-sweep`` (:mod:`tdefx_pin.wording`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from ..exceptions import ConfigError, unknown_choice
from ..wording import label

if TYPE_CHECKING:
    from .runner import SweepSpec

__all__ = ["check_sweep_spec", "simulation_keys"]


def _kind(value: Any) -> str:
    """``value``'s type and a short repr of it, for a message."""
    text = repr(value)
    return f"{type(value).__name__} {text if len(text) <= 60 else text[:57] + '...'}"


def simulation_keys() -> tuple[str, ...]:
    """The keys of ``SweepSpec(simulation=...)``: the settings but ``seed`` (the sweep's own)."""
    from ..settings import SimulationSettings

    return tuple(k for k in SimulationSettings.__dataclass_fields__ if k != "seed")


def check_sweep_spec(spec: SweepSpec) -> None:
    """Refuse a :class:`~tdefx_pin.sweep.SweepSpec` no sweep could run, before anything runs.

    Raises:
        ConfigError: A field of the wrong type, an unknown controller or scenario, an unknown
            axis / ``sets`` / ``simulation`` key, ``seed`` varied or set (``sets`` or
            ``config``'s ``[simulation]``), a setting both ``sets`` and ``simulation`` give
            two values, a key both varied
            and fixed, or a bad ``samples`` / ``seed`` / run count.
    """
    _check_types(spec)
    from ..controllers import load_controller_class
    from ..scenarios import parse_scenario_names
    from .spec import layout

    cls = load_controller_class(spec.controller)
    parse_scenario_names(spec.scenario)
    layout(spec.axes, spec.samples, spec.seed)
    _check_keys(spec, cls)


def _check_types(spec: SweepSpec) -> None:
    """Each field of ``spec`` of the type it takes."""
    from .spec import Axis

    if not isinstance(spec.robot, (str, os.PathLike)):
        raise ConfigError(f"SweepSpec takes the robot as a URDF path or an example-robot-data "
                          f"name (each run loads it), got {_kind(spec.robot)}")  # fmt: skip
    axes = spec.axes
    if (
        isinstance(axes, (str, Axis))
        or not isinstance(axes, Sequence)
        or not all(isinstance(a, Axis) for a in axes)
    ):
        raise ConfigError("SweepSpec takes axes as a list of parse_axis(...) axes, e.g. "
                          f"[parse_axis('alpha=0.5,0.6')], got {_kind(axes)}")  # fmt: skip
    for name in ("controller", "scenario"):
        if not isinstance(getattr(spec, name), str):
            raise ConfigError(f"SweepSpec takes {name} as a name (text), got "
                              f"{_kind(getattr(spec, name))}")  # fmt: skip
    for name in ("sets", "simulation", "config"):
        if not isinstance(getattr(spec, name), Mapping):
            raise ConfigError(f"SweepSpec takes {name} as a dict, got "
                              f"{_kind(getattr(spec, name))}")  # fmt: skip
    if not isinstance(spec.keep_series, bool):
        raise ConfigError(f"SweepSpec takes keep_series as True or False, got "
                          f"{_kind(spec.keep_series)}")  # fmt: skip
    for name in ("reference", "profile"):
        if getattr(spec, name) is not None and not isinstance(getattr(spec, name), str):
            raise ConfigError(f"SweepSpec takes {name} as a name (text) or None, got "
                              f"{_kind(getattr(spec, name))}")  # fmt: skip
    lock = spec.lock
    if lock is not None and (isinstance(lock, str) or not isinstance(lock, Sequence)
                             or not all(isinstance(j, str) for j in lock)):  # fmt: skip
        raise ConfigError(f"SweepSpec takes lock as a list of joint names (e.g. ['j1', 'j2']) "
                          f"or None, got {_kind(lock)}")  # fmt: skip


def _check_keys(spec: SweepSpec, cls: type) -> None:
    """Every axis, ``sets`` and ``simulation`` key names a setting a run takes."""
    from ..overrides import valid_keys
    from ..spec.resolve import check_config, override_keys, refuse_flag_conflicts

    check_config(spec.config)
    keys = valid_keys(override_keys((cls,)))
    choices = [k for k in keys if k != "seed"]  # every run's seed comes from the sweep's
    varied = [k for a in spec.axes for k in a.keys]
    for key in varied:
        if key not in keys:
            raise ConfigError(unknown_choice(label("--vary key", "axis key"), key, choices))
    for key in spec.sets:
        if key not in keys:
            raise ConfigError(unknown_choice(label("--set key", "sets= key"), key, choices))
    allowed = simulation_keys()
    for key in spec.simulation:
        if key not in allowed:
            hint = "; the sweep's seed= sets every run's seed" if key == "seed" else ""
            raise ConfigError(unknown_choice("simulation= key", key, allowed) + hint)
    config_seed = (spec.config.get("simulation") or {}).get("seed")
    if config_seed is not None:  # given to this sweep, as --set seed= is: refused alike
        raise ConfigError(label(
            f"the sweep derives every run's seed from --seed; --config sets [simulation] "
            f"seed = {config_seed!r}: drop it and give --seed (--samples N for repetitions)",
            f"the sweep derives every run's seed from its seed=; config= sets "
            f"['simulation']['seed'] = {config_seed!r}: drop it and give seed= (samples=N "
            "for repetitions)"))  # fmt: skip
    if "seed" in varied or "seed" in spec.sets:
        raise ConfigError(label(
            "the sweep derives every run's seed from --seed; use --samples N for repetitions "
            "instead of varying or setting 'seed'",
            "the sweep derives every run's seed from its seed=; use samples=N for repetitions "
            "instead of varying or setting 'seed'"))  # fmt: skip
    refuse_flag_conflicts(spec.sets, spec.simulation, "simulation=")
    for fixed, where in ((spec.sets, label("--set", "sets=")),
                         (spec.simulation, label("a common flag", "simulation="))):  # fmt: skip
        both = [k for k in varied if k in fixed]
        if both:
            raise ConfigError(f"{both[0]!r} is both varied ({label('--vary', 'an axis')}) and "
                              f"given by {where}; drop one")  # fmt: skip
