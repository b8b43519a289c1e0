"""The ``batch`` sweep backend: runs of one robot advanced in lock-step, one batch per process.

A sweep's runs are cut into shards, one per worker (``--workers``, default 1) and at most
:data:`MAX_BATCH` runs each. With more than one worker the shards run in worker processes,
forked from the sweep's process (after it has loaded the robot and the compiled kernels once)
where that process runs no other thread, else spawned. A shard prepares each of its runs
exactly as :func:`tdefx_pin.spec.run_spec` does (same specification, same objects, same
initial state), then advances every run that the compiled loop supports, and that shares the
shard's robot, together in one
:class:`~tdefx_pin.engine.batch.BatchLoop`: Pinocchio's ``ModelPool`` + ``abaInParallel`` for
the dynamics of all runs at once and one compiled call per stage over all of them. Each run is
then scored and summarised on its own, as the other backends do, so its row is the same (same
seed, same numbers, to the rounding of Pinocchio's batched calls). A run that diverges drops
out of its batch and keeps its rows.

Runs that cannot batch (:func:`tdefx_pin.engine.batch.batchable`) — a plugin law, a payload
that switches the model, substeps, a continuous joint, or the kernels running as plain
Python (``TDEFX_PIN_FAST=0``, no numba) — run on the process backend once the batches are
done; one log line per reason says how many.

Timing columns: a batched run's ``wall_time_s`` (control loop) is its share of its batch's
loop time, in proportion to its control steps; ``task_time_s`` adds its own preparation and
scoring. Their sum over the runs of a batch is the batch's time.
"""

from __future__ import annotations

import itertools
import logging
import multiprocessing
import os
import socket
import threading
import time
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .backends import ATTEMPTS, Backend, ProcessBackend, hold
from .worker import RunOutcome, RunTask, spec_robot

__all__ = [
    "MAX_BATCH",
    "BatchBackend",
    "BatchShard",
    "ShardResult",
    "iter_shard",
    "prepare_engine",
    "run_shard",
]

log = logging.getLogger(__name__)
#: ``extra=`` of a warning about how the sweep runs, not about its results (the rows are the
#: same either way): ``tdefx-sweep --quiet`` leaves such a note out.
ROUTINE = {"routine": True}

#: Most runs in one lock-step batch.
MAX_BATCH = 256
#: Log memory one batch may hold [bytes]; longer runs make smaller batches.
BATCH_LOG_BYTES = 512 * 2**20


@dataclass(frozen=True)
class BatchShard:
    """The runs one worker advances (in batches of one robot each).

    Attributes:
        run_id: A name for messages (``r0000..r0031``).
        tasks: The runs.
        threads: Threads of Pinocchio's batched calls.
    """

    run_id: str
    tasks: tuple[RunTask, ...]
    threads: int = 1


@dataclass
class ShardResult:
    """What a shard hands back: outcomes of the runs it ran, and the runs it could not batch."""

    outcomes: list[RunOutcome] = field(default_factory=list)
    deferred: list[tuple[RunTask, str]] = field(default_factory=list)


@dataclass
class _Member:
    """One prepared run of a batch."""

    task: RunTask
    spec: Any  # RunSpec
    run: Any  # tdefx_pin.simulator.PreparedRun
    engine: Any  # tdefx_pin.engine.runner.Engine
    seconds: float  # preparation time [s]


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _failed(task: RunTask, exc: Exception, seconds: float) -> RunOutcome:
    """A run whose own input failed (as :func:`~tdefx_pin.sweep.worker.run_task` records it)."""
    log.warning("run %s failed: %s: %s", task.run_id, type(exc).__name__, exc)
    return RunOutcome(run_id=task.run_id, status="failed", error=f"{type(exc).__name__}: {exc}",
                      worker=_worker_name(), wall_time_s=seconds)  # fmt: skip


def prepare_engine(spec: Any, robot: Any) -> tuple[Any, Any]:
    """``(run, engine)``: the run of ``spec`` prepared and its engine, not run yet.

    Built as :func:`tdefx_pin.simulator.run_spec` builds them
    (:func:`tdefx_pin.simulator.prepare_run`, :func:`tdefx_pin.simulator.make_engine`).
    """
    from ..simulator import make_engine, prepare_run

    run = prepare_run(spec, robot)
    return run, make_engine(run)


def _prepare(task: RunTask) -> _Member | str:
    """Prepare ``task`` as ``run_spec`` would; the member, or why it cannot batch.

    Raises:
        Exception: The run's own input is bad (recorded as a failed run).
    """
    from ..engine.batch import batchable
    from ..engine.jit import compiled
    from ..spec import RunSpec
    from ..spec.data import TRUSTED_DATA

    start = time.perf_counter()
    if not compiled():
        return "the kernels run as plain Python (TDEFX_PIN_FAST=0 or no numba)"
    spec = RunSpec.from_dict(task.spec, allow_plugin=TRUSTED_DATA)  # planned from the caller's
    run, engine = prepare_engine(spec, spec_robot(spec))
    why = batchable(engine)
    if why is not None:
        return why
    return _Member(task, spec, run, engine, time.perf_counter() - start)


def _finish(member: _Member, outcome: Any, batch: dict[str, Any]) -> RunOutcome:
    """Score and summarise one batched run as ``simulate`` does after its engine ran.

    ``outcome.wall`` is the run's share of the batch's loop time [s]; ``batch`` (its size,
    loop time and run-steps) goes to ``summary["batch"]``, so the summary says how the share
    came about.
    """
    from ..simulator import finish

    start = time.perf_counter()
    result = finish(member.run, outcome)
    result.summary["batch"] = batch
    err = result.arrays["error"]
    return RunOutcome(
        run_id=member.task.run_id,
        status=result.status,
        summary=result.summary,
        arrays=result.arrays if member.task.keep_series else None,
        initial_error=float(np.max(np.abs(err[0]))) if len(err) else None,
        worker=_worker_name(),
        wall_time_s=member.seconds + outcome.wall + time.perf_counter() - start,
    )


def _batch_size(member: _Member) -> int:
    """How many runs like ``member`` one batch may hold (:data:`BATCH_LOG_BYTES`).

    A batched run holds its log twice until the batch ends (its engine's and the batch's).
    """
    per_run = 2 * member.engine.log_array.nbytes + member.engine.w.nbytes
    return max(1, min(MAX_BATCH, BATCH_LOG_BYTES // max(per_run, 1)))


#: Whether this process ran Pinocchio's batched calls on several threads (an OpenMP pool,
#: which a forked child must not inherit: :meth:`_ShardPool._start_method`).
_THREADED: list[bool] = []


def _run_batch(members: Sequence[_Member], threads: int) -> list[RunOutcome]:
    """Advance ``members`` (one robot) in lock-step; score each."""
    from ..engine.batch import BatchLoop

    if threads > 1:
        _THREADED.append(True)
    res = BatchLoop([m.engine for m in members], threads).run()
    log.info("batch of %d runs: %d run-steps in %.3f s (%.0f run-steps/s)", len(members),
             res.run_steps, res.wall, res.run_steps / max(res.wall, 1e-9))  # fmt: skip
    batch = {"runs": len(members), "wall_time_s": res.wall, "run_steps": res.run_steps}
    return [_finish(m, out, batch) for m, out in zip(members, res.outcomes, strict=True)]


def iter_shard(shard: BatchShard, deferred: list[tuple[RunTask, str]]) -> Iterator[RunOutcome]:
    """Prepare the shard's runs and advance the batchable ones in lock-step, batch by batch.

    Yields each batch's outcomes as that batch ends (and a run's own bad input, as a
    ``"failed"`` outcome, at once), so that a stop in a later batch keeps the rows of the
    earlier ones. The runs it cannot batch go to ``deferred`` with the reason.
    """
    from ..engine.jit import notice_compiles

    with notice_compiles(_say_compiling):  # the batch's own notice, as a run says its own
        yield from _shard_outcomes(shard, deferred)


def _say_compiling() -> None:
    """Say the batch's compile notice, with the batch path's own cost.

    :data:`~tdefx_pin.compile_notice.BATCH_COMPILE_NOTICE`, a WARNING of ``tdefx_pin.compile``
    as a run says its own.
    """
    from ..compile_notice import BATCH_COMPILE_NOTICE
    from ..simulator import compile_log

    compile_log.warning(BATCH_COMPILE_NOTICE)


def _shard_outcomes(shard: BatchShard, deferred: list[tuple[RunTask, str]]) -> Iterator[RunOutcome]:
    """:func:`iter_shard` without its compile notice."""
    from ..engine.batch import batch_key

    groups: dict[Any, list[_Member]] = {}
    for task in shard.tasks:
        start = time.perf_counter()
        try:
            member = _prepare(task)
        except Exception as exc:  # a sweep records every failure of a run as a row
            yield _failed(task, exc, time.perf_counter() - start)
            continue
        if isinstance(member, str):
            deferred.append((task, member))
            continue
        group = groups.setdefault(batch_key(member.engine), [])  # robot, law kind, nominal
        group.append(member)
        if len(group) >= _batch_size(member):
            yield from _run_batch(group, shard.threads)
            group.clear()
    for group in groups.values():
        if group:
            yield from _run_batch(group, shard.threads)


def run_shard(shard: BatchShard) -> ShardResult:
    """:func:`iter_shard` as one result (what a pool worker sends back).

    Never raises for a run's own bad input (that run becomes a ``"failed"`` outcome).
    """
    result = ShardResult()
    result.outcomes = list(iter_shard(shard, result.deferred))
    return result


def _warm_parent(task: RunTask) -> None:
    """Load ``task``'s robot and the batch's compiled kernels here, for forked workers."""
    from ..engine.batch import BatchLoop
    from ..engine.jit import notice_compiles

    with notice_compiles(_say_compiling):
        try:
            member = _prepare(task)
        except Exception:  # the run's own bad input: its shard records it as a failed row
            return
        if isinstance(member, _Member):
            BatchLoop([member.engine])  # its warm-up loads the kernels; it does not run


class _ShardPool(ProcessBackend):
    """The process pool with one :class:`BatchShard` per task.

    A shard whose worker dies is run again, then handed back whole for the process backend
    (one run per worker process, which isolates the run that crashes).
    """

    result_type = ShardResult

    def _start_method(self) -> str:
        """``fork`` where this process runs no other thread (none can hold a lock), else spawn.

        Other threads: Python's (``threading``), and an OpenMP pool left by batched calls
        run here on several threads (``threads`` > 1), which ``threading`` does not see.

        A forked worker starts with what :func:`_warm_parent` loaded here (the robot, the
        compiled kernels): ~0.05 s instead of ~1.5 s of CPU for a spawned interpreter that
        imports Pinocchio, validates the URDF and loads the kernels, once per worker.
        """
        alone = threading.active_count() == 1 and not _THREADED
        if alone and "fork" in multiprocessing.get_all_start_methods():
            return "fork"
        return "spawn"

    def _lost(self, worker: Any, queue: Any, attempts: dict[str, int]) -> Iterator[Any]:
        shard = worker.task
        code = worker.process.exitcode
        self._discard(worker)
        attempts[shard.run_id] = attempts.get(shard.run_id, 0) + 1
        if attempts[shard.run_id] < ATTEMPTS:
            log.warning("the worker running the batch %s died (exit %s); running it again",
                        shard.run_id, code)  # fmt: skip
            queue.appendleft(shard)
            return
        why = f"its batch worker died {ATTEMPTS} times (exit {code})"
        yield ShardResult(deferred=[(t, why) for t in shard.tasks])


def _shards(tasks: Sequence[RunTask], count: int, threads: int) -> list[BatchShard]:
    """Cut ``tasks`` into ``count`` shards of consecutive runs (about equal sizes).

    More shards where ``count`` would give one more than :data:`MAX_BATCH` runs: a worker
    sends a shard's rows back when the whole shard ends, so a stop loses at most one batch
    per worker.
    """
    count = max(1, min(max(count, -(-len(tasks) // MAX_BATCH)), len(tasks)))
    bounds = np.linspace(0, len(tasks), count + 1).round().astype(int)
    out = []
    for a, b in itertools.pairwise(bounds.tolist()):
        part = tuple(tasks[a:b])
        if part:
            name = part[0].run_id if len(part) == 1 else f"{part[0].run_id}..{part[-1].run_id}"
            out.append(BatchShard(name, part, threads))
    return out


class BatchBackend(Backend):
    """Lock-step batches of runs of one robot: one shard of the runs per worker process.

    Args:
        workers: Worker processes, each advancing its shard of the runs in lock-step; default
            1: every run in one batch in this process.
        threads: Threads of Pinocchio's batched calls in each worker.
    """

    name = "batch"

    def __init__(self, workers: int | None = None, threads: int = 1) -> None:
        self.workers = workers or 1
        self.threads = threads

    def describe(self) -> str:
        """E.g. ``batch (2 workers)``."""
        return f"batch ({self.workers} worker{'s' if self.workers != 1 else ''})"

    def run(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        """Yield outcomes: each shard's batched runs as the shard ends, then the deferred."""
        shards = _shards(list(tasks), self.workers, self.threads)
        deferred: list[tuple[RunTask, str]] = []
        if self.workers == 1 or len(shards) <= 1:
            for shard in shards:
                hold(shard.run_id)
                yield from iter_shard(shard, deferred)
        else:
            pool_fn: Any = run_shard  # the pool runs shards here, not single runs
            pool = _ShardPool(min(self.workers, len(shards)), task_fn=pool_fn)
            with pool:
                if pool.start_method == "fork":
                    _warm_parent(shards[0].tasks[0])
                shard_results: Any = pool.run(shards)  # type: ignore[arg-type]
                for res in shard_results:
                    deferred += res.deferred
                    yield from res.outcomes
        if not deferred:
            return
        for why, count in Counter(why for _, why in deferred).items():
            log.warning("%d run%s not batched (%s): on the process backend", count,
                        "" if count == 1 else "s", why, extra=ROUTINE)  # fmt: skip
        with ProcessBackend(self.workers) as fallback:
            yield from fallback.run([t for t, _ in deferred])
