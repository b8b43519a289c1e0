"""Session 32f: one reading of settings across layers and both tools (outside tester's list)."""

from __future__ import annotations

from ..mixed_arm import mixed_urdf
from . import Case

# A revolute joint then a prismatic one named "slide" (along x, travel ±0.2 m).
_MIXED = mixed_urdf("revolute", slider="slide").encode()

_SOFT = ("--set", "joint_stiffness=1000")


def _sim(id_: str, what: str, args: tuple[str, ...], message: str, **kw: object) -> Case:
    return Case(id=f"s32f-{id_}", what=what, args=("{two_link}", "--duration", "0.01", *args),
                message=message, timeout=60, before_engine=True, **kw)  # type: ignore[arg-type]  # fmt: skip


def _mixed(id_: str, what: str, args: tuple[str, ...], message: str) -> Case:
    return Case(id=f"s32f-{id_}", what=what, files={"mixed.urdf": _MIXED},
                args=("{tmp}/mixed.urdf", "--controller", "tdc", "--duration", "0.01", *args),
                message=message, timeout=60, before_engine=True)  # fmt: skip


def _sweep(id_: str, what: str, args: tuple[str, ...], message: str, **kw: object) -> Case:
    return Case(id=f"s32f-{id_}", what=what, program="tdefx-sweep",
                args=("{two_link}", "--duration", "0.01", "--out", "{tmp}/o", "--dry-run", *args),
                message=message, timeout=90, **kw)  # type: ignore[arg-type]  # fmt: skip


def _mixed_sweep(id_: str, what: str, args: tuple[str, ...], message: str) -> Case:
    return Case(id=f"s32f-{id_}", what=what, program="tdefx-sweep", files={"mixed.urdf": _MIXED},
                args=("{tmp}/mixed.urdf", "--controller", "tdc", "--duration", "0.01", "--out",
                      "{tmp}/o", "--dry-run", *args),
                message=message, timeout=90)  # fmt: skip


_MUST_SEED = "must be an integer >= 0 and <= 9223372036854775807"

CASES = [
    _sweep("config-seed", "a sweep's --config [simulation] seed = 7 (was recorded, not used)",
           ("--config", "{tmp}/cs.toml"),
           "the sweep derives every run's seed from --seed; --config sets [simulation] seed = 7",
           files={"cs.toml": b"[simulation]\nseed = 7\n"}),
    _sim("flag-and-set-seed", "--set seed=6 --seed 5 (the flag won silently)",
         ("--set", "seed=6", "--seed", "5"),
         "--seed 5 and --set seed=6 give seed two values; give it once (--seed or --set)"),
    _sim("flag-and-set-log-every", "--log-every 3 --set log_every=2 (the flag won silently)",
         ("--log-every", "3", "--set", "log_every=2"),
         "--log-every 3 and --set log_every=2 give log_every two values"),
    _sim("flag-and-set-substeps", "--substeps 2 --set substeps=3 (the flag won silently)",
         ("--substeps", "2", "--set", "substeps=3"),
         "--substeps 2 and --set substeps=3 give substeps two values"),
    _sim("flag-and-set-duration", "--duration 0.01 --set duration=0.02 (the flag won silently)",
         ("--set", "duration=0.02"),
         "--duration 0.01 and --set duration=0.02 give duration two values"),
    _sweep("sweep-flag-and-set-duration", "tdefx-sweep --duration 0.01 --set duration=0.02",
           ("--set", "duration=0.02"),
           "--duration 0.01 and --set duration=0.02 give duration two values"),
    _sweep("seed-fraction", "tdefx-sweep --seed 1.5 (the words of tdefx-sim's --seed)",
           ("--seed", "1.5"), f"--seed {_MUST_SEED}, got 1.5"),
    _sweep("seed-arabic-digits", "tdefx-sweep --seed ١٢ (Arabic-Indic digits were accepted)",
           ("--seed", "١٢"), "--seed = '١٢' is not an integer (ASCII digits)"),
    _sweep("samples-arabic-digits", "tdefx-sweep --samples ٢ (ran 2 runs)",
           ("--samples", "٢"), "--samples = '٢' is not an integer (ASCII digits)"),
    _sweep("linspace-count-arabic", "--vary duration=linspace:0.01:0.02:١ (took the count 1)",
           ("--vary", "duration=linspace:0.01:0.02:١"),
           "--vary duration: the number of points = '١' is not an integer (ASCII digits)"),
    _sweep("seed-huge", "tdefx-sweep --seed 99999999999999999999999999 (no int64 ceiling)",
           ("--seed", "99999999999999999999999999"),
           f"--seed {_MUST_SEED}, got 99999999999999999999999999"),
    _sweep("workers-fraction", "tdefx-sweep --workers 1.5", ("--workers", "1.5"),
           "--workers must be an integer >= 1 and <= 100000, got 1.5"),
    _sim("seed-double-underscore", "--seed 1__0 (read as 10)", ("--seed", "1__0"),
         "got '1__0': an underscore goes between two digits only"),
    _sim("seed-leading-underscore", "--seed _10 (read as 10)", ("--seed", "_10"),
         "got '_10': an underscore goes between two digits only"),
    _sim("seed-underscore-exponent", "--seed 1_e3 (read as 1000)", ("--seed", "1_e3"),
         "got '1_e3': an underscore goes between two digits only"),
    _sweep("vary-log-every-underscore", "--vary log_every=_1,2 (read as 1)",
           ("--vary", "log_every=_1,2"),
           "run r0000 (log_every=_1): simulation setting 'log_every' must be an integer"),
    _sim("substeps-fraction-above", "--substeps 1000.5 (said 'more than 1000', not a fraction)",
         ("--substeps", "1000.5"),
         "simulation setting 'substeps' must be an integer >= 1 and <= 1000, got 1000.5"),
    _mixed("armature-just-above", "--set armature=0.1,1.000001e6 (said 1e+06 is above 1e+06)",
           ("--set", "armature=0.1,1.000001e6"),
           "armature = 1000001.0 kg on the prismatic joint slide is above 1e+06 kg"),
    _mixed("motor-inertia-just-above", "motor_inertia 100000.001 (said 100000 is above 100000)",
           (*_SOFT, "--set", "motor_inertia=100000.001,0.1"),
           "'motor_inertia' = 100000.001 kg m^2 on the revolute joint shoulder is above 100000"),
    _mixed("backlash-joint-name", "backlash 0.5 m on the slide (named it 'joint 2')",
           (*_SOFT, "--set", "motor_inertia=0.1", "--set", "backlash=0,0.5"),
           "[0, 0.1) m of the prismatic joint slide"),
    _mixed_sweep("vary-armature-names-run", "--vary armature=[0.1,1],[0.1,1.5e6] (no run named)",
                 ("--vary", "armature=[0.1,1],[0.1,1.5e6]"),
                 "run r0001 (armature=(0.1, 1500000.0)): armature = 1.5e+06 kg on the prismatic "
                 "joint slide"),
    _mixed_sweep("set-armature-no-empty-parens", "--set armature=0.1,1.5e6 (said 'run r0000 ()')",
                 ("--set", "armature=0.1,1.5e6"), "run r0000: armature = 1.5e+06 kg"),
    Case(id="s32f-robot-upper-case", what="tdefx-sim PANDA (no suggestion)", args=("PANDA",),
         message="unknown robot 'PANDA'. Did you mean 'panda'?", timeout=60,
         before_engine=True),
]  # fmt: skip
