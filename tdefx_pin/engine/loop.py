"""The simulator's control loop with compiled kernels (used by :func:`tdefx_pin.simulate`).

Same steps, same numbers (to rounding) as the numpy loop in :mod:`tdefx_pin.simulator`::

    sensor → controller → RK4 (4 × pin.aba) → score → pin.integrate → log row (RNEA) → checks

but each step makes only 4 kernel calls besides the Pinocchio calls, which are what remains
of the cost (see ``scripts/bench.py``). To get there the work is regrouped, not changed:

- :func:`control_step` (one call) ends the previous step (its velocity update needs the
  last stage's ABA, its configuration comes from ``pin.integrate``; then the divergence
  checks), measures, runs the TDEFxFSMC law on the measurement alone, checks the torque,
  does the torque bookkeeping and sets up RK4 stage 1.
- ``_rk4.stage`` (three calls) turns each stage's ABA acceleration into the next stage's
  state and torque; the third also forms the configuration increment for ``pin.integrate``.
- ``_score.score`` (in the same call as stage 1, ``_score.stage1_and_score``, once stage 1
  has given the step's q̈) adds the step to the metrics accumulator, with M(q)⁻¹ from
  ``pin.computeMinverse`` for ρ(I − M⁻¹ᾱ) (its eigenvalues only where a bound says the step
  could raise the run's maximum); the Ψ truth by RNEA, the independent check, runs only on
  logged rows.
- The reference is sampled in chunks (vectorised).

The controller still sees only measurement and reference: :func:`_tdefxfsmc.law` gets ε, ε̇,
q̈, u(t−z) and q̈_d, nothing of the plant.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..laws.tdefxfsmc import law
from ..stop import stop_requested
from . import workspace as ws
from .jit import kernel
from .rk4 import commit, stage2, stage3, torque_minus_uncertainty
from .score import accumulator, stage1_and_score
from .truth import LOG_COLUMNS, SCALAR_COLUMNS, log_row

if TYPE_CHECKING:
    from collections.abc import Callable

    from ..controllers import Controller
    from ..measurement import Sensor
    from ..plant import Plant
    from ..references import Reference
    from ..settings import SimulationSettings

__all__ = ["FastLoop", "FastOutcome", "unsupported"]

#: Logged arrays that equal another one on runs of this loop (see FastLoop._log_views).
_ALIASES = {"u_cmd": "u", "u_reported": "u", "q_meas": "q", "dq_meas": "dq"}

#: control_step() result when the commanded torque is non-finite or above the bound.
TORQUE_DIVERGED = 1
CHUNK = 1024  # reference samples computed at once


@kernel
def measure(w: NDArray[np.float64], k: int) -> None:
    """The Sensor: ε = q ⊖ q_d (= q − q_d here), ε̇ = q̇ − q̇_d, q̈ over the last period, q̈_d."""
    n = int(w[ws.N])
    q, v, a1, dq_prev = ws.at(w, ws.Q), ws.at(w, ws.V), ws.at(w, ws.A1), ws.at(w, ws.DQPREV)
    err, derr, ddq, ddq_ref = (
        ws.at(w, ws.ERR),
        ws.at(w, ws.DERR),
        ws.at(w, ws.MDDQ),
        ws.at(w, ws.DDQ_REF),
    )
    q_d, dq_d = ws.ref_at(w, k, ws.REF_Q), ws.ref_at(w, k, ws.REF_DQ)
    ddq_d = ws.ref_at(w, k, ws.REF_DDQ)
    fd = w[ws.FD] != 0.0
    for i in range(n):
        if k == 0:
            w[ddq + i] = 0.0
        elif fd:
            w[ddq + i] = (w[v + i] - w[dq_prev + i]) / w[ws.H]
        else:
            w[ddq + i] = w[a1 + i]  # true q̈(t − h) under u(t − h)
        w[dq_prev + i] = w[v + i]
        w[err + i] = w[q + i] - w[q_d + i]  # pin.difference(model, q_d, q) on a vector space
        w[derr + i] = w[v + i] - w[dq_d + i]
        w[ddq_ref + i] = w[ddq_d + i]


@kernel
def control_step(
    w: NDArray[np.float64],
    controller: NDArray[np.float64],
    k: int,
    a4: NDArray[np.float64],
    q_next: NDArray[np.float64],
) -> int:
    """Finish step k − 1, then measure, control and set up RK4 stage 1 of step k.

    Returns 0, or why the run stops: ``_rk4`` VELOCITY_DIVERGED / CONFIGURATION_DIVERGED for
    step k − 1, TORQUE_DIVERGED for the torque of step k.
    """
    if k > 0:
        flag = commit(w, a4, q_next)
        if flag != 0:
            return flag
    measure(w, k)
    n = int(w[ws.N])
    meas, out = ws.at(w, ws.ERR), ws.at(w, ws.U)
    law(controller, w[meas : meas + ws.MEAS_ROWS * n], w[out : out + ws.OUT_ROWS * n])
    u, u_prev, peak, tv = out, ws.at(w, ws.UPREV), ws.at(w, ws.PEAK), ws.at(w, ws.TV)
    for i in range(n):
        if not abs(w[u + i]) <= w[ws.MAX_TORQUE]:
            return TORQUE_DIVERGED
    for i in range(n):
        if k > 0:
            w[tv + i] += abs(w[u + i] - w[u_prev + i])
        w[peak + i] = max(w[peak + i], abs(w[u + i]))
        w[u_prev + i] = w[u + i]
    torque_minus_uncertainty(w, ws.Q, ws.V)
    return 0


def unsupported(
    plant: Plant, sensor: Sensor, controller: Controller, settings: SimulationSettings
) -> str | None:
    """Why this run cannot use the fast loop, or None if it can."""
    from ..measurement import Sensor
    from ..plant import Plant

    model, scenario = plant.model, plant.scenario
    from ..scenarios import Scenario

    if type(plant) is not Plant or type(sensor) is not Sensor:
        return "plant or sensor subclassed"
    if type(scenario) is not Scenario:  # the kernels hard-code the paper's f~ + d~
        return "scenario subclassed"
    if plant.substeps != 1:
        return "substeps > 1"
    if set(scenario.components or ()) - {"uncertain"}:  # payload, fault, noise, saturation
        return f"scenario {scenario.name!r}"
    if scenario.accel_filter_hz or sensor.noise is not None:
        return "filtered or noisy measurements"
    if any(j.nq != 1 or j.nv != 1 for j in model.joints[1:]):
        return "a joint whose configuration space is not a line (e.g. continuous: nq = 2)"
    compiled = getattr(controller, "compiled_law", None)
    if compiled is None or compiled() is None:
        return f"controller {controller.name!r} has no compiled law"
    return None


@dataclass
class FastOutcome:
    """What the fast loop hands back to the simulator.

    Attributes:
        logs: Logged arrays by name (views of one buffer), all rows allocated.
        rows: Rows written.
        done: Control steps completed.
        stop: None, or ``(what, t, x)`` with what in "torque", "velocity", "configuration",
            the time to report and the offending vector, for the simulator's divergence record.
        interrupted: Ctrl-C stopped the run.
        torque_peak: max |u| per joint over every step.
        torque_total_variation: Σ |u_k − u_{k−1}| per joint.
        acc: The metrics accumulator (:mod:`tdefx_pin.metrics` layout), fed every step.
    """

    logs: dict[str, NDArray[np.float64]]
    rows: int
    done: int
    stop: tuple[str, float, NDArray[np.float64]] | None
    interrupted: bool
    torque_peak: NDArray[np.float64]
    torque_total_variation: NDArray[np.float64]
    acc: NDArray[np.float64]


class FastLoop:
    """One run of the fast loop; construct, then :meth:`run` once.

    Args:
        plant: The plant, already reset to the initial state (its model and Data are used).
        controller: A controller whose ``compiled_law()`` returns its packed state.
        reference: The reference trajectory (joint coordinates).
        settings: Simulation settings (dt, steps, log_every, bounds, acceleration, the
            metrics' transient and settling tolerance).
        alpha: ᾱ of the Ψ truth.
    """

    def __init__(
        self,
        plant: Plant,
        controller: Controller,
        reference: Reference,
        settings: SimulationSettings,
        alpha: NDArray[np.float64],
    ) -> None:
        model, n = plant.model, plant.model.nv
        self.plant, self.controller, self.reference = plant, controller, reference
        self.h, self.steps, self.every = settings.dt, settings.steps, settings.log_every
        self.n = n
        # only TDEFxFSMC has the compiled law (unsupported() sends every other law to numpy)
        self.state = controller.compiled_law()  # type: ignore[attr-defined]
        w = np.zeros(ws.size(n, CHUNK))
        w[ws.N], w[ws.H] = n, settings.dt
        w[ws.MAX_TORQUE], w[ws.MAX_VELOCITY] = settings.max_torque, settings.max_velocity
        w[ws.FD] = 1.0 if settings.acceleration == "fd" else 0.0
        w[ws.EVERY] = settings.log_every
        scen = plant.scenario
        w[ws.ACTIVE] = 1.0 if scen.active else 0.0
        for r, value in ((ws.VISC, scen.viscous), (ws.AMP, scen.position_amp),
                         (ws.FREQ, scen.position_freq), (ws.DIST, scen.disturbance_amp),
                         (ws.ALPHA, alpha), (ws.Q, plant.q), (ws.V, plant.v)):  # fmt: skip
            w[ws.rows_slice(n, r)] = value
        self.w = w
        self.acc = accumulator(n, settings.transient, settings.settling_tolerance)
        self._views = {r: w[ws.rows_slice(n, r)] for r in (ws.Q, ws.V, ws.TAU, ws.QS, ws.VS, ws.DQ,
                                                         ws.A1, ws.U, ws.PEAK, ws.TV)}  # fmt: skip
        self._chunk = w[ws.ref_base(n) :].reshape(CHUNK, 3, n)
        self._q_neutral = pin.neutral(model)
        rows = -(-self.steps // self.every)
        self._log = np.full((rows, 3 + 11 * n), np.nan)
        self.logs = self._log_views(self._log, n)
        self._warm_up()

    @staticmethod
    def _log_views(log: NDArray[np.float64], n: int) -> dict[str, NDArray[np.float64]]:
        out, col = {}, 0
        for key in LOG_COLUMNS:
            if key in SCALAR_COLUMNS:
                out[key], col = log[:, col], col + 1
            else:
                out[key], col = log[:, col : col + n], col + n
        # Runs on this loop have ideal drives and exact sensors: the commanded, reported and
        # applied torques are one array, and so are the measured and true q, q̇ (same views).
        for key, same in _ALIASES.items():
            out[key] = out[same]
        return out

    def _fill_reference(self, k0: int) -> None:
        m = min(CHUNK, self.steps - k0)
        t = np.arange(k0, k0 + m, dtype=np.float64) * self.h
        x, dx, ddx = sample_block(self.reference, t)
        self._chunk[:m, ws.REF_Q] = self._q_neutral + x  # pin.integrate(neutral, x), vector space
        self._chunk[:m, ws.REF_DQ] = dx
        self._chunk[:m, ws.REF_DDQ] = ddx
        self.w[ws.CHUNK_START] = k0

    def _warm_up(self) -> None:
        """Compile the kernels (first run on a machine) or load them from numba's cache.

        Done here, before the simulator starts its clock, on copies of the run's arrays and on
        real Pinocchio outputs, so that the entry points kept for :meth:`run` are those of the
        exact argument types the loop will pass.
        """
        w, state = self.w.copy(), self.state.copy()
        model, data = self.plant.model, self.plant.data  # each call recomputes data from scratch
        n = self.n
        q, v = w[ws.rows_slice(n, ws.Q)], w[ws.rows_slice(n, ws.V)]
        zeros = np.zeros(n)
        a = pin.aba(model, data, q, v, zeros)
        q_next = pin.integrate(model, q, zeros)
        log = np.zeros((1, self._log.shape[1]))
        minv = pin.computeMinverse(model, data, q)
        self._entry = {
            "control_step": _entry_point(control_step, w, state, 0, a, q_next),
            "stage1_and_score": _entry_point(stage1_and_score, w, a, self.acc.copy(), 0, minv),
            "stage2": _entry_point(stage2, w, a),
            "stage3": _entry_point(stage3, w, a),
            "commit": _entry_point(commit, w, a, q_next),
            "log_row": _entry_point(log_row, w, log, 0, 0, pin.rnea(model, data, q, v, a)),
        }

    def run(self, progress: Callable[[int, int], None] | None = None) -> FastOutcome:
        """Run all steps (or until divergence / Ctrl-C); ``progress(done, total)`` per chunk."""
        aba, integrate, rnea, minverse = pin.aba, pin.integrate, pin.rnea, pin.computeMinverse
        model, data = self.plant.model, self.plant.data
        w, state, every, steps, log = self.w, self.state, self.every, self.steps, self._log
        q, v, tau, qs, vs, dq, a1 = (self._views[r] for r in (ws.Q, ws.V, ws.TAU, ws.QS, ws.VS,
                                                             ws.DQ, ws.A1))  # fmt: skip
        e = self._entry
        control_step_, stage1_, stage2_, stage3_, log_row_ = (
            e["control_step"], e["stage1_and_score"], e["stage2"], e["stage3"], e["log_row"]
        )  # fmt: skip
        acc = self.acc
        a4 = q_next = np.zeros(self.n)
        stop, flag, k, row, interrupted = None, 0, 0, 0, False
        try:
            for start in range(0, steps, CHUNK):
                self._fill_reference(start)
                for k in range(start, min(start + CHUNK, steps)):
                    flag = control_step_(w, state, k, a4, q_next)
                    if flag:
                        break
                    a = aba(model, data, q, v, tau)
                    stage1_(w, a, acc, k, minverse(model, data, q))
                    a = aba(model, data, qs, vs, tau)
                    stage2_(w, a)
                    a = aba(model, data, qs, vs, tau)
                    stage3_(w, a)
                    q_next = integrate(model, q, dq)
                    a4 = aba(model, data, qs, vs, tau)
                    if k % every == 0:
                        tau_rnea = rnea(model, data, q, v, a1)
                        log_row_(w, log, row, k, tau_rnea)
                        row += 1
                if flag:
                    break
                if stop_requested():  # a stop whose KeyboardInterrupt was swallowed
                    raise KeyboardInterrupt
                if progress is not None:
                    progress(k + 1, steps)
            else:
                k = steps
                flag = e["commit"](w, a4, q_next)
        except KeyboardInterrupt:
            interrupted = True
        if flag:
            stop = self._stop(flag, k)
        self.plant.reset(q, v)
        # TDEFxFSMC only, as compiled_law() above
        self.controller.absorb_compiled_state(state)  # type: ignore[attr-defined]
        return FastOutcome(
            logs=self.logs,
            rows=row,
            done=k,  # control_step(k) finished and checked step k - 1
            stop=stop,
            interrupted=interrupted,
            torque_peak=self._views[ws.PEAK].copy(),
            torque_total_variation=self._views[ws.TV].copy(),
            acc=self.acc[: self.acc.shape[0] - 2 - self.n * self.n],  # without score's memory
        )

    def _stop(self, flag: int, k: int) -> tuple[str, float, NDArray[np.float64]]:
        """The stop record for a flag raised by control_step(k) or the final commit."""
        if flag == TORQUE_DIVERGED:
            return "torque", k * self.h, self._views[ws.U].copy()
        t = (k - 1) * self.h + self.h  # the numpy loop reports t + h of the step that diverged
        what = "velocity" if flag == 2 else "configuration"
        return what, t, self._views[ws.V].copy()


def _entry_point(kernel: Any, *args: Any) -> Any:
    """Call ``kernel(*args)`` once; return its compiled entry point for these argument types.

    Calling the entry point skips the dispatcher's per-call type lookup (~0.1 µs of the
    ~0.25 µs a call costs). It is only valid for arguments of exactly the types of ``args``,
    which is why :meth:`FastLoop._warm_up` passes the loop's own kinds of arrays. Falls back to
    the dispatcher if numba does not expose the entry point.
    """
    kernel(*args)
    try:
        import numba

        return kernel.overloads[tuple(numba.typeof(a) for a in args)].entry_point
    except (ImportError, AttributeError, KeyError):  # plain Python, or numba internals changed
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
