"""The objects of a run, built from its :class:`~tdefx_pin.spec.RunSpec` alone (once each)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import arm_defaults
from ..controllers import Controller, load_controller_class
from ..exceptions import ConfigError
from ..frames import joint_units
from ..references import Reference, reference_from_config
from ..robot import Robot
from ..scenarios import Scenario, make_scenario
from ..settings import SimulationSettings
from ..wording import label
from .arm import load_spec_robot, robot_spec_of
from .data import RobotSpec, RunSpec, thaw

__all__ = ["RunObjects", "build_run", "robot_mismatch"]


@dataclass
class RunObjects:
    """What a run of a :class:`RunSpec` is made of, built from it alone (:func:`build_run`).

    ``poses``: the configurations of the TDE stability check (those the spec's resolution
    sampled, else sampled once by :func:`build_run`); ``None`` for a controller without a TDE
    gain.
    """

    robot: Robot
    controller: Controller
    scenario: Scenario
    reference: Reference
    initial: dict[str, list[float]]
    settings: SimulationSettings
    poses: tuple[np.ndarray, ...] | None = None


def robot_mismatch(given: RobotSpec, spec: RobotSpec) -> str:
    """One line: which fields of the robot given differ from the spec's, both values, the fix.

    The fix in the caller's words (:func:`~tdefx_pin.wording.label`): ``--rerun-urdf PATH``
    on the command line (a ``--rerun`` whose URDF is elsewhere), ``load_spec_robot(spec)``
    in Python.
    """
    fields = [f"{name} is {getattr(given, name)!r} for the robot given, "
              f"{getattr(spec, name)!r} in the spec"
              for name in ("source", "lock", "gravity", "armature")
              if getattr(given, name) != getattr(spec, name)]  # fmt: skip
    return (
        f"the robot given is not the one of the run specification: robot.{'; robot.'.join(fields)}"
        "; " + label("give the recorded run's URDF with --rerun-urdf PATH",
                     "load it with load_spec_robot(spec)")
    )  # fmt: skip


def build_run(spec: RunSpec, robot: Robot | None = None) -> RunObjects:
    """Build the run's objects from ``spec`` (``robot``: a loaded copy of ``spec.robot``).

    What :func:`resolve_spec` built is reused (:class:`ModelSample`: the reference, the TDE
    check's poses, the scenario, a Python caller's controller object); a spec read back from
    JSON builds each here, once.

    Raises:
        ConfigError: A value of the spec is not valid, or ``robot`` is not the spec's arm.
    """
    if robot is None:
        robot = load_spec_robot(spec)
    elif robot_spec_of(robot) != spec.robot:
        raise ConfigError(robot_mismatch(robot_spec_of(robot), spec.robot))
    n = robot.nv
    for key, value in spec.initial.items():
        if len(value) != n:
            raise ConfigError(f"initial {key} has {len(value)} values; the robot has {n} joints")
    sample = spec.model_sample
    controller = sample.built_controller(spec) if sample is not None else None
    if controller is None:
        cls = load_controller_class(spec.controller)
        controller = cls(**thaw(spec.controller_params))
    controller.param_sources.update(spec.param_sources)
    scenario = sample.built_scenario(spec) if sample is not None else None
    if scenario is None:
        scenario = make_scenario(spec.scenario, n, thaw(spec.scenario_params),
                                 units=joint_units(robot.model),
                                 joints=robot.joint_names)  # fmt: skip
    if sample is not None and sample.matches(spec):
        reference, poses = sample.reference, sample.poses
    else:
        reference, poses = reference_from_config(thaw(spec.reference), n), None
    if poses is None and controller.alpha_key is not None:
        poses = tuple(arm_defaults.sample_poses(robot, reference, spec.simulation.duration))
    return RunObjects(
        robot=robot,
        controller=controller,
        scenario=scenario,
        reference=reference,
        initial=thaw(spec.initial),
        settings=spec.simulation,
        poses=poses,
    )
