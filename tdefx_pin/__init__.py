"""tdefx_pin: validate the model-free TDEFxFSMC controller on any fixed-base URDF arm.

Pinocchio is the true plant (ABA forward dynamics, RNEA ground truth of the lumped TDE term);
the controller sees only measurements. Typical use::

    import tdefx_pin as tp

    robot = tp.load_robot("robots/two_link.urdf")
    result = tp.simulate(robot, tp.TDEFxFSMC(), scenario="uncertain", duration=5.0)
    print(result.metrics["rms_error_after_transient"])
    result.save("out")
    same = tp.SimulationResult.load("out")

``simulate`` gives the run ``tdefx-sim`` gives for the same inputs (its arguments are one layer of
``resolve_spec``: what it does not give comes from the sidecar and the defaults, a TDE gain not set
on the controller is proposed from the arm's model) and records it in ``summary["spec"]``. The
layers of the command line (defaults < sidecar < config < overrides) from Python::

    spec = tp.resolve_spec("robots/two_link.urdf", sets={"alpha": 0.5}, flags={"duration": 2.0})
    result = tp.run_spec(spec)  # result.summary["spec"] == spec.to_dict()
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ._lazy import make_lazy
from ._version import __version__

#: Where each public name is defined; its module is imported the first time the name is used
#: (see :mod:`tdefx_pin._lazy`): the command lines install their signal handlers before the
#: numerical stack loads.
_WHERE = {
    "FixedTimeBound": "bounds",
    "fixed_time_bound": "bounds",
    "Comparison": "compare",
    "compare": "compare",
    "CONTROLLERS": "controllers",
    "CTC": "controllers",
    "TDC": "controllers",
    "TDENFTSMC": "controllers",
    "AFtFoSMC": "controllers",
    "AFxSMC": "controllers",
    "Controller": "controllers",
    "ControlOutput": "controllers",
    "ModelBasedController": "controllers",
    "TDEFxFSMC": "controllers",
    "load_controller_class": "controllers",
    "ConfigError": "exceptions",
    "ParameterError": "exceptions",
    "RobotLoadError": "exceptions",
    "RunInterrupted": "exceptions",
    "TdefxError": "exceptions",
    "UnknownKeyError": "exceptions",
    "FractionalOperator": "fractional",
    "Measurement": "measurement",
    "ReferenceSample": "measurement",
    "build_nominal_model": "nominal",
    "scaled_inertia": "nominal",
    "Progress": "progress",
    "TqdmProgress": "progress",
    "ExponentialReference": "references",
    "SimulationResult": "result",
    "Robot": "robot",
    "available_robots": "robot",
    "load_robot": "robot",
    "SCENARIOS": "scenarios",
    "Scenario": "scenarios",
    "make_scenario": "scenarios",
    "SimulationSettings": "settings",
    "simulate": "simulator",
    "RunSpec": "spec",
    "resolve_spec": "spec",
    "run_spec": "simulator",
    "make_controller": "spec",
    "load_sweep": "sweep.frame",
}
make_lazy(__name__, _WHERE)

if TYPE_CHECKING:  # type checkers and editors see the names as plain imports
    from .bounds import FixedTimeBound, fixed_time_bound
    from .compare import Comparison, compare
    from .controllers import (
        CONTROLLERS,
        CTC,
        TDC,
        TDENFTSMC,
        AFtFoSMC,
        AFxSMC,
        Controller,
        ControlOutput,
        ModelBasedController,
        TDEFxFSMC,
        load_controller_class,
    )
    from .exceptions import (
        ConfigError,
        ParameterError,
        RobotLoadError,
        RunInterrupted,
        TdefxError,
        UnknownKeyError,
    )
    from .fractional import FractionalOperator
    from .measurement import Measurement, ReferenceSample
    from .nominal import build_nominal_model, scaled_inertia
    from .progress import Progress, TqdmProgress
    from .references import ExponentialReference
    from .result import SimulationResult
    from .robot import Robot, available_robots, load_robot
    from .scenarios import SCENARIOS, Scenario, make_scenario
    from .settings import SimulationSettings
    from .simulator import run_spec, simulate
    from .spec import RunSpec, make_controller, resolve_spec
    from .sweep.frame import load_sweep

__all__ = [
    "CONTROLLERS",
    "CTC",
    "SCENARIOS",
    "TDC",
    "TDENFTSMC",
    "AFtFoSMC",
    "AFxSMC",
    "Comparison",
    "ConfigError",
    "ControlOutput",
    "Controller",
    "ExponentialReference",
    "FixedTimeBound",
    "FractionalOperator",
    "Measurement",
    "ModelBasedController",
    "ParameterError",
    "Progress",
    "ReferenceSample",
    "Robot",
    "RobotLoadError",
    "RunInterrupted",
    "RunSpec",
    "Scenario",
    "SimulationResult",
    "SimulationSettings",
    "TDEFxFSMC",
    "TdefxError",
    "TqdmProgress",
    "UnknownKeyError",
    "__version__",
    "available_robots",
    "build_nominal_model",
    "compare",
    "fixed_time_bound",
    "load_controller_class",
    "load_robot",
    "load_sweep",
    "make_controller",
    "make_scenario",
    "resolve_spec",
    "run_spec",
    "scaled_inertia",
    "simulate",
]
