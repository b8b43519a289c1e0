"""Session 32a: rotor inertia and backlash bounds per joint kind, integer settings read alike."""

from __future__ import annotations

from ..mixed_arm import mixed_urdf
from . import Case

# A revolute joint then a prismatic one (slides along x, travel ±0.2 m).
_MIXED = mixed_urdf("revolute").encode()


def _mixed(id_: str, what: str, args: tuple[str, ...], message: str) -> Case:
    return Case(id=f"s32a-{id_}", what=what, files={"mixed.urdf": _MIXED},
                args=("{tmp}/mixed.urdf", "--controller", "tdc", "--duration", "0.01", *args),
                message=message, timeout=60, before_engine=True)  # fmt: skip


def _sim(id_: str, what: str, args: tuple[str, ...], message: str, **kw: object) -> Case:
    return Case(id=f"s32a-{id_}", what=what, args=("{two_link}", "--duration", "0.01", *args),
                message=message, timeout=60, before_engine=True, **kw)  # type: ignore[arg-type]  # fmt: skip


CASES = [
    _sim("set-seed-nan", "--set seed=nan (raised ValueError with a traceback)",
         ("--set", "seed=nan"),
         "simulation setting 'seed' must be an integer >= 0 and <= 9223372036854775807, got nan"),
    _sim("seed-fraction", "--seed 1.5 (the same words as --set seed=1.5 and seed = 1.5)",
         ("--seed", "1.5"), "simulation setting 'seed' must be an integer >= 0"),
    _sim("config-seed-huge", "--config [simulation] seed = 10**30 (above what an int64 holds)",
         ("--config", "{tmp}/c.toml"), "must be an integer >= 0 and <= 9223372036854775807",
         files={"c.toml": b"[simulation]\nseed = 1000000000000000000000000000000\n"}),
    _sim("log-every-hex", "--log-every 0x10 (text that is not a decimal number)",
         ("--log-every", "0x10"), "got '0x10': write it in decimal digits"),
]  # fmt: skip

_SOFT = ("--set", "joint_stiffness=1000", "--set", "motor_inertia=0.1")

CASES += [
    _sim("armature-huge", "--set armature=1e300 (a rotor inertia no drive has; was accepted)",
         ("--set", "armature=1e300"),
         "armature = 1e+300 kg m^2 on the revolute joint joint1 is above 100000 kg m^2"),
    _sim("config-armature-huge", "--config [robot] armature = [0.5, 1e300] (was accepted)",
         ("--config", "{tmp}/c.toml"), "on the revolute joint joint2 is above 100000 kg m^2",
         files={"c.toml": b"[robot]\narmature = [0.5, 1e300]\n"}),
    _mixed("armature-prismatic", "--set armature=0,2e6 on an arm whose joint 2 is prismatic",
           ("--set", "armature=0,2e6"),
           "armature = 2e+06 kg on the prismatic joint slider is above 1e+06 kg"),
    _sim("motor-inertia-huge", "--set motor_inertia=1e300 on an elastic joint (was accepted)",
         ("--set", "joint_stiffness=1000", "--set", "motor_inertia=1e300"),
         "'motor_inertia' = 1e+300 kg m^2 on the revolute joint joint1 is above 100000 kg m^2"),
    _mixed("backlash-prismatic", "backlash 0.5 m on a prismatic joint (the bound was pi, in rad)",
           (*_SOFT, "--set", "backlash=0,0.5"),
           "'backlash' = 0.5 is outside its valid range [0, 0.1) m of the prismatic joint slider"),
    _mixed("backlash-revolute-mixed", "backlash 3.5 rad on the revolute joint of a mixed arm",
           (*_SOFT, "--set", "backlash=3.5,0"),
           "'backlash' = 3.5 is outside its valid range [0, 3.14159) rad of the revolute joint"),
]  # fmt: skip
