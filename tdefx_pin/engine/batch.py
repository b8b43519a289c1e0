"""Many runs of one robot in lock-step: the per-run kernels over stacked workspaces.

:class:`BatchLoop` takes runs already set up as :class:`~tdefx_pin.engine.runner.Engine`
objects (same robot, every joint a line, a built-in law, see :func:`batchable`; acceleration
laws also one nominal model, :func:`batch_key`) and advances them together, one control
step of every run at a time, in the order of ``Engine.run``::

    batch_step      (1 call)   per run: commit step k-1, sense, law, actuate (control_step)
                               (acceleration laws: batch_step up to the law, the nominal
                               model's rneaInParallel, batch_step's actuation)
    abaInParallel   (1 call)   stage-1 accelerations of every run (ModelPool, Fortran arrays)
    rneaInParallel  (1 call)   M(q) of every run: RNEA at v = 0, unit accelerations, g = 0
    batch_stage1    (1 call)   per run: M⁻¹ (in-place Gauss-Jordan), RK4 stage 1, metrics
    rneaInParallel + batch_log (on logged steps only)
    abaInParallel / batch_stage2 / abaInParallel / batch_stage3 / abaInParallel

The period after ``batch_step`` is :func:`~tdefx_pin.engine.scheme.rk4_period`, the one the
single run and ``Plant.step`` take, filled with the batched calls. The batch's arrays are one
named layout, :class:`BatchArrays`, which every ``batch_*`` kernel takes as one argument.
Each ``batch_*`` kernel loops over the runs still running and calls the very kernels the
single-run loop calls (:func:`~tdefx_pin.engine.loop.control_step`,
:func:`~tdefx_pin.engine.score.stage1_and_score`, :func:`~tdefx_pin.engine.rk4.stage2`, ...)
on that run's rows of the stacked arrays ``W[r]`` (workspace), ``S[r]`` (law state) and
``ACC[r]`` (metrics accumulator): same arithmetic, same order, so every run's numbers are
those of its single run, to rounding: ``abaInParallel`` is ``pin.aba``, and M⁻¹ (which only
feeds the TDE condition ρ(I − M⁻¹ᾱ)) is inverted from M instead of ``computeMinverse``
(~1e-15 relative on these small, well-conditioned matrices).
Each run's workspace *is* its row of ``W`` (the engine's arrays are re-pointed there), so the
engine's own chunk filling (reference samples, seeded noise draws) and outcome are used as
they are.

A batch compiles only the parts of the engine its runs use, as a run does (:mod:`.jit`'s path
arguments, :func:`~tdefx_pin.engine.loop.path_entries`). The ``batch_*`` kernels are inner
kernels taking the law and the path arguments; Python calls the batch's entry kernels,
closures over the batch's path (:func:`batch_path`, :func:`batch_entries`) that call them.
The path's law: the runs' built-in law number when they all share it, passed as a literal so
that only that law is compiled; when they differ (controllers of one law kind), each run's
own ``laws[r]``, switched at run time over every built-in law. Joint friction, elastic joints,
drive stages: compiled in when any run of the batch has them (each run's workspace then says
whether its own are on, as in the run alone); when none has them, never typed nor compiled.

Pinocchio reads and writes C-ordered ``(runs, n)`` arrays as their Fortran-ordered ``(n,
runs)`` transposes, which is the layout its batched calls want; the kernels gather each run's
stage state into row ``j`` of them. The runs still running are ``idx[:m]``; a run that
diverges or ends drops out in :func:`batch_step`, which compacts ``idx`` (and the gathered
rows) in place, so Pinocchio only ever sees running runs and a diverged run keeps its rows.

The configuration update: on a line joint ``pin.integrate(q, dq)`` is the floating-point sum
``q + dq`` (see :mod:`.rk4`), which :func:`batch_stage3` forms; :func:`batchable` refuses
anything else.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..controllers.registry import controller_label
from ..stop import stop_requested, stops_swallowed_in_compiles
from . import workspace as ws
from .jit import WITH, kernel, memoised_typing, path_of
from .loop import RunPath, act_torque, control_step, sense_and_law
from .rk4 import commit, stage2, stage3
from .runner import CHUNK, RunOutcome, entry_point
from .scheme import Dynamics, Stages, rk4_period
from .score import stage1_and_score
from .truth import log_row

if TYPE_CHECKING:
    from .runner import Engine

__all__ = [
    "EACH_RUNS_LAW",
    "BatchArrays",
    "BatchLoop",
    "BatchResult",
    "batch_arrays",
    "batch_entries",
    "batch_path",
    "batchable",
]

log = logging.getLogger(__name__)


def batchable(engine: Engine) -> str | None:
    """Why this run cannot join a batch, or None if it can."""
    from ..laws import ACCELERATION
    from ..mimic import has_mimic

    if has_mimic(engine.plant.model):
        return "mimic joints (pin.abaInParallel refuses them; each run runs alone)"
    if any(j.nq != 1 or j.nv != 1 for j in engine.plant.model.joints[1:]):
        return "a joint whose configuration space is not a line (pin.integrate is not q + dq)"
    if engine.law is None or engine.law_id < 0:
        name = controller_label(engine.controller)
        return f"controller {name!r} has no built-in engine law"
    if (
        engine.law.kind == ACCELERATION
        and getattr(engine.controller, "nominal_model", None) is None
    ):
        return "a model-based law without its nominal model"
    if engine.plant.substeps != 1:
        return "substeps > 1"
    if engine.plant.payload is not None:
        return "a payload that switches the model during the run"
    return None


def batch_key(engine: Engine) -> tuple[Any, ...]:
    """What runs of one batch share: the plant model, the law's kind, the nominal model.

    The plant model by its content (:attr:`~tdefx_pin.plant.Plant.model_key`): each run's
    plant holds its own copy of the arm, and the batch integrates them all with one.
    """
    from ..laws import ACCELERATION

    assert engine.law is not None  # only engines with a kernel law batch
    kind = engine.law.kind
    if kind != ACCELERATION:
        return (engine.plant.model_key, kind, None)
    nominal = engine.controller.nominal_model
    parts = [np.asarray(nominal.gravity.vector), np.asarray(nominal.armature)]
    parts += [np.asarray(y.toDynamicParameters()) for y in nominal.inertias]
    parts += [np.asarray(p.homogeneous).ravel() for p in nominal.jointPlacements]
    return (engine.plant.model_key, kind, np.concatenate(parts).tobytes())


#: The phases of :func:`batch_step`: the whole control step (torque laws); up to the law
#: (acceleration laws, whose nominal RNEA comes next); the actuation of that RNEA's torque.
CONTROL, SENSE_LAW, ACT = 0, 1, 2


class BatchArrays(NamedTuple):
    """The batch's arrays, one named layout declared once (as MuJoCo mjx's ``types.py``).

    The ``batch_*`` kernels take it as one argument (numba compiles a named tuple of arrays
    without copies or reference counting, and caches it). R runs, n joints; row ``j`` of the
    gathered arrays belongs to run ``idx[j]``, the runs still running being ``idx[:m]``.

    Attributes:
        W: (R, ·) each run's workspace (:mod:`.workspace`).
        S: (R, ·) each run's law state (its buffer).
        ACC: (R, ·) each run's metrics accumulator (:mod:`.score`).
        LOG: (R, rows, width) each run's log (:data:`.truth.LOG_COLUMNS`).
        idx: (R,) int: the running runs first (compacted by :func:`batch_step`).
        steps: (R,) int: each run's control steps.
        every: (R,) int: each run's ``log_every``.
        laws: (R,) int: each run's built-in law number (:data:`.loop.BUILTIN_LAWS`).
        flags: (R,) int: each run's stop flag (0: none).
        done: (R,) int: each run's steps done.
        AB: (R, n) the last ABA's accelerations (stage 4's: the commit's a4).
        QN: (R, n) the next configurations (``pin.integrate`` of the step).
        QB: (R, n) the stage's configurations, ABA's input.
        VB: (R, n) the stage's velocities, ABA's input.
        TB: (R, n) the stage's torques, ABA's input.
        QR: (R n, n) n copies of each run's q (the unit-acceleration RNEA for M).
        MINV: (R, n, n) M(q) of each running run (that RNEA), then its inverse.
        LQ: (R, n) a logged step's q (the Ψ truth's RNEA).
        LV: (R, n) a logged step's q̇.
        LA: (R, n) a logged step's q̈.
        TR: (R, n) that RNEA's torque.
        NQ: (R, n) the measured configuration (the nominal model's RNEA, acceleration laws).
        NV: (R, n) the measured velocity.
        NA: (R, n) the law's acceleration command.
        NT: (R, n) that RNEA's torque.
    """

    W: NDArray[np.float64]
    S: NDArray[np.float64]
    ACC: NDArray[np.float64]
    LOG: NDArray[np.float64]
    idx: NDArray[np.int64]
    steps: NDArray[np.int64]
    every: NDArray[np.int64]
    laws: NDArray[np.int64]
    flags: NDArray[np.int64]
    done: NDArray[np.int64]
    AB: NDArray[np.float64]
    QN: NDArray[np.float64]
    QB: NDArray[np.float64]
    VB: NDArray[np.float64]
    TB: NDArray[np.float64]
    QR: NDArray[np.float64]
    MINV: NDArray[np.float64]
    LQ: NDArray[np.float64]
    LV: NDArray[np.float64]
    LA: NDArray[np.float64]
    TR: NDArray[np.float64]
    NQ: NDArray[np.float64]
    NV: NDArray[np.float64]
    NA: NDArray[np.float64]
    NT: NDArray[np.float64]

    def copies(self, **replaced: NDArray[Any]) -> BatchArrays:
        """A copy of every array (the warm-up runs the kernels on copies), some ``replaced``."""
        fresh = {name: getattr(self, name).copy() for name in self._fields}
        return self._replace(**{**fresh, **replaced})


#: The fields of :class:`BatchArrays` that are a run's row of n values.
_ROWS = ("AB", "QN", "QB", "VB", "TB", "LQ", "LV", "LA", "TR", "NQ", "NV", "NA", "NT")
#: The fields of :class:`BatchArrays` that are one integer per run.
_INTS = ("idx", "steps", "every", "laws", "flags", "done")


def batch_arrays(W: NDArray[np.float64], S: NDArray[np.float64], ACC: NDArray[np.float64],
                 LOG: NDArray[np.float64], n: int) -> BatchArrays:  # fmt: skip
    """The arrays of a batch of R = ``len(W)`` runs of ``n`` joints.

    Around their workspaces ``W``, law states ``S``, accumulators ``ACC`` and logs ``LOG``:
    ``idx`` every run in order, the rest zeros (``steps``, ``every``, ``laws`` are the
    caller's to fill).
    """
    R = W.shape[0]
    ints: dict[str, Any] = {name: np.zeros(R, dtype=np.int64) for name in _INTS}
    ints["idx"][:] = np.arange(R)
    rows: dict[str, Any] = {name: np.zeros((R, n)) for name in _ROWS}
    return BatchArrays(W=W, S=S, ACC=ACC, LOG=LOG, QR=np.zeros((R * n, n)),
                       MINV=np.zeros((R, n, n)), **ints, **rows)  # fmt: skip


@kernel
def _gather(w: NDArray[np.float64], rq: int, rv: int, rt: int, qb: NDArray[np.float64],
            vb: NDArray[np.float64], tb: NDArray[np.float64]) -> None:  # fmt: skip
    """Copy q-row ``rq`` and rows ``rv``, ``rt`` of one run's workspace into qb, vb, tb."""
    n = int(w[ws.N])
    q, v, t = ws.qat(w, rq), ws.at(w, rv), ws.at(w, rt)
    for i in range(n):
        qb[i] = w[q + i]
        vb[i] = w[v + i]
        tb[i] = w[t + i]


@kernel
def _phase(
    B: BatchArrays,
    j: int,
    k: int,
    law: int | None,
    phase: int,
    with_friction: bool | None = WITH,
    with_elastic: bool | None = WITH,
    with_stages: bool | None = WITH,
) -> int:
    """Run ``idx[j]``'s part of :func:`batch_step`: the kernels ``Engine.run`` calls, by ``phase``.

    ``law``: the batch's law number (a literal: that law alone is compiled), or None for each
    run's own ``laws[r]`` (the run-time switch over every built-in law).
    """
    r = B.idx[j]
    w, buf = B.W[r], B.S[r]
    if phase == ACT:
        return act_torque(w, k, B.NT[j], with_friction, with_elastic, with_stages)
    number = B.laws[r] if law is None else law  # numba prunes the branch not taken
    if phase == SENSE_LAW:
        return sense_and_law(w, buf, k, B.AB[j], B.QN[j], number, with_friction, with_elastic)
    return control_step(w, buf, k, B.AB[j], B.QN[j], number, with_friction, with_elastic,
                        with_stages)  # fmt: skip


@kernel
def batch_step(
    B: BatchArrays,
    k: int,
    m: int,
    phase: int,
    law: int | None = None,
    with_friction: bool | None = WITH,
    with_elastic: bool | None = WITH,
    with_stages: bool | None = WITH,
) -> int:
    """Step k of every running run up to RK4 stage 1 (or part of it); returns how many run on.

    Run ``r = idx[j]`` ends step k − 1 with ``AB[j]`` (its last stage's acceleration) and
    ``QN[j]`` (its next configuration); at k = steps[r] that commit is all and the run is done.
    Else, by ``phase``: :data:`CONTROL`, :func:`~tdefx_pin.engine.loop.control_step` with the
    batch's ``law`` (None: the run's own ``laws[r]``); :data:`SENSE_LAW`, ``sense_and_law``,
    which leaves (q_meas, q̇_meas, a_cmd) in ``NQ``, ``NV``, ``NA`` for the nominal model's RNEA
    u = M0 a_cmd + C0 q̇ + g0; :data:`ACT`, u = ``NT[j]`` (that RNEA) then ``act_step``. A run
    that stops records its flag and the steps done (``flags[r]``, ``done[r]``, as
    ``Engine.run``) and leaves ``idx``; the others move to the front and (but after
    SENSE_LAW) get their stage-1 state in ``QB``, ``VB``, ``TB`` and n copies of q in ``QR``
    (the unit-acceleration RNEA for M). The path arguments: the batch's (:func:`batch_path`).
    """
    W, idx = B.W, B.idx
    n = int(W[0, ws.N])
    kept = 0
    for j in range(m):
        r = idx[j]
        w = W[r]
        if phase != ACT and k == B.steps[r]:
            B.flags[r] = commit(w, B.AB[j], B.QN[j], with_friction, with_elastic)
            B.done[r] = k
            continue
        flag = _phase(B, j, k, law, phase, with_friction, with_elastic, with_stages)
        if flag != 0:
            B.flags[r] = flag
            B.done[r] = k
            continue
        idx[kept] = r
        if phase == SENSE_LAW:
            _gather(w, ws.QMEAS, ws.DQ_MEAS, ws.U, B.NQ[kept], B.NV[kept], B.NA[kept])
        else:
            _gather(w, ws.Q, ws.V, ws.TAU, B.QB[kept], B.VB[kept], B.TB[kept])
            q = ws.qat(w, ws.Q)
            for c in range(n):
                for i in range(n):
                    B.QR[kept * n + c, i] = w[q + i]
        kept += 1
    return kept


@kernel
def spd_inverse(a: NDArray[np.float64]) -> None:
    """Invert the symmetric positive definite ``a`` in place (Gauss-Jordan, no pivoting).

    Pivots of an SPD matrix are positive, so no pivoting is needed; M(q) of an arm is SPD.
    """
    n = a.shape[0]
    for p in range(n):
        piv = a[p, p]
        a[p, p] = 1.0
        for j in range(n):
            a[p, j] /= piv
        for i in range(n):
            if i != p:
                f = a[i, p]
                a[i, p] = 0.0
                for j in range(n):
                    a[i, j] -= f * a[p, j]


@kernel
def batch_stage1(
    B: BatchArrays,
    k: int,
    m: int,
    cond_on: bool,
    logged: bool,
    with_friction: bool | None = WITH,
    with_elastic: bool | None = WITH,
) -> None:
    """RK4 stage 1 and the step's metrics of every running run; gather the stage-2 state.

    ``MINV[j]`` holds M(q) of run idx[j] (or nothing, with ``cond_on`` False) and is inverted
    here. With ``logged``, (q, q̇, q̈ of the step) go to ``LQ``, ``LV``, ``LA`` for the Ψ truth.
    """
    for j in range(m):
        r = B.idx[j]
        w = B.W[r]
        if cond_on:
            spd_inverse(B.MINV[j])
        stage1_and_score(w, B.AB[j], B.ACC[r], k, B.MINV[j], with_friction, with_elastic)
        _gather(w, ws.QS, ws.VS, ws.TAU, B.QB[j], B.VB[j], B.TB[j])
        if logged:
            _gather(w, ws.Q, ws.V, ws.A1, B.LQ[j], B.LV[j], B.LA[j])


@kernel
def batch_stage2(
    B: BatchArrays, m: int, with_friction: bool | None = WITH, with_elastic: bool | None = WITH
) -> None:
    """RK4 stage 2 of every running run; gather the stage-3 state."""
    for j in range(m):
        w = B.W[B.idx[j]]
        stage2(w, B.AB[j], with_friction, with_elastic)
        _gather(w, ws.QS, ws.VS, ws.TAU, B.QB[j], B.VB[j], B.TB[j])


@kernel
def batch_stage3(
    B: BatchArrays, m: int, with_friction: bool | None = WITH, with_elastic: bool | None = WITH
) -> None:
    """RK4 stage 3; gather the stage-4 state and the next configuration.

    ``QN[j] = q + dq``: ``pin.integrate`` on line joints (see the module docstring).
    """
    for j in range(m):
        w = B.W[B.idx[j]]
        stage3(w, B.AB[j], with_friction, with_elastic)
        _gather(w, ws.QS, ws.VS, ws.TAU, B.QB[j], B.VB[j], B.TB[j])
        q, dq = ws.qat(w, ws.Q), ws.at(w, ws.DQ)
        for i in range(int(w[ws.N])):
            B.QN[j, i] = w[q + i] + w[dq + i]


@kernel
def batch_log(
    B: BatchArrays,
    k: int,
    m: int,
    with_friction: bool | None = WITH,
    with_elastic: bool | None = WITH,
) -> None:
    """Log row k // every[r] of each running run r that logs at step k (``TR[j]``: its RNEA)."""
    for j in range(m):
        r = B.idx[j]
        every = B.every[r]
        if k % every == 0:
            log_row(B.W[r], B.LOG[r], k // every, k, B.TR[j], with_friction, with_elastic)


#: The law of a batch whose runs have different built-in laws (:func:`batch_path`): each
#: run's own number ``laws[r]``, switched at run time over every built-in law.
EACH_RUNS_LAW = -1


def batch_path(engines: Sequence[Engine]) -> RunPath:
    """The parts of the engine a batch of ``engines`` uses: its entry kernels' path.

    The law: the runs' built-in law number when they all have the same, else
    :data:`EACH_RUNS_LAW`. Friction, elastic joints, drive stages: on when any run has them
    (:meth:`~tdefx_pin.engine.loop.RunPath.of` of each run's workspace); a run without them
    takes the same branches at run time as in its single run (its workspace says so).
    """
    paths = [RunPath.of(e.w, e.law_id) for e in engines]
    laws = {p.law for p in paths}
    law = laws.pop() if len(laws) == 1 else EACH_RUNS_LAW
    return RunPath(law, any(p.friction for p in paths), any(p.elastic for p in paths),
                   any(p.stages for p in paths))  # fmt: skip


@cache
def batch_entries(path: RunPath) -> dict[str, Callable[..., Any]]:
    """The batch's entry kernels for a batch's ``path`` (:func:`batch_path`), by name.

    As :func:`~tdefx_pin.engine.loop.path_entries` for a run: closures over the path that
    call the ``batch_*`` kernels with the law's number as a literal (only that law is
    compiled; None for :data:`EACH_RUNS_LAW`, the run-time switch over ``laws[r]``) and the
    path arguments (the parts no run has are never typed nor compiled). Compiled (or loaded
    from numba's disk cache, per path) on the first call.
    """
    law = None if path.law == EACH_RUNS_LAW else path.law
    fr, el, st = path_of(path.friction), path_of(path.elastic), path_of(path.stages)

    @kernel(entry=True)
    def step_(B: Any, k: int, m: int, phase: int) -> int:
        return batch_step(B, k, m, phase, law, fr, el, st)

    @kernel(entry=True)
    def stage1_(B: Any, k: int, m: int, cond_on: bool, logged: bool) -> None:
        batch_stage1(B, k, m, cond_on, logged, fr, el)

    @kernel(entry=True)
    def stage2_(B: Any, m: int) -> None:
        batch_stage2(B, m, fr, el)

    @kernel(entry=True)
    def stage3_(B: Any, m: int) -> None:
        batch_stage3(B, m, fr, el)

    @kernel(entry=True)
    def log_(B: Any, k: int, m: int) -> None:
        batch_log(B, k, m, fr, el)

    return {"step": step_, "stage1": stage1_, "stage2": stage2_, "stage3": stage3_, "log": log_}


@dataclass
class BatchResult:
    """What :meth:`BatchLoop.run` hands back.

    Attributes:
        outcomes: One :class:`~tdefx_pin.engine.runner.RunOutcome` per run, in input order;
            each ``wall`` is the run's share of the loop time, in proportion to its steps.
        wall: Wall time of the lock-step loop [s] (all runs together).
        run_steps: Control steps done, summed over the runs.
    """

    outcomes: list[RunOutcome]
    wall: float
    run_steps: int


def _stack(rows: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
    """``rows`` as the rows of one array, zero-padded to the longest."""
    out = np.zeros((len(rows), max(len(r) for r in rows)))
    for r, row in enumerate(rows):
        out[r, : len(row)] = row
    return out


def _no_substeps(*_: Any) -> None:
    """A batch's period has one RK4 step (:func:`batchable` refuses ``substeps`` > 1)."""
    raise AssertionError("a batched run has substeps > 1")


def _next_configurations(qn: NDArray[np.float64]) -> NDArray[np.float64]:
    """The batch's configuration update: :func:`batch_stage3` already wrote q + dq to QN."""
    return qn


class BatchLoop:
    """Runs of one robot advanced in lock-step; construct, then :meth:`run` once.

    Args:
        engines: The runs, each a fresh :class:`~tdefx_pin.engine.runner.Engine` whose plant
            holds a copy of the same Pinocchio model (one :func:`batch_key`), that
            :func:`batchable` accepts. Their workspaces become rows of the batch's arrays;
            their outcomes come from their own ``_outcome``.
        threads: Threads of Pinocchio's batched calls (1: no OpenMP hand-off; on a shared
            machine more threads than free cores only wait for each other).
    """

    def __init__(self, engines: Sequence[Engine], threads: int = 1) -> None:
        if not engines:
            raise ValueError("a batch needs at least one run")
        model, key = engines[0].plant.model, batch_key(engines[0])
        for e in engines:
            why = batchable(e)
            if why is not None or batch_key(e) != key:
                raise ValueError(f"this run cannot join the batch: {why or 'another model'}")
        self.accel = key[2] is not None  # acceleration laws: the nominal RNEA in between
        self.engines, self.threads = list(engines), max(1, int(threads))
        R, n = len(engines), engines[0].n
        self.R, self.n = R, n
        rows = max(e.log_array.shape[0] for e in engines)
        width = max(e.log_array.shape[1] for e in engines)  # elastic runs log 3 n more values
        self.B = B = batch_arrays(
            _stack([e.w for e in engines]),
            _stack([e.law.buf for e in engines if e.law is not None]),  # offsets in the buffer
            np.stack([e.acc for e in engines]), np.full((R, rows, width), np.nan), n,
        )  # fmt: skip
        for r, e in enumerate(engines):
            _rebind(e, B.W[r, : len(e.w)])
        B.steps[:] = [e.steps for e in engines]
        B.every[:] = [e.every for e in engines]
        B.laws[:] = [e.law_id for e in engines]
        self.path = batch_path(engines)  # what the entry kernels are compiled for
        self._m = R  # the running runs are idx[:_m]
        self.ZR = np.zeros((R * n, n))  # v = 0
        self.ER = np.tile(np.eye(n), (R, 1))  # unit accelerations: RNEA = the columns of M
        self.MV = B.MINV.reshape(R * n, n)  # a view: MINV[j] = M(q_j), then its inverse
        self.cond_on = any(e.minv_on for e in engines)  # M⁻¹ for the TDE condition or friction
        gravity_free = model.copy()
        gravity_free.gravity = pin.Motion.Zero()
        self.pool = pin.ModelPool(model, self.threads)
        self.pool0 = pin.ModelPool(gravity_free, self.threads)
        if self.accel:
            self.pool_nominal = pin.ModelPool(engines[0].controller.nominal_model, self.threads)
        # a Ctrl-C numba's compile swallowed is raised; builtin calls typed once
        with stops_swallowed_in_compiles(), memoised_typing():
            self._entry = self._warm_up()

    def _warm_up(self) -> dict[str, Any]:
        """Compile (or load) the batch's entry kernels on copies, before the clock starts.

        The entry kernels of the batch's path (:func:`batch_entries`): its law and the parts of
        the engine its runs use.
        """
        for e in self.engines:
            e.fill_chunk(0)  # the runs' first chunk, in W (also what the copy holds)
        B, R = self.B, self.R
        c = B.copies(LOG=B.LOG[:, :1].copy(), steps=np.full_like(B.steps, 2),
                     MINV=np.tile(np.eye(self.n), (R, 1, 1)))  # SPD, as M is  # fmt: skip
        p = batch_entries(self.path)
        return {
            "step": entry_point(p["step"], c, 0, R, CONTROL),
            "stage1": entry_point(p["stage1"], c, 0, R, True, True),
            "stage2": entry_point(p["stage2"], c, R),
            "stage3": entry_point(p["stage3"], c, R),
            "log": entry_point(p["log"], c, 0, R),
        }

    def run(self) -> BatchResult:
        """Run every run to its end or its divergence.

        Raises:
            KeyboardInterrupt: Ctrl-C, or a stop request (checked once per chunk of steps);
                the runs of the batch are then abandoned (a sweep records no row for them).
        """
        start = time.perf_counter()
        B = self.B
        last = int(B.steps.max())  # step ``steps`` only commits the step before it
        for k0 in range(0, last + 1, CHUNK):
            if k0 > 0:  # chunk 0 was filled by the warm-up (noise draws: once per chunk)
                for r in B.idx[: self._m].tolist():
                    if k0 < self.engines[r].steps:
                        self.engines[r].fill_chunk(k0)
            if not self._chunk(k0, min(k0 + CHUNK, last + 1)):
                break
            if stop_requested():
                raise KeyboardInterrupt
        wall = time.perf_counter() - start
        total = max(int(B.done.sum()), 1)
        outcomes = [self._outcome(r, wall * int(B.done[r]) / total) for r in range(self.R)]
        return BatchResult(outcomes, wall, int(B.done.sum()))

    def _chunk(self, k0: int, k1: int) -> bool:
        """Steps k0 … k1 − 1 of the running runs; False once none runs."""
        logs_at, m = _logging_steps(self.B.every, k0, k1), self._m
        period = self._period(m, logs_at, k0)
        for k in range(k0, k1):
            m_new = self._control(k, m)
            if m_new != m:
                m = m_new
                if m == 0:
                    break
                period = self._period(m, logs_at, k0)
            period(k)
        self._m = m
        return m > 0

    def _period(self, m: int, logs_at: list[bool], k0: int) -> Callable[[int], Any]:
        """The :func:`~.scheme.rk4_period` of the ``m`` running runs.

        ``pin.abaInParallel`` on the gathered rows; stage 1 with M of every run by one
        ``rneaInParallel`` (when a run needs M⁻¹) and, on the steps some run logs at
        (``logs_at[k - k0]``), the Ψ truth's RNEA and :func:`batch_log`.
        """
        B, e, threads, pool, pool0 = self.B, self._entry, self.threads, self.pool, self.pool0
        stage1, stage2, stage3, log_ = e["stage1"], e["stage2"], e["stage3"], e["log"]
        rnea, cond_on = pin.rneaInParallel, self.cond_on
        qb, vb, tb, ab, qr, zr, er, mv, lq, lv, la, tr = self._views(m)

        def first(B: BatchArrays, _: Any, k: int) -> None:
            if cond_on:
                rnea(threads, pool0, qr, zr, er, mv)
            logged = logs_at[k - k0]  # a Python bool
            stage1(B, k, m, cond_on, logged)
            if logged:
                rnea(threads, pool, lq, lv, la, tr)
                log_(B, k, m)

        def second(B: BatchArrays, _: Any) -> None:
            stage2(B, m)

        def third(B: BatchArrays, _: Any) -> None:
            stage3(B, m)

        at = (threads, pool, qb, vb, tb, ab)  # stage 1's state and the stages' are gathered
        dynamics = Dynamics(pin.abaInParallel, at, at, at, _next_configurations, (B.QN,))
        return rk4_period(dynamics, Stages(B, first, second, third, _no_substeps, _no_substeps, 0))

    def _control(self, k: int, m: int) -> int:
        """Step k of the ``m`` running runs up to RK4 stage 1; how many run on.

        Torque laws: one :func:`batch_step`. Acceleration laws: up to the law, the nominal
        model's RNEA of every run at once, then the actuation.
        """
        step, B = self._entry["step"], self.B
        if not self.accel:
            return int(step(B, k, m, CONTROL))
        m = int(step(B, k, m, SENSE_LAW))
        if m == 0:
            return 0
        pin.rneaInParallel(self.threads, self.pool_nominal, B.NQ[:m].T, B.NV[:m].T,
                           B.NA[:m].T, B.NT[:m].T)  # fmt: skip
        return int(step(B, k, m, ACT))

    def _views(self, m: int) -> tuple[NDArray[np.float64], ...]:
        """The Fortran-ordered ``(n, m)`` views Pinocchio's batched calls read and write."""
        n, B = self.n, self.B
        rows = (B.QB, B.VB, B.TB, B.AB)
        stacked = (B.QR, self.ZR, self.ER, self.MV)
        logged = (B.LQ, B.LV, B.LA, B.TR)
        return (*(a[:m].T for a in rows), *(a[: m * n].T for a in stacked),
                *(a[:m].T for a in logged))  # fmt: skip

    def _outcome(self, r: int, wall: float) -> RunOutcome:
        """Hand run r's law state, metrics and log back to its engine; its own outcome."""
        e, B = self.engines[r], self.B
        assert e.law is not None
        e.law.buf[:] = B.S[r, : len(e.law.buf)]
        e.acc[:] = B.ACC[r]
        e.log_array = B.LOG[r, : e.log_array.shape[0]]
        e.logs = e.log_views()
        done = int(B.done[r])
        rows = -(-done // e.every)  # steps 0, every, 2 every, ... before ``done``
        return e.outcome(int(B.flags[r]), done, rows, "ok", wall)


def _rebind(engine: Engine, row: NDArray[np.float64]) -> None:
    """Make ``row`` (a copy of the engine's workspace) the engine's workspace, views and all."""
    row[:] = engine.w
    engine.bind_workspace(row)


def _logging_steps(every: NDArray[np.int64], k0: int, k1: int) -> list[bool]:
    """Which steps k0 … k1 − 1 some run logs at (k a multiple of its log_every)."""
    out = np.zeros(k1 - k0, dtype=bool)
    for e in np.unique(every):
        first = -(-k0 // int(e)) * int(e)
        out[first - k0 :: int(e)] = True
    return out.tolist()
