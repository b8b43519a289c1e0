"""The oracle holds the engine's max|q̇| row and the forcing check that reads it (review 32).

``tests/oracle_metrics.py`` lacked the accumulator's newest row ``R_VMAX`` (max|q̇| per joint,
the along-the-run input of the forcing-phase check w·max|q̇|·h_rk > 1 rad), so no test held
the engine's row, nor the phase it marks a run ``untrusted`` with, to an independent
computation. The plain scoring now fills the row from the plant's q̇ at each step's start, and
the oracle loop computes the phase from it; ``tests/test_engine.py::assert_same`` compares
both with the engine on every oracle run.
"""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin import simulator
from tdefx_pin.integrity import FORCING_PHASE_LIMIT
from tdefx_pin.metrics import A_HEADER, A_ROWS, R_VMAX, max_speed, new_accumulator
from tdefx_pin.spec import CallLayer, resolve_call

from .oracle_loop import run_oracle
from .oracle_metrics import forcing_phase_of, score_step
from .test_engine import assert_same

FAST = {"position_amp": 20.0, "position_freq": 1e4}


def _engine_and_oracle(robot, params, **settings):
    settings = {"log_every": 1, "duration": 0.02, **settings}
    got = tp.simulate(robot, tp.TDEFxFSMC(), "uncertain", scenario_params=params, **settings)
    call = CallLayer("uncertain", scenario_params=params, overrides=settings)
    spec = resolve_call(robot, tp.TDEFxFSMC(), call)
    return got, run_oracle(simulator.prepare_run(spec, robot))


def test_the_plain_row_is_the_max_speed_of_the_steps_and_the_last_row():
    n, rng = 3, np.random.default_rng(8)
    acc = new_accumulator(n, 0.01, 0.1).tolist()
    assert len(acc) == A_HEADER + A_ROWS * n and R_VMAX == A_ROWS - 1
    speeds = rng.normal(scale=4.0, size=(30, n))
    zero = np.zeros(n)
    for k, dq in enumerate(speeds):
        score_step(acc, k, k * 1e-3, zero, zero, zero, None, None, dq=dq)
    np.testing.assert_array_equal(max_speed(np.array(acc), n), np.max(np.abs(speeds), axis=0))
    freq, amp = np.array([3.0, 50.0, 1e3]), np.array([1.0, 2.0, 0.0])  # joint 3 not forced
    expected = max(3.0 * np.max(np.abs(speeds[:, 0])), 50.0 * np.max(np.abs(speeds[:, 1]))) * 1e-4
    assert forcing_phase_of(acc, n, freq, amp, 1e-4) == pytest.approx(expected, rel=1e-15)
    assert forcing_phase_of(acc, n, freq, np.zeros(n), 1e-4) == 0.0


@pytest.mark.parametrize("substeps", [1, 3])
def test_an_untrusted_forcing_run_has_the_oracles_phase(two_link, substeps):
    got, ref = _engine_and_oracle(two_link, FAST, substeps=substeps)
    assert got.status == "untrusted" and ref["forcing_phase"] > FORCING_PHASE_LIMIT
    assert got.summary["unresolved_forcing"]["phase"] == pytest.approx(ref["forcing_phase"],
                                                                       rel=1e-9)  # fmt: skip
    assert_same(got, ref)


def test_a_slow_forcing_is_ok_by_the_oracles_phase_too(two_link):
    got, ref = _engine_and_oracle(two_link, {"position_amp": 20.0, "position_freq": 300.0})
    assert got.status == "ok" and "unresolved_forcing" not in got.summary
    assert 0.0 < ref["forcing_phase"] <= FORCING_PHASE_LIMIT
    assert_same(got, ref)
