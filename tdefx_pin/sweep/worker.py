"""The worker side of a sweep: one run from plain data to plain data.

A :class:`RunTask` holds the run's resolved :class:`~tdefx_pin.spec.RunSpec` as plain data
(``RunSpec.to_dict()``); :func:`run_task` loads the robot the spec names — once per worker
process, then from a cache — and runs :func:`tdefx_pin.spec.run_spec`. No setting is looked up
or layered here: the worker runs what the planner resolved and the row reports. It never
raises: any error becomes a ``"failed"`` :class:`RunOutcome` carrying the message, so one bad
run cannot crash a sweep. Pinocchio objects never cross a process boundary.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import socket
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import RunInterrupted

__all__ = ["RunOutcome", "RunTask", "install_worker_signal_handler", "run_task", "spec_robot"]

log = logging.getLogger(__name__)

_ROBOTS: dict[Any, Any] = {}
_RUNNING = False


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs for one run, as plain data.

    Attributes:
        run_id: Id of the run in the sweep (``r0007``).
        spec: The run's :class:`~tdefx_pin.spec.RunSpec` as ``to_dict()`` data (its robot
            source is an absolute URDF path, which must exist on the worker, or a name).
        keep_series: Whether to send the logged time series back.
        command_line: The sweep runs from ``tdefx-sweep``: the run's messages name its flags
            (``--debug``), as they do in the sweep's own process.
    """

    run_id: str
    spec: dict[str, Any]
    keep_series: bool = False
    command_line: bool = False


@dataclass
class RunOutcome:
    """What comes back from a worker.

    Attributes:
        run_id: Id of the run.
        status: ``"ok"``, ``"diverged"``, ``"interrupted"`` (from the simulation) or
            ``"failed"`` (an exception; see ``error``).
        summary: The run's ``summary.json`` content, or ``None`` if it failed.
        arrays: Logged time series when asked for, else ``None``.
        error: ``"ExceptionType: message"`` of a failed run.
        initial_error: ``max_i |ε_i(0)|`` [rad], the largest initial tracking error.
        worker: ``host:pid`` of the process that ran it.
        wall_time_s: Wall time of the whole task in the worker, loading included [s].
        stopped: A stop (Ctrl-C, SIGTERM) came after the run's last step, while it was
            scored: the run is complete and recorded, then the sweep stops.
    """

    run_id: str
    status: str
    summary: dict[str, Any] | None = None
    arrays: dict[str, np.ndarray] | None = None
    error: str | None = None
    initial_error: float | None = None
    worker: str = ""
    wall_time_s: float = 0.0
    stopped: bool = False


def spec_robot(spec: Any) -> Any:
    """Load the arm of ``spec`` once per process (the Pinocchio model stays in this process)."""
    robot = _ROBOTS.get(spec.robot)
    if robot is None:
        from ..spec import load_spec_robot

        robot = _ROBOTS[spec.robot] = load_spec_robot(spec)
    return robot


def _on_sigint(signum: int, frame: Any) -> None:
    """Ctrl-C stops a running simulation (which keeps its rows); an idle worker ignores it."""
    if _RUNNING:
        raise KeyboardInterrupt


def install_worker_signal_handler(log_level: int | None = None) -> None:
    """Initializer of pool workers: Ctrl-C as in :func:`_on_sigint`; the parent's log level."""
    signal.signal(signal.SIGINT, _on_sigint)
    if log_level is not None:
        logging.getLogger("tdefx_pin").setLevel(log_level)


def _wording(command_line: bool) -> contextlib.AbstractContextManager[None]:
    """The run's messages worded as in the sweep's process (a worker process starts without)."""
    from ..wording import command_line_wording

    return command_line_wording() if command_line else contextlib.nullcontext()


def run_task(task: RunTask) -> RunOutcome:
    """Run one simulation; never raises (errors become a ``"failed"`` outcome)."""
    global _RUNNING
    start = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        from ..simulator import run_spec, sweep_run
        from ..spec import RunSpec
        from ..spec.data import TRUSTED_DATA

        # planned in the sweep's own process from its caller's arguments (runner.plan_sweep)
        spec = RunSpec.from_dict(task.spec, allow_plugin=TRUSTED_DATA)
        robot = spec_robot(spec)
        _RUNNING, stopped = True, False
        try:
            with _wording(task.command_line), sweep_run(task.keep_series):
                result = run_spec(spec, robot)
        except RunInterrupted as stop:  # an "interrupted" outcome: the sweep stops on it
            if stop.result is None:  # stopped while prepared: no row, the stop goes on up
                raise
            result, stopped = stop.result, True  # a complete result (scored): a row, then stop
        finally:
            _RUNNING = False
        err = result.arrays["error"]
        initial = float(np.max(np.abs(err[0]))) if len(err) else None
        return RunOutcome(
            run_id=task.run_id,
            status=result.status,
            summary=result.summary,
            arrays=result.arrays if task.keep_series else None,
            initial_error=initial,
            worker=worker,
            wall_time_s=time.perf_counter() - start,
            stopped=stopped,
        )
    except Exception as exc:  # a sweep records every failure as a row
        log.warning("run %s failed: %s: %s", task.run_id, type(exc).__name__, exc)
        return RunOutcome(
            run_id=task.run_id,
            status="failed",
            error=f"{type(exc).__name__}: {exc}",
            worker=worker,
            wall_time_s=time.perf_counter() - start,
        )
