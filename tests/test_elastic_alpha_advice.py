"""An elastic arm's run does not advise the rigid arm's ᾱ: the tester's motor-side run printed
ρ = 20.04 "(must stay < 1)" and suggested the rigid arm's ᾱ = 0.0666, 0.01834, although the
motor-side condition is 0 < ᾱ_i < 2 B_i (docs/guide/arms.md)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from tdefx_pin.cli import main
from tdefx_pin.integrity import motor_side_condition

from .conftest import TWO_LINK

MOTOR = [str(TWO_LINK), "--duration", "0.02", "--set", "joint_stiffness=1e5",
         "--set", "motor_inertia=0.5", "--set", "measure_side=motor",
         "--set", "armature=0"]  # fmt: skip


def test_the_motor_side_condition_is_0_lt_alpha_lt_2b_on_the_elastic_joints():
    sc = SimpleNamespace(joint_stiffness=np.array([1e5, 0.0]), motor_inertia=np.array([0.5, 0]),
                         measure_side="motor")  # fmt: skip
    got = motor_side_condition(sc, np.array([0.6, 3.0]))
    assert got == {"joints": [1], "upper": [1.0], "holds": True, "failing": [],
                   "alpha_from_b": [0.5, 3.0]}  # fmt: skip
    assert not motor_side_condition(sc, np.array([1.0, 3.0]))["holds"]  # 2B itself: |1-α/B| = 1
    assert motor_side_condition(SimpleNamespace(**{**vars(sc), "measure_side": "link"}),
                                np.ones(2)) is None  # fmt: skip


def test_a_motor_side_run_does_not_advise_the_rigid_arms_alpha(capsys, caplog):
    assert main(MOTOR) == 0  # the default 0.6 < 2 B = 1: holds
    out = capsys.readouterr().out
    assert "suggests" not in caplog.text  # no rigid-arm proposal
    assert "along the run" in out and "(must stay < 1)" not in out
    assert "the rigid arm's M(q)" in out
    assert "0 < alpha_i < 2 B_i = [1, 1] on joints [1, 2]: holds" in out


def test_a_motor_side_alpha_beyond_2b_is_advised_alpha_b(capsys, caplog):
    main([*MOTOR, "--set", "alpha=2"])
    assert "0 < alpha_i < 2 B_i = [1, 1] on joints [1, 2]: violated" in capsys.readouterr().out
    assert "violates the motor-side TDE condition" in caplog.text
    assert "--set alpha=0.5,0.5" in caplog.text and "suggests" not in caplog.text
