"""Resolving the layers of settings into a :class:`~tdefx_pin.spec.RunSpec`: the only place.

:func:`resolve_spec` layers the defaults, a profile, the sidecar, ``--config``, a Python call
(:func:`resolve_call`), ``--set``, the flags, ``--vary`` and a seed (see :mod:`tdefx_pin.spec`);
each merged table becomes values in :mod:`.values` (the arm's defaults, the scaled
coefficients, the generic reference and a proposed TDE gain ᾱ, come from
:mod:`tdefx_pin.arm_defaults`). :func:`make_controller` builds a controller with the values
a run on a given robot resolves.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..api_checks import check_poses
from ..arm_defaults import scaled_scenario_params
from ..controllers import (
    Controller,
    check_controller_table,
    controller_name,
    load_controller_class,
)
from ..exceptions import ConfigError
from ..frames import joint_units
from ..overrides import ascii_float, parse_assignment, route_overrides
from ..profiles import Profile, load_profile, periods_at
from ..references import Reference
from ..robot import Robot, is_urdf_path
from ..scenarios import (
    PAPER_COEFFICIENTS,
    SCENARIOS,
    Scenario,
    parse_scenario_names,
    used_params,
)
from ..settings import INTEGER_SETTINGS, SimulationSettings, integer_setting
from ..sidecar import robot_sidecar, robot_table
from ..toml_files import check_sections
from ..wording import label
from .arm import load_run_robot, robot_spec_of
from .data import FrozenDict, RobotSpec, RunSpec, controller_ref, freeze, thaw
from .values import (
    controller_values,
    initial_state,
    merged,
    model_sample,
    reference_and_start,
    scenario_values,
    with_robot_values,
)

log = logging.getLogger(__name__)

__all__ = [
    "CallLayer",
    "adopt_resolved",
    "build_controller",
    "callers_params",
    "check_config",
    "make_controller",
    "marked_profile",
    "marks_before_lengthened",
    "override_keys",
    "profile_record",
    "refuse_flag_conflicts",
    "resolve_call",
    "resolve_spec",
    "sidecar_reference",
]


def override_keys(classes: Sequence[type[Controller]]) -> list[str]:
    """Controller keys an override may name: ``key`` and ``name.key`` of each class."""
    keys = []
    for cls in classes:
        own = controller_name(cls)
        for p in cls.PARAMS:
            keys += [p.name, f"{own}.{p.name}"]
    return list(dict.fromkeys(keys))


def _routed(
    values: Sequence[str] | Mapping[str, Any] | None, keys: Sequence[str], flag: str
) -> dict[str, dict[str, Any]]:
    if isinstance(values, (str, bytes)):  # iterated, it would be one item per character
        raise ConfigError(f"{flag} takes a list of 'KEY=VALUE' items or a dict, got the text "
                          f"{values!r:.60}: write {flag}[{values!r:.60}]")  # fmt: skip
    if not values:
        return {}
    if not isinstance(values, (Mapping, Sequence)):
        raise ConfigError(f"{flag} takes a list of 'KEY=VALUE' items or a dict, got "
                          f"{type(values).__name__} {values!r:.60}")  # fmt: skip
    pairs = (
        values.items()
        if isinstance(values, Mapping)
        else (parse_assignment(i, flag) for i in values)
    )
    return route_overrides(pairs, keys, flag)


def resolve_spec(
    robot: Robot | str | Path,
    *,
    controller: str | type[Controller] = "tdefxfsmc",
    scenario: str = "uncertain",
    config: Mapping[str, Mapping[str, Any]] | None = None,
    api: Mapping[str, Mapping[str, Any]] | None = None,
    sets: Sequence[str] | Mapping[str, Any] | None = None,
    flags: Mapping[str, Any] | None = None,
    vary: Mapping[str, Any] | None = None,
    seed: int | None = None,
    reference: str | None = None,
    lock: Sequence[str] | None = None,
    known: Sequence[str] = (),
    poses: Sequence[np.ndarray] | None = None,
    cache: dict[Any, Any] | None = None,
    profile: str | None = None,
) -> RunSpec:
    """Resolve every layer of one run into a :class:`RunSpec` (the only layering there is).

    Args:
        robot: A robot from :func:`load_run_robot`, or its source (then loaded here with the
            config's ``[robot]`` table and ``lock``).
        controller: Registered name, ``module:Class``, ``path/to/file.py:Class``, or the
            class itself.
        scenario: Scenario name or composition.
        config: Tables of a ``--config`` file (:func:`tdefx_pin.toml_files.read_toml`).
        api: The same tables from a Python call (:func:`resolve_call`: the keyword arguments
            of :func:`tdefx_pin.simulate`, the values set on its controller object), a layer
            over ``config``.
        sets: ``--set`` items (``"key=value"``) or a mapping of them.
        flags: Settings from flags (``duration``, ``dt`` ...), numbers or text; ``None`` skips.
        vary: A sweep run's varied values, by key (the top layer).
        seed: A sweep run's seed, on top of everything.
        reference: Generic reference kind (``--reference``), over any ``[reference]`` table.
        lock: Joints to lock (``--lock``), used only when ``robot`` is a source.
        known: Other controllers of the same invocation (``--compare``), whose keys are valid.
        poses: Configurations [nq] for the TDE stability check and the ᾱ proposal; default:
            sampled (:func:`tdefx_pin.arm_defaults.sample_poses`).
        cache: A dict reused across calls on one robot (its spec, scaled coefficients and ᾱ
            proposals are computed once).
        profile: A real-arm profile of this arm (``"real"``, :mod:`tdefx_pin.profiles`), the
            layer just above the built-in defaults; its scenario components are added.

    Raises:
        ConfigError: Unknown names or keys (a misspelt ``config`` table too), malformed or
            out-of-range values.
    """
    check_config(config)
    if isinstance(robot, (str, Path)):
        robot = load_run_robot(robot, config, lock)
    poses = check_poses(robot, poses)
    cls = load_controller_class(controller) if isinstance(controller, str) else controller
    classes = (cls, *(load_controller_class(k) for k in known))
    if config and "controller" in config:  # a plain key as --set treats it
        check_controller_table(config["controller"], classes, bare="selected")
    given = _given_layers(override_keys(classes), api, sets, flags, vary, seed)
    cache = {} if cache is None else cache
    prof_sections, components, record = _profile_layer(robot, profile, config)
    arm = _arm_of(robot, merged([prof_sections, *given], "robot"), cache)
    choice = _Choice(
        controller=controller_ref(controller), classes=classes,
        scenario=_with_components(scenario, components), reference=reference, poses=poses,
    )  # fmt: skip
    layers = _sections(prof_sections, arm.sidecar, config, given)
    layers[0] = _durations_kept(layers[0], record, merged(layers, "simulation").get("dt"))
    return _resolved(arm, choice, layers, cache, record)


def check_config(config: Mapping[str, Mapping[str, Any]] | None) -> None:
    """Refuse a ``config`` that is not tables of :data:`~tdefx_pin.toml_files.SECTIONS`.

    The same check as a ``--config`` file's (:func:`~tdefx_pin.toml_files.check_sections`):
    a misspelt table would otherwise be ignored and the run use the defaults without a word.
    """
    if config is None:
        return
    if not isinstance(config, Mapping):
        raise ConfigError(f"config= takes a dict of tables such as {{'simulation': "
                          f"{{'duration': 2.0}}}}, got {type(config).__name__} "
                          f"{config!r:.60}")  # fmt: skip
    what = label("section in --config", "config= table")
    not_table = label("--config: [{}] must be a table", "config= table {!r} must be a dict")
    check_sections(config, what, not_table)


@dataclass(frozen=True)
class _Arm:
    """The arm a run resolves on, with what is computed once per arm (kept in the cache).

    Attributes:
        robot: The arm with its ``[robot]`` values applied.
        spec: What it is, as the spec records it.
        scaled: The scenario coefficients scaled to it.
        sidecar: The sections of its sidecar.
    """

    robot: Robot
    spec: RobotSpec
    scaled: Mapping[str, Any]
    sidecar: Mapping[str, Mapping[str, Any]]


@dataclass(frozen=True)
class _Choice:
    """What the run is, besides its layers of values.

    Attributes:
        controller: The controller's reference in the spec (name or ``module:Class``).
        classes: Its class first, then the other controllers of the invocation.
        scenario: The scenario composition, the profile's components added.
        reference: A generic reference kind (``--reference``), or None.
        poses: Configurations [nq] for the TDE check and the ᾱ proposal, or None (sampled).
    """

    controller: str
    classes: tuple[type[Controller], ...]
    scenario: str
    reference: str | None
    poses: Sequence[np.ndarray] | None


def _given_layers(
    keys: Sequence[str],
    api: Mapping[str, Mapping[str, Any]] | None,
    sets: Sequence[str] | Mapping[str, Any] | None,
    flags: Mapping[str, Any] | None,
    vary: Mapping[str, Any] | None,
    seed: int | None,
) -> list[Mapping[str, Any]]:
    """The layers a caller gives, lowest first, each routed to its sections.

    A Python call < ``--set`` < flags < ``--vary`` and the sweep's seed.
    """
    top = _routed(vary, keys, label("--vary", "vary="))
    if seed is not None:
        top.setdefault("simulation", {})["seed"] = seed
    if flags is not None and not isinstance(flags, Mapping):
        raise ConfigError(f"flags= takes a dict of settings such as {{'duration': 2.0}}, got "
                          f"{type(flags).__name__} {flags!r:.60}")  # fmt: skip
    given_flags = {k: v for k, v in (flags or {}).items() if v is not None}
    routed_sets = _routed(sets, keys, label("--set", "sets="))
    routed_flags = _routed(given_flags, keys, label("--set", "flags="))
    shown_flags = {k: v for k, v in given_flags.items() if k in routed_flags.get("simulation", {})}
    refuse_flag_conflicts(_as_given(sets, routed_sets.get("simulation", {})), shown_flags)
    return [dict(api or {}), routed_sets, routed_flags, top]


def _as_given(
    sets: Sequence[str] | Mapping[str, Any] | None, routed: Mapping[str, Any]
) -> dict[str, Any]:
    """The ``routed`` keys of ``sets`` with their values as given (``dt=2e-4``, not 0.0002)."""
    if isinstance(sets, Mapping):
        return {k: sets.get(k, v) for k, v in routed.items()}
    given = dict(parse_assignment(item) for item in sets or ())  # checked when routed
    return {k: given[k].strip() if k in given else v for k, v in routed.items()}


def refuse_flag_conflicts(
    sets: Mapping[str, Any], flags: Mapping[str, Any], keyword: str = "flags="
) -> None:
    """Refuse a setting a flag and ``--set`` both give, with two values (neither wins silently).

    ``sets``, ``flags``: simulation settings by name (numbers, or text as the command line
    gives); ``keyword``: how a Python caller passed ``flags``. The same value twice
    (``--seed 5 --set seed=5``, ``--duration 2 --set duration=2.0``) is one value and passes.

    Raises:
        ConfigError: Naming both and how to fix it; a malformed value, as the run would.
    """
    for key, flag_value in flags.items():
        if key not in sets or _setting(key, sets[key]) == _setting(key, flag_value):
            continue
        flag = f"--{key.replace('_', '-')}"
        raise ConfigError(label(
            f"{flag} {flag_value} and --set {key}={sets[key]} give {key} two values; give "
            f"it once ({flag} or --set)",
            f"{keyword}{{{key!r}: {flag_value!r}}} and sets={{{key!r}: {sets[key]!r}}} give "
            f"{key} two values; give it once"))  # fmt: skip


def _setting(key: str, value: Any) -> Any:
    """The value of simulation setting ``key`` that ``value`` (a number or text) gives."""
    if key in INTEGER_SETTINGS:
        return integer_setting(key, value)
    if isinstance(value, str):
        try:
            return ascii_float(value.strip(), key)
        except ConfigError:
            return value.strip()
    return value


def _arm_of(robot: Robot, robot_values: Mapping[str, Any], cache: dict[Any, Any]) -> _Arm:
    """``robot`` with its ``[robot]`` values, and its spec, scaled coefficients and sidecar."""
    arm = with_robot_values(robot, robot_values, cache)
    if cache.get("robot", (None,))[0] is not arm:
        cache["robot"] = (arm, robot_spec_of(arm), scaled_scenario_params(arm), robot_sidecar(arm))
    return _Arm(*cache["robot"])


def _sections(
    profile: Mapping[str, Mapping[str, Any]],
    sidecar: Mapping[str, Mapping[str, Any]],
    config: Mapping[str, Mapping[str, Any]] | None,
    given: Sequence[Mapping[str, Any]],
) -> list[Mapping[str, Any]]:
    """Every layer, lowest first: profile < sidecar < ``--config`` < the given layers.

    Their ``[robot]`` tables are left out: they were applied when the arm was built.
    """
    return [
        {k: v for k, v in profile.items() if k != "robot"},
        sidecar,
        {k: v for k, v in (config or {}).items() if k != "robot"},
        *given,
    ]


def _resolved(
    arm: _Arm,
    choice: _Choice,
    sections: Sequence[Mapping[str, Any]],
    cache: dict[Any, Any],
    profile: dict[str, Any] | None,
) -> RunSpec:
    """The :class:`RunSpec` of ``choice`` on ``arm`` with the merged ``sections``."""
    robot, cls, n = arm.robot, choice.classes[0], arm.robot.nv
    settings = SimulationSettings().updated(**merged(sections, "simulation"))
    ref, x0 = reference_and_start(robot, sections, choice.reference)
    sample = model_sample(robot, arm.spec, ref, settings.duration, cls, choice.poses, cache)
    params, sources = controller_values(cls, sections, choice.classes, robot, sample, cache)
    values, built = scenario_values(choice.scenario, n, arm.scaled, sections,
                                    joint_units(robot.model), robot.joint_names)  # fmt: skip
    if built is not None:
        sample = dataclasses.replace(sample, scenario=(choice.scenario, FrozenDict(values), built))
    spec = RunSpec(
        robot=arm.spec,
        controller=choice.controller,
        controller_params=params,
        param_sources=sources,
        scenario=choice.scenario,
        scenario_params=values,
        reference=sample.reference_table,
        initial=initial_state(merged(sections, "initial"), x0, n),
        simulation=settings,
        profile=profile,
        model_sample=sample,
    )
    if profile is None:
        return spec
    return dataclasses.replace(spec, profile=marked_profile(profile, spec, robot))


@dataclass(frozen=True)
class CallLayer:
    """The arguments of a Python call (:func:`tdefx_pin.simulate`) that are a layer of settings.

    Attributes:
        scenario: Scenario name or composition, or a resolved
            :class:`~tdefx_pin.scenarios.Scenario` (its name and the values it holds).
        settings: Simulation settings, or None: the fields it was given are a layer
            (:attr:`~tdefx_pin.settings.SimulationSettings.given`), the others are not.
        scenario_params: Scenario parameters by name, over the scenario object's values.
        reference: A reference trajectory (its ``[reference]`` table), a generic kind, or None.
        initial: ``{"q": [...], "dq": [...]}``, or None.
        overrides: Simulation settings by name, over ``settings`` (``duration=2.0``).
    """

    scenario: str | Scenario = "uncertain"
    settings: SimulationSettings | None = None
    scenario_params: Mapping[str, Any] | None = None
    reference: Reference | str | None = None
    initial: Mapping[str, Any] | None = None
    overrides: Mapping[str, Any] | None = None

    @property
    def scenario_name(self) -> str:
        """The scenario composition the call names."""
        return self.scenario if isinstance(self.scenario, str) else self.scenario.name

    @property
    def reference_kind(self) -> str | None:
        """A generic reference kind, if that is what the call gives."""
        return self.reference if isinstance(self.reference, str) else None

    def tables(self, controller: str, caller: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
        """The call as a layer of tables; ``caller``: the parameters set on ``controller``."""
        sc = self.scenario
        tables: dict[str, dict[str, Any]] = {
            "simulation": {**(self.settings.given_dict() if self.settings is not None else {}),
                           **(self.overrides or {})},  # only the fields the caller set
            "scenario": {**(_scenario_object_values(sc) if not isinstance(sc, str) else {}),
                         **(self.scenario_params or {})},
            "controller": {controller: dict(caller)},
        }  # fmt: skip
        if self.reference is not None and not isinstance(self.reference, str):
            tables["reference"] = self.reference.to_config()
        if self.initial:
            tables["initial"] = dict(self.initial)
        return tables


def resolve_call(
    robot: Robot,
    controller: Controller,
    call: CallLayer | None = None,
    *,
    poses: Sequence[np.ndarray] | None = None,
    cache: dict[Any, Any] | None = None,
) -> RunSpec:
    """The spec of a Python call (:func:`tdefx_pin.simulate`): its arguments as one layer.

    The run the CLI gives for the same inputs: what the call gives (``call``: settings and
    overrides, a scenario's values and ``scenario_params``, ``reference``, ``initial``; the
    parameters set on ``controller``: those whose ``param_sources`` entry is ``"given"``)
    sits over the sidecar and the defaults; every parameter not given comes from those, and a
    TDE gain ᾱ not given is proposed from the arm's model, as :func:`resolve_spec` does for
    ``tdefx-sim``. ``controller`` takes the resolved values (its ``params`` and
    ``param_sources``) and is the object that runs (:meth:`ModelSample.built_controller`).

    Args:
        robot: From :func:`tdefx_pin.load_robot`.
        controller: The controller object that runs.
        call: The call's layer; default: the ``uncertain`` scenario and nothing else.
        poses: Configurations [nq] for the TDE check and the ᾱ proposal; default: sampled.
        cache: As for :func:`resolve_spec`.

    Raises:
        ConfigError: Unknown names or keys, malformed or out-of-range values.
    """
    call = CallLayer() if call is None else call
    cls = type(controller)
    caller = callers_params(controller)
    spec = resolve_spec(robot, controller=cls, scenario=call.scenario_name,
                        api=call.tables(controller_name(cls), caller), poses=poses,
                        reference=call.reference_kind, cache=cache)  # fmt: skip
    adopt_resolved(controller, spec, caller)
    sample = spec.model_sample
    assert sample is not None  # resolve_spec always carries one
    own = (spec.controller, FrozenDict(spec.controller_params), controller)
    return dataclasses.replace(spec, model_sample=dataclasses.replace(sample, controller=own))


def callers_params(controller: Controller) -> dict[str, Any]:
    """The parameters the caller set on ``controller``: ``param_sources`` ``"given"``.

    Not those an earlier run's resolution took from its arm's sidecar or config
    (:attr:`~tdefx_pin.controllers.Controller.layered_params`, unless changed since): a
    controller reused on another arm gets that arm's values, as a fresh one does.
    """
    layered = controller.layered_params
    return {
        k: v
        for k, v in controller.params.items()
        if controller.param_sources.get(k) == "given" and not (k in layered and layered[k] == v)
    }


def adopt_resolved(controller: Controller, spec: RunSpec, caller: Mapping[str, Any]) -> None:
    """Give ``controller`` the values and sources of ``spec``; note those not ``caller``'s."""
    if FrozenDict(controller.params) != spec.controller_params:
        controller.params = dict(spec.controller_params)
    controller.param_sources.update(spec.param_sources)
    controller.layered_params = {
        k: controller.params[k]
        for k, source in spec.param_sources.items()
        if source == "given" and k not in caller
    }


def _scenario_object_values(scenario: Scenario) -> dict[str, Any]:
    """The values a resolved :class:`~tdefx_pin.scenarios.Scenario` runs with, as a layer.

    Its f̃/d̃ coefficients as the per-joint arrays it holds (a default of the paper's two joints
    is repeated to the arm's joints there, not in ``params``).
    """
    values = used_params(scenario.name, scenario.params)
    for key in PAPER_COEFFICIENTS:
        values[key] = tuple(float(v) for v in getattr(scenario, key))
    return values


def _durations_kept(
    layer: Mapping[str, Any], record: Mapping[str, Any] | None, dt: float | None
) -> Mapping[str, Any]:
    """The profile's ``layer`` with its per-period values in periods of the run's ``dt``.

    A ``per_period`` value (a latency) counts periods of the profile's own ``simulation.dt``;
    a later layer that sets another ``dt`` keeps its duration (:func:`periods_at`). A later
    layer that sets the value itself wins over it, as over any profile value.
    """
    if record is None or dt is None:
        return layer
    out = {k: dict(v) for k, v in layer.items()}
    profile_dt = float(record["values"]["simulation.dt"]["value"]) if any(
        e.get("per_period") for e in record["values"].values()) else None  # fmt: skip
    for key, entry in record["values"].items():
        section, _, name = key.partition(".")
        if entry.get("per_period") and profile_dt is not None and name in out.get(section, {}):
            out[section][name] = periods_at(entry["value"], profile_dt, float(dt))
    return out


def _profile_layer(
    robot: Robot,
    name: str | None,
    config: Mapping[str, Mapping[str, Any]] | None,
    quiet: bool = False,
) -> tuple[dict[str, dict[str, Any]], tuple[str, ...], dict[str, Any] | None]:
    """``(sections, scenario components, record)`` of the profile ``name`` of ``robot``.

    A ``[robot]`` key the sidecar or ``--config`` sets (applied when the arm loaded) wins over
    the profile's. No profile: ``({}, (), None)``.

    Raises:
        ConfigError: No such profile, or one for another arm.
    """
    if name is None:
        return {}, (), None
    arm_name = robot.name if is_urdf_path(robot.source) else robot.source
    prof = load_profile(name, arm_name)
    mapped = _on_run_joints(prof, list(robot.joint_names), quiet)
    record = prof.record()
    for key, entry in record["values"].items():
        section, _, k = key.partition(".")
        entry["value"] = mapped[section][k]
    sections = {k: dict(v) for k, v in mapped.items()}
    loaded = {**robot_table(robot), **(config or {}).get("robot", {})}
    for key in loaded:
        sections.get("robot", {}).pop(key, None)
    return sections, prof.components, record


def _on_run_joints(
    prof: Profile, joints: list[str], quiet: bool = False
) -> dict[str, dict[str, Any]]:
    """The profile's sections with every per-joint list mapped by joint name onto ``joints``.

    A list is per joint of ``prof.joints`` (the arm's joints, in that order); a run with some
    of them locked takes the values of the others, by name, and a locked joint's values are
    dropped (logged). A scalar holds for every joint.

    Raises:
        ConfigError: The run moves a joint the profile gives no value for.
    """
    sections = {k: dict(v) for k, v in prof.sections.items()}
    if not prof.joints or joints == list(prof.joints):
        return sections
    foreign = [j for j in joints if j not in prof.joints]
    if foreign:
        raise ConfigError(
            f"profile {prof.name!r} of {prof.robot} gives values for {', '.join(prof.joints)}, "
            f"but this run also moves {', '.join(foreign)}: lock "
            f"{'it' if len(foreign) == 1 else 'them'} too "
            f"({label('--lock', 'lock=')} replaces the default locks) or drop "
            f"{label('--profile', 'profile=')}"
        )
    where = [prof.joints.index(j) for j in joints]
    dropped: list[str] = []
    for section, table in sections.items():
        for key, value in table.items():
            if isinstance(value, list) and len(value) == len(prof.joints):
                table[key] = [value[i] for i in where]
                dropped.append(f"{section}.{key}")
    locked = [j for j in prof.joints if j not in joints]
    if locked and dropped and not quiet:
        log.warning(
            "profile %r of %s: %s locked, so the values of %s for %s are dropped; the "
            "other joints keep theirs, by name",
            prof.name,
            prof.robot,
            ", ".join(locked),
            ", ".join(dropped),
            "it" if len(locked) == 1 else "them",
        )
    return sections


def profile_record(spec: RunSpec, robot: Robot) -> dict[str, Any] | None:
    """``spec.profile`` as the run of ``spec`` on ``robot`` gives it (``None``: no profile).

    Rebuilt from the profile's file and what ran, not copied from ``spec``: ``--rerun`` records
    (and compares) this, so an edited profile block of a ``summary.json`` is not passed on.

    Raises:
        ConfigError: ``spec.profile`` names no profile of this arm.
    """
    if spec.profile is None:
        return None
    name = spec.profile.get("name")
    if not isinstance(name, str):
        raise ConfigError(f"spec.profile.name must be a profile's name, got {name!r}")
    _, _, record = _profile_layer(robot, name, None, quiet=True)
    assert record is not None
    return marked_profile(record, spec, robot)


def marked_profile(record: Mapping[str, Any], spec: RunSpec, robot: Robot) -> dict[str, Any]:
    """The profile ``record`` with each value a later layer overrode marked.

    Such an entry keeps the profile's ``value`` and ``source`` and adds ``overridden: true``
    and ``used``, the value the run of ``spec`` on ``robot`` ran with. A ``per_period`` value
    the run took in periods of its own ``dt`` (:func:`_durations_kept`) adds ``converted``
    (what the conversion was) and ``used`` instead: the profile's duration, not overridden.
    """
    out = thaw(record)
    profile_dt = out["values"].get("simulation.dt", {}).get("value")
    dt = spec.simulation.dt
    for key, entry in out["values"].items():
        used = _used_value(key, spec, robot)
        for mark in ("overridden", "used", "converted", "lengthened"):
            entry.pop(mark, None)
        converted = (entry.get("per_period") and profile_dt is not None and dt != profile_dt
                     and used == periods_at(entry["value"], profile_dt, dt))  # fmt: skip
        if converted:  # also when the count is the profile's: the period is not
            entry.update(_conversion(entry["value"], used, profile_dt, dt))
        elif used is None or _same_numbers(entry["value"], used):
            continue
        else:
            entry["overridden"] = True
        entry["used"] = thaw(freeze(used))
    return out


def marks_before_lengthened(block: Mapping[str, Any], dt: float) -> dict[str, Any]:
    """A profile ``block`` marked by :func:`marked_profile`, as earlier versions marked it.

    Versions before the ``lengthened`` mark (a run of period ``dt`` [s]) marked a
    ``per_period`` value ``converted`` (in their wording) only when its count of periods
    changed, and never ``lengthened``; ``overridden`` entries as now. A rerun of a summary
    those versions wrote compares its profile block with this.
    """
    out = thaw(block)
    values = out.get("values")
    profile_dt = values.get("simulation.dt", {}).get("value") if isinstance(values, dict) else None
    for entry in values.values() if isinstance(values, dict) else ():
        if not isinstance(entry, dict) or "converted" not in entry:
            continue
        entry.pop("lengthened", None)
        value, used = entry.get("value"), entry.get("used")
        if _same_numbers(value, used) or not isinstance(used, (int, float)):
            for mark in ("converted", "used"):
                entry.pop(mark, None)
        elif isinstance(profile_dt, (int, float)):
            entry["converted"] = (
                f"{value} periods of the profile's dt = {profile_dt:g} s are {used:g} periods "
                f"of this run's dt = {dt:g} s ({used * dt:g} s): the source's duration kept"
            )
    return out


def _periods(count: float) -> str:
    """``"1 period"``, ``"3 periods"``."""
    return f"{count:g} period" + ("" if count == 1 else "s")


def _conversion(value: float, used: int, profile_dt: float, dt: float) -> dict[str, Any]:
    """The marks of a per-period ``value`` of ``profile_dt`` [s] run as ``used`` periods of ``dt``.

    ``converted``: what the conversion was. ``lengthened``: the source's duration is shorter
    than half a period of ``dt``, so the run's one period (a latency stays a latency) is
    longer than the source's; else the duration is kept to the nearest period.
    """
    source, ran = value * profile_dt, used * dt
    text = (f"{_periods(value)} of the profile's dt = {profile_dt:g} s ({source:g} s) are "
            f"{_periods(used)} of this run's dt = {dt:g} s ({ran:g} s)")  # fmt: skip
    if math.floor(value * profile_dt / dt + 0.5) == 0:
        return {"converted": f"{text}: at least one period, longer than the source's",
                "lengthened": True}  # fmt: skip
    return {"converted": f"{text}: the source's duration kept"}


def _used_value(key: str, spec: RunSpec, robot: Robot) -> Any:
    """What the run of ``spec`` on ``robot`` ran with for the profile key ``section.name``."""
    section, _, name = key.partition(".")
    if section == "robot" and name == "armature":
        model = robot.model
        return [float(model.armature[model.joints[model.getJointId(j)].idx_v])
                for j in robot.joint_names]  # fmt: skip
    if section == "scenario":
        return spec.scenario_params.get(name)
    if section == "simulation":
        return getattr(spec.simulation, name, None)
    return None


def _same_numbers(value: Any, used: Any) -> bool:
    """Whether a profile's ``value`` (a scalar holds for every joint) is what ran (``used``)."""
    try:
        a, b = np.asarray(thaw(freeze(value)), dtype=float), np.asarray(thaw(freeze(used)), float)
        return a.shape in ((), b.shape) and bool(np.all(np.broadcast_to(a, b.shape) == b))
    except (TypeError, ValueError):
        return bool(value == used)


def _with_components(scenario: str, components: Sequence[str]) -> str:
    """``scenario`` with ``components`` added (``nominal`` plus friction is ``friction``)."""
    if not components:
        return scenario
    have = set(parse_scenario_names(scenario)) | set(components)
    return ",".join(s for s in SCENARIOS if s in have) or "nominal"


def sidecar_reference(
    robot: Robot,
    kind: str | None = None,
    sidecar: Mapping[str, Mapping[str, Any]] | None = None,
) -> tuple[Reference, np.ndarray]:
    """The reference of a run on ``robot`` and its start x0 (defaults < sidecar < ``kind``).

    ``kind`` (``--reference``) picks a generic reference; without it the sidecar's
    ``[reference]`` table, else the generic ``"exponential"``. ``sidecar``: the sections of
    :func:`robot_sidecar`, if already read.
    """
    return reference_and_start(robot, [robot_sidecar(robot) if sidecar is None else sidecar], kind)


def build_controller(
    cls: type[Controller],
    params: Mapping[str, Any],
    robot: Robot | None = None,
    reference: str | None = None,
    duration: float | None = None,
) -> Controller:
    """``cls(**params)``; with a robot, the values a run of it on that robot resolves.

    With a robot, the parameters not in ``params`` are resolved as ``tdefx-sim`` resolves them
    (:func:`resolve_spec`: the sidecar's ``[controller]`` table, the defaults,
    and a TDE gain ᾱ proposed from the robot's true model, ``param_sources`` ``"proposed"``).
    The controller itself never sees the robot. :func:`tdefx_pin.simulate` proposes ᾱ again
    for the run it is given (its reference and duration).

    Args:
        cls: The controller class.
        params: Resolved parameter overrides (e.g. from
            :func:`tdefx_pin.controllers.controller_params`).
        robot: The robot the controller will run on, for the ᾱ proposal.
        reference: Generic reference kind the ᾱ proposal samples (default: the robot's).
        duration: Simulated time the sampled reference spans [s] (default: the sidecar's,
            else the package's).
    """
    if robot is None:
        return cls(**params)
    spec = resolve_spec(robot, controller=cls, reference=reference,
                        api={"controller": {controller_name(cls): dict(params)}},
                        flags={"duration": duration})  # fmt: skip
    ctrl = cls(**dict(spec.controller_params))
    adopt_resolved(ctrl, spec, params)
    return ctrl


def make_controller(
    name: str, robot: Robot | None = None, reference: str | None = None, **params: Any
) -> Controller:
    """Build the controller ``name`` (registered name or ``module:Class``).

    Args:
        name: A key of :data:`tdefx_pin.CONTROLLERS`, ``module:Class`` or ``path/to/file.py:Class``.
        robot: If given, the parameters not in ``params`` are those a run on the robot
            resolves (its sidecar's ``[controller]`` table, a proposed TDE gain ᾱ:
            :func:`build_controller`).
        reference: Generic reference kind the ᾱ proposal samples (default: the robot's).
        **params: Parameter overrides by name.

    Raises:
        ConfigError: ``name`` is not text or names no controller, or a bad parameter.
    """
    if not isinstance(name, str):
        raise ConfigError(f"make_controller takes a controller's name such as 'tdc' or "
                          f"'tdefxfsmc' (tdefx_pin.CONTROLLERS), got {type(name).__name__} "
                          f"{name!r:.60}")  # fmt: skip
    return build_controller(load_controller_class(name), params, robot, reference)
