"""An independent, readable control loop: the oracle the engine is held to.

The package has one engine (tdefx_pin.engine); this is a literal numpy transcription of what a
control step is (docs/theory.md §1–§4), written without the engine's kernels or workspace:

    sensor    ε = q ⊖ q_d (pin.difference), ε̇, q̈ by backward difference of the measured q̇
              (or the true q̈ of the previous step), optional noise (one default_rng(seed),
              q then q̇ per step) and first-order low-pass of q̈
    law       controller.compute(meas, ref)       (the laws have their own literal oracles)
    drives    reported = clip(u_cmd, ±limit); applied = B(t) reported (fault)
    plant     RK4 with pin.integrate, ABA(q, v, u − f̃ − d̃), the payload model from its time
    score     metrics.score_step every step, ρ(I − ᾱ^½M⁻¹ᾱ^½) exact every step, max|q̇|
              and from it the forcing phase w·max|q̇|·h_rk of a position-periodic f̃
    log row   Ψ truth and residual by RNEA

It runs on the objects ``tdefx_pin.simulator.prepare_run`` builds (robot, scenario, reference,
settings, initial state), so a test compares the engine with it on the same inputs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from tdefx_pin.arm_defaults import tde_condition
from tdefx_pin.measurement import Measurement, ReferenceSample
from tdefx_pin.metrics import accumulated_metrics, new_accumulator

from .oracle_metrics import forcing_phase_of, score_step

TIME_TOL = 1e-9


def uncertainty(scenario: Any, model: pin.Model, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """f̃ + d̃ = b q̇ + a sin(w θ) + c sin(q̇), θ the joint coordinates of q (theory §1)."""
    if not scenario.active:
        return np.zeros_like(v)
    theta = pin.difference(model, pin.neutral(model), q)
    return (scenario.viscous * v + scenario.position_amp * np.sin(scenario.position_freq * theta)
            + scenario.disturbance_amp * np.sin(v))  # fmt: skip


def rk4(model, data, scenario, q, v, u, h, substeps):
    """One control period of RK4 with the torque u held; returns (q, v, a at the start)."""
    dt, a_start = h / substeps, None

    def accel(qs, vs):
        return pin.aba(model, data, qs, vs, u - uncertainty(scenario, model, qs, vs))

    for _ in range(substeps):
        a1 = accel(q, v)
        a_start = a1 if a_start is None else a_start
        v2, q2 = v + 0.5 * dt * a1, pin.integrate(model, q, 0.5 * dt * v)
        a2 = accel(q2, v2)
        v3, q3 = v + 0.5 * dt * a2, pin.integrate(model, q, 0.5 * dt * v2)
        a3 = accel(q3, v3)
        v4, q4 = v + dt * a3, pin.integrate(model, q, dt * v3)
        a4 = accel(q4, v4)
        q = pin.integrate(model, q, (dt / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4))
        v = v + (dt / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q, v, a_start


class Sensor:
    """Measurement of the true state (noise, q̈ by backward difference or exact, low-pass)."""

    def __init__(self, model, settings, scenario):
        self.model, self.h = model, settings.dt
        self.fd = settings.acceleration == "fd"
        self.noise = scenario.noise
        self.rng = np.random.default_rng(settings.seed)
        hz = scenario.accel_filter_hz
        self.beta, self.filtered = 1.0 - math.exp(-2.0 * math.pi * hz * self.h), hz > 0
        self.dq_prev = self.lp = None
        self.u_prev = np.zeros(model.nv)

    def measure(self, t, q, dq, ref, a_prev):
        nv = self.model.nv
        if self.noise is not None:
            q = pin.integrate(self.model, q, self.noise.q * self.rng.standard_normal(nv))
            dq = dq + self.noise.dq * self.rng.standard_normal(nv)
        if self.dq_prev is None:
            ddq = np.zeros(nv)
        else:
            ddq = (dq - self.dq_prev) / self.h if self.fd else a_prev.copy()
            if self.filtered:
                self.lp = ddq if self.lp is None else self.lp + self.beta * (ddq - self.lp)
                ddq = self.lp.copy()
        self.dq_prev = dq.copy()
        return Measurement(t, q.copy(), dq.copy(), ddq, pin.difference(self.model, ref.q, q),
                           dq - ref.dq, self.u_prev.copy())  # fmt: skip


def drives(scenario, limit, u_cmd, t):
    """(reported, applied): clip at the limit, then the fault's loss of effectiveness."""
    reported = u_cmd if limit is None else np.clip(u_cmd, -limit, limit)
    b = np.ones(len(u_cmd))
    fault = scenario.fault
    if fault is not None and t >= fault.time - TIME_TOL:
        b[fault.joint] = 1.0 - fault.loss
    return reported, reported * b, b


def run_oracle(run: Any) -> dict[str, Any]:
    """Simulate the prepared run ``run`` (a simulator ``_Run``); logs (every step) and metrics."""
    model, s, sc = run.robot.model, run.settings, run.scenario
    data, n, h = model.createData(), model.nv, s.dt
    loaded = run.plant._payload
    sensor = Sensor(model, s, sc)
    q, v, a_prev, u_last = run.q0.copy(), run.dq0.copy(), None, np.zeros(n)
    acc = new_accumulator(n, s.transient, s.settling_tolerance).tolist()
    rows: dict[str, list] = {}
    peak, tv, residual, steps = np.zeros(n), np.zeros(n), 0.0, 0
    for k in range(s.steps):
        t = k * h
        m, d = (loaded[1], loaded[2]) if loaded and t >= loaded[0] - TIME_TOL else (model, data)
        x, dx, ddx = run.reference.sample(t)
        ref = ReferenceSample(pin.integrate(model, pin.neutral(model), x), dx, ddx)
        meas = sensor.measure(t, q, v, ref, a_prev)
        out = run.controller.compute(meas, ref)
        u_cmd = np.asarray(out.u, dtype=float)
        if not np.all(np.abs(u_cmd) <= s.max_torque):
            break
        reported, u, b = drives(sc, run.torque_limit, u_cmd, t)
        q_next, v_next, a = rk4(m, d, sc, q, v, u, h, run.plant.substeps)
        sensor.u_prev = reported.copy()
        tv += np.abs(u - u_last) if k else 0.0
        peak = np.maximum(peak, np.abs(u))
        err = pin.difference(model, ref.q, q)
        cond = 0.0
        if run.controller.alpha_key is not None:
            cond = tde_condition(m, d, q, run.alpha * b)
        psi_hat = None if out.psi_hat is None else np.asarray(out.psi_hat, dtype=float)
        score_step(acc, k, t, err, u, a - reported / run.alpha, psi_hat, cond, dq=v)
        tau = pin.rnea(m, d, q, v, a) + uncertainty(sc, m, q, v)
        psi = -(tau + (reported - u) - run.alpha * a) / run.alpha
        residual = max(residual, float(np.max(np.abs(tau - u))))
        row = {"q": q, "dq": v, "ddq": a, "u": u, "u_cmd": u_cmd, "u_reported": reported,
               "ddq_meas": meas.ddq, "error": err, "psi": psi, "tde_condition": cond,
               "q_meas": meas.q, "dq_meas": meas.dq}  # fmt: skip
        if run.controller.alpha_key is None:  # no TDE: no ρ logged (the summary's is null)
            del row["tde_condition"]
        for key, value in row.items():
            rows.setdefault(key, []).append(np.array(value, dtype=float))
        q, v, a_prev, u_last, steps = q_next, v_next, a, u, k + 1
        if not np.all(np.abs(v) <= s.max_velocity):
            break
    metrics = accumulated_metrics(
        np.array(acc), dt=h, torque_peak=peak, torque_total_variation=tv,
        rnea_residual=residual, wall_time_s=1.0, effort_limit=run.robot.effort_limit,
    )  # fmt: skip
    h_rk = h / run.plant.substeps
    phase = forcing_phase_of(acc, n, sc.position_freq, sc.position_amp, h_rk) if sc.active else 0.0
    return {"logs": {k: np.array(v) for k, v in rows.items()}, "metrics": metrics, "steps": steps,
            "forcing_phase": phase}  # fmt: skip
