"""One run on the engine: the workspace built from a prepared run, the step loop, the outcome.

:class:`Engine` lays out the workspace (:mod:`.workspace`) from what the simulator prepared
(plant, scenario, settings, controller), then :meth:`Engine.run` advances it step by step,
with the Pinocchio calls between the kernels of :mod:`.loop`, :mod:`.rk4`, :mod:`.score`
and :mod:`.truth`: each step's control kernel, then its control period by the one RK4
sequence of :func:`.scheme.rk4_period`. Every run takes this loop: every law (a kernel, or
a plugin's Python ``compute()``), every scenario, continuous joints, substeps. Compiled or
plain (see :mod:`.jit`), the loop and the kernels are the same code.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..compile_notice import first_notice
from ..controllers.registry import controller_label
from ..exceptions import ConfigError
from ..frames import joint_units
from ..laws import ACCELERATION, EngineLaw
from ..measurement import Measurement, ReferenceSample
from ..metrics import A_STEPS
from ..scenarios import backlash_limits, refuse_python_terms
from ..stop import stop_requested, stops_swallowed_in_compiles
from ..wording import lock_hint
from . import workspace as ws
from .actuation import diagnostics as actuator_diagnostics
from .actuation import pack_actuators, stage_values
from .boundary import (
    PLUGIN_ERRORS,
    ControllerError,
    checked_call,
    checked_diagnostics,
    checked_output,
    merge_counters,
    non_finite_output,
)
from .friction import diagnostics as friction_diagnostics
from .friction import impulse_work, pack_friction
from .jit import compiled, memoised_typing
from .loop import TORQUE_DIVERGED, RunPath, path_entries
from .rk4 import CONFIGURATION_DIVERGED
from .scheme import Dynamics, Stages, pin_dynamics, rk4_period
from .score import accumulator
from .sensing import joint_masks, pack_sensor
from .truth import ELASTIC_COLUMNS, LOG_COLUMNS, log_width

if TYPE_CHECKING:
    from ..controllers import Controller

__all__ = ["CHUNK", "Engine", "RunOutcome"]

log = logging.getLogger(__name__)

CHUNK = 1024  # reference samples and noise draws made at once
FAILED = 9  # a Python law raised or broke its contract
_TIME_TOL = 1e-9  # an event at T acts from the first t_k >= T - _TIME_TOL


@dataclass
class RunOutcome:
    """What a run of the engine hands to scoring.

    Attributes:
        logs: Logged arrays by name (views of one buffer), ``rows`` of them written.
        rows: Rows written.
        done: Control steps done: each was scored into ``acc`` (after a Ctrl-C, the last one
            may not have been integrated: see :meth:`Engine._cut_step`).
        status: "ok", "interrupted" (Ctrl-C / SIGTERM) or "failed" (the controller).
        stop: None, or ``(what, t, x)`` with what in "torque", "velocity", "motor velocity"
            (an elastic joint's motor, x = θ̇), "configuration".
        failure: The controller's error, for a failed run.
        acc: The metrics accumulator (:mod:`tdefx_pin.metrics` layout), fed every step.
        torque_peak: max |u_applied| per joint over every step [N·m].
        torque_tv: Σ |u_k − u_{k−1}| of the applied torque per joint [N·m].
        wall: Wall time of the loop [s].
        provides: Whether the law gave Ψ̂ and S.
        condition: Whether the law has a TDE condition ρ(I − ᾱ^½M⁻¹ᾱ^½) (its ``alpha_key``);
            without one the logged ``tde_condition`` is NaN (never computed) and the
            simulator leaves the column out, as the summary's ``tde_condition_max`` is null.
        diagnostics: The drives' and the law's counters.
        tampered: Why the run cannot be trusted though its plant checked out (its scenario
            rows changed during the run), or None.
    """

    logs: dict[str, NDArray[np.float64]]
    rows: int
    done: int
    status: str
    stop: tuple[str, float, NDArray[np.float64]] | None
    failure: ControllerError | None
    acc: NDArray[np.float64]
    torque_peak: NDArray[np.float64]
    torque_tv: NDArray[np.float64]
    wall: float
    provides: dict[str, bool]
    diagnostics: dict[str, Any] = field(default_factory=dict)
    condition: bool = True
    tampered: str | None = None


def joint_geometry(model: pin.Model) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rows JKIND and JQ of the workspace: each velocity's joint kind and configuration index.

    Raises:
        ConfigError: For a joint that is neither a line nor a circle (e.g. spherical, free).
    """
    n = model.nv
    kind, jq = np.zeros(n), np.zeros(n)
    for joint in model.joints[1:]:
        if joint.nv == 0 and joint.shortname() == "JointModelMimic":  # follows its leader
            continue
        if joint.nv == 1 and joint.nq in (1, 2):
            kind[joint.idx_v] = ws.LINE if joint.nq == 1 else ws.CIRCLE
            jq[joint.idx_v] = joint.idx_q
            continue
        raise ConfigError(
            f"joint of type {joint.shortname()} (nq = {joint.nq}, nv = {joint.nv}) is not "
            "supported: the engine simulates revolute, continuous and prismatic joints; lock it "
            f"with {lock_hint(['NAME'])}"
        )
    return kind, jq


def elastic_block(scenario: Any, model: pin.Model, q: NDArray[np.float64],
                  v: NDArray[np.float64]) -> NDArray[np.float64]:  # fmt: skip
    """The elastic-joint block (:func:`.drive.elastic.pack`) relaxed at (q, v), or empty (off)."""
    from .drive import elastic

    if getattr(scenario, "joint_stiffness", None) is None:
        return np.zeros(0)
    kind, jq = joint_geometry(model)
    x = _coordinates(np.asarray(q, dtype=float), kind, jq)
    limit = backlash_limits(joint_units(model), model.nv)
    return elastic.pack(scenario.joint_stiffness, scenario.motor_inertia, scenario.backlash,
                        scenario.measure_side == "motor", (kind != ws.LINE).astype(float), x,
                        np.asarray(v, dtype=float), limit)  # fmt: skip


def link_coordinates(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """The link's joint coordinates θ of the workspace's configuration Q (nv)."""
    n, nq = int(w[ws.N]), int(w[ws.NQ])
    q = w[ws.qrow_slice(n, nq, ws.Q)]
    return _coordinates(q, w[ws.rows_slice(n, ws.JKIND)], w[ws.rows_slice(n, ws.JQ)])


def _coordinates(q: NDArray[np.float64], kind: NDArray[np.float64],
                 jq: NDArray[np.float64]) -> NDArray[np.float64]:  # fmt: skip
    """Joint coordinates θ (nv) of configuration ``q``: q on a line, atan2 on a circle."""
    return np.array([q[int(j)] if c == ws.LINE else math.atan2(q[int(j) + 1], q[int(j)])
                     for c, j in zip(kind, jq, strict=True)])  # fmt: skip


def engine_law_of(controller: Controller) -> EngineLaw | None:
    """The controller's kernel (``engine_law()``), or None: its Python ``compute()`` runs."""
    get = getattr(controller, "engine_law", None)
    return None if get is None else get()


def builtin_law_id(law: EngineLaw | None) -> int:
    """The number of a built-in law's kernel in :data:`.loop.BUILTIN_LAWS`, else −1."""
    import importlib

    from .loop import BUILTIN_LAWS

    if law is None:
        return -1
    for i, name in enumerate(BUILTIN_LAWS):
        if importlib.import_module(name).law is law.kernel:
            return i
    return -1


class Engine:
    """One run on the engine; construct (builds and warms up the kernels), then :meth:`run`.

    Args:
        plant: The plant, reset to the initial state (its model, Data and payload are used).
        controller: The controller, reset for this run.
        reference: The reference trajectory (joint coordinates).
        settings: Simulation settings.
        scenario: The resolved scenario (f̃ + d̃, noise, fault, sensor options).
        torque_limit: The saturation limit per joint, resolved against the URDF, or None.
        alpha: ᾱ of the Ψ truth and the TDE condition.
    """

    def __init__(self, plant: Any, controller: Controller, reference: Any, settings: Any,
                 scenario: Any, torque_limit: NDArray[np.float64] | None,
                 alpha: NDArray[np.float64]) -> None:  # fmt: skip
        from ..references import check_sampling

        refuse_python_terms(scenario)
        check_sampling(reference, settings.dt)
        model = plant.model
        self.plant, self.controller, self.reference, self.settings = (
            plant, controller, reference, settings)  # fmt: skip
        self.n, self.nq = model.nv, model.nq
        self.h, self.steps, self.every = settings.dt, settings.steps, settings.log_every
        self.failure: ControllerError | None = None  # a plugin's error: the run fails at once
        try:
            self.law = checked_call(controller, "engine_law()", lambda: engine_law_of(controller))
        except ControllerError as exc:
            self.failure, self.law = exc, None
        self.law_id = builtin_law_id(self.law)
        if self.law is not None and self.law_id < 0:  # a plugin's kernel: check what it gave
            owner = controller_label(controller)
            self.law.check(owner, model.nv, controller.needs_model)
        self.cond_on = controller.alpha_key is not None
        self.w = self._workspace(plant, scenario, settings, torque_limit, alpha)
        self._warn_late_fault(scenario.fault)
        self._truth_slice = ws.rows_slice(self.n, ws.VISC, ws.ALPHA - ws.VISC + 1)
        self._scenario_rows = self._truth_rows()  # compared after each Python law call, at the end
        self._changed_at: float | None = None  # the first step [s] whose law call changed them
        self.minv_on = self.cond_on or self.w[ws.FRICTION] != 0  # friction needs M⁻¹ too
        self.acc = accumulator(self.n, settings.transient, settings.settling_tolerance)
        width = log_width(self.n, self.nq, self.w[ws.ELASTIC] != 0)
        self.log_array = np.full((-(-self.steps // self.every), width), np.nan)
        self.logs = self.log_views()
        self._rng = np.random.default_rng(settings.seed)
        self._noise = scenario.noise
        self._q_neutral = pin.neutral(model)
        self.provides = {
            "psi_hat": bool(self.law and self.law.provides_psi_hat),
            "s": bool(self.law and self.law.provides_s),
        }
        self.w[ws.PSI_ON] = 1.0 if self.provides["psi_hat"] else 0.0
        self.bind_workspace(self.w)
        # what the kernels are handed: the arrays, or in plain mode memoryviews of them
        self._kw, self._kacc = kernel_array(self.w), kernel_array(self.acc)
        self._buf = kernel_array(self.law.buf) if self.law is not None else None
        self._entries: dict[str, Any] | None = None  # warm_up(): the run's entry points
        self._energy0 = self._energy(model, plant.data)  # E(0): the energy balance's start
        self._payload_energy = 0.0  # E jump where the payload attaches (energy balance)

    def _truth_rows(self) -> bytes:
        """The rows of ``w`` the plant and the Ψ truth read, as bytes (constant through a run).

        VISC, AMP, FREQ, DIST hold f̃ and d̃ of the scenario, ALPHA the ᾱ of the Ψ truth:
        nothing in the engine writes them after t = 0, so a change came from outside.
        """
        return self.w[self._truth_slice].tobytes()

    def _check_truth_rows(self, k: int) -> None:
        """After a Python law's call at step ``k``: note the first step it changed the rows.

        Python code (a plugin's ``compute()`` or its kernel) acts only in these calls during a
        run, so a change it makes is seen at once, also if a later call restores the rows
        before the end (the plant ran the steps between with other rows). 5·n doubles, on the
        Python law path only: the built-in kernel laws cannot reach the rows.
        """
        if self._changed_at is None and self._truth_rows() != self._scenario_rows:
            self._changed_at = k * self.h

    def _tampered(self) -> str | None:
        """Why the run is untrusted if its plant's rows changed in it, else None.

        They changed if a Python law's call changed them (:meth:`_check_truth_rows`) or if at
        the end they differ from the start's.
        """
        if self._changed_at is None and self._truth_rows() == self._scenario_rows:
            return None
        from ..integrity import SCENARIO_ROWS_CHANGED

        log.warning("the run is untrusted: %s", SCENARIO_ROWS_CHANGED)
        if self._changed_at is not None:
            log.warning("the plant's scenario rows were first changed by the controller's call "
                        "at t = %g s", self._changed_at)  # fmt: skip
        return SCENARIO_ROWS_CHANGED

    def bind_workspace(self, w: NDArray[np.float64]) -> None:
        """Make ``w`` the engine's workspace, its row views included (a batch run's row)."""
        n, nq = self.n, self.nq
        self.w = w
        self._views = {r: w[ws.rows_slice(n, r)] for r in range(ws.ROWS)}
        self._qviews = {r: w[ws.qrow_slice(n, nq, r)] for r in range(ws.QROWS)}
        self._meas_block = w[ws.rows_slice(n, ws.ERR, ws.MEAS_ROWS)]
        self._out_block = w[ws.rows_slice(n, ws.U, ws.OUT_ROWS)]

    def _energy(self, model: Any, data: Any) -> tuple[float, float]:
        """(E, kinetic energy) [J] of the workspace's state under ``model``."""
        from ..integrity import energy
        from ..mimic import potential_energy

        q, v = self._qviews[ws.Q], self._views[ws.V]
        e = energy(model, data, q, v)
        kinetic = e - potential_energy(model, data, q)
        e0 = int(self.w[ws.ELASTIC])
        if e0 == 0:
            return e, kinetic
        from .drive.elastic import stored_energy

        motor, spring = stored_energy(self.w[e0:], link_coordinates(self.w))
        return e + motor + spring, kinetic + motor

    def _workspace(self, plant: Any, scenario: Any, settings: Any,
                   torque_limit: NDArray[np.float64] | None,
                   alpha: NDArray[np.float64]) -> NDArray[np.float64]:  # fmt: skip
        """The workspace of this run at t = 0."""
        n, nq = self.n, self.nq
        kind, jq = joint_geometry(plant.model)
        sb = pack_sensor(
            n, settings.dt, acceleration=settings.acceleration,
            accel_filter_hz=scenario.accel_filter_hz, sensor_delay=scenario.sensor_delay,
            tde_delay=scenario.tde_delay, encoder_counts=scenario.encoder_counts, wrap=kind,
            angular=joint_masks(plant.model)[1],  # the encoder quantises angles, not prismatic
            tde_aligned=scenario.tde_aligned,
        )  # fmt: skip
        fault = scenario.fault
        ab = pack_actuators(n, torque_limit, -1 if fault is None else fault.joint,
                            0.0 if fault is None else fault.loss,
                            0.0 if fault is None else fault.time,
                            stage_values(scenario), settings.dt)  # fmt: skip
        fb = pack_friction(n, **plant.friction_terms()) if plant.has_friction else np.zeros(0)
        eb = plant.elastic_state()
        base = ws.size(n, nq, CHUNK)
        w = np.zeros(base + len(sb) + len(ab) + len(fb) + len(eb))
        w[base : base + len(sb)], w[base + len(sb) : base + len(sb) + len(ab)] = sb, ab
        w[ws.SENSOR], w[ws.ACTUATORS] = base, base + len(sb)
        at = base + len(sb) + len(ab)
        if len(fb):
            w[at : at + len(fb)] = fb
            w[ws.FRICTION] = at
        if len(eb):
            w[at + len(fb) :] = eb
            w[ws.ELASTIC] = at + len(fb)
        w[ws.N], w[ws.NQ], w[ws.H], w[ws.CHUNK] = n, nq, settings.dt, CHUNK
        w[ws.STEPS] = settings.steps
        w[ws.DT_RK] = settings.dt / plant.substeps
        w[ws.MAX_TORQUE], w[ws.MAX_VELOCITY] = settings.max_torque, settings.max_velocity
        w[ws.EVERY], w[ws.ACTIVE] = settings.log_every, 1.0 if scenario.active else 0.0
        w[ws.COND_ON] = 1.0 if self.cond_on else 0.0
        w[ws.COND] = 0.0 if self.cond_on else np.nan  # a law without TDE logs no ρ, not ρ = 0
        for r, value in ((ws.VISC, scenario.viscous), (ws.AMP, scenario.position_amp),
                         (ws.FREQ, scenario.position_freq), (ws.DIST, scenario.disturbance_amp),
                         (ws.ALPHA, alpha), (ws.ALPHA_B, alpha), (ws.V, plant.v),
                         (ws.JKIND, kind), (ws.JQ, jq)):  # fmt: skip
            w[ws.rows_slice(n, r)] = value
        w[ws.qrow_slice(n, nq, ws.Q)] = plant.q
        return w

    def log_views(self) -> dict[str, NDArray[np.float64]]:
        """The log's columns by name (:data:`LOG_COLUMNS`): views of :attr:`log_array`.

        A rigid run has no motor columns (nor their memory).
        """
        log, out, col = self.log_array, {}, 0
        rigid = self.w[ws.ELASTIC] == 0
        for key, width in LOG_COLUMNS:
            size = {"1": 1, "n": self.n, "q": self.nq}[width]
            if not (rigid and key in ELASTIC_COLUMNS):
                out[key] = log[:, col] if width == "1" else log[:, col : col + size]
            col += size
        return out

    def fill_chunk(self, k0: int) -> None:
        """Reference samples (joint coordinates) and noise draws of steps k0 .. k0 + CHUNK."""
        n, m = self.n, min(CHUNK, self.steps - k0)
        w, base = self.w, ws.ref_base(n, self.nq)
        x, dx, ddx = sample_block(self.reference, np.arange(k0, k0 + m, dtype=float) * self.h)
        chunk = w[base : base + 3 * CHUNK * n].reshape(CHUNK, 3, n)
        chunk[:m, ws.REF_THETA], chunk[:m, ws.REF_DQ], chunk[:m, ws.REF_DDQ] = x, dx, ddx
        if self._noise is not None:  # q then q̇ per step, as drawn one step at a time
            z = self._rng.standard_normal((m, 2, n))
            nb = ws.noise_base(n, self.nq, CHUNK)
            noise = w[nb : nb + 2 * CHUNK * n].reshape(CHUNK, 2, n)
            noise[:m, 0], noise[:m, 1] = self._noise.q * z[:, 0], self._noise.dq * z[:, 1]
        w[ws.CHUNK_START] = k0

    def warm_up(self) -> None:
        """Compile the entry kernels this run's path calls (or load them) and warm them up.

        :meth:`run` does it first if it was not done (the simulator does it before, inside its
        compile notice). The batch backend runs its own lock-step kernels on this engine's
        workspace and never calls it: it would compile a single run's loop for nothing.
        """
        if self._entries is None:
            # a Ctrl-C numba's compile swallowed is raised; builtin calls typed once
            with stops_swallowed_in_compiles(), memoised_typing():
                self._entries = self._warm_up()

    @property
    def _entry(self) -> dict[str, Any]:
        """The run's entry points (:meth:`warm_up` on the first use)."""
        self.warm_up()
        assert self._entries is not None
        return self._entries

    def _warm_up(self) -> dict[str, Any]:
        """Compile the kernels (first run on a machine) or load them from numba's cache.

        Done before the run's clock starts, on copies of the run's arrays and on real
        Pinocchio outputs, so that the entry points kept for :meth:`run` are those of the exact
        argument types the loop passes (plain Python: the functions themselves).
        """
        w, n = self.w.copy(), self.n
        buf = self.law.buf.copy() if self.law else np.zeros(1)
        law = self.law.kernel if self.law else None
        model, data = self.plant.model, self.plant.data
        q, v, zeros = w[ws.qrow_slice(n, self.nq, ws.Q)], w[ws.rows_slice(n, ws.V)], np.zeros(n)
        a = self.plant.aba(model, data, q, v, zeros)
        q_next = pin.integrate(model, q, zeros)
        minv = self.plant.minverse(model, data, q)
        log, tau = np.zeros((1, self.log_array.shape[1])), pin.rnea(model, data, q, v, a)
        split = self.law is None or self.law_id < 0
        accel = self.law is not None and self.law.kind == ACCELERATION
        substeps = self.plant.substeps > 1
        # only the entry points this run's path calls are compiled (or loaded) now, each for
        # the parts of the engine the run uses (loop.path_entries); the others stay
        # dispatchers, compiled on a first call that never comes
        p = path_entries(RunPath.of(w, self.law_id))

        def warm(name: str, *args: Any) -> Any:
            return entry_point(p[name], *args)

        entry = {
            "sense_step": warm("sense_step", w, 0, a, q_next) if split else p["sense_step"],
            "act_step": warm("act_step", w, 0) if split else p["act_step"],
            "act_torque": warm("act_torque", w, 0, tau) if accel else p["act_torque"],
            "stage1": warm("stage1", w, a, self.acc.copy(), 0, minv),
            "substage1": warm("substage1", w, a) if substeps else p["substage1"],
            "stage2": warm("stage2", w, a),
            "stage3": warm("stage3", w, a),
            "restart": warm("restart", w, a, q_next) if substeps else p["restart"],
            "log_row": warm("log_row", w, log, 0, 0, tau),
        }
        if self.law is not None and self.law_id >= 0:
            fused = self.law.kind != ACCELERATION
            step = p["control_step"] if fused else p["sense_and_law"]
            entry["law_step"] = entry_point(step, w, buf, 0, a, q_next, self.law_id)
        elif law is not None:  # a plugin's own kernel, called from Python
            n5, e0, u0 = 5 * n, ws.HEADER + ws.ERR * n, ws.HEADER + ws.U * n
            try:
                checked_call(self.controller, "its engine kernel",
                             lambda: law(buf, w[e0 : e0 + n5], w[u0 : u0 + 3 * n]))  # fmt: skip
            except ControllerError as exc:  # the run fails before its first step
                self.failure = exc
            self._check_truth_rows(0)  # Python code too: it sees (and may reach) the real rows
        return entry

    def _warn_late_fault(self, fault: Any) -> None:
        """Warn when the actuator fault starts after the last control step (it never acts)."""
        if fault is not None and self._after_last_step(fault.time) and first_notice("late_fault"):
            self._warn_never("fault_time", fault.time, "fault never acts")

    def _after_last_step(self, t: float) -> bool:
        """Whether an event at ``t`` [s] comes after the run's last control step (e.g. 1e308 s)."""
        return t - _TIME_TOL > (self.steps - 1) * self.h

    def _warn_never(self, name: str, t: float, never: str) -> None:
        """The warning of an event set at ``t`` [s] after the last control step: the ``never``."""
        log.warning(
            "%s = %g s is after the run's last control step (t = %g s): the %s; give a %s below "
            "the duration", name, t, (self.steps - 1) * self.h, never, name,
        )  # fmt: skip

    def _payload_switch(self) -> tuple[int, Any, Any]:
        """First step with the payload's model, and that model and Data (or never)."""
        payload = self.plant.payload
        if payload is None:
            return self.steps + 1, None, None
        t, model, data = payload
        if self._after_last_step(t):
            self._warn_never("payload_time", t, "payload is never attached")
            return self.steps + 1, None, None
        k = max(0, math.ceil((t - _TIME_TOL) / self.h) - 1)
        while k * self.h < t - _TIME_TOL:
            k += 1
        return k, model, data

    def _end(self, split: bool, a4: NDArray[np.float64], q_next: NDArray[np.float64]) -> int:
        """End the run's last step (its velocity and configuration, the divergence checks).

        The step kernel the loop called, at k = the run's steps, which only finishes step
        k − 1 there (:func:`~.workspace.run_ended`): no entry kernel of its own to compile.
        """
        e, k = self._entry, self.steps
        if split:
            return int(e["sense_step"](self._kw, k, a4, q_next))
        return int(e["law_step"](self._kw, self._buf, k, a4, q_next, self.law_id))

    def _split_step(self, k: int, a4: NDArray[np.float64], q_next: NDArray[np.float64]) -> int:
        """A step whose law runs from Python (``compute()`` or a plugin kernel): sense, law, act."""
        e = self._entry
        flag = e["sense_step"](self._kw, k, a4, q_next)
        if flag != 0:
            return int(flag)
        ran = self._python_law(k) if self.law is None else self._plugin_kernel()
        self._check_truth_rows(k)
        if not ran:
            return FAILED
        if self.law is not None and self.law.kind == ACCELERATION:  # as run()'s built-in path
            nominal, ndata = self._nominal
            u = pin.rnea(nominal, ndata, self._qviews[ws.QMEAS], self._views[ws.DQ_MEAS],
                         self._views[ws.U])  # fmt: skip
            return int(e["act_torque"](self._kw, k, u))
        return int(e["act_step"](self._kw, k))

    def _plugin_kernel(self) -> bool:
        """Run a plugin's own kernel on the measurement block; False (a failed run) if it raised."""
        assert self.law is not None
        try:
            self.law.kernel(self.law.buf, self._meas_block, self._out_block)
        except KeyboardInterrupt:
            raise
        except PLUGIN_ERRORS as exc:  # a plugin's error ends the run as failed, keeping its rows
            name = controller_label(self.controller)
            self.failure = ControllerError(
                f"controller {name!r} raised {type(exc).__name__} in its engine kernel: {exc}"
            )
            self.failure.__cause__ = exc
            return False
        for key, row in (("psi_hat", ws.PSIH), ("s", ws.S)):
            if self.provides[key]:  # a finite estimate, as compute()'s (boundary)
                bad = non_finite_output(self.controller, key, self._views[row])
                if bad is not None:
                    self.failure = bad
                    return False
        return True

    def _python_law(self, k: int) -> bool:
        """Run the controller's ``compute()`` on copies of the measurement; False if it failed."""
        v, model = self._views, self.plant.model
        base, n = int(ws.ref_at(self.w, k, ws.REF_THETA)), self.n
        ref_x, ref_dq, ref_ddq = (
            self.w[base + c * n : base + (c + 1) * n].copy() for c in range(3)
        )
        ref = ReferenceSample(pin.integrate(model, self._q_neutral, ref_x), ref_dq, ref_ddq)
        meas = Measurement(
            t=k * self.h, q=self._qviews[ws.QMEAS].copy(), dq=v[ws.DQ_MEAS].copy(),
            ddq=v[ws.MDDQ].copy(), error=v[ws.ERR].copy(), derror=v[ws.DERR].copy(),
            u_prev=v[ws.UPREV].copy(),
        )  # fmt: skip
        try:
            out, u = checked_output(self.controller, meas, ref, n)
        except ControllerError as exc:
            self.failure = exc
            return False
        v[ws.U][:] = u
        for key, row in (("psi_hat", ws.PSIH), ("s", ws.S)):
            value = getattr(out, key)
            if value is not None:
                self.provides[key] = True
            # a step without Ψ̂ or S: NaN in the log (never stale, never a 0 it did not give)
            v[row][:] = np.nan if value is None else np.asarray(value, dtype=float)
        # whether this step has an estimate: score.py leaves the steps without one out of the
        # TDE metrics (a law that gives Ψ̂ after a warm-up is scored where it gave one)
        self.w[ws.PSI_ON] = 0.0 if out.psi_hat is None else 1.0
        return True

    def run(self, progress: Callable[[int, int], None] | None = None) -> RunOutcome:
        """Run all steps (or until divergence, failure, Ctrl-C); ``progress(done, total)``.

        The hot loop: everything it touches is a local, and each kind of law has its own
        branch: a built-in torque law is one kernel call (sense, law, act), a built-in
        acceleration law adds the nominal model's RNEA between its law and act kernels, and a
        Python law (or a plugin's kernel) goes through :meth:`_split_step`.
        """
        rnea = pin.rnea
        model, data, w, steps = self.plant.model, self.plant.data, self._kw, self.steps
        qmeas, u, dqmeas = self._qviews[ws.QMEAS], self._views[ws.U], self._views[ws.DQ_MEAS]
        e = self._entry
        law_step, act_torque_, law, buf = e.get("law_step"), e["act_torque"], self.law_id, self._buf
        split, accel, (nominal, ndata) = self._law_path()
        switch, loaded, loaded_data = self._payload_switch()
        rows = [0]  # rows logged (the period's stage 1 logs)
        period = self._period(model, data, rows)
        a4 = q_next = np.zeros(self.n)
        flag, k, status = 0, 0, "ok"
        start_time = time.perf_counter()
        if self.failure is not None:  # engine_law() or the kernel's warm-up call raised
            self._final_model = (model, data)
            return self.outcome(FAILED, 0, 0, status, 0.0)
        try:
            for start in range(0, steps, CHUNK):
                self.fill_chunk(start)
                for k in range(start, min(start + CHUNK, steps)):
                    if k == switch:
                        model, data = loaded, loaded_data
                        period = self._period(model, data, rows)
                    if split:
                        flag = self._split_step(k, a4, q_next)
                    else:
                        flag = law_step(w, buf, k, a4, q_next, law)  # type: ignore[misc]
                        if accel and flag == 0:  # U holds the acceleration command
                            flag = act_torque_(w, k, rnea(nominal, ndata, qmeas, dqmeas, u))
                    if flag:
                        break
                    if k == switch:  # the payload attaches at the state of step k
                        self._attach_energy(model, data)
                    a4, q_next = period(k)
                if flag:
                    break
                if stop_requested():  # a stop whose KeyboardInterrupt was swallowed
                    raise KeyboardInterrupt
                if progress is not None:
                    progress(k + 1, steps)
            else:
                k = steps
                flag = self._end(split, a4, q_next)
            row = rows[0]
        except KeyboardInterrupt:
            status = "interrupted"
            k, row = self._cut_step(k, rows[0], model, data)
        self._final_model = (model, data)
        return self.outcome(flag, k, row, status, time.perf_counter() - start_time)

    def _period(self, model: Any, data: Any, rows: list[int]) -> Callable[[int], Any]:
        """This run's :func:`~.scheme.rk4_period` under ``model``, ``data``.

        The plant's ``pin.aba`` on the workspace's row views; stage 1 fused with scoring (M⁻¹
        from ``pin.computeMinverse``, which reuses stage 1's WORLD forward pass, when the TDE
        condition or the friction needs it) and, on logged steps, the row of the log (the Ψ
        truth by RNEA), counted in ``rows[0]``.
        """
        e, acc, log, every = self._entry, self._kacc, self.log_array, self.every
        stage1, log_row_, rnea = e["stage1"], e["log_row"], pin.rnea
        minverse = self.plant.minverse  # pin.computeMinverse, or its mimic-joint form
        q, a1 = self._qviews[ws.Q], self._views[ws.A1]
        no_minv, minv_on = np.zeros((self.n, self.n)), self.minv_on

        def first(w: Any, a: NDArray[np.float64], k: int) -> None:
            stage1(w, a, acc, k, minverse(model, data) if minv_on else no_minv)
            if k % every == 0:
                log_row_(w, log, k // every, k, rnea(model, data, q, v, a1))
                rows[0] = k // every + 1

        v = self._views[ws.V]
        stages = Stages(self._kw, first, e["stage2"], e["stage3"], e["restart"], e["substage1"],
                        self.plant.substeps - 1)  # fmt: skip
        return rk4_period(self._dynamics(model, data), stages)

    def _dynamics(self, model: Any, data: Any) -> Dynamics:
        """The plant's ``pin.aba`` (or mimic form) and ``pin.integrate`` on this run's row views."""
        q, qs = self._qviews[ws.Q], self._qviews[ws.QS]
        v, vs, tau, dq = (self._views[r] for r in (ws.V, ws.VS, ws.TAU, ws.DQ))
        return pin_dynamics(model, data, (q, v, tau), (qs, vs, tau), dq, self.plant.aba)

    def _attach_energy(self, loaded: Any, loaded_data: Any) -> None:
        """Book the energy the payload brings at its switch: E under the loaded − the bare model."""
        self._payload_energy += (self._energy(loaded, loaded_data)[0]
                                 - self._energy(self.plant.model, self.plant.data)[0])  # fmt: skip

    def _energy_balance(self, model: Any, data: Any, status: str) -> dict[str, Any]:
        """The summary's energy balance of the steps done (None: a Ctrl-C mid-step, no step)."""
        from ..integrity import energy_balance

        if status == "interrupted" or int(self.acc[A_STEPS]) == 0:
            return {"energy_balance_residual": None, "energy_balance_residual_relative": None}
        w, f0 = self.w, int(self.w[ws.FRICTION])
        e0, k0 = self._energy0
        with np.errstate(all="ignore"):
            e1, k1 = self._energy(model, data)
            v0 = e0 - k0
        done, gross = w[ws.energy_slice(self.n, self.nq, CHUNK)]
        work = float(done) + self._payload_energy + (impulse_work(w[f0:]) if f0 else 0.0)
        return energy_balance(e0, e1, work, float(gross), k0 + k1, (e1 - k1) - v0)

    def _check_plant(self, diagnostics: dict[str, Any], status: str, judge: bool = True) -> str:
        """Add the energy balance to ``diagnostics``; an ok run whose balance fails: untrusted.

        ``judge=False`` (a run stopped at the divergence bounds): the balance is recorded but
        not judged, since it was taken at an exploded state and the run is reported diverged.
        """
        from ..integrity import verdict

        model, data = getattr(self, "_final_model", (self.plant.model, self.plant.data))
        balance = self._energy_balance(model, data, status)
        diagnostics.update(balance)
        if not judge:
            return status
        warning = verdict(balance, self.plant.substeps, self.h)
        if warning is None:
            return status
        log.warning("%s", warning)
        return "untrusted" if status == "ok" else status

    def _cut_step(self, k: int, row: int, model: Any, data: Any) -> tuple[int, int]:
        """Steps done and rows logged after a Ctrl-C that landed in or after step ``k``.

        A step is scored at RK4's first stage, before its row is logged and its integration
        ends; a Ctrl-C after that point (a later stage, the row's RNEA, the chunk's progress
        report) leaves step ``k`` scored. It then counts as done, and its row is logged here
        if it is a logged step whose row was not written yet (the state, a1 and the law's
        outputs are still those of step ``k``: only the commit changes them). The plant keeps
        the state at the start of step ``k``. So the steps done, the metrics' steps and the
        rows always agree.
        """
        if int(self.acc[A_STEPS]) <= k:  # step k was not scored: k steps done
            return k, row
        if k % self.every == 0 and row <= k // self.every:
            n = self.n
            q, v = self._qviews[ws.Q], self._views[ws.V]
            a1 = self.w[ws.rows_slice(n, ws.A1)]
            self._entry["log_row"](self._kw, self.log_array, k // self.every, k,
                                   pin.rnea(model, data, q, v, a1))  # fmt: skip
            row = k // self.every + 1
        return k + 1, row

    def _law_path(self) -> tuple[bool, bool, tuple[Any, Any]]:
        """``(split, accel, (nominal model, its Data))`` of :meth:`run`'s step.

        split: the law runs from Python (:meth:`_split_step`); accel: a built-in acceleration
        law, whose command the nominal model's RNEA turns into torque (model-based laws).
        """
        is_accel = self.law is not None and self.law.kind == ACCELERATION
        if is_accel:
            nominal = self.controller.nominal_model  # bound by the simulator (needs_model)
            self._nominal = (nominal, nominal.createData())
        split = self.law is None or self.law_id < 0
        return split, is_accel and not split, self._nominal if is_accel else (None, None)

    def outcome(self, flag: int, k: int, rows: int, status: str, wall: float) -> RunOutcome:
        """The outcome of :meth:`run`; the plant and the controller take the final state back."""
        stop = None
        if flag == FAILED:
            status = "failed"
        elif flag:
            stop = self._stop(flag, k)
        f0 = int(self.w[ws.FRICTION])  # Plant.step continues from the run's friction block
        e0 = int(self.w[ws.ELASTIC])  # ... and its motors' state
        friction = self.w[f0 : e0 if e0 > f0 else len(self.w)].copy() if f0 else None
        self.plant.reset(self._qviews[ws.Q].copy(), self._views[ws.V].copy(), friction,
                         self.w[e0:].copy() if e0 else None)  # fmt: skip
        diagnostics = actuator_diagnostics(self.w[int(self.w[ws.ACTUATORS]) :])
        if self.w[ws.FRICTION] != 0:
            diagnostics.update(friction_diagnostics(self.w[int(self.w[ws.FRICTION]) :]))
        status = self._check_plant(diagnostics, status, judge=stop is None)
        tampered = self._tampered()
        if tampered is not None and status == "ok":
            status = "untrusted"
        try:
            merge_counters(diagnostics, self._law_diagnostics(), controller_label(self.controller))
        except ControllerError as exc:  # the run is done; its result cannot hold these
            if self.failure is None:
                self.failure, status = exc, "failed"
        n = self.n
        return RunOutcome(
            logs=self.logs, rows=rows, done=k, status=status, stop=stop, failure=self.failure,
            acc=self.acc[: self.acc.shape[0] - 2 - n * n],  # without score's memory
            torque_peak=self._views[ws.PEAK].copy(), torque_tv=self._views[ws.TV].copy(),
            wall=wall, provides=dict(self.provides), diagnostics=diagnostics,
            condition=self.cond_on, tampered=tampered,
        )  # fmt: skip

    def _law_diagnostics(self) -> dict[str, Any]:
        """The law's counters after the run: its kernel's, then its ``diagnostics()``.

        Raises:
            ControllerError: A plugin's ``absorb_engine_state()`` or diagnostics raised, or
                its diagnostics are not JSON data (:func:`.boundary.checked_diagnostics`).
        """
        out: dict[str, Any] = {}
        law = self.law
        if law is not None:
            absorb = getattr(self.controller, "absorb_engine_state", None)
            if absorb is not None:
                checked_call(self.controller, "absorb_engine_state()", lambda: absorb(law.buf))
            out.update(checked_diagnostics(self.controller, lambda: law.diagnostics(law.buf)))
        out.update(checked_diagnostics(self.controller, self.controller.diagnostics))
        return out

    def _stop(self, flag: int, k: int) -> tuple[str, float, NDArray[np.float64]]:
        """The stop record for a flag raised at step k (or by the final commit)."""
        if flag == TORQUE_DIVERGED:
            return "torque", k * self.h, self._views[ws.U].copy()
        if flag == CONFIGURATION_DIVERGED:
            return "configuration", k * self.h, self._views[ws.V].copy()
        v, e0 = self._views[ws.V].copy(), int(self.w[ws.ELASTIC])
        if e0 and np.all(np.abs(v) <= self.settings.max_velocity):  # a motor ran away
            from .drive.elastic import DTH, TH, motor_rows

            dth = motor_rows(self.w[e0:], DTH).copy()
            dth[~np.isfinite(motor_rows(self.w[e0:], TH))] = np.nan
            return "motor velocity", k * self.h, dth
        return "velocity", k * self.h, v


def kernel_array(x: NDArray[np.float64]) -> Any:
    """``x`` as the loop hands it to the kernels: itself, or a memoryview of it in plain mode.

    Plain Python kernels index their arrays element by element; a memoryview of the same
    memory returns and takes Python floats (about twice as fast as numpy's scalar indexing,
    and Python float arithmetic is faster than numpy's float64 scalars), with the same IEEE
    double values. Slices of it are views as well. The vectorised plain bodies
    (``plain=`` in :mod:`.jit`) take ``np.asarray`` of what they get.
    """
    return x if compiled() else memoryview(x)  # type: ignore[arg-type]


def entry_point(kernel: Any, *args: Any) -> Any:
    """Call ``kernel(*args)`` once; return its compiled entry point for these argument types.

    Calling the entry point skips the dispatcher's per-call type lookup (~0.1 µs of the
    ~0.25 µs a call costs). It is only valid for arguments of exactly the types of ``args``,
    which is why :meth:`Engine._warm_up` passes the loop's own kinds of arrays. Plain Python
    (no numba), or a numba that does not expose it: the kernel itself.
    """
    kernel(*args)
    if not compiled():
        return kernel
    try:
        import numba

        return kernel.overloads[tuple(numba.typeof(a) for a in args)].entry_point
    except (ImportError, AttributeError, KeyError):
        return kernel


def sample_block(
    reference: Any, t: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``(x, ẋ, ẍ)`` at the times ``t``, each ``(len(t), n)``: vectorised if the reference can."""
    from ..references import ExponentialReference, SinusoidReference

    # only the built-in references: a subclass may override sample() but not sample_block()
    if type(reference) in (ExponentialReference, SinusoidReference):
        return reference.sample_block(t)
    samples = [reference.sample(float(tk)) for tk in t]
    x, dx, ddx = (np.array([s[c] for s in samples], dtype=float) for c in range(3))
    return x, dx, ddx
