"""Scenarios beyond the paper: each effect is real, checked by an independent computation.

Short runs on the paper's arm (0.2 s, every step logged). The independent checks use the
closed form of the arm (a payload at the tip of link 2 is m2 + m_p there), RNEA on models
built here, and a recording controller that keeps what the controller was shown.
"""

from __future__ import annotations

import json
import logging

import numpy as np
import pinocchio as pin
import pytest

import tdefx_pin as tp
from tdefx_pin.actuation import resolve_torque_limit
from tdefx_pin.cli import main
from tdefx_pin.exceptions import ConfigError, ParameterError
from tdefx_pin.overrides import split_sets
from tdefx_pin.plant import payload_frame, with_payload
from tdefx_pin.report import format_summary
from tdefx_pin.scenarios import SCENARIO_PARAMS, make_scenario, parse_scenario_names
from tdefx_pin.wording import command_line_wording

from .conftest import TWO_LINK
from .test_simulation import paper_uncertainty
from .test_two_link_model import INERTIA, L1, L2, M1, M2, G

ALPHA = 0.6
H = 1e-4


class Recording(tp.TDEFxFSMC):
    """The paper's controller, keeping every measurement it was given."""

    def reset(self, n_dof: int, dt: float, horizon: int) -> None:
        super().reset(n_dof, dt, horizon)
        self.seen: list[tp.Measurement] = []

    def compute(self, meas: tp.Measurement, ref: tp.ReferenceSample) -> tp.ControlOutput:
        self.seen.append(meas)
        return super().compute(meas, ref)


def run(two_link, scenario, duration=0.2, seed=0, ctrl=None, **params):
    ctrl = ctrl if ctrl is not None else tp.TDEFxFSMC()
    return tp.simulate(
        two_link, ctrl, scenario, duration=duration, log_every=1, seed=seed,
        scenario_params=params,
    )  # fmt: skip


def closed_form_torque(q, dq, ddq, m2):
    """M q̈ + C q̇ + g of the paper's arm with tip mass m2 on link 2 (SPEC §1)."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    m11 = (M1 + m2) * L1**2 + m2 * L2**2 + 2 * m2 * L1 * L2 * c2 + INERTIA
    m12 = m2 * L2**2 + m2 * L1 * L2 * c2
    m22 = m2 * L2**2 + INERTIA
    cor = m2 * L1 * L2 * s2 * np.array([-(2 * dq[0] * dq[1] + dq[1] ** 2), dq[0] ** 2])
    g1 = np.cos(q[0]) * (M1 * L1 + m2 * L1) * G + np.cos(q[0] + q[1]) * m2 * L2 * G
    grav = np.array([g1, np.cos(q[0] + q[1]) * m2 * L2 * G])
    return np.array([[m11, m12], [m12, m22]]) @ ddq + cor + grav


# --- names, composition, parameters -------------------------------------------------------


def test_composition_is_canonical_and_nominal_stands_alone():
    assert parse_scenario_names("noise, uncertain") == ("uncertain", "noise")
    with pytest.raises(ConfigError, match="names 'noise' twice"):  # once each (outside30)
        parse_scenario_names("noise, uncertain,noise")
    assert parse_scenario_names("nominal") == ()
    scen = make_scenario("saturation,payload", 2)
    assert scen.name == "payload,saturation"
    assert scen.payload is not None and scen.torque_limit is not None
    assert scen.fault is None and scen.noise is None
    # payload alone is the rigid-body arm plus the payload: no f~, d~
    assert not scen.active
    assert make_scenario("uncertain,payload", 2).active
    with pytest.raises(ConfigError, match="'nominal' adds nothing and cannot be combined"):
        parse_scenario_names("nominal,noise")


@pytest.mark.parametrize("name", ["uncertain,windy", "uncertain,", "paylod"])
def test_unknown_or_empty_names_list_the_valid_ones(name):
    with pytest.raises(ConfigError) as err:
        make_scenario(name, 2)
    choices = "fault, friction, noise, nominal, payload, saturation, uncertain"
    assert f"Valid choices: {choices}" in str(err.value)


@pytest.mark.parametrize(
    "params,needle",
    [
        ({"fault_loss": 1.5}, "'fault_loss' = 1.5 is outside its valid range [0, 1]"),
        ({"fault_joint": 3}, "give an integer in 1..2"),
        ({"fault_joint": 1.5}, "give an integer in 1..2"),
        ({"noise_q": -1e-3}, "'noise_q' = -0.001 is outside its valid range >= 0"),
        ({"payload_mass": -1}, "'payload_mass' = -1 is outside its valid range >= 0"),
        ({"torque_limit": (1, 2, 3)}, "3 values but the robot has 2 joints"),
        ({"payload_mas": 1}, "Did you mean 'payload_mass'"),
    ],
)
def test_parameters_are_validated(params, needle):
    with pytest.raises(ParameterError if "Did you" not in needle else ConfigError) as err:
        make_scenario("payload,fault,noise,saturation", 2, params)
    assert needle in str(err.value)


def test_every_scenario_parameter_is_a_set_key(tmp_path):
    for spec in SCENARIO_PARAMS:
        assert spec.doc
        assert split_sets([f"{spec.name}=1"], [])["scenario"] == {spec.name: "1"}
    out = tmp_path / "o"
    argv = [str(TWO_LINK), "--duration", "0.02", "--scenario", "noise,uncertain",
            "--set", "noise_q=2e-4", "--out", str(out), "--quiet"]  # fmt: skip
    assert main(argv) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["scenario"] == "uncertain,noise"
    assert s["parameters"]["scenario"]["noise_q"] == 2e-4


def test_cli_rejects_bad_scenarios_in_one_line(capsys):
    for argv, needle in (
        (["--scenario", "nominal,noise"], "cannot be combined"),
        (["--scenario", "uncertain,fault", "--set", "fault_loss=2"], "valid range [0, 1]"),
    ):
        assert main([str(TWO_LINK), *argv]) == 2
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1


def test_parameters_of_an_absent_effect_warn(caplog):
    with caplog.at_level(logging.WARNING, logger="tdefx_pin.scenarios"):
        make_scenario("uncertain", 2, {"payload_mass": 2.0})
    assert "scenario='uncertain,payload'" in caplog.text  # from Python: the keyword
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="tdefx_pin.scenarios"), command_line_wording():
        make_scenario("uncertain", 2, {"payload_mass": 2.0})
    assert "--scenario uncertain,payload" in caplog.text


# --- payload -------------------------------------------------------------------------------


def test_payload_changes_the_plant_at_the_switch_time(two_link):
    """RNEA with the mass reproduces the applied torque after t_switch, without it before."""
    mp, ts = 0.7, 0.1
    res = run(two_link, "uncertain,payload", payload_mass=mp, payload_time=ts)
    a = res.arrays
    after = a["t"] >= ts - 1e-9
    assert 0 < after.sum() < len(after)
    for q, dq, ddq, u, late in zip(a["q"], a["dq"], a["ddq"], a["u"], after, strict=True):
        f = paper_uncertainty(q, dq)
        with_mass = closed_form_torque(q, dq, ddq, M2 + mp) + f
        without = closed_form_torque(q, dq, ddq, M2) + f
        right, wrong = (with_mass, without) if late else (without, with_mass)
        np.testing.assert_allclose(right, u, atol=1e-9 * max(1.0, np.abs(u).max()))
        assert np.abs(wrong - u).max() > 0.1  # the payload's torque is really there
    np.testing.assert_allclose(a["psi"], a["ddq"] - a["u"] / ALPHA, rtol=1e-9, atol=1e-9)
    assert res.metrics["rnea_residual_relative"] < 1e-12
    # the TDE condition is evaluated with the heavier arm after the switch
    loaded = with_payload(two_link.model, mp)
    k = int(np.flatnonzero(after)[0])
    m = pin.crba(loaded, loaded.createData(), a["q"][k])
    minv = np.linalg.inv(np.triu(m) + np.triu(m, 1).T)
    assert a["tde_condition"][k] == pytest.approx(
        np.linalg.norm(np.eye(2) - minv * ALPHA, 2), rel=1e-9
    )


def test_payload_sits_at_the_tool_frame(two_link):
    model = two_link.model
    assert model.frames[payload_frame(model)].name == "tip"
    res = run(two_link, "payload", duration=0.01)
    assert res.summary["parameters"]["scenario"]["payload_frame"] == "tip"
    loaded = with_payload(model, 2.0)
    assert loaded.inertias[2].mass == pytest.approx(M2 + 2.0)
    np.testing.assert_allclose(loaded.inertias[2].lever, [L2, 0, 0], atol=1e-15)
    assert model.inertias[2].mass == pytest.approx(M2)  # the robot's model is untouched


def test_payload_frame_of_an_arm_with_finger_joints():
    """Two finger joints on the wrist: the payload goes to the wrist's tool frame."""
    model = pin.Model()
    parent = 0
    for name in ("shoulder", "wrist"):
        parent = model.addJoint(parent, pin.JointModelRY(), pin.SE3.Identity(), name)
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
        model.addJointFrame(parent)
    tool = pin.Frame("tool", parent, 0, pin.SE3(np.eye(3), np.array([0, 0, 0.2])), pin.OP_FRAME)
    wrist_tool = model.addFrame(tool)
    for name in ("finger_a", "finger_b"):
        j = model.addJoint(parent, pin.JointModelPX(), pin.SE3.Identity(), name)
        model.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
        model.addJointFrame(j)
    assert payload_frame(model) == wrist_tool
    loaded = with_payload(model, 1.0)
    assert loaded.inertias[parent].mass == pytest.approx(model.inertias[parent].mass + 1.0)


# --- fault -----------------------------------------------------------------------------------


def test_fault_scales_the_applied_torque_and_the_controller_is_not_told(two_link):
    loss, tf = 0.4, 0.1
    ctrl = Recording()
    res = run(two_link, "uncertain,fault", ctrl=ctrl, fault_joint=2, fault_loss=loss,
              fault_time=tf)  # fmt: skip
    a = res.arrays
    late = a["t"] >= tf - 1e-9
    np.testing.assert_array_equal(a["u"][~late], a["u_cmd"][~late])
    np.testing.assert_array_equal(a["u"][late, 0], a["u_cmd"][late, 0])
    np.testing.assert_allclose(a["u"][late, 1], (1 - loss) * a["u_cmd"][late, 1], rtol=1e-15)
    assert np.abs(a["u_cmd"][late, 1]).min() > 0.1  # the loss is not of a zero torque
    # the plant moved under the applied torque
    model, data = two_link.model, two_link.model.createData()
    for q, dq, ddq, u in zip(a["q"], a["dq"], a["ddq"], a["u"], strict=True):
        tau = pin.rnea(model, data, q, dq, ddq) + paper_uncertainty(q, dq)
        np.testing.assert_allclose(tau, u, atol=1e-9 * max(1.0, np.abs(u).max()))
    # the drives report the command; the lost torque is part of the lumped term Ψ
    u_prev = np.array([m.u_prev for m in ctrl.seen])
    np.testing.assert_array_equal(u_prev[1:], a["u_cmd"][:-1])
    np.testing.assert_array_equal(a["u_reported"], a["u_cmd"])
    np.testing.assert_allclose(a["psi"], a["ddq"] - a["u_cmd"] / ALPHA, rtol=1e-9, atol=1e-9)


# --- noise and the acceleration filter --------------------------------------------------------


def test_noise_has_the_given_sigma_and_leaves_the_truth_alone(two_link):
    sq, sdq = np.array([1e-3, 3e-4]), np.array([2e-2, 5e-3])
    ctrl = Recording()
    res = run(two_link, "uncertain,noise", ctrl=ctrl, noise_q=tuple(sq), noise_dq=tuple(sdq))
    a = res.arrays
    nq_err = a["q_meas"] - a["q"]
    ndq_err = a["dq_meas"] - a["dq"]
    rows = len(a["t"])  # 2000: the sample std is within ~3 % (1.6 % one sigma)
    np.testing.assert_allclose(nq_err.std(axis=0), sq, rtol=0.05)
    np.testing.assert_allclose(ndq_err.std(axis=0), sdq, rtol=0.05)
    assert np.all(np.abs(nq_err.mean(axis=0)) < 4 * sq / np.sqrt(rows))
    # the controller saw the noisy values, and q̈ by finite differences of them
    np.testing.assert_array_equal([m.q for m in ctrl.seen], a["q_meas"])
    fd_true = np.diff(a["dq"], axis=0) / H
    np.testing.assert_allclose(
        (a["ddq_meas"][1:] - fd_true).std(axis=0), np.sqrt(2) * sdq / H, rtol=0.05
    )
    # metrics score the true tracking error, and the plant's consistency is untouched
    np.testing.assert_allclose(a["error"], a["q"] - a["q_ref"], atol=1e-15)
    assert res.metrics["rnea_residual_relative"] < 1e-12


def test_noise_is_seeded(two_link):
    runs = [run(two_link, "uncertain,noise", duration=0.02, seed=s) for s in (5, 5, 6)]
    for key in ("q_meas", "dq_meas", "u", "q"):
        np.testing.assert_array_equal(runs[0].arrays[key], runs[1].arrays[key])
    assert not np.array_equal(runs[0].arrays["q_meas"], runs[2].arrays["q_meas"])
    assert not np.array_equal(runs[0].arrays["u"], runs[2].arrays["u"])
    assert runs[0].summary["seed"] == 5


def test_accel_filter_is_the_documented_first_order_low_pass(two_link):
    fc = 300.0
    res = run(two_link, "uncertain", duration=0.05, accel_filter_hz=fc)
    a = res.arrays
    beta = 1 - np.exp(-2 * np.pi * fc * H)
    x = np.diff(a["dq"], axis=0) / H  # unfiltered backward differences, rows 1..
    y = [x[0]]
    for xk in x[1:]:
        y.append(y[-1] + beta * (xk - y[-1]))
    np.testing.assert_array_equal(a["ddq_meas"][0], [0.0, 0.0])
    np.testing.assert_allclose(a["ddq_meas"][1:], np.array(y), rtol=1e-9, atol=1e-9)
    assert not np.allclose(a["ddq_meas"][1:], x, rtol=1e-3)


def test_accel_filter_attenuates_noise(two_link):
    raw = run(two_link, "uncertain,noise", duration=0.1, noise_dq=1e-2).arrays
    lp = run(two_link, "uncertain,noise", duration=0.1, noise_dq=1e-2, accel_filter_hz=100.0)
    a = lp.arrays
    fd_raw = np.diff(raw["dq"], axis=0) / H
    fd_lp = np.diff(a["dq"], axis=0) / H
    late = slice(200, None)  # past the filter's settling and the largest transient
    noise_raw = (raw["ddq_meas"][1:] - fd_raw)[late].std(axis=0)
    noise_lp = (a["ddq_meas"][1:] - fd_lp)[late].std(axis=0)
    assert np.all(noise_lp < 0.2 * noise_raw)


# --- saturation --------------------------------------------------------------------------------


def test_saturation_clips_and_the_controller_is_told(two_link):
    limit = np.array([50.0, 30.0])
    ctrl = Recording()
    res = run(two_link, "uncertain,saturation", ctrl=ctrl, duration=0.1, torque_limit=tuple(limit))
    a = res.arrays
    assert np.all(np.abs(a["u"]) <= limit)
    np.testing.assert_array_equal(a["u"], np.clip(a["u_cmd"], -limit, limit))
    clipped = np.abs(a["u_cmd"]) > limit
    assert clipped.any(axis=0).all()  # the limit really acted on both joints
    assert res.metrics["saturated_steps"] == clipped.sum(axis=0).tolist()
    assert res.metrics["max_abs_torque"] == limit.tolist()
    assert max(res.metrics["max_abs_torque_commanded"]) > 100.0
    u_prev = np.array([m.u_prev for m in ctrl.seen])
    np.testing.assert_array_equal(u_prev[1:], a["u"][:-1])
    np.testing.assert_allclose(a["psi"], a["ddq"] - a["u"] / ALPHA, rtol=1e-9, atol=1e-9)
    assert res.metrics["rnea_residual_relative"] < 1e-12
    steps = " / ".join(str(v) for v in clipped.sum(axis=0))
    assert f"torque limit 50 / 30 N m acted in {steps} control steps" in format_summary(res)


def test_saturation_defaults_to_the_urdf_effort_limits(two_link):
    res = run(two_link, "saturation", duration=0.01)
    assert res.metrics["torque_limit"] == [5000.0, 5000.0]  # robots/two_link.urdf effort
    model = pin.Model(two_link.model)
    model.effortLimit = np.array([0.0, np.finfo(float).max])
    np.testing.assert_array_equal(
        resolve_torque_limit(np.array([7.0, 8.0]), model, ["a", "b"]), [7.0, 8.0]
    )
    for given, bad in (([0.0, 8.0], "a"), ([7.0, 0.0], "b")):
        with pytest.raises(ConfigError, match=f"joint '{bad}' has no usable URDF effort limit"):
            resolve_torque_limit(np.array(given), model, ["a", "b"])


# --- all of them at once -----------------------------------------------------------------------


def test_everything_composes(two_link):
    limit, loss = np.array([60.0, 40.0]), 0.3
    res = run(two_link, "uncertain,payload,fault,noise,saturation", duration=0.2,
              torque_limit=tuple(limit), fault_joint=1, fault_loss=loss, fault_time=0.05,
              payload_time=0.1, accel_filter_hz=500.0)  # fmt: skip
    a = res.arrays
    assert (
        res.status == "ok" and res.summary["scenario"] == "uncertain,payload,fault,noise,saturation"
    )
    assert all(np.all(np.isfinite(v)) for v in a.values())
    np.testing.assert_array_equal(a["u_reported"], np.clip(a["u_cmd"], -limit, limit))
    b = np.where(a["t"][:, None] >= 0.05 - 1e-9, [1 - loss, 1.0], 1.0)
    np.testing.assert_allclose(a["u"], b * a["u_reported"], rtol=1e-15)
    np.testing.assert_allclose(a["psi"], a["ddq"] - a["u_reported"] / ALPHA, rtol=1e-9, atol=1e-9)
    assert res.metrics["rnea_residual_relative"] < 1e-12
    assert not np.array_equal(a["q_meas"], a["q"])
