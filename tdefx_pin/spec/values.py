"""The values of one run from its layered sections: what each merged table turns into.

:func:`tdefx_pin.spec.resolve_spec` orders the layers; here the merged tables become values:
the arm (a given armature reloads it), the reference and the TDE check's poses
(:class:`~tdefx_pin.spec.ModelSample`), the controller's parameters with a ᾱ proposed from the
arm's model when no layer sets one, the scenario's values and the initial state.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .. import arm_defaults
from ..arm_defaults import propose_alpha, robot_motion
from ..controllers import Controller, controller_name
from ..controllers import controller_params as layered_controller_params
from ..exceptions import ConfigError, unknown_choice
from ..parameters import resolve_params
from ..references import Reference
from ..robot import ROBOT_PARAMS, Robot, load_robot
from ..scenarios import Scenario, make_scenario, used_params
from ..wording import label
from .data import FrozenDict, ModelSample, RobotSpec

__all__ = [
    "controller_values",
    "initial_state",
    "merged",
    "model_sample",
    "reference_and_start",
    "scenario_values",
    "with_robot_values",
]


def merged(sections: Sequence[Mapping[str, Any]], name: str) -> dict[str, Any]:
    """The table ``name`` of ``sections`` (lowest first), merged key by key."""
    out: dict[str, Any] = {}
    for section in sections:
        out.update(section.get(name, {}))
    return out


def with_robot_values(robot: Robot, values: Mapping[str, Any], cache: dict[Any, Any]) -> Robot:
    """``robot`` with the robot properties given by name (``armature``), reloaded once per value.

    ``armature``: one value (every joint), one per unlocked joint, or one per URDF joint
    [kg·m²]; it replaces the sidecar's and ``--config``'s. Validated by its ParamSpec.

    Raises:
        ConfigError: A bad value (negative, not finite, a wrong count).
    """
    if "armature" not in values:
        return robot
    value = resolve_params(ROBOT_PARAMS, {"armature": values["armature"]}, "robot")["armature"]
    full = robot.full_model if robot.full_model is not None else robot.model
    arm = np.atleast_1d(np.asarray(value, dtype=float))
    vec = np.array(full.armature, dtype=float)
    if arm.size == 1:
        vec[:] = arm[0]
    elif arm.size == full.nv:
        vec = arm
    elif arm.size == robot.nv:
        for name, a in zip(robot.joint_names, arm, strict=True):
            vec[full.joints[full.getJointId(name)].idx_v] = a
    else:
        counts = f"{robot.nv}" + (f" (or {full.nv}, the URDF's)" if full.nv != robot.nv else "")
        raise ConfigError(f"robot parameter 'armature' has {arm.size} values but the robot has "
                          f"{counts} joints: give one value or {robot.nv}")  # fmt: skip
    if np.array_equal(vec, np.asarray(full.armature)):
        return robot
    token = ("armature", id(robot), tuple(vec.tolist()))
    if token not in cache:
        cache[token] = load_robot(robot.source, gravity=float(-robot.model.gravity.linear[2]),
                                  armature=vec.tolist(), lock=list(robot.locked))  # fmt: skip
    return cache[token]


def model_sample(
    robot: Robot,
    robot_spec: RobotSpec,
    ref: Reference,
    duration: float,
    cls: type[Controller],
    poses: Sequence[np.ndarray] | None,
    cache: dict[Any, Any],
) -> ModelSample:
    """The reference built once, and the TDE check's poses if ``cls`` has a TDE gain.

    The poses (unless given) are sampled once per (robot, reference, duration) in ``cache``: a
    ``--compare`` or a sweep planner samples them once for all its runs.
    """
    table = FrozenDict(ref.to_config())
    kept = None
    if cls.alpha_key is not None and poses is not None:
        kept = tuple(np.asarray(q, dtype=float) for q in poses)
    elif cls.alpha_key is not None:
        token = ("poses", id(robot), table, duration)
        if token not in cache:
            cache[token] = tuple(arm_defaults.sample_poses(robot, ref, duration))
        kept = cache[token]
    return ModelSample(robot_spec, table, duration, ref, kept)


def reference_and_start(
    robot: Robot, sections: Sequence[Mapping[str, Any]], kind: str | None
) -> tuple[Reference, np.ndarray]:
    """The top ``[reference]`` table (whole), or the generic ``kind``; and the start x0."""
    tables = [section["reference"] for section in sections if "reference" in section]
    return robot_motion(robot, kind, tables[-1] if tables else None)


def controller_values(
    cls: type[Controller],
    sections: Sequence[Mapping[str, Any]],
    classes: Sequence[type[Controller]],
    robot: Robot,
    sample: ModelSample,
    cache: dict[Any, Any],
) -> tuple[dict[str, Any], dict[str, str]]:
    """Every parameter value of ``cls`` and where it came from (ᾱ proposed if no layer sets it).

    The values are checked as the class checks them (its ``PARAMS`` and ``CONSTRAINTS``); the
    controller itself is built once, by the run (:func:`tdefx_pin.spec.build_run`).
    """
    given = layered_controller_params(cls, *(s.get("controller", {}) for s in sections),
                                      known=classes)  # fmt: skip
    key = cls.alpha_key
    proposed = key is not None and key not in given
    if key is not None and proposed:
        given[key] = _proposed_alpha(robot, sample, cache)
    values = resolve_params(cls.PARAMS, given, controller_name(cls), cls.CONSTRAINTS)
    sources = {p.name: "given" if p.name in given else "default" for p in cls.PARAMS}
    if key is not None and proposed:
        sources[key] = "proposed"
    return values, sources


def _proposed_alpha(robot: Robot, sample: ModelSample, cache: dict[Any, Any]) -> tuple[float, ...]:
    """ᾱ from the arm's model over the run's sampled poses (those the TDE check uses)."""
    token = ("alpha", id(robot), sample.reference_table, sample.duration)
    sampled = cache.get(("poses", *token[1:])) is sample.poses  # not poses a caller gave
    if not sampled or token not in cache:
        proposal = propose_alpha(robot, list(sample.poses or ()))
        alpha = tuple(float(a) for a in proposal.alpha)
        if not sampled:
            return alpha
        cache[token] = alpha
    return cache[token]


def scenario_values(
    name: str,
    n: int,
    scaled: Mapping[str, Any],
    sections: Sequence[Mapping[str, Any]],
    units: Sequence[str] | None = None,
    joints: Sequence[str] | None = None,
) -> tuple[dict[str, Any], Scenario | None]:
    """The values of the parameters the scenario uses, and the scenario built from them.

    The values: the given ones on the arm-scaled defaults. The scenario is the run's
    (:meth:`~tdefx_pin.spec.ModelSample.built_scenario`).

    The scenario is the one :func:`tdefx_pin.spec.build_run` would build from the values alone
    (the effects the scenario does not include keep the package's defaults); ``None`` if a
    layer gave a value to such an effect (warned about): then the run builds its own from the
    values. ``units``: the joints' "rad"/"m", for the bounds that differ by joint kind;
    ``joints``: their names, for the messages.
    """
    given = merged(sections, "scenario")
    scenario = make_scenario(name, n, given, defaults=used_params(name, scaled), units=units,
                             joints=joints)  # fmt: skip
    same = used_params(name, given) == given
    return used_params(name, scenario.params), scenario if same else None


def initial_state(
    section: Mapping[str, Any], x0: np.ndarray, n: int
) -> dict[str, tuple[float, ...]]:
    """``[initial]`` q and dq as ``n`` finite numbers each (default: the reference's start, 0).

    One value (a number or a list of one) is given to every joint, the rule of a per-joint
    parameter (:func:`tdefx_pin.parameters.per_joint`).
    """
    for key in section:
        if key not in ("q", "dq"):
            kind = label("[initial] key", "initial key")
            raise ConfigError(unknown_choice(kind, key, ("q", "dq")))
    out = {}
    for key, default in (("q", x0), ("dq", np.zeros(n))):
        value = section.get(key, default)
        if isinstance(value, np.ndarray):
            value = value.tolist()
        items = value if isinstance(value, (list, tuple)) else [value]
        bad = [v for v in items if isinstance(v, bool) or not isinstance(v, (int, float))]
        if bad or not all(math.isfinite(v) for v in items) or len(items) not in (1, n):
            raise ConfigError(
                f"{label(f'[initial] {key}', f'initial[{key!r}]')} must be one number or a "
                f"list of {n} finite numbers "
                f"(rad or m{'/s' if key == 'dq' else ''}), got {value!r} (a list of one number "
                "is that number for every joint, as for a per-joint parameter)"
            )
        out[key] = tuple(float(v) for v in (items * n if len(items) == 1 else items))
    return out
