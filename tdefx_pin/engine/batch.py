"""Many runs of one robot in lock-step: the per-run kernels over stacked workspaces.

:class:`BatchLoop` takes runs already set up as :class:`~tdefx_pin.engine.loop.FastLoop`
objects (same robot, every joint a line: nq = nv = 1) and advances them together, one control
step of every run at a time::

    batch_control   (1 call)   per run: commit step k-1, checks, measure, law, torque checks
    abaInParallel   (1 call)   stage-1 accelerations of every run (ModelPool, Fortran arrays)
    abaInParallel   (1 call)   M(q)^-1 of every run: ABA at v = 0 under unit torques, g = 0
    batch_stage1    (1 call)   per run: RK4 stage 1 + the step's metrics
    abaInParallel / batch_stage2 / abaInParallel / batch_stage3 / abaInParallel
    rneaInParallel + batch_log (on logged steps only)

Each ``batch_*`` kernel loops over the runs still running and calls the very kernels the
single-run loop calls (:func:`~tdefx_pin.engine.loop.control_step`,
:func:`~tdefx_pin.engine.score.stage1_and_score`, :func:`~tdefx_pin.engine.rk4.stage2`, ...)
on that run's rows of the stacked arrays ``W[r]`` (workspace), ``S[r]`` (law state) and
``ACC[r]`` (metrics accumulator): same arithmetic, same order, so every run's numbers are
those of its single run (to the rounding of Pinocchio's batched calls, which are the same
algorithms: ``abaInParallel`` is ``pin.aba`` and the unit-torque ABA is ``computeMinverse``).

Pinocchio reads and writes C-ordered ``(runs, n)`` arrays as their Fortran-ordered ``(n,
runs)`` transposes, which is the layout its batched calls want; the kernels gather each run's
stage state into row ``j`` of them. The runs still running are ``idx[:m]``; a run that
diverges or ends drops out in :func:`batch_control`, which compacts ``idx`` (and the gathered
rows) in place, so Pinocchio only ever sees running runs and a diverged run keeps its rows.

The configuration update: on a line joint ``pin.integrate(q, dq)`` is the floating-point sum
``q + dq`` (see :mod:`.rk4`), which :func:`batch_stage3` forms; :func:`batchable` refuses
anything else.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..stop import stop_requested
from . import workspace as ws
from .jit import kernel
from .loop import CHUNK, FastOutcome, _entry_point, control_step, sample_block
from .rk4 import commit, stage2, stage3
from .score import stage1_and_score
from .truth import log_row

if TYPE_CHECKING:
    from .loop import FastLoop

__all__ = ["BatchLoop", "BatchResult", "batchable"]

log = logging.getLogger(__name__)


def batchable(model: pin.Model) -> str | None:
    """Why runs of ``model`` cannot share a batch, or None if they can."""
    if any(j.nq != 1 or j.nv != 1 for j in model.joints[1:]):
        return "a joint whose configuration space is not a line (pin.integrate is not q + dq)"
    return None


@kernel(inline=True)
def _gather(w: NDArray[np.float64], rq: int, rv: int, qb: NDArray[np.float64],
            vb: NDArray[np.float64], tb: NDArray[np.float64]) -> None:  # fmt: skip
    """Copy rows (rq, rv, TAU) of one run's workspace into its rows of the ABA inputs."""
    n = int(w[ws.N])
    q, v, tau = ws.at(w, rq), ws.at(w, rv), ws.at(w, ws.TAU)
    for i in range(n):
        qb[i] = w[q + i]
        vb[i] = w[v + i]
        tb[i] = w[tau + i]


@kernel
def batch_control(
    W: NDArray[np.float64],
    S: NDArray[np.float64],
    k: int,
    idx: NDArray[np.int64],
    m: int,
    steps: NDArray[np.int64],
    flags: NDArray[np.int64],
    done: NDArray[np.int64],
    AB: NDArray[np.float64],
    QN: NDArray[np.float64],
    QB: NDArray[np.float64],
    VB: NDArray[np.float64],
    TB: NDArray[np.float64],
    QR: NDArray[np.float64],
) -> int:
    """Step k of every running run up to RK4 stage 1; returns how many still run.

    Run ``r = idx[j]`` ends step k − 1 with ``AB[j]`` (its last stage's acceleration) and
    ``QN[j]`` (its next configuration); then, at k = steps[r], it is done; else
    :func:`~tdefx_pin.engine.loop.control_step`. A run that stops records its flag and the
    steps done (``flags[r]``, ``done[r]``, as ``FastLoop.run``) and leaves ``idx``; the others
    move to the front and get their stage-1 state in ``QB``, ``VB``, ``TB`` and n copies of q
    in ``QR`` (the unit-torque ABA for M⁻¹).
    """
    n = int(W[0, ws.N])
    kept = 0
    for j in range(m):
        r = idx[j]
        w = W[r]
        if k == steps[r]:
            flags[r] = commit(w, AB[j], QN[j])
            done[r] = k
            continue
        flag = control_step(w, S[r], k, AB[j], QN[j])
        if flag != 0:
            flags[r] = flag
            done[r] = k
            continue
        idx[kept] = r
        _gather(w, ws.Q, ws.V, QB[kept], VB[kept], TB[kept])
        q = ws.at(w, ws.Q)
        for c in range(n):
            for i in range(n):
                QR[kept * n + c, i] = w[q + i]
        kept += 1
    return kept


@kernel
def batch_stage1(
    W: NDArray[np.float64],
    idx: NDArray[np.int64],
    m: int,
    AB: NDArray[np.float64],
    ACC: NDArray[np.float64],
    k: int,
    MINV: NDArray[np.float64],
    QB: NDArray[np.float64],
    VB: NDArray[np.float64],
    TB: NDArray[np.float64],
) -> None:
    """RK4 stage 1 and the step's metrics of every running run; gather the stage-2 state."""
    for j in range(m):
        r = idx[j]
        stage1_and_score(W[r], AB[j], ACC[r], k, MINV[j])
        _gather(W[r], ws.QS, ws.VS, QB[j], VB[j], TB[j])


@kernel
def batch_stage2(
    W: NDArray[np.float64],
    idx: NDArray[np.int64],
    m: int,
    AB: NDArray[np.float64],
    QB: NDArray[np.float64],
    VB: NDArray[np.float64],
    TB: NDArray[np.float64],
) -> None:
    """RK4 stage 2 of every running run; gather the stage-3 state."""
    for j in range(m):
        r = idx[j]
        stage2(W[r], AB[j])
        _gather(W[r], ws.QS, ws.VS, QB[j], VB[j], TB[j])


@kernel
def batch_stage3(
    W: NDArray[np.float64],
    idx: NDArray[np.int64],
    m: int,
    AB: NDArray[np.float64],
    QB: NDArray[np.float64],
    VB: NDArray[np.float64],
    TB: NDArray[np.float64],
    QN: NDArray[np.float64],
    logged: bool,
    LQ: NDArray[np.float64],
    LV: NDArray[np.float64],
    LA: NDArray[np.float64],
) -> None:
    """RK4 stage 3; gather the stage-4 state, the next configuration and (logged) RNEA input.

    ``QN[j] = q + dq``: ``pin.integrate`` on line joints (see the module docstring). With
    ``logged``, (q, q̇, q̈ at the step start) go to ``LQ``, ``LV``, ``LA`` for the Ψ truth.
    """
    for j in range(m):
        r = idx[j]
        w = W[r]
        stage3(w, AB[j])
        _gather(w, ws.QS, ws.VS, QB[j], VB[j], TB[j])
        n = int(w[ws.N])
        q, dq, v, a1 = ws.at(w, ws.Q), ws.at(w, ws.DQ), ws.at(w, ws.V), ws.at(w, ws.A1)
        for i in range(n):
            QN[j, i] = w[q + i] + w[dq + i]
            if logged:
                LQ[j, i] = w[q + i]
                LV[j, i] = w[v + i]
                LA[j, i] = w[a1 + i]


@kernel
def batch_log(
    W: NDArray[np.float64],
    LOG: NDArray[np.float64],
    idx: NDArray[np.int64],
    m: int,
    k: int,
    every: NDArray[np.int64],
    TR: NDArray[np.float64],
) -> None:
    """Log row k // every[r] of each running run r that logs at step k (``TR[j]``: its RNEA)."""
    for j in range(m):
        r = idx[j]
        if k % every[r] == 0:
            log_row(W[r], LOG[r], k // every[r], k, TR[j])


@dataclass
class BatchResult:
    """What :meth:`BatchLoop.run` hands back.

    Attributes:
        outcomes: One :class:`~tdefx_pin.engine.loop.FastOutcome` per run, in input order.
        wall: Wall time of the lock-step loop [s] (all runs together).
        run_steps: Control steps done, summed over the runs.
    """

    outcomes: list[FastOutcome]
    wall: float
    run_steps: int


class BatchLoop:
    """Runs of one robot advanced in lock-step; construct, then :meth:`run` once.

    Args:
        loops: The runs, each a fresh :class:`~tdefx_pin.engine.loop.FastLoop` on the same
            Pinocchio model (their own arrays are updated when the batch ends).
        threads: Threads of Pinocchio's batched calls (1: no OpenMP hand-off; on a shared
            machine more threads than free cores only wait for each other).
    """

    def __init__(self, loops: Sequence[FastLoop], threads: int = 1) -> None:
        if not loops:
            raise ValueError("a batch needs at least one run")
        model = loops[0].plant.model
        why = batchable(model)
        if why is not None:
            raise ValueError(f"these runs cannot be batched: {why}")
        if any(lp.plant.model is not model for lp in loops):
            raise ValueError("the runs of a batch must share one Pinocchio model")
        self.loops, self.threads = list(loops), max(1, int(threads))
        R, n = len(loops), loops[0].n
        self.R, self.n = R, n
        self.W = np.stack([lp.w for lp in loops])
        self.S = np.zeros((R, max(len(lp.state) for lp in loops)))
        for r, lp in enumerate(loops):  # a law reads its operators' offsets from its header
            self.S[r, : len(lp.state)] = lp.state
        self.ACC = np.stack([lp.acc for lp in loops])
        self.steps = np.array([lp.steps for lp in loops], dtype=np.int64)
        self.every = np.array([lp.every for lp in loops], dtype=np.int64)
        rows = max(lp._log.shape[0] for lp in loops)
        self.LOG = np.full((R, rows, loops[0]._log.shape[1]), np.nan)
        self.idx = np.arange(R, dtype=np.int64)  # the running runs are idx[:_m]
        self._m = R
        self.flags = np.zeros(R, dtype=np.int64)
        self.done = np.zeros(R, dtype=np.int64)
        self.AB, self.QN, self.QB, self.VB, self.TB, self.LQ, self.LV, self.LA, self.TR = (
            np.zeros((R, n)) for _ in range(9)
        )
        self.QR = np.zeros((R * n, n))  # n copies of each run's q
        self.ZR = np.zeros((R * n, n))  # v = 0
        self.ER = np.tile(np.eye(n), (R, 1))  # unit torques: ABA = the columns of M⁻¹
        self.MV = np.zeros((R * n, n))
        self.MINV = self.MV.reshape(R, n, n)  # a view: MINV[j] = M(q_j)⁻¹ (symmetric)
        gravity_free = model.copy()
        gravity_free.gravity = pin.Motion.Zero()
        self.pool = pin.ModelPool(model, self.threads)
        self.pool0 = pin.ModelPool(gravity_free, self.threads)
        self._entry = self._warm_up()

    def _warm_up(self) -> dict[str, Any]:
        """Compile (or load) the batch kernels on copies, before the clock starts."""
        W, S, ACC, LOG = self.W.copy(), self.S.copy(), self.ACC.copy(), self.LOG[:, :1].copy()
        idx, flags, done = self.idx.copy(), self.flags.copy(), self.done.copy()
        AB, QN, QB, VB, TB, QR = (a.copy() for a in (self.AB, self.QN, self.QB, self.VB,
                                                     self.TB, self.QR))  # fmt: skip
        self._fill_reference(0, W, range(self.R))
        steps = np.full_like(self.steps, 2)
        return {
            "control": _entry_point(
                batch_control, W, S, 0, idx, self.R, steps, flags, done, AB, QN, QB, VB, TB, QR
            ),
            "stage1": _entry_point(
                batch_stage1, W, idx, self.R, AB, ACC, 0, self.MINV.copy(), QB, VB, TB
            ),
            "stage2": _entry_point(batch_stage2, W, idx, self.R, AB, QB, VB, TB),
            "stage3": _entry_point(
                batch_stage3,
                W,
                idx,
                self.R,
                AB,
                QB,
                VB,
                TB,
                QN,
                True,
                self.LQ.copy(),
                self.LV.copy(),
                self.LA.copy(),
            ),
            "log": _entry_point(batch_log, W, LOG, idx, self.R, 0, self.every, self.TR.copy()),
        }

    def _fill_reference(self, k0: int, W: NDArray[np.float64], runs: Sequence[int]) -> None:
        """Reference samples of steps k0 … k0 + CHUNK − 1 of ``runs``, into their rows of W."""
        n, base = self.n, ws.ref_base(self.n)
        for r in runs:
            lp = self.loops[r]
            count = min(CHUNK, lp.steps - k0)
            if count <= 0:
                continue
            t = np.arange(k0, k0 + count, dtype=np.float64) * lp.h
            x, dx, ddx = sample_block(lp.reference, t)
            chunk = W[r, base:].reshape(CHUNK, 3, n)
            chunk[:count, ws.REF_Q] = lp._q_neutral + x  # pin.integrate(neutral, x) on lines
            chunk[:count, ws.REF_DQ] = dx
            chunk[:count, ws.REF_DDQ] = ddx
            W[r, ws.CHUNK_START] = k0

    def run(self) -> BatchResult:
        """Run every run to its end or its divergence.

        Raises:
            KeyboardInterrupt: Ctrl-C, or a stop request (checked once per chunk of steps);
                the runs of the batch are then abandoned (a sweep records no row for them).
        """
        start = time.perf_counter()
        last = int(self.steps.max())  # step ``steps`` only commits the step before it
        for k0 in range(0, last + 1, CHUNK):
            self._fill_reference(k0, self.W, self.idx[: self._m].tolist())
            if not self._chunk(k0, min(k0 + CHUNK, last + 1)):
                break
            if stop_requested():
                raise KeyboardInterrupt
        wall = time.perf_counter() - start
        outcomes = [self._outcome(r) for r in range(self.R)]
        return BatchResult(outcomes, wall, int(self.done.sum()))

    def _chunk(self, k0: int, k1: int) -> bool:
        """Steps k0 … k1 − 1 of the running runs; False once none runs."""
        aba, rnea, threads, pool, pool0 = (pin.abaInParallel, pin.rneaInParallel, self.threads,
                                           self.pool, self.pool0)  # fmt: skip
        e = self._entry
        control, stage1, stage2_, stage3_, log_ = (e["control"], e["stage1"], e["stage2"],
                                                   e["stage3"], e["log"])  # fmt: skip
        W, S, ACC, LOG, idx, steps, flags, done, every = (
            self.W, self.S, self.ACC, self.LOG, self.idx, self.steps, self.flags, self.done,
            self.every)  # fmt: skip
        AB, QN, QB, VB, TB, QR, LQ, LV, LA, TR = (
            self.AB,
            self.QN,
            self.QB,
            self.VB,
            self.TB,
            self.QR,
            self.LQ,
            self.LV,
            self.LA,
            self.TR,
        )
        logs_at = _logging_steps(self.every, k0, k1)
        m, views = self._m, self._views(self._m)
        for k in range(k0, k1):
            m_new = control(W, S, k, idx, m, steps, flags, done, AB, QN, QB, VB, TB, QR)
            if m_new != m:
                m, views = m_new, self._views(m_new)
                if m == 0:
                    break
            qb, vb, tb, ab, qr, zr, er, mv, lq, lv, la, tr = views
            aba(threads, pool, qb, vb, tb, ab)
            aba(threads, pool0, qr, zr, er, mv)
            stage1(W, idx, m, AB, ACC, k, self.MINV, QB, VB, TB)
            aba(threads, pool, qb, vb, tb, ab)
            stage2_(W, idx, m, AB, QB, VB, TB)
            aba(threads, pool, qb, vb, tb, ab)
            logged = logs_at[k - k0]  # a Python bool
            stage3_(W, idx, m, AB, QB, VB, TB, QN, logged, LQ, LV, LA)
            aba(threads, pool, qb, vb, tb, ab)
            if logged:
                rnea(threads, pool, lq, lv, la, tr)
                log_(W, LOG, idx, m, k, every, TR)
        self._m = m
        return m > 0

    def _views(self, m: int) -> tuple[NDArray[np.float64], ...]:
        """The Fortran-ordered ``(n, m)`` views Pinocchio's batched calls read and write."""
        n = self.n
        rows = (self.QB, self.VB, self.TB, self.AB)
        stacked = (self.QR, self.ZR, self.ER, self.MV)
        logged = (self.LQ, self.LV, self.LA, self.TR)
        return (*(a[:m].T for a in rows), *(a[: m * n].T for a in stacked),
                *(a[:m].T for a in logged))  # fmt: skip

    def _outcome(self, r: int) -> FastOutcome:
        """Hand run r's arrays back to its FastLoop and build its outcome as FastLoop.run."""
        lp, n = self.loops[r], self.n
        lp.w[:] = self.W[r]  # its views (q, v, torque bookkeeping) now show the end state
        lp.state[:] = self.S[r, : len(lp.state)]
        lp.acc[:] = self.ACC[r]
        rows = lp._log.shape[0]
        lp._log = self.LOG[r, :rows]
        lp.logs = lp._log_views(lp._log, n)
        flag, done = int(self.flags[r]), int(self.done[r])
        lp.plant.reset(lp._views[ws.Q], lp._views[ws.V])
        lp.controller.absorb_compiled_state(lp.state)  # type: ignore[attr-defined]
        return FastOutcome(
            logs=lp.logs,
            rows=-(-done // lp.every),  # steps 0, every, 2 every, ... before ``done``
            done=done,
            stop=lp._stop(flag, done) if flag else None,
            interrupted=False,
            torque_peak=lp._views[ws.PEAK].copy(),
            torque_total_variation=lp._views[ws.TV].copy(),
            acc=lp.acc[: lp.acc.shape[0] - 2 - n * n],  # without score's memory
        )


def _logging_steps(every: NDArray[np.int64], k0: int, k1: int) -> list[bool]:
    """Which steps k0 … k1 − 1 some run logs at (k a multiple of its log_every)."""
    out = np.zeros(k1 - k0, dtype=bool)
    for e in np.unique(every):
        first = -(-k0 // int(e)) * int(e)
        out[first - k0 :: int(e)] = True
    return out.tolist()
