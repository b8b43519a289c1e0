"""The plant (tdefx_pin.plant.Plant) step by step against an independent RK4 and the paper's f̃ + d̃.

The reference integrator is the classic RK4 on (q, v) written here, with the acceleration
ABA(q, v, u − f̃ − d̃) and f̃ + d̃ from the paper's text (tests/paper.py); configurations are
advanced with ``pin.integrate``. One step must agree to rounding, so a changed weight, a
dropped stage or a stage at the wrong state changes the result.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tdefx_pin.plant import Plant, with_payload
from tdefx_pin.scenarios import make_scenario

from . import paper


def rk4(model, q, v, u, h, substeps=1, uncertainty=paper.uncertainty):
    data = model.createData()

    def acc(q, v):
        return pin.aba(model, data, q, v, u - uncertainty(q, v))

    dt = h / substeps
    first = None
    for _ in range(substeps):
        k1 = acc(q, v)
        first = k1 if first is None else first
        k2 = acc(pin.integrate(model, q, dt / 2 * v), v + dt / 2 * k1)
        v2 = v + dt / 2 * k1
        k3 = acc(pin.integrate(model, q, dt / 2 * v2), v + dt / 2 * k2)
        v3 = v + dt / 2 * k2
        k4 = acc(pin.integrate(model, q, dt * v3), v + dt * k3)
        v4 = v + dt * k3
        q = pin.integrate(model, q, dt / 6 * (v + 2 * v2 + 2 * v3 + v4))
        v = v + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return q, v, first


@pytest.mark.parametrize("substeps", [1, 3])
def test_one_step_is_classic_rk4_of_the_papers_plant(two_link, substeps):
    model = two_link.model
    plant = Plant(model, make_scenario("uncertain", 2), substeps)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, v, u = rng.uniform(-2, 2, 2), rng.uniform(-3, 3, 2), rng.uniform(-20, 20, 2)
        h = 0.02  # large enough that every stage and weight matters
        plant.reset(q, v)
        a0 = plant.step(u, 0.0, h)
        q_ref, v_ref, a_ref = rk4(model, q, v, u, h, substeps)
        np.testing.assert_allclose(plant.q, q_ref, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(plant.v, v_ref, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(a0, a_ref, rtol=1e-13, atol=1e-12)


def test_nominal_plant_has_no_uncertainty(two_link):
    model = two_link.model
    plant = Plant(model, make_scenario("nominal", 2))
    q, v, u = np.array([0.4, -1.1]), np.array([1.5, -0.5]), np.array([3.0, -2.0])
    plant.reset(q, v)
    plant.step(u, 0.0, 0.01)
    q_ref, v_ref, _ = rk4(model, q, v, u, 0.01, uncertainty=lambda q, v: np.zeros(2))
    np.testing.assert_allclose(plant.q, q_ref, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(plant.v, v_ref, rtol=1e-13, atol=1e-13)


def test_acceleration_at_the_start_is_aba_under_the_papers_uncertainty(two_link):
    model = two_link.model
    plant = Plant(model, make_scenario("uncertain", 2))
    q, v, u = np.array([0.4, -1.1]), np.array([1.5, -0.5]), np.array([3.0, -2.0])
    plant.reset(q, v)
    expected = pin.aba(model, model.createData(), q, v, u - paper.uncertainty(q, v))
    np.testing.assert_allclose(plant.step(u, 0.0, 0.01), expected, rtol=1e-13)


@pytest.mark.parametrize("scenario", ["uncertain", "uncertain,fault"])
def test_logged_truth_is_the_rnea_identity(two_link, scenario):
    """The Ψ logged (RNEA + f̃ + d̃ + the fault's lost torque, theory §4) equals the identity
    Ψ = q̈ − ᾱ⁻¹ u_reported, and the residual RNEA + f̃ + d̃ − u_applied is rounding."""
    import tdefx_pin as tp

    ctrl = tp.TDEFxFSMC(alpha=(0.6, 0.45))
    res = tp.simulate(two_link, ctrl, scenario, scenario_params={"fault_time": 0.01},
                      duration=0.03, log_every=1)  # fmt: skip
    a = res.arrays
    identity = a["ddq"] - a["u_reported"] / np.array([0.6, 0.45])
    np.testing.assert_allclose(a["psi"], identity, rtol=1e-9, atol=1e-9)
    assert np.max(a["rnea_residual"]) < 1e-9
    if "fault" in scenario:
        assert np.any(a["u_reported"] != a["u"])


def test_payload_switches_at_its_time(two_link):
    model = two_link.model
    sc = make_scenario("payload", 2, {"payload_mass": 2.0, "payload_time": 0.5})
    plant = Plant(model, sc)
    loaded = with_payload(model, 2.0)
    own = plant.model  # the plant's copy of model
    assert plant.dynamics_at(0.5 - 1e-6)[0] is own
    assert plant.dynamics_at(0.5 - 1e-10)[0] is not own  # within the instant tolerance
    assert plant.dynamics_at(0.5)[0] is not own
    q, v, u = np.array([0.4, -1.1]), np.array([1.5, -0.5]), np.array([3.0, -2.0])
    zero = lambda q, v: np.zeros(2)  # noqa: E731
    for t, m in ((0.2, model), (0.7, loaded)):
        plant.reset(q, v)
        plant.step(u, t, 0.01)
        _, v_ref, _ = rk4(m, q, v, u, 0.01, uncertainty=zero)
        np.testing.assert_allclose(plant.v, v_ref, rtol=1e-13, atol=1e-13)
    assert plant.describe()["payload_frame"] == "tip"
    assert "payload_frame" not in Plant(model, make_scenario("uncertain", 2)).describe()


def test_zero_payload_mass_leaves_the_plant_alone(two_link):
    plant = Plant(two_link.model, make_scenario("payload", 2, {"payload_mass": 0.0}))
    assert plant.dynamics_at(10.0)[0] is plant.model  # its own copy of the arm, no payload
    assert "payload_frame" not in plant.describe()


def test_payload_frame_of_a_tree_without_a_common_joint_is_the_last_joints():
    """Two chains from the base share no joint: the payload goes on the last joint's frame."""
    from tdefx_pin.plant import payload_frame

    model = pin.Model()
    for name in ("left", "right"):
        j = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), name)
        model.addJointFrame(j)
        model.appendBodyToJoint(j, pin.Inertia.Random(), pin.SE3.Identity())
    frame = model.frames[payload_frame(model)]
    assert frame.parentJoint == 2 and frame.name == "right"


# -- Plant.step by hand against a run's logged states, with joint friction --------------------

_DYN_URDF = """<robot name="dyn">
 <link name="base"/>
 <link name="l1"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
  <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
 <link name="l2"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>
  <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
 <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>
  <limit lower="-3" upper="3" effort="100" velocity="10"/><dynamics damping="0.3" friction="0.7"/>
 </joint>
 <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/>
  <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="100" velocity="10"/>
  <dynamics damping="0.1" friction="0.4"/></joint>
</robot>
"""


def _sine_torque(amplitude, hz):
    """A plugin controller applying u = amplitude sin(2π hz t) [N·m] (no TDE, no model)."""
    import tdefx_pin as tp

    class Sine(tp.Controller):
        name = "sine"
        PARAMS = ()

        def reset(self, n_dof, dt, horizon):
            self.amp = np.resize(np.asarray(amplitude, dtype=float), n_dof)

        def compute(self, meas, ref):
            return tp.ControlOutput(u=self.amp * np.sin(2 * np.pi * hz * meas.t))

    return Sine()


def _replay(robot, scenario, result, substeps):
    """Step a fresh Plant by hand with the run's applied torques; its states, row by row."""
    a = result.arrays
    h = result.summary["dt"]
    plant = Plant(robot.model, scenario, substeps)
    plant.reset(a["q"][0], a["dq"][0])
    q, v, acc = [plant.q.copy()], [plant.v.copy()], []
    for k in range(len(a["t"]) - 1):
        acc.append(plant.step(a["u"][k], a["t"][k], h))
        q.append(plant.q.copy())
        v.append(plant.v.copy())
    return np.array(q), np.array(v), np.array(acc), plant


@pytest.mark.parametrize("substeps", [1, 2])
def test_stepping_by_hand_integrates_what_a_run_integrates_with_joint_friction(tmp_path, substeps):
    """URDF <dynamics damping friction> plus the friction scenario's Coulomb/Stribeck terms:
    the states of Plant.step driven by a run's applied torques are the run's logged states,
    through stick-slip (joints that stop, stick and break away)."""
    import tdefx_pin as tp

    path = tmp_path / "dyn.urdf"
    path.write_text(_DYN_URDF)
    robot = tp.load_robot(path, gravity=0.0)
    scenario = make_scenario("friction,uncertain", 2,
                             {"coulomb": [0.5, 0.3], "stribeck": [0.2, 0.1]})  # fmt: skip
    result = tp.simulate(robot, _sine_torque([2.0, 1.2], 2.0), scenario, duration=0.6,
                         log_every=1, substeps=substeps)  # fmt: skip
    m = result.summary["metrics"]
    assert m["friction_stops"] > 0 and m["friction_stuck_joint_steps"] > 0  # stick-slip ran
    q, v, acc, plant = _replay(robot, scenario, result, substeps)
    a = result.arrays
    # the same kernels and Pinocchio calls in the same order: equal to the last bit
    np.testing.assert_array_equal(q, a["q"])
    np.testing.assert_array_equal(v, a["dq"])
    np.testing.assert_array_equal(acc, a["ddq"][:-1])
    assert m["friction_breakaways"] > 0
    fb = plant.friction_state()
    from tdefx_pin.engine import friction

    counts = friction.diagnostics(fb)
    assert 0 < counts["friction_stops"] <= m["friction_stops"]  # the last step is not replayed


def test_reset_continues_or_restarts_the_friction_block():
    """reset() with a friction block continues from it; reset() without starts afresh."""
    import tdefx_pin as tp

    from .conftest import TWO_LINK

    robot = tp.load_robot(TWO_LINK, gravity=0.0)
    scenario = make_scenario("friction", 2, {"coulomb": [0.5, 0.3], "stribeck": [0.2, 0.1]})
    plant = Plant(robot.model, scenario)
    assert plant.friction_state().size > 0
    fresh = plant.friction_state()
    plant.reset(np.array([0.1, 0.2]), np.zeros(2), fresh)
    for k in range(3):  # within static friction: stays stuck
        plant.step(np.array([0.1, 0.1]), 0.01 * k, 0.01)
    np.testing.assert_array_equal(plant.v, [0.0, 0.0])
    assert plant.friction_state()[friction_index("STUCK_STEPS")] == 2 * 3
    plant.reset(plant.q, plant.v, plant.friction_state())
    assert plant.friction_state()[friction_index("STUCK_STEPS")] == 2 * 3
    plant.reset(plant.q, plant.v)
    assert plant.friction_state()[friction_index("STUCK_STEPS")] == 0  # reset starts afresh


def friction_index(name):
    from tdefx_pin.engine import friction

    return getattr(friction, name)
