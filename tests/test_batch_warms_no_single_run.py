"""The batch backend compiles only its own lock-step kernels, not a single run's loop.

It builds each run's engine for the workspace and arrays the lock-step kernels advance, but
never runs that engine's loop; warming the engine's entry kernels up (numba compiles them on
a first run on a machine) cost about 13 CPU s of the first batch sweep for nothing. The
engine warms up only when its own loop is about to run (:meth:`Engine.warm_up`).
"""

from __future__ import annotations

import os

import pytest

from tdefx_pin import engine
from tdefx_pin.engine.runner import Engine
from tdefx_pin.sweep import SweepSpec, parse_axis, read_rows, run_sweep

from .conftest import TWO_LINK


@pytest.mark.skipif(not engine.compiled(), reason="the batch loop needs numba")
def test_a_batch_sweep_never_warms_a_single_runs_loop_up(tmp_path, monkeypatch):
    def refuse(self):  # the single run's entry kernels, compiled or loaded
        raise AssertionError("the batch backend warmed a single run's loop up")

    monkeypatch.setattr(Engine, "warm_up", refuse)
    spec = SweepSpec(robot=str(TWO_LINK), axes=[parse_axis("initial_error_scale=0.5,1")],
                     simulation={"duration": 0.02})  # fmt: skip
    run_sweep(spec, tmp_path / "o", backend="batch", workers=1)
    rows = read_rows(tmp_path / "o")
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert {r["worker"] for r in rows} == {f"{os.uname().nodename}:{os.getpid()}"}  # batched
