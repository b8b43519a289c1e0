"""The run specification as frozen data: :class:`RunSpec` and what it is made of.

A :class:`RunSpec` holds resolved values only (no layer, no robot object): the robot's source,
locks, gravity and armature (:class:`RobotSpec`); the controller's name and every parameter
value; the scenario and its values; the reference; the initial state; the simulation settings
with the seed. ``to_dict()``/``from_dict()`` give plain JSON data; ``summary.json`` records it
under ``spec``. :class:`ModelSample` carries what resolving built to the run (not part of the
specification). The layers are resolved in :mod:`tdefx_pin.spec.resolve`.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..controllers import CONTROLLERS, Controller
from ..controllers.registry import PLUGIN_MODULE_PREFIX
from ..exceptions import ConfigError, unknown_choice
from ..scenarios import Scenario
from ..settings import SimulationSettings

if TYPE_CHECKING:
    from ..references import Reference

__all__ = [
    "SPEC_FORMAT",
    "TRUSTED_DATA",
    "FrozenDict",
    "ModelSample",
    "RobotSpec",
    "RunSpec",
    "check_plugin_named",
    "class_ref",
    "controller_ref",
    "freeze",
    "thaw",
]

#: Version of the ``to_dict()`` layout (``summary.json`` key ``spec``).
SPEC_FORMAT = 1


class FrozenDict(Mapping[str, Any]):
    """A read-only mapping (values frozen too: lists become tuples); picklable."""

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[str, Any] | Iterable[tuple[str, Any]] = ()) -> None:
        self._data = {str(k): freeze(v) for k, v in dict(data).items()}

    def __getitem__(self, key: str) -> Any:
        return self._data[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __repr__(self) -> str:
        return f"FrozenDict({self._data!r})"

    def __hash__(self) -> int:
        return hash(tuple(self._data.items()))

    def __reduce__(self) -> tuple[Any, ...]:
        return (FrozenDict, (self._data,))


def freeze(value: Any) -> Any:
    """``value`` read-only: lists (and arrays) as tuples, mappings as :class:`FrozenDict`."""
    if type(value) in (float, int, str, bool, FrozenDict) or value is None:
        return value
    if isinstance(value, (list, tuple, np.ndarray)):
        return tuple(freeze(v) for v in value)
    if isinstance(value, Mapping):
        return FrozenDict(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def thaw(value: Any) -> Any:
    """The plain (JSON) form of a :func:`freeze`-d value: tuples as lists, mappings as dicts."""
    if type(value) in (float, int, str, bool) or value is None:
        return value
    if isinstance(value, tuple):
        return [thaw(v) for v in value]
    if isinstance(value, Mapping):
        return {k: thaw(v) for k, v in value.items()}
    return value


@dataclass(frozen=True)
class RobotSpec:
    """Which arm, exactly as it was built.

    Attributes:
        source: Absolute URDF path, or an example-robot-data name.
        lock: Locked joints (in lock order); empty: none.
        gravity: Gravity magnitude [m/s²].
        armature: Rotor inertia per URDF joint, before locking [kg·m² or kg].
    """

    source: str
    lock: tuple[str, ...]
    gravity: float
    armature: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (JSON)."""
        return {"source": self.source, "lock": list(self.lock), "gravity": self.gravity,
                "armature": list(self.armature)}  # fmt: skip


@dataclass(frozen=True)
class ModelSample:
    """What resolving a run built, carried to the run so that each object is built once.

    Not part of the specification: not in ``to_dict()``, not compared, and used by
    :func:`build_run` only while it matches the spec (the reference and poses: same robot,
    reference and duration; the scenario and controller: same name and values); a spec read
    back with ``from_dict()`` builds them again, once, in its run.

    Attributes:
        robot: The arm it was built on.
        reference_table: The ``[reference]`` table of the reference.
        duration: Simulated time the poses span [s].
        reference: The reference object of ``reference_table``.
        poses: The configurations of the TDE stability check and of the ᾱ proposal
            (:func:`tdefx_pin.arm_defaults.sample_poses`); ``None`` for a controller without a
            TDE gain.
        scenario: ``(name, values, object)``: the scenario resolving built to check the values.
        controller: ``(reference, values, object)``: the controller object a Python caller
            gave (:func:`resolve_call`), run instead of a new one.
    """

    robot: RobotSpec
    reference_table: FrozenDict
    duration: float
    reference: Reference
    poses: tuple[np.ndarray, ...] | None
    scenario: tuple[str, FrozenDict, Scenario] | None = None
    controller: tuple[str, FrozenDict, Controller] | None = None

    def matches(self, spec: RunSpec) -> bool:
        """Whether this sample was built for ``spec``'s robot, reference and duration."""
        return (
            self.robot == spec.robot
            and self.reference_table == spec.reference
            and self.duration == spec.simulation.duration
        )

    def built_scenario(self, spec: RunSpec) -> Scenario | None:
        """The scenario :func:`resolve_spec` built, if it is ``spec``'s (name and values)."""
        if self.scenario is None or self.robot != spec.robot:
            return None
        name, values, scenario = self.scenario
        return scenario if (name, values) == (spec.scenario, spec.scenario_params) else None

    def built_controller(self, spec: RunSpec) -> Controller | None:
        """The Python caller's controller object (:func:`resolve_call`), if it is ``spec``'s.

        It is the one that runs (with its own state and constructor options); its values are
        the spec's.
        """
        if self.controller is None:
            return None
        ref, values, controller = self.controller
        same = (ref, values) == (spec.controller, spec.controller_params)
        return controller if same and FrozenDict(controller.params) == values else None


@dataclass(frozen=True)
class RunSpec:
    """One run, fully resolved (see the module docstring for the layers).

    Attributes:
        robot: The arm.
        controller: Registered name, ``module:Class`` or ``/abs/path/file.py:Class``.
        controller_params: Every declared parameter of the controller and its value.
        param_sources: Per parameter: ``"default"``, ``"given"`` (by some layer) or
            ``"proposed"`` (ᾱ from the arm's model).
        scenario: Scenario name (a composition such as ``"uncertain,noise"``).
        scenario_params: The value of every scenario parameter the scenario uses.
        reference: The reference trajectory, in its ``[reference]`` table form.
        initial: ``{"q": (...), "dq": (...)}``: joint coordinates [rad or m] and velocities.
        simulation: Simulation settings, the seed included.
        profile: The real-arm profile the run layered (:mod:`tdefx_pin.profiles`): its name,
            arm, and every value with its source; ``None`` without one.
        model_sample: The reference and poses :func:`resolve_spec` built (not part of the
            specification: see :class:`ModelSample`).
    """

    robot: RobotSpec
    controller: str
    controller_params: Mapping[str, Any]
    param_sources: Mapping[str, str]
    scenario: str
    scenario_params: Mapping[str, Any]
    reference: Mapping[str, Any]
    initial: Mapping[str, Any]
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    profile: Mapping[str, Any] | None = None
    model_sample: ModelSample | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("controller_params", "param_sources", "scenario_params", "reference",
                     "initial"):  # fmt: skip
            object.__setattr__(self, name, FrozenDict(getattr(self, name)))
        if self.profile is not None:
            object.__setattr__(self, "profile", FrozenDict(self.profile))

    @property
    def seed(self) -> int:
        """The run's seed (``simulation.seed``)."""
        return self.simulation.seed

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON data; :meth:`from_dict` reads it back to an equal spec."""
        return {
            "format": SPEC_FORMAT,
            "robot": self.robot.to_dict(),
            "controller": {
                "name": self.controller,
                "params": thaw(self.controller_params),
                "sources": thaw(self.param_sources),
            },
            "scenario": {"name": self.scenario, "params": thaw(self.scenario_params)},
            "reference": thaw(self.reference),
            "initial": thaw(self.initial),
            "simulation": self.simulation.to_dict(),
            **({} if self.profile is None else {"profile": thaw(self.profile)}),
        }

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], *, allow_plugin: str | Iterable[str] | object = ()
    ) -> RunSpec:
        """Read :meth:`to_dict` data back (values are checked again when the run is built).

        Such data usually comes from a file (a ``summary.json``'s ``spec``), and a controller
        that is a plugin (``path/file.py:Class`` or ``module:Class``) is code: running the spec
        would import it. So a plugin controller is refused unless ``allow_plugin`` names it
        (the Python twin of ``tdefx-sim --rerun ... --allow-plugin``): a file plugin by its
        path (compared as an absolute path), a module plugin as ``module:Class``. Nothing is
        imported here either way. Registered controllers need no permission.

        Args:
            data: :meth:`to_dict` data.
            allow_plugin: The plugin controllers you trust, one or several.

        Raises:
            ConfigError: Data that is not a run specification of this format, or a plugin
                controller that ``allow_plugin`` does not name.
        """
        spec = cls._from_data(data)
        if allow_plugin is not TRUSTED_DATA:
            check_plugin_named(spec.controller, allow_plugin)  # type: ignore[arg-type]
        return spec

    @classmethod
    def _from_data(cls, data: Mapping[str, Any]) -> RunSpec:
        """:meth:`from_dict` without its plugin check."""
        try:
            if isinstance(data, Mapping) and data.get("format") != SPEC_FORMAT:
                raise ConfigError(f"format {data.get('format')!r}, expected {SPEC_FORMAT}")
            data = _section({"spec": data}, "spec", _SPEC_KEYS, required=_SPEC_KEYS[:-1])
            r = _section(data, "robot", _ROBOT_KEYS)
            c = _section(data, "controller", _CONTROLLER_KEYS)
            s = _section(data, "scenario", _SCENARIO_KEYS)
            sim = _section(data, "simulation", _SIMULATION_KEYS, required=())
            robot = RobotSpec(
                source=_text(r["source"], "robot.source"),
                lock=tuple(_text(j, "robot.lock") for j in _list(r["lock"], "robot.lock")),
                gravity=_real(r["gravity"], "robot.gravity"),
                armature=tuple(_real(a, "armature") for a in _list(r["armature"], "armature")),
            )  # fmt: skip
            return cls(
                robot=robot,
                controller=_text(c["name"], "controller.name"),
                controller_params=_table(c["params"], "controller.params"),
                param_sources=_table(c["sources"], "controller.sources"),
                scenario=_text(s["name"], "scenario.name"),
                scenario_params=_table(s["params"], "scenario.params"),
                reference=_table(data["reference"], "reference"),
                initial=_table(data["initial"], "initial"),
                simulation=SimulationSettings(**sim),
                profile=_table(data["profile"], "profile") if "profile" in data else None,
            )
        except KeyError as exc:
            raise ConfigError(f"not a run specification: it lacks {exc.args[0]!r}") from None
        except (TypeError, AttributeError) as exc:
            raise ConfigError(f"not a run specification: {exc}") from None
        except ConfigError as exc:
            raise type(exc)(f"not a valid run specification: {exc}") from None


#: The keys of ``to_dict()`` data, per section (``from_dict`` refuses any other).
_SPEC_KEYS = ("format", "robot", "controller", "scenario", "reference", "initial",
              "simulation", "profile")  # fmt: skip
_ROBOT_KEYS = ("source", "lock", "gravity", "armature")
_CONTROLLER_KEYS = ("name", "params", "sources")
_SCENARIO_KEYS = ("name", "params")
_SIMULATION_KEYS = tuple(f.name for f in fields(SimulationSettings))


def _section(
    data: Mapping[str, Any],
    name: str,
    keys: tuple[str, ...],
    required: tuple[str, ...] | None = None,
) -> dict[str, Any]:
    """``data[name]`` as a table of known keys only, each of ``required`` (default: all) there.

    A section of an older file may lack a simulation setting (its default applies); a key
    this version does not know would be silently dropped, so it is refused.

    Raises:
        ConfigError: Not a table, an unknown key (named, with close matches) or a missing one.
    """
    where = name
    if name not in data:
        raise ConfigError(f"it lacks the section {where!r}")
    table = data[name]
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where} must be a table, got {_shown_value(table)}")
    for key in table:
        if key not in keys:
            raise ConfigError(unknown_choice(f"key in {where}", str(key), keys))
    for key in keys if required is None else required:
        if key not in table:
            raise ConfigError(f"{where} lacks {key!r}")
    return dict(table)


def _shown_value(v: Any, most: int = 60) -> str:
    text = f"{type(v).__name__} {v!r}"
    return text if len(text) <= most else text[: most - 3] + "..."


def _text(v: Any, what: str) -> str:
    if not isinstance(v, str):
        raise ConfigError(f"{what} must be text, got {v!r}")
    return v


def _real(v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(f"{what} must be a finite number, got {v!r}")
    return float(v)


def _list(v: Any, what: str) -> list[Any]:
    if not isinstance(v, (list, tuple)):
        raise ConfigError(f"{what} must be a list, got {v!r}")
    return list(v)


def _table(v: Any, what: str) -> dict[str, Any]:
    if not isinstance(v, Mapping):
        raise ConfigError(f"{what} must be a table, got {v!r}")
    return dict(v)


#: ``RunSpec.from_dict(data, allow_plugin=TRUSTED_DATA)``: data the package made itself in this
#: process from its caller's own arguments (a sweep's planned runs), or read only for its
#: robot (the viewer), or checked against ``--allow-plugin`` by the caller (``--rerun``).
#: Never for data read from a file and then run.
TRUSTED_DATA: object = object()


def check_plugin_named(controller: str, allowed: str | Iterable[str] | None) -> None:
    """Refuse the plugin ``controller`` of a spec from data unless ``allowed`` names it.

    Raises:
        ConfigError: ``controller`` is a plugin and not one of ``allowed`` (None: none), or
            ``allowed`` holds something that is not a plugin name.
    """
    if controller in CONTROLLERS:
        return
    if allowed is None:
        allowed = ()
    names: list[Any]
    if isinstance(allowed, str):
        names = [allowed]
    elif isinstance(allowed, (list, tuple, set, frozenset)):
        names = list(allowed)
    else:
        names = [allowed]  # refused below: not a name
    if not all(isinstance(a, str) for a in names):
        raise ConfigError("allow_plugin= takes plugin names ('path/file.py:Class', 'module:Class')")
    if controller in {controller_ref(a) for a in names}:
        return
    raise ConfigError(
        f"the specification's controller is the plugin {controller!r}: running it would import "
        f"and run that code; if you trust it, pass allow_plugin={controller!r} to "
        "RunSpec.from_dict"
    )


def controller_ref(name: str | type[Controller]) -> str:
    """How a spec names the controller, so that it reruns.

    A registered class by its name; a plugin given as a file (``path/file.py:Class``, or a
    class imported from one) by the file's absolute path; another class as ``module:Class``.
    """
    if not isinstance(name, str):
        return class_ref(name)
    if name in CONTROLLERS or ":" not in name:
        return name
    where, _, cls_name = name.rpartition(":")
    if where.endswith(".py") or "/" in where or "\\" in where:
        return f"{Path(where).expanduser().resolve()}:{cls_name}"
    return name


def class_ref(cls: type[Controller]) -> str:
    """``name`` of a registered class, else ``/abs/file.py:Class`` or ``module:Class``."""
    if CONTROLLERS.get(cls.name) is cls:
        return cls.name
    module = sys.modules.get(cls.__module__)
    where = getattr(module, "__file__", None)
    if cls.__module__.startswith(PLUGIN_MODULE_PREFIX) and where:  # loaded from a file
        return f"{Path(where).resolve()}:{cls.__qualname__}"
    return f"{cls.__module__}:{cls.__qualname__}"
