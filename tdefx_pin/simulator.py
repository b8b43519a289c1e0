"""The simulator: connects plant, sensor and controller, logs, and scores the run.

One control step at t_k = k h::

    reference → q_d, q̇_d, q̈_d          (analytic)
    sensor    → Measurement(q, q̇, q̈ over [t_{k−1}, t_k], ε, ε̇, u_{k−1})  (noisy if asked)
    controller→ u_cmd,k                (sees nothing else)
    actuators → reported u_k = clip(u_cmd,k), applied B(t_k) u_k  (saturation, fault)
    plant     → RK4 over [t_k, t_k + h] with the applied torque held; true q̈(t_k) under it
    score     → every step: ε, Ψ = q̈ − ᾱ⁻¹u (exact), Ψ̂, ρ(I − M⁻¹ᾱ) into the metrics
    log row   → every ``log_every`` steps, with Ψ truth by RNEA (the independent check)

Every run takes one path, :func:`run_spec`: a :class:`~tdefx_pin.spec.RunSpec` (from
:func:`tdefx_pin.spec.resolve_spec`, the only place settings are layered; :func:`simulate`
resolves its arguments there too) is prepared (:func:`prepare_run`: scenario, reference,
plant, actuators, controller, TDE check), run (:func:`make_engine`, :func:`run_engine`: the
engine :class:`tdefx_pin.engine.runner.Engine`, compiled or plain) and finished
(:func:`finish`: divergence, metrics from the accumulator every step fed, ``summary.json``
with the spec). A non-finite or exploding state
or torque stops the run as ``"diverged"``, a controller that raises or breaks its output
contract as ``"failed"``, Ctrl-C as ``"interrupted"``; the rows logged so far are kept and
every step done is scored. The log is held in memory: a run whose log would exceed
:data:`MAX_LOG_BYTES` is refused before it starts, with the ``log_every`` that fits.
"""

from __future__ import annotations

import contextvars
import copy
import json
import logging
import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ._version import package_versions
from .actuation import resolve_torque_limit
from .api_checks import check_progress, check_simulate_args
from .arm_defaults import check_alpha, propose_alpha, sample_poses
from .compile_notice import COMPILE_LOGGER, COMPILE_NOTICE, first_notice
from .controllers import Controller
from .controllers.in_use import running
from .controllers.registry import controller_label
from .engine.boundary import PLUGIN_ERRORS, merge_counters
from .engine.jit import notice_compiles
from .exceptions import ConfigError, RunInterrupted, TdefxError
from .frames import coordinate_names, effort_units, joint_units
from .integrity import (
    FORCING_PHASE_LIMIT,
    Unresolved,
    backlash_caveat,
    check_before_run,
    forcing_cause,
    forcing_phase,
    forcing_substeps,
    motor_side_condition,
    needs_poses,
    unresolved_cause,
    untrusted_advice,
)
from .metric_table import estimate_metrics
from .metrics import accumulated_metrics, max_speed
from .model_edits import changed_parts
from .nominal import build_nominal_model
from .parameters import per_joint
from .plant import Plant
from .progress import Progress, ProgressCallback, step_reporter
from .references import Reference
from .rerun import input_files
from .result import SimulationResult
from .robot import Robot, effort_limits, gravity_magnitude
from .scenarios import Scenario, acting_params, recorded_params
from .settings import SimulationSettings
from .stop import TerminatedCall, sigterm_stops_the_call
from .wording import controller_hint, label, scenario_hint, setting_hint

if TYPE_CHECKING:  # the engine (and numba) load when a run starts, not on import
    from .engine.runner import Engine, RunOutcome
    from .spec import RobotSpec, RunSpec

__all__ = [
    "MAX_LOG_BYTES",
    "PreparedRun",
    "check_run",
    "finish",
    "make_engine",
    "package_versions",
    "prepare_run",
    "run_engine",
    "run_spec",
    "simulate",
]

log = logging.getLogger(__name__)


#: Largest in-memory log a run may allocate [bytes] (2 GiB): longer runs need a larger
#: ``log_every``; the message says which (metrics do not depend on it).
MAX_LOG_BYTES = 2 * 1024**3


def _initial_state(
    robot: Robot, section: Mapping[str, Any]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """q0 [nq] and q̇0 [nv] of a spec's ``[initial]`` (q as joint coordinates, tangent)."""
    model = robot.model
    unknown = set(section) - {"q", "dq"}
    if unknown:
        raise ConfigError(f"unknown [initial] key {sorted(unknown)[0]!r}. Valid choices: dq, q")
    x = per_joint(section["q"], model.nv, "q", "[initial]")
    dq = per_joint(section["dq"], model.nv, "dq", "[initial]")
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

    The run is the one ``tdefx-sim`` gives for the same inputs: the arguments are one layer
    of :func:`tdefx_pin.spec.resolve_spec` (through :func:`tdefx_pin.spec.resolve_call`) over
    the robot's sidecar and the package's defaults, so every parameter the call does not give
    comes from those (a TDE gain ᾱ not set on ``controller`` is proposed from the arm's
    model). ``result.summary["spec"]`` records the run; ``run_spec(RunSpec.from_dict(...))``
    of it gives the same arrays.

    Args:
        robot: From :func:`tdefx_pin.load_robot`.
        controller: A :class:`~tdefx_pin.controllers.Controller`: it runs (it is reset here).
            The parameters set on it (``param_sources`` ``"given"``) are kept; it takes the
            resolved values of the others (``params``, ``param_sources``).
        scenario: Scenario name (``"uncertain"``, ``"nominal"``, ``"payload"``, ... or a
            composition such as ``"uncertain,noise"``) or a resolved
            :class:`~tdefx_pin.scenarios.Scenario` (its name and values).
        settings: Simulation settings; default: the package's under the robot sidecar's
            ``[simulation]`` table.
        scenario_params: Overrides of the scenario's parameters (on top of the sidecar's).
        reference: A reference trajectory (:class:`~tdefx_pin.references.ExponentialReference`
            or :class:`~tdefx_pin.references.SinusoidReference`: a run records it, so an
            object of your own is refused), or a generic kind (``"exponential"``,
            ``"sinusoid"``, see :func:`tdefx_pin.arm_defaults.default_motion`); default: the
            sidecar's ``[reference]``, else ``"exponential"``.
        initial: ``{"q": [...], "dq": [...]}`` joint coordinates; default: the sidecar's, else
            the reference's start and rest.
        nominal_model: For a model-based controller (``controller.needs_model``): the nominal
            model it gets; default: a fresh one from the URDF (:func:`build_nominal_model`).
            One given here is not part of the recorded spec.
        progress: Called with a :class:`~tdefx_pin.progress.Progress` now and then during the
            run (``stage="preparing"`` first, while the compiled loop is built, then
            ``stage="compiling"`` only if numba compiles kernels rather than loading them).
        poses: Configurations [nq] the TDE stability condition is checked on (and a proposed ᾱ
            fitted to); default: :func:`tdefx_pin.arm_defaults.sample_poses` over the
            reference and the duration.
        **setting_overrides: Changes to ``settings`` by name (e.g. ``duration=2.0``).

    Raises:
        ConfigError: An argument of the wrong type (a path for ``robot``, a name for
            ``controller``: :func:`tdefx_pin.api_checks.check_simulate_args`), bad settings,
            scenario or initial state, or a log above
            :data:`MAX_LOG_BYTES` (the message names the ``log_every`` that fits).
        RunInterrupted: Ctrl-C or SIGTERM stopped the call; its ``result`` is the run so far
            (status ``"interrupted"``), or ``None`` when the stop came while the run was
            prepared (settings resolved, kernels loaded or compiled): nothing was computed.
            A ``KeyboardInterrupt``, so a loop of runs stops too.
    """
    from .spec import CallLayer, resolve_call

    check_simulate_args(robot, controller, scenario, settings, scenario_params=scenario_params,
                        reference=reference, initial=initial, progress=progress)  # fmt: skip
    call = CallLayer(scenario, settings, scenario_params=scenario_params, reference=reference,
                     initial=initial, overrides=setting_overrides)  # fmt: skip
    with sigterm_stops_the_call(), running(controller):  # SIGTERM raises RunInterrupted
        with _stops_before_the_loop():
            spec = resolve_call(robot, controller, call, poses=poses)
        return _run_held(spec, robot, progress, nominal_model)


def run_spec(
    spec: RunSpec,
    robot: Robot | None = None,
    *,
    progress: ProgressCallback | None = None,
    nominal_model: pin.Model | None = None,
) -> SimulationResult:
    """Run ``spec`` and return the result; its ``summary["spec"]`` is ``spec.to_dict()``.

    Every run takes this path: :func:`prepare_run`, :func:`make_engine`, :func:`run_engine`,
    :func:`finish` (the batch backend calls the same steps around its shared loop).

    Args:
        spec: The run (:func:`tdefx_pin.spec.resolve_spec`, or ``RunSpec.from_dict``).
        robot: A loaded copy of ``spec.robot`` (loaded here if ``None``).
        progress: Called with a :class:`~tdefx_pin.progress.Progress` now and then.
        nominal_model: For a model-based controller: the nominal model it gets (default: a
            fresh one from the URDF); not part of the spec.
    """
    check_progress(progress, "run_spec()")
    sample = spec.model_sample
    with running(sample.built_controller(spec) if sample is not None else None):
        return _run_held(spec, robot, progress, nominal_model)


def _run_held(
    spec: RunSpec,
    robot: Robot | None,
    progress: ProgressCallback | None,
    nominal_model: pin.Model | None,
) -> SimulationResult:
    """:func:`run_spec` once its controller object is held (:func:`controllers.in_use.running`)."""
    with sigterm_stops_the_call():
        with _stops_before_the_loop():
            run = prepare_run(spec, robot, nominal_model)
            outcome = _control_loop(run, progress)
        return _raise_if_interrupted(_finish_holding_stops(run, outcome, progress))


def _finish_holding_stops(
    run: PreparedRun, outcome: RunOutcome, callback: ProgressCallback | None
) -> SimulationResult:
    """:func:`run_engine`'s end and :func:`finish`, Ctrl-C / SIGTERM / SIGHUP held meanwhile.

    A stop that lands after the control loop, while its end is logged and reported
    (``callback``'s ``stage="done"``) or the result is scored (divergence, arrays, metrics),
    would otherwise escape as a bare ``KeyboardInterrupt`` and lose the whole run. It is
    delivered once the result is complete, to the handler the program has (so the command
    line still hears it and exits 3), and answered with :class:`RunInterrupted` carrying that
    result, with the status the run earned.
    """
    from .run_dir import deferred_signals

    result: SimulationResult | None = None
    try:
        with deferred_signals("the finished run is scored"):
            _after_loop(run, outcome, callback)
            result = finish(run, outcome)
    except KeyboardInterrupt:
        if result is None:  # not the held stop: the scoring itself was stopped otherwise
            raise
        if result.status == "interrupted":  # the loop was stopped too: said as such
            return result
        raise RunInterrupted(
            f"stopped after the control loop, while its result was scored; the complete "
            f"result (status {result.status!r}) is in this exception's .result",
            result,
        ) from None
    return result


@contextmanager
def _stops_before_the_loop() -> Iterator[None]:
    """Ctrl-C or SIGTERM while a run is prepared (its kernels load or compile) is RunInterrupted.

    The control loop answers an interrupt itself (status ``"interrupted"``, rows kept); one
    that escapes the block came before the loop ran a step: nothing was computed, so the
    :class:`RunInterrupted` carries ``result=None``.
    """
    try:
        yield
    except RunInterrupted:
        raise
    except KeyboardInterrupt as stop:
        why = "terminated (SIGTERM)" if isinstance(stop, TerminatedCall) else "interrupted"
        raise RunInterrupted(
            f"run {why} while it was being prepared (settings resolved, kernels loaded or "
            "compiled), before its first step: nothing was computed (this exception's .result "
            "is None)",
            None,
        ) from None


def _raise_if_interrupted(result: SimulationResult) -> SimulationResult:
    """``result``, or :class:`RunInterrupted` carrying it if Ctrl-C / SIGTERM stopped the run."""
    if result.status != "interrupted":
        return result
    rows = len(result.arrays["t"])
    at = result.summary.get("simulated_time")
    when = "" if at is None else f" at t = {at:.4g} s"
    raise RunInterrupted(
        f"run interrupted{when}; its {rows} logged rows (every step done scored) are in "
        "this exception's .result",
        result,
    )


@dataclass(kw_only=True)
class PreparedRun:
    """Everything :func:`prepare_run` built for one run of ``spec`` (made by keyword only)."""

    spec: RunSpec
    robot: Robot
    controller: Controller
    scenario: Scenario
    settings: SimulationSettings
    reference: Reference
    plant: Plant
    torque_limit: NDArray[np.float64] | None  # saturation's limit, resolved against the URDF
    alpha: NDArray[np.float64]
    q0: NDArray[np.float64]
    dq0: NDArray[np.float64]
    stability: dict[str, Any] | None
    #: The controller's parameters as the run started (after ``reset``), what summary.json
    #: records: a law may change its own ``params`` during the run (an adaptive ᾱ), but the
    #: truth's ᾱ and the spec are the start values.
    controller_params: dict[str, Any] = field(default_factory=dict)
    divergence: dict[str, Any] | None = None
    #: The fastest mode RK4 does not resolve at the plant's step (the pre-run check warned),
    #: with the substeps that would; None when every mode is resolved.
    unresolved: Unresolved | None = None
    #: The parts of ``robot.model`` changed in place since it was loaded, as the plant copied
    #: it when the run started (:func:`tdefx_pin.model_edits.changed_parts`): the arm the run
    #: integrates, whatever is done to ``robot.model`` during the run.
    model_edited: list[str] = field(default_factory=list)


def prepare_run(
    spec: RunSpec, robot: Robot | None = None, nominal_model: pin.Model | None = None
) -> PreparedRun:
    """Build the run of ``spec``: its objects, plant, drives, initial state and TDE check.

    The objects come from :func:`tdefx_pin.spec.build_run`; the controller is reset here.

    Raises:
        ConfigError: A value of the spec is not valid, or a log above :data:`MAX_LOG_BYTES`.
    """
    from .spec import build_run, profile_record

    o = build_run(spec, robot)
    robot, controller, settings, scenario = o.robot, o.controller, o.settings, o.scenario
    if spec.profile is not None:  # as this run gives it: a spec read from a file may be edited
        spec = replace(spec, profile=profile_record(spec, robot))
    q0, dq0 = _checked_start(o)
    _checked_controller(o, nominal_model)
    plant, torque_limit, unresolved = _checked_plant(o, q0, dq0)
    alpha = _truth_alpha(controller, robot.nv)
    stability = _tde_stability(robot, controller, alpha, o.poses, scenario)
    # said once every check has passed: bad input gets its one line alone
    _warn_if_only_t0_logged(settings)
    _warn_if_no_step_after_transient(settings)
    return PreparedRun(
        spec=spec, robot=robot, controller=controller, scenario=scenario, settings=settings,
        reference=o.reference, plant=plant, torque_limit=torque_limit, alpha=alpha, q0=q0,
        dq0=dq0, stability=stability, unresolved=unresolved,
        controller_params=copy.deepcopy(_plain(controller.params)),
        model_edited=changed_parts(plant.model, robot.loaded_fingerprint),
    )  # fmt: skip


def check_run(
    spec: RunSpec,
    robot: Robot,
    checked: set[str] | None = None,
    nominal_models: dict[RobotSpec, pin.Model] | None = None,
) -> None:
    """Every check :func:`prepare_run` makes before a run starts, without preparing it.

    A sweep validates each planned run with it before the first starts. The plant's checks
    (RK4's stability on the sampled poses, the delays; ~25 ms) depend on everything but the
    controller: ``checked`` holds the plant parts already checked, so runs that vary only the
    controller check it once. ``nominal_models`` holds the nominal model of each arm already
    built (:func:`build_nominal_model` depends on the arm alone: URDF, locks, gravity,
    armature), so a model-based controller is bound to a copy of it instead of the URDF
    parsed again for every run. Warnings are left to the run itself.

    Raises:
        ConfigError: As :func:`prepare_run` (a delay as long as the run, a damping beyond
            RK4's stability, a per-joint parameter of the wrong length, ...).
    """
    from .spec import build_run

    o = build_run(spec, robot)
    q0, dq0 = _checked_start(o)
    _checked_controller(o, _planned_nominal(o, spec.robot, nominal_models))
    part = spec.to_dict()
    part.pop("controller", None)
    part["simulation"] = {k: v for k, v in part["simulation"].items() if k != "seed"}
    key = json.dumps(part, sort_keys=True, default=repr)
    if checked is None or key not in checked:
        with _warnings_off():
            _checked_plant(o, q0, dq0)
        if checked is not None:
            checked.add(key)


def _planned_nominal(
    o: Any, arm: RobotSpec, models: dict[RobotSpec, pin.Model] | None
) -> pin.Model | None:
    """A copy of ``arm``'s nominal model from ``models`` (built there the first time), or None.

    For a built run ``o`` whose controller needs one (None: it does not, or there is no
    ``models``; the controller's model is then built from the URDF). A copy each time: a
    controller may change the model it is given (its own business), and the next run's check
    must not see that.
    """
    if models is None or not o.controller.needs_model:
        return None
    if arm not in models:
        models[arm] = build_nominal_model(o.robot)
    return pin.Model(models[arm])


@contextmanager
def _warnings_off() -> Iterator[None]:
    """The package's warnings held back (a check ahead of the run: the run says them)."""
    root = logging.getLogger("tdefx_pin")
    before = root.level
    root.setLevel(logging.ERROR)
    try:
        yield
    finally:
        root.setLevel(before)


def _checked_start(o: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The log's size checked, and the initial state (q0, dq0) of the built run ``o``."""
    robot, settings, scenario = o.robot, o.settings, o.scenario
    _check_log_size(settings, robot.model.nq, robot.nv, scenario.joint_stiffness is not None)
    q0, dq0 = _initial_state(robot, o.initial)
    if settings.initial_error_scale != 1.0:
        q0 = _scale_initial_error(robot.model, o.reference, q0, settings.initial_error_scale)
    return q0, dq0


def _checked_controller(o: Any, nominal_model: pin.Model | None) -> None:
    """The built run's controller bound to its nominal model (if it needs one) and reset."""
    controller, robot = o.controller, o.robot
    if controller.needs_model:
        controller.bind_nominal_model(
            build_nominal_model(robot) if nominal_model is None else nominal_model
        )
    _reset(controller, robot.nv, o.settings)


def _checked_plant(
    o: Any, q0: NDArray[np.float64], dq0: NDArray[np.float64]
) -> tuple[Plant, NDArray[np.float64] | None, Unresolved | None]:
    """The plant at (q0, dq0), the saturation limit and RK4's pre-run verdict (delays too).

    The plant takes its own copy of ``robot.model`` here, as the run starts: an edit of
    ``robot.model`` during the run (a controller or a callback holding the robot) does not
    reach the truth.
    """
    robot, settings, scenario = o.robot, o.settings, o.scenario
    plant = Plant(robot.model, scenario, settings.substeps)
    torque_limit = None
    if scenario.torque_limit is not None:
        torque_limit = resolve_torque_limit(scenario.torque_limit, plant.model, robot.joint_names)
    plant.reset(q0, dq0)
    poses = o.poses
    if poses is None and needs_poses(plant):  # RK4's stability check of a damped arm
        poses = tuple(sample_poses(robot, o.reference, settings.duration))
    unresolved = check_before_run(robot, plant, scenario, settings, o.reference, poses)
    return plant, torque_limit, unresolved


def _reset(controller: Controller, n: int, settings: SimulationSettings) -> None:
    """``controller.reset``; a plugin's own error in it becomes one clear ConfigError."""
    try:
        controller.reset(n, settings.dt, settings.steps)
    except (TdefxError, KeyboardInterrupt):
        raise
    except PLUGIN_ERRORS as exc:  # chained: --debug shows the controller's traceback
        name = controller_label(controller)
        raise ConfigError(
            f"controller {name!r} raised {type(exc).__name__} in reset(): {exc}"
        ) from exc


def _check_log_size(settings: SimulationSettings, nq: int, n: int, elastic: bool = False) -> None:
    """Refuse a run whose in-memory log would exceed :data:`MAX_LOG_BYTES`."""
    from .engine.truth import log_width

    width = log_width(n, nq, elastic)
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
        f"log; use {setting_hint('log_every', need)} or more ([simulation] log_every; every "
        "metric is scored on every control step whatever it is), or a shorter duration"
    )


def _warn_if_only_t0_logged(settings: SimulationSettings) -> None:
    """Warn when ``log_every`` is not below the run's control steps: one row, t = 0, is logged.

    Once for all the runs of a comparison (:func:`~tdefx_pin.compile_notice.said_once`).
    """
    steps, every = int(settings.steps), int(settings.log_every)
    if steps <= 1 or every < steps or not first_notice("log_every"):
        return
    figures = label("a --plot or --html of it has", "a plot() or view() of it has")
    log.warning(
        "log_every = %d is not below the run's %d control steps: only t = 0 is logged, and %s "
        "one frame (the metrics are scored on every control step all the same); to log the "
        "motion, give a smaller one, e.g. %s", every, steps, figures,
        setting_hint("log_every", max(1, steps // 100)),
    )  # fmt: skip


def _warn_if_no_step_after_transient(settings: SimulationSettings) -> None:
    """Warn when no control step reaches ``transient``: every ``*_after_transient`` metric is null.

    A step k is in the window when k h >= transient (:func:`tdefx_pin.engine.score.score`);
    the last is (steps − 1) h. Once for all the runs of a comparison.
    """
    steps, dt, transient = int(settings.steps), float(settings.dt), float(settings.transient)
    last = (steps - 1) * dt
    if last >= transient or not first_notice("transient"):
        return
    hint = label(f"--set transient={0.5 * settings.duration:g}",
                 f"transient={0.5 * settings.duration:g} (simulate)")  # fmt: skip
    log.warning(
        "transient = %g s is after the run's last control step (t = %g s): no step is scored "
        "after the transient, so every *_after_transient metric is null (the report's '—'); "
        "give a transient below the duration, e.g. %s", transient, last, hint,
    )  # fmt: skip


def make_engine(run: PreparedRun) -> Engine:
    """The engine (:class:`tdefx_pin.engine.runner.Engine`) of ``run``, not run yet."""
    from .engine.runner import Engine

    return Engine(run.plant, run.controller, run.reference, run.settings, run.scenario,
                  run.torque_limit, run.alpha)  # fmt: skip


compile_log = logging.getLogger(COMPILE_LOGGER)


def _compiling(task: str, steps: int, callback: ProgressCallback | None) -> None:
    """Say that the engine's kernels are being compiled (not loaded from numba's cache)."""
    if first_notice():
        compile_log.warning(COMPILE_NOTICE)
    if callback is not None:
        callback(Progress(task, 0, steps, "step", stage="compiling"))


def run_engine(run: PreparedRun, callback: ProgressCallback | None = None) -> RunOutcome:
    """Build the engine of ``run`` (:func:`make_engine`) and run its control loop.

    ``callback`` hears ``stage="preparing"`` before the engine is built (the compiled loop
    loads and warms up then), ``stage="compiling"`` once if numba compiles a kernel then (not
    when every kernel comes from its cache), the steps as they run, and ``stage="done"``.
    """
    outcome = _control_loop(run, callback)
    _after_loop(run, outcome, callback)
    return outcome


def _control_loop(run: PreparedRun, callback: ProgressCallback | None) -> RunOutcome:
    """:func:`run_engine` up to the end of its control loop (``callback``: as there)."""
    s = run.settings
    task = controller_label(run.controller)
    if callback is not None:
        callback(Progress(task, 0, s.steps, "step", stage="preparing"))
    progress = step_reporter(callback, task)
    with notice_compiles(lambda: _compiling(task, s.steps, callback)):
        engine = make_engine(run)
        engine.warm_up()
    log.info("control loop started: %d steps of %g s (%s)", s.steps, s.dt, _engine_name())
    return engine.run(progress)


def _after_loop(run: PreparedRun, outcome: RunOutcome, callback: ProgressCallback | None) -> None:
    """:func:`run_engine` after its loop: an interrupt or failure logged, ``stage="done"``."""
    s = run.settings
    if outcome.status == "interrupted" and _SWEEP_RUN.get() is not None:  # not a sweep's row
        log.warning("run interrupted at t = %.4g s", outcome.done * s.dt)
    elif outcome.status == "interrupted":
        log.warning(
            "run interrupted at t = %.4g s; keeping %d logged rows", outcome.done * s.dt,
            outcome.rows,
        )  # fmt: skip
    if outcome.failure is not None:
        _log_failure(outcome)
    if callback is not None:
        task = controller_label(run.controller)
        callback(Progress(task, outcome.done, s.steps, "step", stage="done"))


def finish(run: PreparedRun, outcome: RunOutcome) -> SimulationResult:
    """The scored result of ``run`` after its engine ran: divergence, arrays, metrics, summary.

    ``summary["spec"]`` is ``run.spec.to_dict()``.
    """
    divergence = _divergence(outcome.stop, run.settings, run.robot)
    if divergence is not None:
        outcome.status = "diverged"
        log.warning("run diverged at t = %.4g s: %s", divergence["time"], divergence["cause"])
    run.divergence = divergence
    arrays, provides = _logged_arrays(outcome)
    metrics = _score(run, outcome, provides)
    s, unresolved = run.settings, _unresolved_record(run, outcome)
    untrusted = outcome.status == "untrusted" and outcome.tampered is None
    if untrusted and unresolved is None:  # the substeps to try, said once
        checked = run.unresolved.substeps if run.unresolved is not None else None
        rel = metrics.get("energy_balance_residual_relative")
        log.warning("%s", untrusted_advice(s.substeps, s.dt, checked, rel))
    forcing = _forcing_record(run, outcome)
    _settling_of_status(metrics, outcome.status)  # the status is final only now
    summary = _finite(_summarise(run, outcome, provides, metrics))
    if unresolved is not None:
        summary["unresolved_mode"] = unresolved
    if forcing is not None:
        summary["unresolved_forcing"] = forcing
    caveat = backlash_caveat(run.scenario.joint_stiffness, run.scenario.backlash)
    if caveat is not None and outcome.done > 0:
        log.warning("%s", caveat)
        summary["convergence_caveat"] = caveat
    if outcome.tampered is not None:
        summary["untrusted_cause"] = outcome.tampered
    summary["spec"] = run.spec.to_dict()
    return SimulationResult(arrays=arrays, summary=summary)


def _settling_of_status(metrics: dict[str, Any], status: str) -> None:
    """No settling time (null per joint) for a run whose status is not ``ok``.

    "Stays in the band for good" is unknown for a run that stopped early (diverged,
    interrupted, failed), and is not the plant's for an ``untrusted`` one, whichever check
    marked it (the energy balance, an unresolved mode, a forcing faster than the step, its
    scenario rows changed): its other metrics are given, with its status and cause saying they
    are off; a settling time is a time the error stayed in the band to the end, which such a
    trajectory does not show. The report says so below its table
    (:func:`tdefx_pin.report.settling_note`), the sweep's CSV leaves it empty.
    """
    if status != "ok":
        metrics["settling_time"] = [None] * len(metrics["settling_time"])


def _unresolved_record(run: PreparedRun, outcome: RunOutcome) -> dict[str, Any] | None:
    """Mark an ``ok`` run whose fastest mode RK4 did not resolve ``untrusted``; its record.

    Any mode above h_rk·|μ| = 0.3 (:attr:`Unresolved.marks_untrusted`). The record
    (``summary["unresolved_mode"]``): ``h_mu`` (h_rk·|μ|), ``h_omega`` (h_rk·ω of the fastest
    oscillation), ``fitting_substeps`` (None: more than 100000) and ``cause``. A run whose
    energy balance failed, or that diverged or failed, keeps its own status and cause.
    """
    if run.unresolved is None or not run.unresolved.marks_untrusted or outcome.status != "ok":
        return None
    s = run.settings
    outcome.status = "untrusted"
    cause = unresolved_cause(run.unresolved, s.substeps, s.dt)
    log.warning("the run is untrusted: %s", cause)
    return {"h_mu": run.unresolved.h_mu, "h_omega": run.unresolved.h_omega,
            "fitting_substeps": run.unresolved.substeps, "cause": cause}  # fmt: skip


def _forcing_record(run: PreparedRun, outcome: RunOutcome) -> dict[str, Any] | None:
    """Mark a run whose position-periodic forcing outran its RK4 step ``untrusted``; its record.

    Measured along the run: max_j w_j·max|q̇_j|·h_rk (:func:`tdefx_pin.integrity.forcing_phase`,
    max|q̇| over the control steps) above :data:`~tdefx_pin.integrity.FORCING_PHASE_LIMIT`.
    The record (``summary["unresolved_forcing"]``): ``phase`` [rad per RK4 step], ``joint``
    (1-based), ``fitting_substeps`` and ``cause``. Only an ``ok`` or ``untrusted`` run that did
    steps is checked; a diverged, failed or interrupted one keeps its status and cause.
    """
    sc, s = run.scenario, run.settings
    if not sc.active or outcome.status not in ("ok", "untrusted") or outcome.done == 0:
        return None
    speed = max_speed(np.asarray(outcome.acc, dtype=float), len(sc.position_freq))
    phase, joint = forcing_phase(sc.position_freq, sc.position_amp, speed, s.dt / s.substeps)
    if phase <= FORCING_PHASE_LIMIT:
        return None
    outcome.status = "untrusted"
    cause = forcing_cause(phase, joint, s.substeps, s.dt)
    log.warning("the run is untrusted: %s", cause)
    return {"phase": phase, "joint": joint + 1,
            "fitting_substeps": forcing_substeps(phase, s.substeps), "cause": cause}  # fmt: skip


def _engine_name() -> str:
    """``"numba"`` when the kernels run compiled, else ``"python"``."""
    from .engine.jit import compiled

    return "numba" if compiled() else "python"


#: How a Python caller sees a failed controller's traceback (the CLI's ``--debug``).
_DEBUG_LOGGING = "logging.getLogger('tdefx_pin').setLevel('DEBUG')"

#: Inside a sweep's run (:func:`sweep_run`): whether its logged series are kept; else None.
_SWEEP_RUN: contextvars.ContextVar[bool | None] = contextvars.ContextVar(
    "tdefx_pin_sweep_run", default=None
)


@contextmanager
def sweep_run(keep_series: bool) -> Iterator[None]:
    """Mark the runs inside the block as a sweep's (their failure and interrupt lines).

    A sweep's row keeps the metrics, and the logged rows only with ``keep_series``; an
    interrupted run is no row (the sweep reruns it on resume). So those lines speak of kept
    rows only where some are kept.
    """
    token = _SWEEP_RUN.set(keep_series)
    try:
        yield
    finally:
        _SWEEP_RUN.reset(token)


def _log_failure(outcome: RunOutcome) -> None:
    """One error line for a failed run; the controller's own traceback at debug level."""
    exc = outcome.failure
    assert exc is not None
    raised = exc.__cause__ is not None
    kept = "" if _SWEEP_RUN.get() is False else f", keeping {outcome.rows} logged rows"
    log.error(
        "%s at step %d; the run stops as failed%s%s", exc, outcome.done, kept,
        f" ({label('--debug', _DEBUG_LOGGING)} shows the controller's traceback)" if raised else "",
    )  # fmt: skip
    if raised:
        log.debug("the controller's traceback", exc_info=exc.__cause__)


def _logged_arrays(
    outcome: RunOutcome,
) -> tuple[dict[str, NDArray[np.float64]], dict[str, bool]]:
    """The logged rows, and which optional outputs (Ψ̂, S) the controller gave."""
    row = outcome.rows
    arrays = {k: v[:row] for k, v in outcome.logs.items()}
    # Controllers without an estimate or a sliding variable log zeros (never NaN); the
    # summary says which columns are real. A column the controller gives is kept as it gave
    # it (the engine fails the run at a non-finite one: engine.boundary.non_finite_output).
    provides = dict(outcome.provides)
    for k in provides:
        if not provides[k]:
            arrays[k] = np.nan_to_num(arrays[k], nan=0.0, copy=False)
    if not outcome.condition:  # no TDE, no ρ: absent, as tde_condition_max is null (never 0)
        del arrays["tde_condition"]
    return arrays, provides


def estimate_scored(controller: Controller, provides: Mapping[str, bool]) -> bool:
    """Whether the run's Ψ̂ is scored: the law gave one, and its ᾱ (``alpha_key``) gives the truth.

    The one rule: the metrics, and through ``summary["estimate_scored"]`` the plots and the
    comparison table (:func:`tdefx_pin.metric_table.estimate_scored_in`), follow it.
    """
    return bool(provides["psi_hat"]) and controller.alpha_key is not None


def _score(run: PreparedRun, outcome: RunOutcome, provides: Mapping[str, bool]) -> dict[str, Any]:
    """The metrics of the run, from the accumulator that every control step fed."""
    robot, controller = run.robot, run.controller
    logged = outcome.logs["rnea_residual"][: outcome.rows]  # the RNEA check: logged rows
    residual = float(np.max(logged)) if outcome.rows else 0.0
    metrics = accumulated_metrics(
        np.asarray(outcome.acc, dtype=float),
        dt=run.settings.dt,
        torque_peak=outcome.torque_peak,
        torque_total_variation=outcome.torque_tv,
        rnea_residual=residual,
        wall_time_s=outcome.wall,
        effort_limit=effort_limits(run.plant.model),
    )
    merge_counters(metrics, outcome.diagnostics, controller_label(controller))
    if controller.alpha_key is None:
        metrics["tde_condition_max"] = None
    if provides["psi_hat"] and not estimate_scored(controller, provides):
        log.warning(
            "%s returns psi_hat but declares no alpha_key: the truth Ψ = q̈ − ᾱ⁻¹u needs the "
            "law's TDE gain, so its estimate is not scored (declare alpha_key to score it)",
            controller_label(controller),
        )
    if not estimate_scored(controller, provides):  # no Ψ̂, or no ᾱ to score it against
        for key in [k for k in estimate_metrics() if k in metrics]:
            metrics[key] = [None] * robot.nv
    over = [
        name
        for name, ratio in zip(robot.joint_names, metrics["torque_to_effort_ratio"], strict=True)
        if ratio is not None and ratio > 1.0
    ]
    if over:
        log.warning(
            "%s asked for more torque than the URDF effort limit on %s "
            "(see torque_to_effort_ratio; %s would clip it)",
            controller_label(controller),
            ", ".join(over),
            scenario_hint("saturation"),
        )
    return metrics


def _summarise(
    run: PreparedRun, outcome: RunOutcome, provides: Mapping[str, bool], metrics: dict[str, Any]
) -> dict[str, Any]:
    """The ``summary.json`` dict of the run."""
    robot, controller, model, s = run.robot, run.controller, run.plant.model, run.settings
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
        "controller": controller_label(controller),
        "scenario": run.scenario.name,
        "dt": s.dt,
        "duration": s.duration,
        "simulated_time": outcome.done * s.dt,
        "steps": outcome.done,
        "seed": s.seed,
        "parameters": {
            "controller": run.controller_params,
            "scenario": {
                **recorded_params(acting_params(run.scenario.name, run.scenario.params)),
                **run.plant.describe(),
            },
            "simulation": s.to_dict(),
            "robot": {
                "gravity": gravity_magnitude(model),
                "armature": model.armature.tolist(),
            },
            "initial": {
                "q": pin.difference(model, q_neutral, run.q0).tolist(),
                "dq": run.dq0.tolist(),
            },
            "reference": run.reference.to_config(),
        },
        "divergence": run.divergence,
        "controller_provides": dict(provides),
        "estimate_scored": estimate_scored(controller, provides),
        "engine": _engine_name(),
        "tde_stability": run.stability,
        "locked_joints": robot.locked,
        "effort_limit": effort_limits(model),
        "versions": package_versions(),
        "inputs": input_files(robot, controller),  # what --rerun checks (tdefx_pin.rerun)
        "metrics": metrics,
    }
    if outcome.failure is not None:
        summary["failure"] = {"time": outcome.done * s.dt, "cause": str(outcome.failure)}
    _note_model_edits(summary, run)
    return summary


def _note_model_edits(summary: dict[str, Any], run: PreparedRun) -> None:
    """Record (and warn of) the parts of ``robot.model`` changed in place since it was loaded.

    As the plant copied it when the run started (:attr:`PreparedRun.model_edited`): the arm
    the run integrated. A change made during the run did not reach the plant: it is said.
    """
    robot = run.robot
    if robot.model != run.plant.model:
        log.warning(
            "robot.model was changed during the run (by the controller or a callback holding "
            "the robot): the plant integrates its own copy of the model taken as the run "
            "started, so this run used the arm as it was then; the change applies to the next "
            "run of this robot",
        )
    edited = run.model_edited
    if not edited:
        return
    summary["model_edited_after_load"] = edited
    log.warning(
        "robot.model was changed after load_robot (%s): this run used the changed arm, but its "
        "spec records the one %s loads, so running the spec again (run_spec, tdefx-sim "
        "--rerun) runs the unchanged arm; write the change into the URDF or its sidecar to "
        "make it part of the record",
        ", ".join(edited), robot.source,
    )  # fmt: skip


def _scale_initial_error(
    model: pin.Model, reference: Reference, q0: NDArray[np.float64], scale: float
) -> NDArray[np.float64]:
    """Return q_d(0) ⊕ scale·(q0 ⊖ q_d(0)): the initial error ε(0) multiplied by ``scale``."""
    qd0 = pin.integrate(model, pin.neutral(model), reference.sample(0.0)[0])
    return pin.integrate(model, qd0, scale * pin.difference(model, qd0, q0))


def _divergence(
    stop: tuple[str, float, NDArray[np.float64]] | None,
    settings: SimulationSettings,
    robot: Robot,
) -> dict[str, Any] | None:
    """The divergence record of an engine stop: time, joint, cause."""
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
    alpha: NDArray[np.float64],
    poses: Sequence[NDArray[np.float64]] | None,
    scenario: Scenario | None = None,
) -> dict[str, Any] | None:
    """Check ᾱ against the TDE stability condition on the run's poses; warn if it fails.

    ``poses``: those the run's spec sampled (:func:`tdefx_pin.spec.build_run`, the ones a
    proposed ᾱ was fitted to); ``None`` for a controller without a TDE gain. With elastic
    joints the rigid arm's ρ(I − M⁻¹ᾱ) is recorded (``rigid_arm_only``) but not advised on:
    on the motor side :func:`tdefx_pin.integrity.motor_side_condition` is the run's
    (``motor_side``), on the link side TDE's premise fails whatever ᾱ.
    """
    if controller.alpha_key is None or poses is None:
        return None
    poses = list(poses)
    result = check_alpha(robot, alpha, poses)
    elastic = scenario is not None and scenario.joint_stiffness is not None
    if elastic:
        return _elastic_tde_stability(controller, alpha, result.to_dict(), scenario)
    if result.condition_max >= 1.0:
        proposal = propose_alpha(robot, poses)
        log.warning(
            "%s = %s violates the TDE stability condition rho(I - M^-1 alpha) < 1 "
            "(max %.3g over %d sampled poses); the model suggests %s (max %.3g)",
            controller.alpha_key,
            np.array2string(alpha, precision=4, separator=","),
            result.condition_max,
            result.poses,
            controller_hint(controller.alpha_key, ",".join(f"{a:.4g}" for a in proposal.alpha)),
            proposal.condition_max,
        )
    out = result.to_dict()
    out["alpha_source"] = controller.param_sources.get(controller.alpha_key, "given")
    return out


def _elastic_tde_stability(
    controller: Controller, alpha: NDArray[np.float64], out: dict[str, Any], scenario: Any
) -> dict[str, Any]:
    """An elastic arm's ``tde_stability``: the rigid arm's record, marked, and the motor side's.

    Warns when the motor-side condition 0 < ᾱ_i < 2 B_i fails, naming ᾱ = B (no rigid-arm ᾱ
    proposal: it is not this run's condition).
    """
    key = controller.alpha_key
    assert key is not None
    out["alpha_source"] = controller.param_sources.get(key, "given")
    out["rigid_arm_only"] = True
    motor = motor_side_condition(scenario, alpha)
    out["motor_side"] = motor
    if motor is not None and not motor["holds"]:
        log.warning(
            "%s = %s violates the motor-side TDE condition 0 < alpha_i < 2 B_i = %s (of the "
            "elastic joints %s) on joints %s (measure_side = motor: the instant inertia is B; "
            "the condition of docs/guide/arms.md); alpha = B meets it: %s", key,
            np.array2string(alpha, precision=4, separator=","),
            [float(f"{u:.4g}") for u in motor["upper"]], motor["joints"], motor["failing"],
            controller_hint(key, ",".join(f"{a:.4g}" for a in motor["alpha_from_b"])),
        )  # fmt: skip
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
