"""Controllers: the paper's TDEFxFSMC, and the registry of names for ``--controller``."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..exceptions import ConfigError, unknown_choice
from .base import Controller, ControlOutput
from .tdefxfsmc import TDEFxFSMC

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["CONTROLLERS", "ControlOutput", "Controller", "TDEFxFSMC", "make_controller"]

#: Controllers by CLI name.
CONTROLLERS: dict[str, type[Controller]] = {TDEFxFSMC.name: TDEFxFSMC}


def make_controller(
    name: str, robot: Robot | None = None, reference: str | None = None, **params: Any
) -> Controller:
    """Build the controller registered as ``name``.

    Args:
        name: A key of :data:`CONTROLLERS`.
        robot: If given, the robot's sidecar ``[controller]`` table fills parameters not in
            ``params``, and a TDE gain ᾱ still unset is proposed from the robot's true model
            (:func:`tdefx_pin.arm_defaults.propose_alpha` over the reference and sampled poses;
            ``param_sources`` records ``"proposed"``). The controller itself never sees the robot.
        reference: Generic reference kind the ᾱ proposal samples (default: the robot's).
        **params: Parameter overrides by name.
    """
    if name not in CONTROLLERS:
        raise ConfigError(unknown_choice("controller", name, CONTROLLERS))
    cls = CONTROLLERS[name]
    if robot is None:
        return cls(**params)
    params = {**robot.settings.get("controller", {}), **params}
    key = cls.alpha_key
    if key is None or key in params:
        return cls(**params)
    from ..arm_defaults import propose_alpha, robot_motion, sample_poses

    duration = float(robot.settings.get("simulation", {}).get("duration", 10.0))
    ref, _ = robot_motion(robot, reference)
    proposal = propose_alpha(robot, sample_poses(robot, ref, duration))
    ctrl = cls(**params, **{key: tuple(float(a) for a in proposal.alpha)})
    ctrl.param_sources[key] = "proposed"
    return ctrl
