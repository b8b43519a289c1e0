"""The simulator: connects plant, sensor and controller, logs, and scores the run.

One control step at t_k = k h::

    reference → q_d, q̇_d, q̈_d          (analytic)
    sensor    → Measurement(q, q̇, q̈ over [t_{k−1}, t_k], ε, ε̇, u_{k−1})  (noisy if asked)
    controller→ u_cmd,k                (sees nothing else)
    actuators → reported u_k = clip(u_cmd,k), applied B(t_k) u_k  (saturation, fault)
    plant     → RK4 over [t_k, t_k + h] with the applied torque held; true q̈(t_k) under it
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

from . import __version__, _fast
from .actuation import Actuators
from .arm_defaults import (
    check_alpha,
    propose_alpha,
    robot_motion,
    sample_poses,
    scaled_scenario_params,
)
from .controllers import Controller
from .exceptions import ConfigError
from .frames import coordinate_names, effort_units, joint_units
from .measurement import ReferenceSample, Sensor
from .metrics import compute_metrics
from .nominal import build_nominal_model
from .parameters import per_joint
from .plant import Plant
from .references import Reference
from .result import SimulationResult
from .robot import Robot
from .scenarios import Scenario, make_scenario
from .settings import SimulationSettings

__all__ = ["simulate"]

log = logging.getLogger(__name__)

ProgressCallback = Callable[[int, int], None]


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
    reference: Reference | str | None = None,
    initial: Mapping[str, Any] | None = None,
    nominal_model: pin.Model | None = None,
    progress: ProgressCallback | None = None,
    **setting_overrides: Any,
) -> SimulationResult:
    """Run ``controller`` on ``robot`` and return the scored result.

    Args:
        robot: From :func:`tdefx_pin.load_robot`.
        controller: A :class:`~tdefx_pin.controllers.Controller` (it is reset here).
        scenario: Scenario name (``"uncertain"``, ``"nominal"``, ``"payload"``, ... or a
            composition such as ``"uncertain,noise"``) or a resolved
            :class:`~tdefx_pin.scenarios.Scenario`.
        settings: Simulation settings; default: the robot sidecar's ``[simulation]`` table.
        scenario_params: Overrides of the scenario's parameters (on top of the sidecar's).
        reference: A reference trajectory, or a generic kind (``"exponential"``,
            ``"sinusoid"``, see :func:`tdefx_pin.arm_defaults.default_motion`); default: the
            sidecar's ``[reference]``, else ``"exponential"``.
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
        params = {
            **scaled_scenario_params(robot),
            **sidecar.get("scenario", {}),
            **(scenario_params or {}),
        }
        scenario = make_scenario(scenario, n, params)
    if reference is None or isinstance(reference, str):
        reference, x0 = robot_motion(robot, reference)
    else:
        x0 = reference.sample(0.0)[0]
    q0, dq0 = _initial_state(robot, initial or sidecar.get("initial", {}), x0)
    if settings.initial_error_scale != 1.0:
        q0 = _scale_initial_error(model, reference, q0, settings.initial_error_scale)

    h, steps, every = settings.dt, settings.steps, settings.log_every
    plant = Plant(model, scenario, settings.substeps)
    actuators = Actuators(scenario, model, robot.joint_names)
    sensor = Sensor(
        model, h, settings.acceleration,  # type: ignore[arg-type]
        noise=scenario.noise, seed=settings.seed, accel_filter_hz=scenario.accel_filter_hz,
    )  # fmt: skip
    if controller.needs_model:
        controller.bind_nominal_model(
            build_nominal_model(robot) if nominal_model is None else nominal_model
        )
    controller.reset(n, h, steps)
    alpha = _truth_alpha(controller, n)
    q_neutral = pin.neutral(model)
    plant.reset(q0, dq0)
    stability = _tde_stability(robot, controller, reference, settings, alpha)

    rows = math.ceil(steps / every)
    nq = model.nq
    log_shapes = {
        "t": (), "q": (nq,), "q_ref": (nq,), "dq": (n,), "dq_ref": (n,), "ddq": (n,),
        "ddq_meas": (n,), "u": (n,), "psi": (n,), "psi_hat": (n,), "s": (n,), "error": (n,),
        "tde_condition": (), "rnea_residual": (), "u_cmd": (n,), "u_reported": (n,),
        "q_meas": (nq,), "dq_meas": (n,),
    }  # fmt: skip
    fast = _fast_loop(plant, sensor, controller, reference, settings, alpha)
    if fast is not None:
        logs = fast.logs  # same keys and shapes, views of one buffer
    else:
        logs = {k: np.full((rows, *shape), np.nan) for k, shape in log_shapes.items()}
    u_prev = np.zeros(n)
    torque_peak, torque_tv = np.zeros(n), np.zeros(n)
    a_prev: NDArray[np.float64] | None = None
    status, divergence, done, row = "ok", None, 0, 0
    report_every = max(1, steps // 200)

    log.info("control loop started: %d steps of %g s", steps, h)
    start = time.perf_counter()
    if fast is not None:  # the compiled loop; the numpy loop below is its reference
        outcome = fast.run(progress)
        row, done = outcome.rows, outcome.done
        torque_peak, torque_tv = outcome.torque_peak, outcome.torque_total_variation
        actuators.peak_commanded[:] = torque_peak  # ideal drives here: commanded = applied
        divergence = _fast_divergence(outcome.stop, settings, robot)
        if outcome.interrupted:
            status = "interrupted"
            log.warning("run interrupted at t = %.4f s; keeping %d logged rows", done * h, row)
    try:
        for k in range(steps if fast is None else 0):
            t = k * h
            x, dx, ddx = reference.sample(t)
            ref = ReferenceSample(pin.integrate(model, q_neutral, x), dx, ddx)
            q, v = plant.q, plant.v
            meas = sensor.measure(t, q, v, ref, a_prev)
            out = controller.compute(meas, ref)
            u_cmd = np.asarray(out.u, dtype=float)
            divergence = _check(t, u_cmd, settings.max_torque, "torque", robot)
            if divergence is not None:
                break
            act = actuators.apply(u_cmd, t)
            u = act.applied
            a = plant.step(u, t, h)
            sensor.record_command(act.reported)
            if k:
                torque_tv += np.abs(u - u_prev)
            np.maximum(torque_peak, np.abs(u), out=torque_peak)
            if k % every == 0:
                psi, residual = plant.lumped_truth(q, v, a, u, t, alpha, act.reported)
                cond = (
                    plant.tde_condition(q, alpha * actuators.effectiveness(t), t)
                    if controller.alpha_key is not None
                    else 0.0  # no TDE: no condition (the metric is null)
                )
                for key, value in (
                    ("t", t), ("q", q), ("q_ref", ref.q), ("dq", v), ("dq_ref", dx),
                    ("ddq", a), ("ddq_meas", meas.ddq), ("u", u), ("psi", psi),
                    ("error", pin.difference(model, ref.q, q)), ("rnea_residual", residual),
                    ("tde_condition", cond), ("u_cmd", u_cmd), ("u_reported", act.reported),
                    ("q_meas", meas.q), ("dq_meas", meas.dq),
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
        arrays[k] = np.nan_to_num(arrays[k], nan=0.0, copy=False)
    metrics = compute_metrics(
        arrays,
        dt=h,
        transient=settings.transient,
        settling_tolerance=settings.settling_tolerance,
        torque_peak=torque_peak,
        torque_total_variation=torque_tv,
        wall_time_s=wall,
        steps=done,
        effort_limit=robot.effort_limit,
    )
    metrics.update(actuators.diagnostics())
    if status != "ok":  # "for good" is unknown when the run stopped early
        metrics["settling_time"] = [None] * n
    if controller.alpha_key is None:
        metrics["tde_condition_max"] = None
    if not provides["psi_hat"]:  # no estimate: TDE errors would just be |Ψ|
        for key in [k for k in metrics if k.startswith("tde_") and k != "tde_condition_max"]:
            metrics[key] = [None] * n
    over = [
        name
        for name, ratio in zip(robot.joint_names, metrics["torque_to_effort_ratio"], strict=True)
        if ratio is not None and ratio > 1.0
    ]
    if over:
        log.warning(
            "%s asked for more torque than the URDF effort limit on %s "
            "(see torque_to_effort_ratio; --scenario saturation would clip it)",
            controller.name or type(controller).__name__,
            ", ".join(over),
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
        "joint_units": joint_units(model),
        "effort_units": effort_units(model),
        "q_coordinates": coordinate_names(model),
        "controller": controller.name or type(controller).__name__,
        "scenario": scenario.name,
        "dt": h,
        "duration": settings.duration,
        "simulated_time": done * h,
        "steps": done,
        "seed": settings.seed,
        "parameters": {
            "controller": _plain(controller.params),
            "scenario": {**_plain(scenario.params), **plant.describe()},
            "simulation": settings.to_dict(),
            "robot": {"gravity": robot.gravity, "armature": model.armature.tolist()},
            "initial": {"q": pin.difference(model, q_neutral, q0).tolist(), "dq": dq0.tolist()},
            "reference": reference.to_config(),
        },
        "divergence": divergence,
        "controller_provides": provides,
        "engine": "numba" if fast is not None else "numpy",
        "tde_stability": stability,
        "locked_joints": robot.locked,
        "effort_limit": robot.effort_limit,
        "versions": _versions(),
        "metrics": metrics,
    }
    return SimulationResult(arrays=arrays, summary=_finite(summary))


def _scale_initial_error(
    model: pin.Model, reference: Reference, q0: NDArray[np.float64], scale: float
) -> NDArray[np.float64]:
    """Return q_d(0) ⊕ scale·(q0 ⊖ q_d(0)): the initial error ε(0) multiplied by ``scale``."""
    qd0 = pin.integrate(model, pin.neutral(model), reference.sample(0.0)[0])
    return pin.integrate(model, qd0, scale * pin.difference(model, qd0, q0))


def _fast_loop(
    plant: Plant,
    sensor: Sensor,
    controller: Controller,
    reference: Reference,
    settings: SimulationSettings,
    alpha: NDArray[np.float64],
) -> Any:
    """The compiled loop for this run (:class:`tdefx_pin._fast._loop.FastLoop`), or None.

    None (the numpy loop runs) without numba, with ``TDEFX_PIN_FAST=0``, or when the run uses
    something the compiled loop does not implement (see ``_fast._loop.unsupported``).
    """
    loop = _fast.kernels("_loop")
    if loop is None:
        return None
    reason = loop.unsupported(plant, sensor, controller, settings)
    if reason is not None:
        log.debug("numpy loop for this run: %s", reason)
        return None
    try:  # compiles the kernels on the first run on a machine
        return loop.FastLoop(plant, controller, reference, settings, alpha)
    except Exception as exc:  # e.g. a numba version that cannot compile them
        log.warning("compiled loop unavailable (%s: %s); using numpy", type(exc).__name__, exc)
        return None


def _fast_divergence(
    stop: tuple[str, float, NDArray[np.float64]] | None,
    settings: SimulationSettings,
    robot: Robot,
) -> dict[str, Any] | None:
    """The divergence record of a fast-loop stop, as the numpy loop writes it."""
    if stop is None:
        return None
    what, t, x = stop
    if what == "configuration":
        return {"time": t, "joint": None, "cause": "non-finite configuration"}
    return _check(t, x, settings.max_torque if what == "torque" else settings.max_velocity,
                  what, robot)  # fmt: skip


def _truth_alpha(controller: Controller, n: int) -> NDArray[np.float64]:
    """ᾱ of the controller's TDE convention, for Ψ truth and the stability condition."""
    key = controller.alpha_key
    value = controller.params.get(key, 1.0) if key else 1.0
    return per_joint(value, n, key or "alpha", controller.name)


def _tde_stability(
    robot: Robot,
    controller: Controller,
    reference: Reference,
    settings: SimulationSettings,
    alpha: NDArray[np.float64],
) -> dict[str, Any] | None:
    """Check ᾱ against the TDE stability condition on sampled poses; warn if it fails."""
    if controller.alpha_key is None:
        return None
    # seed 0, as the proposal in build_controller: a model check, not a noise realisation
    poses = sample_poses(robot, reference, settings.duration)
    result = check_alpha(robot, alpha, poses)
    if result.condition_max >= 1.0:
        proposal = propose_alpha(robot, poses)
        log.warning(
            "%s = %s violates the TDE stability condition rho(I - M^-1 alpha) < 1 "
            "(max %.3g over %d sampled poses); the model suggests --set %s=%s (max %.3g)",
            controller.alpha_key,
            np.array2string(alpha, precision=4, separator=","),
            result.condition_max,
            result.poses,
            controller.alpha_key,
            ",".join(f"{a:.4g}" for a in proposal.alpha),
            proposal.condition_max,
        )
    out = result.to_dict()
    out["alpha_source"] = controller.param_sources.get(controller.alpha_key, "given")
    return out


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
    if isinstance(obj, (np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, np.ndarray):  # e.g. a plugin controller's diagnostics
        return _finite(obj.tolist())
    return obj


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"tdefx-pin": __version__, "pin": pin.__version__, "numpy": np.__version__}
    for dist in ("example-robot-data", "yourdfpy", "meshcat", "numba"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
    return out
