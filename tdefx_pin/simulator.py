"""The simulator: connects plant, sensor and controller, logs, and scores the run.

One control step at t_k = k h::

    reference → q_d, q̇_d, q̈_d          (analytic)
    sensor    → Measurement(q, q̇, q̈ over [t_{k−1}, t_k], ε, ε̇, u_{k−1})  (noisy if asked)
    controller→ u_cmd,k                (sees nothing else)
    actuators → reported u_k = clip(u_cmd,k), applied B(t_k) u_k  (saturation, fault)
    plant     → RK4 over [t_k, t_k + h] with the applied torque held; true q̈(t_k) under it
    score     → every step: ε, Ψ = q̈ − ᾱ⁻¹u (exact), Ψ̂, ρ(I − M⁻¹ᾱ) into the metrics
    log row   → every ``log_every`` steps, with Ψ truth by RNEA (the independent check)

:func:`simulate` runs in four steps: prepare (settings, scenario, reference, plant, sensor,
actuators, controller), run (the compiled or the numpy loop), score (metrics from the
accumulator every step fed) and summarise (``summary.json``). A non-finite or exploding state
or torque stops the run as ``"diverged"``, a controller that raises or breaks its output
contract as ``"failed"``, Ctrl-C as ``"interrupted"``; the rows logged so far are kept and
every step done is scored. The log is held in memory: a run whose log would exceed
:data:`MAX_LOG_BYTES` is refused before it starts, with the ``log_every`` that fits.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from . import __version__, engine
from .actuation import Actuators
from .arm_defaults import check_alpha, propose_alpha
from .controllers import Controller, ControlOutput
from .exceptions import ConfigError, TdefxError
from .frames import coordinate_names, effort_units, joint_units
from .measurement import ReferenceSample, Sensor
from .metrics import ConditionMax, accumulated_metrics, new_accumulator, score_step
from .nominal import build_nominal_model
from .parameters import per_joint
from .plant import Plant
from .progress import Progress, ProgressCallback, step_reporter
from .references import Reference
from .result import SimulationResult
from .robot import Robot
from .scenarios import Scenario
from .settings import SimulationSettings
from .stop import stop_requested

__all__ = ["MAX_LOG_BYTES", "simulate"]

log = logging.getLogger(__name__)


#: Largest in-memory log a run may allocate [bytes] (2 GiB): longer runs need a larger
#: ``log_every``; the message says which (metrics do not depend on it).
MAX_LOG_BYTES = 2 * 1024**3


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
    poses: Sequence[NDArray[np.float64]] | None = None,
    **setting_overrides: Any,
) -> SimulationResult:
    """Run ``controller`` on ``robot`` and return the scored result.

    Args:
        robot: From :func:`tdefx_pin.load_robot`.
        controller: A :class:`~tdefx_pin.controllers.Controller` (it is reset here).
        scenario: Scenario name (``"uncertain"``, ``"nominal"``, ``"payload"``, ... or a
            composition such as ``"uncertain,noise"``) or a resolved
            :class:`~tdefx_pin.scenarios.Scenario`.
        settings: Simulation settings; default: the package's under the robot sidecar's
            ``[simulation]`` table (:func:`tdefx_pin.spec.sidecar_settings`).
        scenario_params: Overrides of the scenario's parameters (on top of the sidecar's).
        reference: A reference trajectory, or a generic kind (``"exponential"``,
            ``"sinusoid"``, see :func:`tdefx_pin.arm_defaults.default_motion`); default: the
            sidecar's ``[reference]``, else ``"exponential"``.
        initial: ``{"q": [...], "dq": [...]}`` joint coordinates; default: the sidecar's.
        nominal_model: For a model-based controller (``controller.needs_model``): the nominal
            model it gets; default: a fresh one from the URDF (:func:`build_nominal_model`).
        progress: Called with a :class:`~tdefx_pin.progress.Progress` now and then during the
            run (``stage="preparing"`` first, while the compiled loop is built).
        poses: Configurations [nq] the TDE stability condition is checked on; default:
            :func:`tdefx_pin.arm_defaults.sample_poses` over the reference and the duration
            (:func:`tdefx_pin.run_spec` passes those its specification sampled).
        **setting_overrides: Changes to ``settings`` by name (e.g. ``duration=2.0``).

    Raises:
        ConfigError: Bad settings, scenario or initial state, or a log above
            :data:`MAX_LOG_BYTES` (the message names the ``log_every`` that fits).
    """
    run = _prepare(
        robot, controller, scenario, settings, scenario_params, reference, initial,
        nominal_model, setting_overrides, poses,
    )  # fmt: skip
    outcome = _run(run, progress)
    arrays, provides = _logged_arrays(outcome)
    metrics = _score(run, outcome, provides)
    summary = _summarise(run, outcome, provides, metrics)
    return SimulationResult(arrays=arrays, summary=_finite(summary))


@dataclass
class _Run:
    """Everything :func:`_prepare` resolved for one run."""

    robot: Robot
    controller: Controller
    scenario: Scenario
    settings: SimulationSettings
    reference: Reference
    plant: Plant
    actuators: Actuators
    sensor: Sensor
    alpha: NDArray[np.float64]
    q0: NDArray[np.float64]
    dq0: NDArray[np.float64]
    stability: dict[str, Any] | None


@dataclass
class _Outcome:
    """What a control loop hands to scoring: logs, how it ended, the per-step accumulators."""

    logs: dict[str, NDArray[np.float64]]
    #: A list while the numpy loop updates it element by element (faster than an array there),
    #: an array once the loop has ended.
    acc: NDArray[np.float64] | list[float]
    torque_peak: NDArray[np.float64]
    torque_tv: NDArray[np.float64]
    engine: str
    rows: int = 0
    done: int = 0
    status: str = "ok"
    divergence: dict[str, Any] | None = None
    failure: dict[str, Any] | None = None
    wall: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)


def _prepare(
    robot: Robot,
    controller: Controller,
    scenario: str | Scenario,
    settings: SimulationSettings | None,
    scenario_params: Mapping[str, Any] | None,
    reference: Reference | str | None,
    initial: Mapping[str, Any] | None,
    nominal_model: pin.Model | None,
    setting_overrides: Mapping[str, Any],
    poses: Sequence[NDArray[np.float64]] | None = None,
) -> _Run:
    """Resolve settings, scenario, reference and initial state; build plant, drives, sensor.

    What the caller leaves out comes from the package defaults under the robot's sidecar, as
    :mod:`tdefx_pin.spec` resolves them (the only reader of the sidecar).
    """
    from . import spec

    sidecar = spec.robot_sidecar(robot)
    if settings is None:
        settings = spec.sidecar_settings(robot, sidecar)
    settings = settings.updated(**setting_overrides) if setting_overrides else settings
    model, n = robot.model, robot.nv
    _check_log_size(settings, model.nq, n)
    if isinstance(scenario, str):
        scenario = spec.sidecar_scenario(robot, scenario, scenario_params, sidecar)
    if reference is None or isinstance(reference, str):
        reference, x0 = spec.sidecar_reference(robot, reference, sidecar)
    else:
        x0 = reference.sample(0.0)[0]
    q0, dq0 = _initial_state(robot, initial or sidecar.get("initial", {}), x0)
    if settings.initial_error_scale != 1.0:
        q0 = _scale_initial_error(model, reference, q0, settings.initial_error_scale)
    plant = Plant(model, scenario, settings.substeps)
    actuators = Actuators(scenario, model, robot.joint_names)
    sensor = Sensor(
        # acceleration is one of ACCELERATION_SOURCES: SimulationSettings checked it
        model, settings.dt, settings.acceleration,  # type: ignore[arg-type]
        noise=scenario.noise, seed=settings.seed, accel_filter_hz=scenario.accel_filter_hz,
    )  # fmt: skip
    if controller.needs_model:
        controller.bind_nominal_model(
            build_nominal_model(robot) if nominal_model is None else nominal_model
        )
    _reset(controller, n, settings)
    alpha = _truth_alpha(controller, n)
    plant.reset(q0, dq0)
    stability = _tde_stability(robot, controller, reference, settings, alpha, poses)
    return _Run(robot, controller, scenario, settings, reference, plant, actuators, sensor,
                alpha, q0, dq0, stability)  # fmt: skip


def _reset(controller: Controller, n: int, settings: SimulationSettings) -> None:
    """``controller.reset``; a plugin's own error in it becomes one clear ConfigError."""
    try:
        controller.reset(n, settings.dt, settings.steps)
    except TdefxError:
        raise
    except Exception as exc:  # chained: --debug shows the controller's traceback
        name = controller.name or type(controller).__name__
        raise ConfigError(
            f"controller {name!r} raised {type(exc).__name__} in reset(): {exc}"
        ) from exc


def _log_shapes(nq: int, n: int) -> dict[str, tuple[int, ...]]:
    """Shape of one row of each logged array (the numpy loop's log)."""
    return {
        "t": (), "q": (nq,), "q_ref": (nq,), "dq": (n,), "dq_ref": (n,), "ddq": (n,),
        "ddq_meas": (n,), "u": (n,), "psi": (n,), "psi_hat": (n,), "s": (n,), "error": (n,),
        "tde_condition": (), "rnea_residual": (), "u_cmd": (n,), "u_reported": (n,),
        "q_meas": (nq,), "dq_meas": (n,),
    }  # fmt: skip


def _check_log_size(settings: SimulationSettings, nq: int, n: int) -> None:
    """Refuse a run whose in-memory log would exceed :data:`MAX_LOG_BYTES`."""
    width = sum(math.prod(shape) for shape in _log_shapes(nq, n).values())
    steps, every = settings.steps, settings.log_every
    rows = -(-steps // every)
    size = rows * width * 8
    if size <= MAX_LOG_BYTES:
        return
    fits = MAX_LOG_BYTES // (width * 8)  # rows that fit
    need = -(-steps // fits) if fits else steps
    while -(-steps // need) > fits:  # pragma: no cover - guards the integer rounding
        need += 1
    raise ConfigError(
        f"the log of this run would take {size / 1e9:.3g} GB ({rows:.4g} rows x {width} values "
        f"at log_every = {every}), above the {MAX_LOG_BYTES / 2**30:g} GiB limit of the in-memory "
        f"log; use --log-every {need} or more ([simulation] log_every; every metric is "
        "scored on every control step whatever it is), or a shorter duration"
    )


def _run(run: _Run, callback: ProgressCallback | None) -> _Outcome:
    """The control loop: compiled if this run can use it, else the numpy reference loop."""
    s = run.settings
    task = run.controller.name or type(run.controller).__name__
    if callback is not None:
        callback(Progress(task, 0, s.steps, "step", stage="preparing"))
    progress = step_reporter(callback, task)
    fast = _fast_loop(run.plant, run.sensor, run.controller, run.reference, s, run.alpha)
    log.info("control loop started: %d steps of %g s", s.steps, s.dt)
    if fast is None:
        outcome = _numpy_loop(run, progress)
    else:
        start = time.perf_counter()
        res = fast.run(progress)
        outcome = _Outcome(
            fast.logs, res.acc, res.torque_peak, res.torque_total_variation, "numba",
            rows=res.rows, done=res.done, wall=time.perf_counter() - start,
        )  # fmt: skip
        run.actuators.peak_commanded[:] = res.torque_peak  # ideal drives: commanded = applied
        outcome.divergence = _fast_divergence(res.stop, s, run.robot)
        if res.interrupted:
            outcome.status = "interrupted"
    if outcome.status == "interrupted":
        log.warning(
            "run interrupted at t = %.4f s; keeping %d logged rows", outcome.done * s.dt,
            outcome.rows,
        )  # fmt: skip
    if outcome.divergence is not None:
        outcome.status = "diverged"
        d = outcome.divergence
        log.warning("run diverged at t = %.4g s: %s", d["time"], d["cause"])
    if callback is not None:
        callback(Progress(task, outcome.done, s.steps, "step", stage="done"))
    return outcome


class _ControllerError(Exception):
    """The controller raised in ``compute()`` or broke its output contract."""


def _control(
    controller: Controller, meas: Any, ref: ReferenceSample, n: int
) -> tuple[ControlOutput, NDArray[np.float64]]:
    """``controller.compute``, checked against the output contract; the torque as floats.

    Raises:
        _ControllerError: ``compute()`` raised (chained), or its output is not a
            ``ControlOutput`` whose ``u`` (and ``psi_hat``, ``s`` if given) have shape (nv,).
    """
    name = controller.name or type(controller).__name__
    try:
        out = controller.compute(meas, ref)
    except Exception as exc:
        raise _ControllerError(
            f"controller {name!r} raised {type(exc).__name__} in compute(): {exc}"
        ) from exc
    contract = (
        f"compute() must return a tdefx_pin.ControlOutput whose u (and psi_hat, s if given) "
        f"is a float array of shape (nv,) = ({n},)"
    )
    if not isinstance(out, ControlOutput):
        raise _ControllerError(f"controller {name!r}: {contract}; got {type(out).__name__}")
    for key in ("u", "psi_hat", "s"):
        value = getattr(out, key)
        if key != "u" and value is None:
            continue
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.shape != (n,):
            got = "a non-numeric value" if arr is None else f"shape {arr.shape}"
            raise _ControllerError(f"controller {name!r}: {contract}; got {key} of {got}")
    return out, np.asarray(out.u, dtype=float)


def _numpy_loop(run: _Run, progress: Callable[[int, int], None] | None) -> _Outcome:
    """The readable control loop (the reference of ``tdefx_pin.engine.loop``)."""
    s, n, nq = run.settings, run.robot.nv, run.robot.model.nq
    steps, every = s.steps, s.log_every
    rows = -(-steps // every)
    logs = {k: np.full((rows, *shape), np.nan) for k, shape in _log_shapes(nq, n).items()}
    acc = new_accumulator(n, s.transient, s.settling_tolerance).tolist()  # scalar code: faster
    out = _Outcome(logs, acc, np.zeros(n), np.zeros(n), "numpy")
    state: dict[str, Any] = {
        "a_prev": None, "u_prev": np.zeros(n), "residual": 0.0,
        "q_neutral": pin.neutral(run.robot.model), "condition": ConditionMax(n),
    }  # fmt: skip
    report_every = max(1, steps // 200)
    start = time.perf_counter()
    try:
        for k in range(steps):
            _numpy_step(run, out, state, k)
            if out.divergence is not None or out.failure is not None:
                break
            if out.done % report_every == 0:
                if stop_requested():  # a stop whose KeyboardInterrupt was swallowed
                    raise KeyboardInterrupt
                if progress is not None:
                    progress(out.done, steps)
    except KeyboardInterrupt:
        out.status = "interrupted"
    out.wall = time.perf_counter() - start
    out.acc = np.array(out.acc, dtype=float)
    out.extra["rnea_residual"] = state["residual"]
    return out


def _numpy_step(run: _Run, out: _Outcome, state: dict[str, Any], k: int) -> None:
    """Control step ``k`` of the numpy loop: measure, control, act, integrate, score, log."""
    model, plant, h = run.robot.model, run.plant, run.settings.dt
    t = k * h
    x, dx, ddx = run.reference.sample(t)
    ref = ReferenceSample(pin.integrate(model, state["q_neutral"], x), dx, ddx)
    q, v = plant.q, plant.v
    meas = run.sensor.measure(t, q, v, ref, state["a_prev"])
    try:
        ctrl, u_cmd = _control(run.controller, meas, ref, run.robot.nv)
    except _ControllerError as exc:
        _record_failure(run, out, t, exc)
        return
    out.divergence = _check(t, u_cmd, run.settings.max_torque, "torque", run.robot)
    if out.divergence is not None:
        return
    act = run.actuators.apply(u_cmd, t)
    u = act.applied
    a = plant.step(u, t, h)
    run.sensor.record_command(act.reported)
    if k:
        out.torque_tv += np.abs(u - state["u_prev"])
    np.maximum(out.torque_peak, np.abs(u), out=out.torque_peak)
    err = pin.difference(model, ref.q, q)
    logged = k % run.settings.log_every == 0
    cond: float | None = 0.0  # no TDE: no condition (the metric is null)
    if run.controller.alpha_key is not None:
        b = plant.tde_operator(q, run.alpha * run.actuators.effectiveness(t), t)
        cond = state["condition"].update(b, exact=logged or k == 0)
    psi_hat = None if ctrl.psi_hat is None else np.asarray(ctrl.psi_hat, dtype=float)
    # out.acc is a list while the numpy loop runs (see _Outcome.acc); score_step indexes it only
    score_step(out.acc, k, t, err, u, a - act.reported / run.alpha, psi_hat, cond)  # type: ignore[arg-type]
    if logged:
        psi, residual = plant.lumped_truth(q, v, a, u, t, run.alpha, act.reported)
        state["residual"] = max(state["residual"], residual)
        row = {
            "t": t, "q": q, "q_ref": ref.q, "dq": v, "dq_ref": dx, "ddq": a, "ddq_meas": meas.ddq,
            "u": u, "psi": psi, "error": err, "rnea_residual": residual, "tde_condition": cond,
            "u_cmd": u_cmd, "u_reported": act.reported, "q_meas": meas.q, "dq_meas": meas.dq,
            "psi_hat": psi_hat, "s": ctrl.s,
        }  # fmt: skip
        for key, value in row.items():
            if value is not None:
                out.logs[key][out.rows] = value
        out.rows += 1
    out.done = k + 1
    out.divergence = _check(t + h, plant.v, run.settings.max_velocity, "velocity", run.robot)
    if out.divergence is None and not np.all(np.isfinite(plant.q)):
        out.divergence = {"time": t + h, "joint": None, "cause": "non-finite configuration"}
    state["a_prev"], state["u_prev"] = a, u


def _record_failure(run: _Run, out: _Outcome, t: float, exc: _ControllerError) -> None:
    """End the run as failed: one error line; the controller's own traceback at debug level."""
    out.status = "failed"
    out.failure = {"time": float(t), "cause": str(exc)}
    raised = exc.__cause__ is not None
    log.error(
        "%s at t = %.6g s; the run stops as failed, keeping %d logged rows%s", exc, t, out.rows,
        " (--debug shows the controller's traceback)" if raised else "",
    )  # fmt: skip
    if raised:
        log.debug("the controller's traceback", exc_info=exc.__cause__)


def _logged_arrays(
    outcome: _Outcome,
) -> tuple[dict[str, NDArray[np.float64]], dict[str, bool]]:
    """The logged rows, and which optional outputs (Ψ̂, S) the controller gave."""
    from .metrics import A_PSI_HAT

    row = outcome.rows
    arrays = {k: v[:row] for k, v in outcome.logs.items()}
    # Controllers without an estimate or a sliding variable log zeros (never NaN); the
    # summary says which columns are real.
    provides = {
        "psi_hat": bool(outcome.acc[A_PSI_HAT] > 0),
        "s": bool(row) and not np.isnan(arrays["s"]).all(),
    }
    for k in provides:
        arrays[k] = np.nan_to_num(arrays[k], nan=0.0, copy=False)
    return arrays, provides


def _score(run: _Run, outcome: _Outcome, provides: Mapping[str, bool]) -> dict[str, Any]:
    """The metrics of the run, from the accumulator that every control step fed."""
    robot, controller = run.robot, run.controller
    residual = outcome.extra.get("rnea_residual")
    if residual is None:  # the compiled loop: from its logged rows
        logged = outcome.logs["rnea_residual"][: outcome.rows]
        residual = float(np.max(logged)) if outcome.rows else 0.0
    metrics = accumulated_metrics(
        np.asarray(outcome.acc, dtype=float),
        dt=run.settings.dt,
        torque_peak=outcome.torque_peak,
        torque_total_variation=outcome.torque_tv,
        rnea_residual=residual,
        wall_time_s=outcome.wall,
        effort_limit=robot.effort_limit,
    )
    metrics.update(run.actuators.diagnostics())
    if outcome.status != "ok":  # "for good" is unknown when the run stopped early
        metrics["settling_time"] = [None] * robot.nv
    if controller.alpha_key is None:
        metrics["tde_condition_max"] = None
    if not provides["psi_hat"]:  # no estimate: TDE errors would just be |Ψ|
        for key in [k for k in metrics if k.startswith("tde_") and k != "tde_condition_max"]:
            metrics[key] = [None] * robot.nv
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
    return metrics


def _summarise(
    run: _Run, outcome: _Outcome, provides: Mapping[str, bool], metrics: dict[str, Any]
) -> dict[str, Any]:
    """The ``summary.json`` dict of the run."""
    robot, controller, model, s = run.robot, run.controller, run.robot.model, run.settings
    q_neutral = pin.neutral(model)
    summary = {
        "status": outcome.status,
        "robot": robot.name,
        "robot_source": robot.source,
        "n_dof": robot.nv,
        "nq": model.nq,
        "nv": robot.nv,
        "joint_names": robot.joint_names,
        "joint_units": joint_units(model),
        "effort_units": effort_units(model),
        "q_coordinates": coordinate_names(model),
        "controller": controller.name or type(controller).__name__,
        "scenario": run.scenario.name,
        "dt": s.dt,
        "duration": s.duration,
        "simulated_time": outcome.done * s.dt,
        "steps": outcome.done,
        "seed": s.seed,
        "parameters": {
            "controller": _plain(controller.params),
            "scenario": {**_plain(run.scenario.params), **run.plant.describe()},
            "simulation": s.to_dict(),
            "robot": {"gravity": robot.gravity, "armature": model.armature.tolist()},
            "initial": {
                "q": pin.difference(model, q_neutral, run.q0).tolist(),
                "dq": run.dq0.tolist(),
            },
            "reference": run.reference.to_config(),
        },
        "divergence": outcome.divergence,
        "controller_provides": dict(provides),
        "engine": outcome.engine,
        "tde_stability": run.stability,
        "locked_joints": robot.locked,
        "effort_limit": robot.effort_limit,
        "versions": _versions(),
        "metrics": metrics,
    }
    if outcome.failure is not None:
        summary["failure"] = outcome.failure
    return summary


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
    """The compiled loop for this run (:class:`tdefx_pin.engine.loop.FastLoop`), or None.

    None (the numpy loop runs) without numba, with ``TDEFX_PIN_FAST=0``, or when the run uses
    something the compiled loop does not implement (see ``engine.loop.unsupported``).
    """
    loop = engine.kernels("loop")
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
    poses: Sequence[NDArray[np.float64]] | None = None,
) -> dict[str, Any] | None:
    """Check ᾱ against the TDE stability condition on sampled poses; warn if it fails.

    ``poses``: those the run's specification sampled (and the ᾱ proposal used); ``None``: sampled
    here, once (seed 0, as the proposal: a model check, not a noise realisation).
    """
    from . import arm_defaults

    if controller.alpha_key is None:
        return None
    if poses is None:
        poses = arm_defaults.sample_poses(robot, reference, settings.duration)
    poses = list(poses)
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
