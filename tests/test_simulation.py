"""Closed-loop runs: the paper's run converges, and every logged row is physically consistent."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import tdefx_pin as tp
from tdefx_pin.plant import Plant
from tdefx_pin.scenarios import make_scenario

CONTRACT = ("t", "q", "q_ref", "dq", "dq_ref", "ddq", "ddq_meas", "u", "psi", "psi_hat", "s")


def paper_uncertainty(q, dq):
    f = np.array([1.5 * dq[0] + 0.5 * np.sin(1.5 * q[0]), 1.3 * dq[1] + 0.8 * np.sin(2 * q[1])])
    d = np.array([0.5 * np.sin(dq[0]), 1.1 * np.sin(dq[1])])
    return f + d


def test_paper_run_converges(paper_run):
    assert paper_run.status == "ok"
    a = paper_run.arrays
    late = a["t"] >= 1.0
    assert np.max(np.abs(a["error"][late])) < 2e-3
    m = paper_run.metrics
    assert m["max_abs_torque"][0] > 1e3  # the paper's gains with a 1.9 rad initial error
    assert all(v < 5e-4 for v in m["tde_rms_error_after_transient"])
    assert m["tde_condition_max"] < 1.0


def test_logged_rows_satisfy_the_equation_of_motion(paper_run, two_link):
    """RNEA(q, dq, ddq) + f̃ + d̃ = u on every row, by an independent computation."""
    model = two_link.model
    data = model.createData()
    a = paper_run.arrays
    for q, dq, ddq, u in zip(a["q"], a["dq"], a["ddq"], a["u"], strict=True):
        tau = pin.rnea(model, data, q, dq, ddq) + paper_uncertainty(q, dq)
        assert np.max(np.abs(tau - u)) <= 1e-9 * max(1.0, np.max(np.abs(u)))
    np.testing.assert_allclose(a["psi"], a["ddq"] - a["u"] / 0.6, rtol=1e-9, atol=1e-9)
    assert paper_run.metrics["rnea_residual_relative"] < 1e-12


def test_tde_estimate_is_the_delayed_truth(paper_run):
    """Ψ̂(t) = q̈_meas(t) − u(t − h)/α; q_ref is the paper's reference."""
    a = paper_run.arrays
    t = a["t"]
    q1d = 0.35 * np.exp(-4 * t) - 1.4 * np.exp(-t) + 1.25
    q2d = -0.25 * np.exp(-4 * t) * np.exp(-t) + 1.25
    np.testing.assert_allclose(a["q_ref"], np.stack([q1d, q2d], axis=1), atol=1e-14)
    np.testing.assert_array_equal(a["q"][0], [2.1, 0.3])
    late = t > 1.0
    assert np.max(np.abs(a["psi"][late] - a["psi_hat"][late])) < 1e-3


def test_plant_conserves_energy_without_gravity_and_uncertainty(two_link):
    model = pin.Model(two_link.model)
    model.gravity.linear[:] = 0.0
    plant = Plant(model, make_scenario("nominal", 2))
    plant.reset(np.array([0.3, -0.4]), np.array([2.0, -3.0]))
    data = model.createData()

    def energy():  # 0.5 v^T M v with M from CRBA, which includes the armature
        m = pin.crba(model, data, plant.q)
        m = np.triu(m) + np.triu(m, 1).T
        return 0.5 * plant.v @ m @ plant.v

    e0 = energy()
    for k in range(2000):
        plant.step(np.zeros(2), k * 1e-3, 1e-3)
    assert abs(energy() - e0) / e0 < 1e-9


def test_rk4_substeps_agree(two_link):
    scen = make_scenario("uncertain", 2)
    ends = []
    for sub in (1, 4):
        plant = Plant(two_link.model, scen, substeps=sub)
        plant.reset(np.array([0.5, 0.2]), np.array([0.0, 1.0]))
        for k in range(100):
            plant.step(np.array([3.0, -1.0]), k * 1e-3, 1e-3)
        ends.append(np.concatenate([plant.q, plant.v]))
    np.testing.assert_allclose(ends[0], ends[1], atol=1e-10)


def test_nominal_scenario_has_no_uncertainty(two_link):
    res = tp.simulate(two_link, tp.TDEFxFSMC(), "nominal", duration=0.05)
    model, data = two_link.model, two_link.model.createData()
    a = res.arrays
    for q, dq, ddq, u in zip(a["q"], a["dq"], a["ddq"], a["u"], strict=True):
        np.testing.assert_allclose(pin.rnea(model, data, q, dq, ddq), u, atol=1e-9)
    assert res.summary["scenario"] == "nominal"


def test_result_roundtrip_and_contract(paper_run, tmp_path):
    paper_run.save(tmp_path)
    loaded = tp.SimulationResult.load(tmp_path)
    assert loaded.summary == paper_run.summary
    rows = len(paper_run.arrays["t"])
    for key in CONTRACT:
        np.testing.assert_array_equal(loaded.arrays[key], paper_run.arrays[key])
        assert loaded.arrays[key].shape[0] == rows
        assert np.all(np.isfinite(loaded.arrays[key]))
    np.testing.assert_allclose(np.diff(loaded.t), 10 * 1e-4)


def test_divergence_stops_the_run_and_keeps_rows():
    robot = tp.load_robot("ur5")  # alpha = 0.6 violates the TDE condition on this arm
    res = tp.simulate(robot, tp.TDEFxFSMC(), "uncertain", duration=0.5, log_every=1)
    assert res.status == "diverged"
    assert res.summary["divergence"]["cause"]
    assert 0 < len(res.arrays["t"]) < 5000
    assert all(np.all(np.isfinite(v)) for v in res.arrays.values())


@pytest.mark.parametrize("log_every", [1, 7])
def test_log_decimation(two_link, log_every):
    res = tp.simulate(two_link, tp.TDEFxFSMC(), duration=0.01, log_every=log_every)
    assert len(res.arrays["t"]) == -(-100 // log_every)
    assert res.summary["steps"] == 100
