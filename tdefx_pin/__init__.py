"""tdefx_pin: validate the model-free TDEFxFSMC controller on any fixed-base URDF arm.

Pinocchio is the true plant (ABA forward dynamics, RNEA ground truth of the lumped TDE term);
the controller sees only measurements. Typical use::

    import tdefx_pin as tp

    robot = tp.load_robot("robots/two_link.urdf")
    result = tp.simulate(robot, tp.TDEFxFSMC(), scenario="uncertain", duration=5.0)
    print(result.metrics["rms_error_after_transient"])
    result.save("out")
    same = tp.SimulationResult.load("out")
"""

from __future__ import annotations

__version__ = "0.1.0"

from .controllers import CONTROLLERS, Controller, ControlOutput, TDEFxFSMC, make_controller
from .exceptions import ConfigError, ParameterError, RobotLoadError, TdefxError
from .fractional import FractionalOperator
from .measurement import Measurement, ReferenceSample
from .references import ExponentialReference
from .result import SimulationResult
from .robot import Robot, available_robots, load_robot
from .scenarios import SCENARIOS, Scenario, make_scenario
from .settings import SimulationSettings
from .simulator import simulate

__all__ = [
    "CONTROLLERS",
    "SCENARIOS",
    "ConfigError",
    "ControlOutput",
    "Controller",
    "ExponentialReference",
    "FractionalOperator",
    "Measurement",
    "ParameterError",
    "ReferenceSample",
    "Robot",
    "RobotLoadError",
    "Scenario",
    "SimulationResult",
    "SimulationSettings",
    "TDEFxFSMC",
    "TdefxError",
    "__version__",
    "available_robots",
    "load_robot",
    "make_controller",
    "make_scenario",
    "simulate",
]
