"""Elastic joints with backlash (the drive chain's last stage): bad settings, one line, exit 2."""

from __future__ import annotations

from . import Case, ends_before_the_engine


def bad(id: str, args: tuple[str, ...], message: str) -> Case:
    """A case running the paper's arm with ``args``."""
    return Case(id=f"elastic-{id}", what=" ".join(args), args=("{two_link}", *args),
                message=message)  # fmt: skip


_SOFT = ("--set", "joint_stiffness=100", "--set", "motor_inertia=0.1")

CASES = [
    bad("stiffness-negative", ("--set", "joint_stiffness=-1"),
        "'joint_stiffness' = -1 is outside its valid range >= 0 N m/rad"),
    bad("stiffness-nan", ("--set", "joint_stiffness=nan"),
        "'joint_stiffness' = nan is outside its valid range >= 0 N m/rad"),
    bad("stiffness-count", ("--set", "joint_stiffness=1,2,3"),
        "'joint_stiffness' has 3 values but the robot has 2 joints"),
    bad("motor-inertia-negative", ("--set", "motor_inertia=-0.1"),
        "'motor_inertia' = -0.1 is outside its valid range >= 0 kg m^2"),
    bad("motor-inertia-nan", ("--set", "motor_inertia=nan"),
        "'motor_inertia' = nan is outside its valid range >= 0 kg m^2"),
    bad("motor-inertia-zero", ("--set", "joint_stiffness=100,0"),
        "'motor_inertia' is 0 on joint(s) joint1 whose joint_stiffness is > 0"),
    bad("backlash-pi", (*_SOFT, "--set", "backlash=3.1416"),
        "'backlash' = 3.1416 is outside its valid range [0, 3.14159) rad"),
    bad("backlash-negative", (*_SOFT, "--set", "backlash=-0.01"),
        "'backlash' = -0.01 is outside its valid range >= 0 rad or m"),
    bad("measure-side-unknown", (*_SOFT, "--set", "measure_side=moter"),
        "measure_side 'moter'. Did you mean 'motor'?"),
    bad("measure-side-number", (*_SOFT, "--set", "measure_side=0.5"),
        "unknown value of the scenario parameter measure_side '0.5'. Valid choices: link, motor"),
    bad("stiffness-beyond-rk4", ("--set", "joint_stiffness=1e9", "--set", "motor_inertia=0.1"),
        "is beyond RK4's stability at dt/substeps = 0.0001 s (h_rk ω = 10.9 > 2√2 = 2.83); "
        "use --substeps 39"),
    bad("stiffness-beyond-floating-point",
        ("--set", "joint_stiffness=1e300", "--set", "motor_inertia=1e-300"),
        "the springs' fastest mode ω = inf rad/s"),
]  # fmt: skip
CASES = ends_before_the_engine(
    CASES, but=("elastic-stiffness-beyond-rk4", "elastic-stiffness-beyond-floating-point")
)
