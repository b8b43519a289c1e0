"""Where the runs of a sweep execute: in this process, a local process pool, or Dask.

Every backend takes :class:`~tdefx_pin.sweep.worker.RunTask` objects and yields
:class:`~tdefx_pin.sweep.worker.RunOutcome` objects as runs finish (not in submission order).
A run that crashes its worker process becomes a ``"failed"`` outcome, never an exception.
Backends are context managers; leaving the ``with`` block (also by Ctrl-C) cancels what has
not run and releases the workers.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import uuid
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from types import TracebackType
from typing import Any

from ..exceptions import ConfigError, unknown_choice
from .worker import RunOutcome, RunTask, install_worker_signal_handler, run_task

__all__ = ["BACKENDS", "Backend", "DaskBackend", "ProcessBackend", "SerialBackend", "make_backend"]

log = logging.getLogger(__name__)

#: Backend names for ``--backend``.
BACKENDS: dict[str, str] = {
    "serial": "one run after the other in this process",
    "process": "a pool of local worker processes (default)",
    "dask": "dask.distributed: a cluster given by --scheduler, or a local cluster",
}

DASK_INSTALL = "pip install 'tdefx-pin[sweep]'"


def default_workers() -> int:
    """The machine's cores (the process pool's and the local Dask cluster's default size)."""
    return os.cpu_count() or 1


class Backend:
    """Base class: a context manager with :meth:`run`."""

    name = ""

    def __enter__(self) -> Backend:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Release workers; runs not finished are abandoned."""

    def describe(self) -> str:
        """One line for the console and ``sweep.json``."""
        return self.name

    def run(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        """Yield the outcome of every task as it finishes."""
        raise NotImplementedError


class SerialBackend(Backend):
    """Runs in this process, in order (debugging, tiny sweeps, the reference for tests)."""

    name = "serial"

    def run(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        """Yield outcomes in task order."""
        for task in tasks:
            yield run_task(task)


class ProcessBackend(Backend):
    """A pool of ``workers`` local processes (started with ``spawn``: no state is inherited).

    At most ``workers`` runs are in flight, so a worker process that dies takes down only the
    runs it and its siblings were running: those become ``"failed"`` rows, the pool is
    restarted, and the sweep goes on.

    Args:
        workers: Pool size; default: the cores.
        task_fn: What runs one task (an importable function; tests substitute it).
    """

    name = "process"

    def __init__(
        self, workers: int | None = None, task_fn: Callable[[RunTask], RunOutcome] = run_task
    ) -> None:
        self.task_fn = task_fn
        self.workers = workers or default_workers()
        if self.workers < 1:
            raise ConfigError(f"--workers must be >= 1, got {self.workers}")
        self._pool: ProcessPoolExecutor | None = None

    def describe(self) -> str:
        """E.g. ``process (2 workers)``."""
        return f"process ({self.workers} worker{'s' if self.workers != 1 else ''})"

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=install_worker_signal_handler,
            initargs=(logging.getLogger("tdefx_pin").getEffectiveLevel(),),
        )

    def run(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        """Yield outcomes as runs finish."""
        queue = list(tasks)
        queue.reverse()
        pending: dict[Future[RunOutcome], RunTask] = {}
        self._pool = self._new_pool()
        while queue or pending:
            while queue and len(pending) < self.workers:
                task = queue.pop()
                pending[self._pool.submit(self.task_fn, task)] = task
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            broken = False
            for fut in done:
                task = pending.pop(fut)
                try:
                    yield fut.result()
                except BrokenProcessPool:
                    broken = True
                    yield _crashed(
                        task,
                        "a worker process died while running this run or one "
                        "beside it (e.g. out of memory or a crash in C code)",
                    )
            if broken:
                for fut, task in list(pending.items()):
                    fut.cancel()
                    yield _crashed(task, "a worker process died while this run was in flight")
                pending.clear()
                self._pool.shutdown(wait=True, cancel_futures=True)
                log.warning("process pool broke; starting a new one for the remaining runs")
                self._pool = self._new_pool()

    def close(self) -> None:
        """Cancel queued runs and wait for the workers to exit."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskBackend(Backend):
    """``dask.distributed``: an existing cluster (``scheduler='tcp://host:port'``) or a local one.

    The local cluster has ``workers`` processes with one thread each (the simulation holds the
    GIL). On a real cluster every worker needs this package installed and, for a URDF robot,
    the file at the same absolute path.
    """

    name = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError as exc:
            raise ConfigError(
                f"--backend dask needs dask.distributed: {DASK_INSTALL} (import failed: {exc})"
            ) from None
        self.workers = workers or default_workers()
        self.scheduler = scheduler
        self._cluster: Any = None
        try:
            if scheduler:
                self._client = Client(scheduler, timeout="10s")
            else:
                self._cluster = LocalCluster(
                    n_workers=self.workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
                self._client = Client(self._cluster)
        except OSError as exc:
            raise ConfigError(
                f"cannot connect to the Dask scheduler {scheduler!r}: {exc}. Start one with "
                "`dask scheduler` and workers with `dask worker tcp://HOST:PORT`"
            ) from None

    def describe(self) -> str:
        """E.g. ``dask (tcp://127.0.0.1:8786, 2 workers)``."""
        n = len(self._client.scheduler_info().get("workers", {}))
        where = self.scheduler or "local cluster"
        return f"dask ({where}, {n} worker{'s' if n != 1 else ''})"

    def run(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        """Submit every task and yield outcomes as they complete."""
        from dask.distributed import as_completed

        token = uuid.uuid4().hex[:8]
        futures = {}
        for task in tasks:
            fut = self._client.submit(
                run_task, task, pure=False, key=f"tdefx-{task.run_id}-{token}"
            )
            futures[fut.key] = (fut, task)
        try:
            for fut in as_completed([f for f, _ in futures.values()]):
                task = futures[fut.key][1]
                try:
                    yield fut.result()
                except Exception as exc:  # e.g. KilledWorker, or the package missing there
                    yield _crashed(task, f"{type(exc).__name__}: {exc}")
                finally:
                    fut.release()
        finally:
            left = [f for f, _ in futures.values() if not f.done()]
            if left:  # cancelling finished futures makes distributed log a traceback
                self._client.cancel(left)

    def close(self) -> None:
        """Close the client (and the local cluster, if this backend started it)."""
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def _crashed(task: RunTask, why: str) -> RunOutcome:
    return RunOutcome(run_id=task.run_id, status="failed", error=why)


def make_backend(name: str, workers: int | None = None, scheduler: str | None = None) -> Backend:
    """Build the backend called ``name`` (see :data:`BACKENDS`)."""
    if name not in BACKENDS:
        raise ConfigError(unknown_choice("backend", name, BACKENDS))
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {workers}")
    if scheduler and name != "dask":
        raise ConfigError("--scheduler is for --backend dask")
    if name == "serial":
        return SerialBackend()
    if name == "process":
        return ProcessBackend(workers)
    return DaskBackend(workers, scheduler)
