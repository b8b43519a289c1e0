"""Where the runs of a sweep execute: in this process, a local process pool, or Dask.

Every backend takes :class:`~tdefx_pin.sweep.worker.RunTask` objects and yields
:class:`~tdefx_pin.sweep.worker.RunOutcome` objects as runs finish (not in submission order).
Backends are context managers; leaving the ``with`` block (also by Ctrl-C or SIGTERM) cancels
what has not run and ends the workers.

A failure of the machinery is never recorded as a run's result:

- a worker process that dies while running a run (killed, out of memory, a crash in C code)
  costs only that run, which is run again on a fresh worker; a run whose worker dies on each
  of :data:`ATTEMPTS` tries becomes a ``"crashed"`` outcome (``--resume`` reruns it);
- losing the Dask scheduler raises :class:`BackendLostError`: the runs not yet recorded are left
  for ``--resume``. Dask itself reruns a run whose worker died (up to its
  ``distributed.scheduler.allowed-failures``) and then reports it ``"crashed"``.

Pool workers end with the sweep, also when the sweep process is killed (SIGKILL): on Linux
the kernel signals them when their parent dies (``PR_SET_PDEATHSIG``), and elsewhere a thread
in each worker watches its parent.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import multiprocessing
import multiprocessing.connection
import os
import re
import signal
import sys
import threading
import time
import uuid
import warnings
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from ..compile_notice import COMPILE_LOGGER
from ..exceptions import ConfigError
from ..stop import stop_requested
from ..wording import label
from .worker import RunOutcome, RunTask, install_worker_signal_handler, run_task

__all__ = [
    "ATTEMPTS",
    "BACKENDS",
    "HOLD_ENV",
    "Backend",
    "BackendLostError",
    "DaskBackend",
    "ProcessBackend",
    "SerialBackend",
    "hold",
]

log = logging.getLogger(__name__)

#: Backend names for ``--backend``.
BACKENDS: dict[str, str] = {
    "serial": "one run after the other in this process",
    "process": "a pool of local worker processes (default)",
    "batch": "runs of one robot in lock-step, one batch per worker process (compiled laws)",
    "dask": "dask.distributed: a cluster given by --scheduler, or a local cluster",
}

DASK_INSTALL = "pip install 'tdefx-pin[sweep]'"

#: How many times the process pool starts a run whose worker process dies before it records
#: the run as ``"crashed"``.
ATTEMPTS = 2

#: Test hook: with this environment variable naming a folder, each run first writes
#: ``<folder>/<run_id>-<pid>.started`` and then waits until ``<folder>/<run_id>.go`` or
#: ``<folder>/all.go`` exists, so a test can signal a worker or the sweep at a known point.
HOLD_ENV = "TDEFX_SWEEP_TEST_HOLD"

#: Seconds a stopped pool waits for its workers to exit before killing them.
STOP_WAIT_S = 5.0
#: How often the pool's wait checks the stop flag [s] (an interrupt swallowed by the code it
#: landed in, e.g. an optional import that took it for an ImportError, is not lost).
STOP_POLL_S = 0.5

_GONE = object()  # what _collect returns for a worker whose pipe closed

#: Exit code of a spawned worker that found itself re-running the sweep's own script (a
#: script that calls run_sweep without an ``if __name__ == "__main__":`` guard).
UNGUARDED_EXIT = 87


def unguarded_script(workers: str = "the sweep's worker processes") -> str:
    """What a sweep whose ``workers`` re-ran its script says (one line)."""
    return (
        f"{workers} start with spawn, which imports the script that called run_sweep again, "
        "and this script calls run_sweep at import: put the script's code under "
        '`if __name__ == "__main__":` (or use backend="serial")'
    )


#: What a sweep whose pool workers re-ran its script says.
UNGUARDED_SCRIPT = unguarded_script()


def leave_if_reimporting_main() -> None:
    """End a spawned worker quietly when it is re-running the parent's unguarded script.

    Python's ``spawn`` (and ``forkserver``) start imports the parent's ``__main__`` script
    in each worker before the worker's task arrives (``multiprocessing`` marks the process as
    still bootstrapping meanwhile); a script that calls :func:`~tdefx_pin.sweep.run_sweep`
    outside an ``if __name__ == "__main__":`` block would start a sweep in every worker. The
    worker exits with :data:`UNGUARDED_EXIT`, which the pool reports as
    :data:`UNGUARDED_SCRIPT`.
    """
    # multiprocessing's own flag (private; read with a default, so a Python without it only
    # loses the check: tests/test_s29_outside.py runs an unguarded script on each backend)
    if getattr(multiprocessing.current_process(), "_inheriting", False):
        raise SystemExit(UNGUARDED_EXIT)


class BackendLostError(RuntimeError):
    """The backend itself failed (e.g. the Dask scheduler is gone).

    The runs not yet recorded are left for ``--resume``.
    """


def _local_cluster(cluster_class: Any, workers: int) -> Any:
    """A local Dask cluster of ``workers`` one-thread processes.

    Raises:
        ConfigError: Its workers did not start. Dask's nannies spawn them, which imports the
            calling script again, so an unguarded script that calls ``run_sweep`` at import
            ends them (:func:`leave_if_reimporting_main`): the message names the guard.
    """
    try:
        with warnings.catch_warnings():
            # Its scheduler serves HTTP (no dashboard) on 8787, or on another port with a
            # UserWarning when another cluster holds that one: nobody reads that port here.
            warnings.filterwarnings("ignore", message=r"Port \d+ is already in use")
            return _new_local_cluster(cluster_class, workers)
    except RuntimeError as exc:  # distributed's "Nanny failed to start."
        why = unguarded_script("the Dask cluster's worker processes")
        did_not = f"the local Dask cluster's workers did not start ({exc})"
        raise ConfigError(f"{did_not}; {why}") from None


def _new_local_cluster(cluster_class: Any, workers: int) -> Any:
    """``cluster_class(...)`` of ``workers`` one-thread worker processes, logs silenced."""
    return cluster_class(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        # CRITICAL, not ERROR: a worker whose heartbeat meets the closing scheduler logs a
        # traceback at ERROR (seen in CI after a killed worker). What a run raised reaches
        # the sweep through its future, not the log.
        silence_logs=logging.CRITICAL,
    )


def _connect(client_class: Any, scheduler: str) -> Any:
    """A Dask client of the scheduler at ``scheduler`` (``tcp://HOST:PORT``).

    Raises:
        ConfigError: It cannot be reached, with how to start one.
    """
    try:
        return client_class(scheduler, timeout="10s")
    except (OSError, ValueError, TypeError) as exc:
        raise ConfigError(
            f"cannot connect to the Dask scheduler {scheduler!r}: {exc}. Give its address "
            "as tcp://HOST:PORT; start one with `dask scheduler` and workers with "
            "`dask worker tcp://HOST:PORT`"
        ) from None


def default_workers() -> int:
    """The machine's cores (the process pool's and the local Dask cluster's default size)."""
    return os.cpu_count() or 1


def hold(run_id: str) -> None:
    """The :data:`HOLD_ENV` test hook (does nothing unless the variable is set)."""
    folder = os.environ.get(HOLD_ENV)
    if not folder:
        return
    hold = Path(folder)
    (hold / f"{run_id}-{os.getpid()}.started").touch()
    while not ((hold / f"{run_id}.go").exists() or (hold / "all.go").exists()):
        time.sleep(0.02)


def hooked_run_task(task: RunTask) -> RunOutcome:
    """:func:`~tdefx_pin.sweep.worker.run_task` behind the :data:`HOLD_ENV` test hook."""
    hold(task.run_id)
    return run_task(task)


def leveled_run_task(task: RunTask, log_level: int) -> RunOutcome:
    """:func:`hooked_run_task` with ``tdefx_pin``'s log level set to the sweep's while it runs.

    A Dask worker (of the local cluster or reached via ``--scheduler``) is not started by the
    sweep, so the level comes with the task, as the process pool passes it to its workers
    (:func:`_worker_main`): ``tdefx-sweep`` sets ``ERROR`` (the row records a run's warnings),
    ``--debug`` ``DEBUG``. The worker's own level is restored when the last task running
    there ends (a worker may run tasks on several threads: the level is the process's).
    """
    logger = logging.getLogger("tdefx_pin")
    with _LEVELED_LOCK:
        if not _LEVELED:
            _LEVELED.append(logger.level)  # the worker's own, under the running tasks
        _LEVELED.append(log_level)
        logger.setLevel(log_level)
    try:
        return hooked_run_task(task)
    finally:
        with _LEVELED_LOCK:
            _LEVELED.remove(log_level)
            if len(_LEVELED) == 1:
                logger.setLevel(_LEVELED.pop())


#: Guards :data:`_LEVELED`: the worker's own ``tdefx_pin`` level, then each running task's.
_LEVELED_LOCK = threading.Lock()
_LEVELED: list[int] = []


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
            hold(task.run_id)
            yield run_task(task)


def _die_with_parent(parent_pid: int) -> None:
    """End this worker process as soon as ``parent_pid`` (the sweep) is gone."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            pr_set_pdeathsig = 1
            ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, int(signal.SIGKILL))
    if os.getppid() != parent_pid:  # the parent died before the line above
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="tdefx-watch-parent", daemon=True).start()


@dataclass(frozen=True)
class _Compiling:
    """A worker's word that numba started compiling its run's kernels (the notice's text)."""

    notice: str


class _NoticeToSweep(logging.Handler):
    """In a pool worker: the compile notice goes to the sweep's process, not to stderr.

    Every worker on an empty kernel cache compiles; the sweep logs the first worker's notice
    once (:meth:`ProcessBackend._collect`), where its caller shows it (``tdefx-sweep``: its
    own line) or silences it, as a run in its own process would.
    """

    def __init__(self, conn: multiprocessing.connection.Connection) -> None:
        super().__init__(logging.WARNING)
        self.conn = conn

    def emit(self, record: logging.LogRecord) -> None:
        with contextlib.suppress(OSError):
            self.conn.send(_Compiling(record.getMessage()))

    def install(self) -> None:
        """Take the notice from this process's own logging (a worker serves one sweep)."""
        logger = logging.getLogger(COMPILE_LOGGER)
        logger.setLevel(logging.WARNING)
        logger.addHandler(self)
        logger.propagate = False


def _worker_main(
    conn: multiprocessing.connection.Connection,
    parent_pid: int,
    log_level: int,
    task_fn: Callable[[RunTask], RunOutcome],
) -> None:
    """A pool worker: run each task received on ``conn`` and send its outcome back."""
    _die_with_parent(parent_pid)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a forked worker has the sweep's handler
    if hasattr(signal, "SIGHUP"):  # a closed terminal hangs up the sweep, which ends its pool
        signal.signal(signal.SIGHUP, signal.SIG_IGN)
    install_worker_signal_handler(log_level)
    _NoticeToSweep(conn).install()
    try:
        _serve(conn, task_fn)
    except KeyboardInterrupt:  # Ctrl-C or the pool's SIGTERM: the sweep reports the stop
        raise SystemExit(1) from None  # quietly: no traceback per worker


def _serve(
    conn: multiprocessing.connection.Connection, task_fn: Callable[[RunTask], RunOutcome]
) -> None:
    """Run each task received on ``conn`` and send its outcome back, until told to stop."""
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        hold(task.run_id)
        outcome = task_fn(task)
        try:
            conn.send(outcome)
        except OSError:
            return


@dataclass(eq=False)
class _Worker:
    """One pool process, its end of the pipe, and the task it is running (if any)."""

    process: Any
    conn: multiprocessing.connection.Connection
    task: RunTask | None = None


class ProcessBackend(Backend):
    """A pool of ``workers`` local processes (started with ``spawn``: no state is inherited).

    Each process runs one run at a time, so a process that dies costs only the run it held:
    that run starts again on a new process (up to :data:`ATTEMPTS` tries, then it is
    ``"crashed"``), the other runs go on untouched.

    Args:
        workers: Pool size; default: the cores.
        task_fn: What runs one task (an importable function; tests substitute it).
    """

    name = "process"
    #: What a worker sends back for one task (a subclass may run other kinds of task).
    result_type: type = RunOutcome

    def __init__(
        self, workers: int | None = None, task_fn: Callable[[RunTask], RunOutcome] = run_task
    ) -> None:
        self.task_fn = task_fn
        self.workers = workers or default_workers()
        if self.workers < 1:
            raise ConfigError(label(f"--workers must be >= 1, got {self.workers}",
                                    f"workers= must be >= 1, got {self.workers}"))  # fmt: skip
        self._ctx: Any = multiprocessing.get_context(self._start_method())
        self._pool: list[_Worker] = []
        self._most = 0  # the most workers alive at once (what describe() reports once run)
        self._aborted = False
        self._compile_said = False

    @property
    def start_method(self) -> str:
        """How this pool's workers start (``spawn``; ``fork`` for the batch backend's shards)."""
        return str(self._ctx.get_start_method())

    def _start_method(self) -> str:
        """How workers start: ``spawn``, a fresh interpreter that inherits no state."""
        return "spawn"

    def describe(self) -> str:
        """E.g. ``process (2 workers)``: its size, or once it ran the most it started at once."""
        n = self._most or self.workers
        return f"process ({n} worker{'s' if n != 1 else ''})"

    def _start_worker(self) -> _Worker:
        ours, theirs = self._ctx.Pipe()
        level = logging.getLogger("tdefx_pin").getEffectiveLevel()
        process = self._ctx.Process(
            target=_worker_main,
            args=(theirs, os.getpid(), level, self.task_fn),
            name="tdefx-sweep-worker",
            daemon=True,
        )
        process.start()
        theirs.close()
        worker = _Worker(process, ours)
        self._pool.append(worker)
        self._most = max(self._most, len(self._pool))
        return worker

    def _dispatch(self, worker: _Worker | None, task: RunTask) -> _Worker:
        """Hand ``task`` to ``worker`` (or a new one if it is gone)."""
        while True:
            if worker is None:
                worker = self._start_worker()
            try:
                worker.conn.send(task)
            except OSError:  # it died while idle
                self._discard(worker)
                worker = None
                continue
            worker.task = task
            return worker

    def _discard(self, worker: _Worker) -> None:
        """Forget a worker that died (make sure it is gone)."""
        if worker.process.is_alive():
            worker.process.kill()
        worker.process.join(1.0)
        worker.conn.close()
        self._pool.remove(worker)

    def run(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        """Yield outcomes as runs finish."""
        queue = deque(tasks)
        attempts: dict[str, int] = {}
        while queue or any(w.task is not None for w in self._pool):
            idle = [w for w in self._pool if w.task is None]
            while queue and sum(w.task is not None for w in self._pool) < self.workers:
                self._dispatch(idle.pop() if idle else None, queue.popleft())
            busy = [w for w in self._pool if w.task is not None]
            multiprocessing.connection.wait(
                [w.conn for w in busy] + [w.process.sentinel for w in busy], STOP_POLL_S
            )
            stop = stop_requested()  # a stop whose KeyboardInterrupt was swallowed
            for worker in busy:  # a run that finished is handed over, stop or not
                outcome = self._collect(worker)
                if isinstance(outcome, self.result_type):
                    yield outcome  # type: ignore[misc]  # result_type: RunOutcome or a shard's
                elif not stop and (outcome is _GONE or not worker.process.is_alive()):
                    if worker.process.exitcode == UNGUARDED_EXIT:
                        raise ConfigError(UNGUARDED_SCRIPT)
                    yield from self._lost(worker, queue, attempts)
            if stop:
                raise KeyboardInterrupt

    def _collect(self, worker: _Worker) -> RunOutcome | object | None:
        """What ``worker`` has sent: its outcome (its task is then done).

        ``None`` if it has sent nothing yet (or only the compile notice, logged here once for
        the whole pool), or ``_GONE`` if its pipe is closed (it died).
        """
        while True:  # the notice, then maybe the outcome right behind it
            try:
                if not worker.conn.poll():
                    return None
                outcome: RunOutcome = worker.conn.recv()
            except (EOFError, OSError):
                worker.process.join(STOP_WAIT_S)  # let its exit code arrive
                return _GONE
            if not isinstance(outcome, _Compiling):
                worker.task = None
                return outcome
            if not self._compile_said:
                self._compile_said = True
                logging.getLogger(COMPILE_LOGGER).warning("%s", outcome.notice)

    def _lost(
        self, worker: _Worker, queue: deque[RunTask], attempts: dict[str, int]
    ) -> Iterator[RunOutcome]:
        """``worker`` died holding a task: run it again, or give it up as ``"crashed"``."""
        task = worker.task
        assert task is not None
        code = worker.process.exitcode
        how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit {code}"
        self._discard(worker)
        attempts[task.run_id] = attempts.get(task.run_id, 0) + 1
        if attempts[task.run_id] < ATTEMPTS:
            log.warning(
                "the worker process running %s died (%s); running it again",
                task.run_id,
                how,
            )
            queue.appendleft(task)
            return
        log.warning("run %s crashed its worker process %d times", task.run_id, ATTEMPTS)
        yield _crashed(
            task,
            f"the worker process died each of the {ATTEMPTS} times this run was started "
            f"(last: {how}; e.g. out of memory or a crash in C code)",
        )

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._aborted = exc_type is not None
        self.close()

    def close(self) -> None:
        """End every worker: idle ones are asked to exit, busy ones are terminated."""
        for worker in self._pool:
            with contextlib.suppress(OSError):
                if worker.task is None:
                    worker.conn.send(None)
                else:
                    worker.process.terminate()
        deadline = time.monotonic() + (1.0 if self._aborted else STOP_WAIT_S)
        for worker in self._pool:
            worker.process.join(max(0.0, deadline - time.monotonic()))
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join(1.0)
            worker.conn.close()
        self._pool.clear()


class DaskBackend(Backend):
    """``dask.distributed``: an existing cluster (``scheduler='tcp://host:port'``) or a local one.

    The local cluster has ``workers`` processes with one thread each (the simulation holds the
    GIL); they ignore SIGHUP and SIGINT, which the sweep answers (:mod:`.dask_plugin`). On a
    real cluster every worker needs this package installed and, for a URDF robot, the file at
    the same absolute path.
    """

    name = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError as exc:
            which = label("--backend dask", 'backend="dask"')
            raise ConfigError(
                f"{which} needs dask.distributed: {DASK_INSTALL} (import failed: {exc})"
            ) from None
        self.workers = workers or default_workers()
        self.scheduler = scheduler
        self._cluster: Any = None
        if scheduler:
            self._client = _connect(Client, scheduler)
            return
        # A local cluster: no scheduler address was given, so its failure (an unguarded
        # script's, ConfigError) is never worded as a connection to one.
        self._cluster = _local_cluster(LocalCluster, self.workers)
        try:
            self._client = Client(self._cluster)
        except (OSError, ValueError, TypeError) as exc:
            self._cluster.close()
            other = label("--backend process", 'backend="process"')
            raise ConfigError(f"the local Dask cluster did not answer its client ({exc}); "
                              f"try {other}") from None  # fmt: skip
        from .dask_plugin import IgnoreTerminalStops

        self._client.register_plugin(IgnoreTerminalStops())  # as the pool's workers do

    def describe(self) -> str:
        """E.g. ``dask (tcp://127.0.0.1:8786, 2 workers)``."""
        n = len(self._client.scheduler_info().get("workers", {}))
        where = self.scheduler or "local cluster"
        return f"dask ({where}, {n} worker{'s' if n != 1 else ''})"

    def run(self, tasks: Iterable[RunTask]) -> Iterator[RunOutcome]:
        """Submit every task and yield outcomes as they complete.

        Raises:
            BackendLostError: The scheduler went away; the runs not yielded are left undone.
        """
        from dask.distributed import KilledWorker, as_completed
        from distributed.client import FutureCancelledError

        token = uuid.uuid4().hex[:8]
        level = logging.getLogger("tdefx_pin").getEffectiveLevel()  # as the pool's workers
        futures = {}
        for task in tasks:
            fut = self._client.submit(
                leveled_run_task, task, level, pure=False, key=f"tdefx-{task.run_id}-{token}"
            )
            futures[fut.key] = (fut, task)
        done = 0
        try:
            for fut in as_completed([f for f, _ in futures.values()]):
                task = futures[fut.key][1]
                try:
                    outcome = fut.result()
                except (FutureCancelledError, OSError) as exc:
                    reason = re.search(r"reason: ([\w-]+)", str(exc))
                    raise BackendLostError(
                        f"lost the Dask scheduler after {done} of {len(futures)} runs "
                        f"({reason.group(1) if reason else type(exc).__name__})"
                    ) from None
                except KilledWorker as exc:
                    outcome = _crashed(task, f"KilledWorker: {exc}")
                except Exception as exc:  # e.g. the package missing on a worker
                    outcome = _crashed(task, f"{type(exc).__name__}: {exc}")
                finally:
                    fut.release()
                done += 1
                yield outcome
        finally:
            left = [f for f, _ in futures.values() if not f.done()]
            if left and self._client.status == "running":
                # cancelling finished futures makes distributed log a traceback
                with contextlib.suppress(Exception):
                    self._client.cancel(left)

    def close(self) -> None:
        """Close the client (and the local cluster, if this backend started it).

        A local worker still inside a run when the sweep stops (Ctrl-C) cannot leave it, so its
        nanny kills it after 4 s; that is this close doing its job, logged here at debug level
        rather than as distributed's warning on the user's terminal.
        """
        with contextlib.suppress(Exception):
            self._client.close(timeout=5)
        if self._cluster is not None:
            nanny = logging.getLogger("distributed.nanny")
            nanny.addFilter(_BUSY_WORKER_KILLED)
            try:
                self._cluster.close()
            finally:
                nanny.removeFilter(_BUSY_WORKER_KILLED)


class _BusyWorkerKilled(logging.Filter):
    """The nanny's "Worker process still alive after 4.0 seconds, killing", as a debug line."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.getMessage().startswith("Worker process still alive after"):
            log.debug("dask: a local worker busy in a run at close was killed (%s)",
                      record.getMessage())  # fmt: skip
            return False
        return True


_BUSY_WORKER_KILLED = _BusyWorkerKilled()


def _crashed(task: RunTask, why: str) -> RunOutcome:
    return RunOutcome(run_id=task.run_id, status="crashed", error=why)
