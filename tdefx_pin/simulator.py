"""The simulator: connects plant, sensor and controller, logs, and scores the run.

One control step at t_k = k h::

    reference → q_d, q̇_d, q̈_d          (analytic)
    sensor    → Measurement(q, q̇, q̈ over [t_{k−1}, t_k], ε, ε̇, u_{k−1})
    controller→ u_k                    (sees nothing else)
    plant     → RK4 over [t_k, t_k + h] with u_k held; true q̈(t_k) under u_k
    log row   → every ``log_every`` steps, with Ψ truth by RNEA and ‖I − M⁻¹ᾱ‖

A non-finite or exploding state or torque stops the run as ``"diverged"``; Ctrl-C stops it as
``"interrupted"``. Either way the rows logged so far are kept and scored.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from . import __version__
from .controllers import Controller
from .exceptions import ConfigError
from .measurement import ReferenceSample, Sensor
from .metrics import compute_metrics
from .nominal import build_nominal_model
from .parameters import per_joint
from .plant import Plant
from .references import ExponentialReference, reference_from_config
from .result import SimulationResult
from .robot import Robot
from .scenarios import Scenario, make_scenario
from .settings import SimulationSettings

__all__ = ["default_motion", "simulate"]

log = logging.getLogger(__name__)

ProgressCallback = Callable[[int, int], None]


def default_motion(robot: Robot) -> tuple[ExponentialReference, NDArray[np.float64]]:
    """Reference and initial joint coordinates for a robot without a sidecar.

    The reference approaches the home posture as ``home + Δ e^{-t}`` with Δ = 0.2 rad (or m)
    towards the middle of each joint's range; the arm starts 0.1 further out.
    """
    model = robot.model
    n = model.nv
    neutral = pin.neutral(model)
    home = robot.q_home if robot.q_home is not None else neutral
    x_home = pin.difference(model, neutral, home)
    direction = np.ones(n)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    if model.nq == n:
        finite = np.isfinite(lo) & np.isfinite(hi) & (hi - lo < 1e10)
        middle = np.where(finite, 0.5 * (lo + hi), x_home + 1.0)
        direction = np.where(middle >= x_home, 1.0, -1.0)
    delta = 0.2 * direction
    ref = ExponentialReference(x_home, delta[None, :], np.array([1.0]))
    return ref, x_home + 1.5 * delta


def _initial_state(
    robot: Robot, section: Mapping[str, Any], x0: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    model = robot.model
    unknown = set(section) - {"q", "dq"}
    if unknown:
        raise ConfigError(f"unknown [initial] key {sorted(unknown)[0]!r}. Valid choices: dq, q")
    x = per_joint(section.get("q", x0), model.nv, "q", "[initial]")
    dq = per_joint(section.get("dq", 0.0), model.nv, "dq", "[initial]")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(dq))):
        raise ConfigError("[initial] q and dq must be finite")
    return pin.integrate(model, pin.neutral(model), x), dq


def simulate(
    robot: Robot,
    controller: Controller,
    scenario: str | Scenario = "uncertain",
    settings: SimulationSettings | None = None,
    *,
    scenario_params: Mapping[str, Any] | None = None,
    reference: ExponentialReference | None = None,
    initial: Mapping[str, Any] | None = None,
    nominal_model: pin.Model | None = None,
    progress: ProgressCallback | None = None,
    **setting_overrides: Any,
) -> SimulationResult:
    """Run ``controller`` on ``robot`` and return the scored result.

    Args:
        robot: From :func:`tdefx_pin.load_robot`.
        controller: A :class:`~tdefx_pin.controllers.Controller` (it is reset here).
        scenario: Scenario name (``"uncertain"``, ``"nominal"``) or a resolved
            :class:`~tdefx_pin.scenarios.Scenario`.
        settings: Simulation settings; default: the robot sidecar's ``[simulation]`` table.
        scenario_params: Overrides of the scenario's parameters (on top of the sidecar's).
        reference: Reference trajectory; default: the sidecar's, else :func:`default_motion`.
        initial: ``{"q": [...], "dq": [...]}`` joint coordinates; default: the sidecar's.
        nominal_model: For a model-based controller (``controller.needs_model``): the nominal
            model it gets; default: a fresh one from the URDF (:func:`build_nominal_model`).
        progress: Called as ``progress(step, total)`` now and then during the run.
        **setting_overrides: Changes to ``settings`` by name (e.g. ``duration=2.0``).
    """
    sidecar = robot.settings
    if settings is None:
        settings = SimulationSettings().updated(**sidecar.get("simulation", {}))
    settings = settings.updated(**setting_overrides) if setting_overrides else settings
    model, n = robot.model, robot.nv
    if isinstance(scenario, str):
        params = {**sidecar.get("scenario", {}), **(scenario_params or {})}
        scenario = make_scenario(scenario, n, params)
    x_ref, x0 = default_motion(robot)
    if reference is None and "reference" in sidecar:
        reference = reference_from_config(sidecar["reference"], n)
        x0 = reference.sample(0.0)[0]
    reference = reference or x_ref
    q0, dq0 = _initial_state(robot, initial or sidecar.get("initial", {}), x0)

    h, steps, every = settings.dt, settings.steps, settings.log_every
    plant = Plant(model, scenario, settings.substeps)
    sensor = Sensor(model, h, settings.acceleration)  # type: ignore[arg-type]
    if controller.needs_model:
        controller.bind_nominal_model(
            build_nominal_model(robot) if nominal_model is None else nominal_model
        )
    controller.reset(n, h, steps)
    alpha = _truth_alpha(controller, n)
    q_neutral = pin.neutral(model)
    plant.reset(q0, dq0)
    if controller.alpha_key is not None:  # laws without TDE have no ᾱ to check
        _warn_tde_condition(plant, q0, alpha)

    rows = math.ceil(steps / every)
    nq = model.nq
    log_shapes = {
        "t": (), "q": (nq,), "q_ref": (nq,), "dq": (n,), "dq_ref": (n,), "ddq": (n,),
        "ddq_meas": (n,), "u": (n,), "psi": (n,), "psi_hat": (n,), "s": (n,), "error": (n,),
        "tde_condition": (), "rnea_residual": (),
    }  # fmt: skip
    logs = {k: np.full((rows, *shape), np.nan) for k, shape in log_shapes.items()}
    u_prev = np.zeros(n)
    torque_peak, torque_tv = np.zeros(n), np.zeros(n)
    a_prev: NDArray[np.float64] | None = None
    status, divergence, done, row = "ok", None, 0, 0
    report_every = max(1, steps // 200)

    start = time.perf_counter()
    try:
        for k in range(steps):
            t = k * h
            x, dx, ddx = reference.sample(t)
            ref = ReferenceSample(pin.integrate(model, q_neutral, x), dx, ddx)
            q, v = plant.q, plant.v
            meas = sensor.measure(t, q, v, ref, a_prev)
            out = controller.compute(meas, ref)
            u = np.asarray(out.u, dtype=float)
            divergence = _check(t, u, settings.max_torque, "torque", robot)
            if divergence is not None:
                break
            a = plant.step(u, t, h)
            sensor.record_command(u)
            if k:
                torque_tv += np.abs(u - u_prev)
            np.maximum(torque_peak, np.abs(u), out=torque_peak)
            if k % every == 0:
                psi, residual = plant.lumped_truth(q, v, a, u, t, alpha)
                for key, value in (
                    ("t", t), ("q", q), ("q_ref", ref.q), ("dq", v), ("dq_ref", dx),
                    ("ddq", a), ("ddq_meas", meas.ddq), ("u", u), ("psi", psi),
                    ("error", meas.error), ("rnea_residual", residual),
                    ("tde_condition", plant.tde_condition(q, alpha)),
                ):  # fmt: skip
                    logs[key][row] = value
                if out.psi_hat is not None:
                    logs["psi_hat"][row] = out.psi_hat
                if out.s is not None:
                    logs["s"][row] = out.s
                row += 1
            done = k + 1
            divergence = _check(t + h, plant.v, settings.max_velocity, "velocity", robot)
            if divergence is None and not np.all(np.isfinite(plant.q)):
                divergence = {"time": t + h, "joint": None, "cause": "non-finite configuration"}
            if divergence is not None:
                break
            a_prev, u_prev = a, u
            if progress is not None and done % report_every == 0:
                progress(done, steps)
    except KeyboardInterrupt:
        status = "interrupted"
        log.warning("run interrupted at t = %.4f s; keeping %d logged rows", done * h, row)
    wall = time.perf_counter() - start
    if divergence is not None:
        status = "diverged"
        log.warning("run diverged at t = %.4g s: %s", divergence["time"], divergence["cause"])
    if progress is not None:
        progress(done, steps)

    arrays = {k: v[:row] for k, v in logs.items()}
    # Controllers without an estimate or a sliding variable log zeros (never NaN); the
    # summary says which columns are real.
    provides = {k: bool(row) and not np.isnan(arrays[k]).all() for k in ("psi_hat", "s")}
    for k in provides:
        arrays[k] = np.nan_to_num(arrays[k], nan=0.0)
    metrics = compute_metrics(
        arrays,
        dt=h,
        transient=settings.transient,
        settling_tolerance=settings.settling_tolerance,
        torque_peak=torque_peak,
        torque_total_variation=torque_tv,
        wall_time_s=wall,
        steps=done,
    )
    metrics.update(controller.diagnostics())
    summary = {
        "status": status,
        "robot": robot.name,
        "robot_source": robot.source,
        "n_dof": n,
        "nq": nq,
        "nv": n,
        "joint_names": robot.joint_names,
        "controller": controller.name or type(controller).__name__,
        "scenario": scenario.name,
        "dt": h,
        "duration": settings.duration,
        "simulated_time": done * h,
        "steps": done,
        "seed": settings.seed,
        "parameters": {
            "controller": _plain(controller.params),
            "scenario": _plain(scenario.params),
            "simulation": settings.to_dict(),
            "robot": {"gravity": robot.gravity, "armature": model.armature.tolist()},
            "initial": {"q": pin.difference(model, q_neutral, q0).tolist(), "dq": dq0.tolist()},
            "reference": reference.to_config(),
        },
        "divergence": divergence,
        "controller_provides": provides,
        "versions": _versions(),
        "metrics": metrics,
    }
    return SimulationResult(arrays=arrays, summary=_finite(summary))


def _truth_alpha(controller: Controller, n: int) -> NDArray[np.float64]:
    """ᾱ of the controller's TDE convention, for Ψ truth and the stability condition."""
    key = controller.alpha_key
    value = controller.params.get(key, 1.0) if key else 1.0
    return per_joint(value, n, key or "alpha", controller.name)


def _warn_tde_condition(plant: Plant, q0: NDArray[np.float64], alpha: NDArray[np.float64]) -> None:
    """Warn when ᾱ violates the TDE stability condition ‖I − M⁻¹ᾱ‖ < 1 at the start."""
    cond = plant.tde_condition(q0, alpha)
    if cond < 1.0:
        return
    m = pin.crba(plant.model, plant.data, q0)
    m = np.triu(m) + np.triu(m, 1).T
    lam_min = float(np.linalg.eigvalsh(m)[0])
    log.warning(
        "alpha violates the TDE stability condition at the initial state: "
        "||I - M^-1 alpha|| = %.3g >= 1; a scalar alpha must be below 2 lambda_min(M) = %.3g "
        "(e.g. --set alpha=%.3g)",
        cond,
        2 * lam_min,
        lam_min,
    )


def _check(
    t: float, x: NDArray[np.float64], bound: float, what: str, robot: Robot
) -> dict[str, Any] | None:
    bad = ~np.isfinite(x) | (np.abs(x) > bound)
    if not bad.any():
        return None
    j = int(np.flatnonzero(bad)[0])
    value = x[j]
    cause = (
        f"non-finite {what}" if not np.isfinite(value) else f"|{what}| {abs(value):.3g} > {bound:g}"
    )
    return {"time": float(t), "joint": robot.joint_names[j], "cause": cause}


def _plain(params: Mapping[str, Any]) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in params.items()}


def _finite(obj: Any) -> Any:
    """Replace non-finite floats by None so summary.json stays valid JSON."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"tdefx-pin": __version__, "pin": pin.__version__, "numpy": np.__version__}
    for dist in ("example-robot-data", "yourdfpy", "meshcat"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
    return out
