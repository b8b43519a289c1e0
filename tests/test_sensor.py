"""The sensor (tdefx_pin.measurement.Sensor), exactly, on hand-built states.

What a controller sees: ε = q ⊖ q_d in the tangent space, ε̇ = q̇ − q̇_d, q̈ by backward
difference of the measured q̇ (zero at the first step), optionally low-passed by
y_k = y_{k−1} + β (x_k − y_{k−1}), β = 1 − exp(−2π f_c h), started at the first difference,
the drives' last torque as u_prev, and seeded Gaussian noise.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from tdefx_pin.exceptions import ConfigError
from tdefx_pin.measurement import Measurement, ReferenceSample, Sensor
from tdefx_pin.scenarios import Noise

H = 0.01


def ref(q=(0.0, 0.0), dq=(0.0, 0.0)):
    return ReferenceSample(np.array(q, float), np.array(dq, float), np.zeros(2))


def test_first_measurement_has_no_acceleration_and_no_torque(two_link):
    sensor = Sensor(two_link.model, H)
    m = sensor.measure(0.0, np.array([0.3, -0.1]), np.array([1.0, 2.0]), ref(), np.ones(2))
    assert isinstance(m, Measurement)
    np.testing.assert_array_equal(m.ddq, [0.0, 0.0])
    np.testing.assert_array_equal(m.u_prev, [0.0, 0.0])
    assert m.t == 0.0


def test_errors_are_measured_minus_desired(two_link):
    sensor = Sensor(two_link.model, H)
    m = sensor.measure(0.5, np.array([0.3, -0.1]), np.array([1.0, 2.0]),
                       ref((0.1, 0.4), (0.25, -1.5)), None)  # fmt: skip
    np.testing.assert_allclose(m.error, [0.2, -0.5], rtol=0, atol=1e-15)
    np.testing.assert_allclose(m.derror, [0.75, 3.5], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(m.q, [0.3, -0.1])
    np.testing.assert_array_equal(m.dq, [1.0, 2.0])


def test_backward_difference_of_measured_velocity(two_link):
    sensor = Sensor(two_link.model, H)
    q = np.zeros(2)
    sensor.measure(0.0, q, np.array([1.0, 2.0]), ref(), None)
    m = sensor.measure(H, q, np.array([1.5, 1.0]), ref(), np.array([99.0, 99.0]))
    np.testing.assert_allclose(m.ddq, [50.0, -100.0], rtol=1e-12)
    m = sensor.measure(2 * H, q, np.array([1.5, 1.25]), ref(), np.array([99.0, 99.0]))
    np.testing.assert_allclose(m.ddq, [0.0, 25.0], rtol=1e-12, atol=1e-12)


def test_exact_source_reports_the_plants_acceleration(two_link):
    sensor = Sensor(two_link.model, H, "exact")
    q = np.zeros(2)
    first = sensor.measure(0.0, q, np.ones(2), ref(), np.array([7.0, 8.0]))
    np.testing.assert_array_equal(first.ddq, [0.0, 0.0])  # nothing before the first step
    m = sensor.measure(H, q, np.ones(2), ref(), np.array([7.0, -8.0]))
    np.testing.assert_array_equal(m.ddq, [7.0, -8.0])


def test_low_pass_is_the_documented_recursion(two_link):
    fc = 3.0
    beta = 1.0 - math.exp(-2.0 * math.pi * fc * H)
    sensor = Sensor(two_link.model, H, accel_filter_hz=fc)
    q = np.zeros(2)
    rows = ([0.0, 0.0], [1.0, -1.0], [1.5, 0.0], [1.0, 2.0], [3.0, 2.0])
    velocities = [np.array(v) for v in rows]
    sensor.measure(0.0, q, velocities[0], ref(), None)
    y = None
    for k in range(1, len(velocities)):
        x = (velocities[k] - velocities[k - 1]) / H
        y = x if y is None else y + beta * (x - y)  # started at the first difference
        m = sensor.measure(k * H, q, velocities[k], ref(), np.zeros(2))
        np.testing.assert_allclose(m.ddq, y, rtol=1e-12, atol=1e-12)


def test_torque_reported_is_the_last_recorded_command(two_link):
    sensor = Sensor(two_link.model, H)
    q = np.zeros(2)
    sensor.measure(0.0, q, q, ref(), None)
    u = np.array([3.0, -4.0])
    sensor.record_command(u)
    u[:] = 0.0  # the sensor keeps its own copy
    m = sensor.measure(H, q, q, ref(), np.zeros(2))
    np.testing.assert_array_equal(m.u_prev, [3.0, -4.0])
    sensor.record_command(np.array([1.0, 2.0]))
    np.testing.assert_array_equal(sensor.measure(2 * H, q, q, ref(), np.zeros(2)).u_prev, [1, 2])


def test_reset_forgets_the_past(two_link):
    sensor = Sensor(two_link.model, H)
    q = np.zeros(2)
    sensor.measure(0.0, q, np.ones(2), ref(), None)
    sensor.record_command(np.ones(2))
    sensor.reset()
    m = sensor.measure(0.0, q, 3 * np.ones(2), ref(), np.ones(2))
    np.testing.assert_array_equal(m.ddq, [0.0, 0.0])
    np.testing.assert_array_equal(m.u_prev, [0.0, 0.0])


def test_noise_is_the_seeded_generators_draws(two_link):
    noise = Noise(q=np.array([1e-3, 2e-3]), dq=np.array([0.1, 0.3]))
    sensor = Sensor(two_link.model, H, noise=noise, seed=42)
    q, dq = np.array([0.2, -0.3]), np.array([1.0, -1.0])
    rng = np.random.default_rng(42)
    for k in range(3):
        dq_q = noise.q * rng.standard_normal(2)
        dq_noise = noise.dq * rng.standard_normal(2)
        m = sensor.measure(k * H, q, dq, ref(), None)
        np.testing.assert_allclose(m.q, pin.integrate(two_link.model, q, dq_q), rtol=1e-15)
        np.testing.assert_allclose(m.dq, dq + dq_noise, rtol=1e-15)
    sensor.reset()  # restarts the generator: the same draws again
    again = Sensor(two_link.model, H, noise=noise, seed=42).measure(0.0, q, dq, ref(), None)
    np.testing.assert_array_equal(sensor.measure(0.0, q, dq, ref(), None).q, again.q)


def test_error_is_taken_in_the_tangent_space_of_a_continuous_joint():
    model = pin.Model()
    model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "wrap")
    sensor = Sensor(model, H)
    angle, desired = 3.1, -3.1  # 0.083 rad apart across ±π, 6.2 rad apart as numbers
    q = np.array([math.cos(angle), math.sin(angle)])
    q_d = np.array([math.cos(desired), math.sin(desired)])
    m = sensor.measure(0.0, q, np.zeros(1), ReferenceSample(q_d, np.zeros(1), np.zeros(1)), None)
    np.testing.assert_allclose(m.error, [angle - desired - 2 * math.pi], rtol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [({"acceleration": "spline"}, "unknown acceleration source 'spline'"),
     ({"accel_filter_hz": -1.0}, "accel_filter_hz must be >= 0"),
     ({"accel_filter_hz": math.nan}, "accel_filter_hz must be >= 0")],
)  # fmt: skip
def test_bad_settings_are_refused(two_link, kwargs, needle):
    with pytest.raises(ConfigError, match=needle):
        Sensor(two_link.model, H, **kwargs)


def test_zero_cut_off_means_no_filter(two_link):
    sensor = Sensor(two_link.model, H, accel_filter_hz=0.0)
    q = np.zeros(2)
    sensor.measure(0.0, q, np.zeros(2), ref(), None)
    sensor.measure(H, q, np.ones(2), ref(), np.zeros(2))
    m = sensor.measure(2 * H, q, np.ones(2), ref(), np.zeros(2))
    np.testing.assert_array_equal(m.ddq, [0.0, 0.0])  # unfiltered: the last difference only


def test_default_seed_is_zero(two_link):
    noise = Noise(q=np.array([1e-3, 1e-3]), dq=np.array([0.1, 0.1]))
    q, dq = np.array([0.2, -0.3]), np.array([1.0, -1.0])
    default = Sensor(two_link.model, H, noise=noise).measure(0.0, q, dq, ref(), None)
    seeded = Sensor(two_link.model, H, noise=noise, seed=0).measure(0.0, q, dq, ref(), None)
    np.testing.assert_array_equal(default.dq, seeded.dq)
    assert Sensor(two_link.model, H).seed == 0
