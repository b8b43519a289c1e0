"""The worker side of a sweep: one run from plain data to plain data.

A :class:`RunTask` holds only picklable plain values (the robot's path or name, setting
tables, a seed); :func:`run_task` loads the robot itself — once per worker process, then from a
cache — builds the controller and runs the simulation. It never raises: any error becomes a
``"failed"`` :class:`RunOutcome` carrying the message, so one bad run cannot crash a sweep.
Pinocchio objects never cross a process boundary.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import signal
import socket
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["RunOutcome", "RunTask", "install_worker_signal_handler", "run_task"]

log = logging.getLogger(__name__)

_ROBOTS: dict[tuple[str, tuple[str, ...] | None], Any] = {}
_RUNNING = False


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs for one run, as plain data.

    Attributes:
        run_id: Id of the run in the sweep (``r0007``).
        robot: URDF path (absolute; must exist on the worker) or example-robot-data name.
        controller: Controller name.
        scenario: Scenario name.
        layers: Setting tables on top of the robot's sidecar (``controller``, ``scenario``,
            ``simulation``, optionally ``initial`` and ``reference``): the ``--config`` file,
            the common flags and this run's values, already merged.
        seed: The run's simulation seed.
        keep_series: Whether to send the logged time series back.
        reference: Generic reference kind (``tdefx-sim --reference``), or ``None``.
        lock: Joints to lock (``tdefx-sim --lock``), or ``None`` for the robot's default.
    """

    run_id: str
    robot: str
    controller: str
    scenario: str
    layers: dict[str, dict[str, Any]]
    seed: int
    keep_series: bool = False
    reference: str | None = None
    lock: tuple[str, ...] | None = None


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
        initial_error: max_i |ε_i(0)| [rad], the largest initial tracking error.
        worker: ``host:pid`` of the process that ran it.
        wall_time_s: Wall time of the whole task in the worker, loading included [s].
    """

    run_id: str
    status: str
    summary: dict[str, Any] | None = None
    arrays: dict[str, np.ndarray] | None = None
    error: str | None = None
    initial_error: float | None = None
    worker: str = ""
    wall_time_s: float = 0.0


def _robot(spec: str, lock: tuple[str, ...] | None) -> Any:
    """Load ``spec`` once per process (the Pinocchio model stays in this process)."""
    robot = _ROBOTS.get((spec, lock))
    if robot is None:
        from ..robot import load_robot

        robot = _ROBOTS[spec, lock] = load_robot(spec, lock=lock)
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


def run_task(task: RunTask) -> RunOutcome:
    """Run one simulation; never raises (errors become a ``"failed"`` outcome)."""
    global _RUNNING
    start = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        from ..controllers import build_controller, controller_params, load_controller_class
        from ..settings import SimulationSettings
        from ..simulator import simulate
        from ..toml_files import merge

        base = _robot(task.robot, task.lock)
        layers = merge(base.settings, task.layers)
        robot = dataclasses.replace(
            base, settings={k: v for k, v in layers.items() if k != "robot"}
        )
        # Sidecar and sweep layers stay separate tables so a varied plain key (``mu1``) wins
        # over the sidecar's ``[controller.NAME]`` sub-table, as in tdefx-sim.
        cls = load_controller_class(task.controller)
        params = controller_params(
            cls, base.settings.get("controller", {}), task.layers.get("controller", {})
        )
        controller = build_controller(cls, params, robot, task.reference)
        settings = SimulationSettings().updated(
            **{**layers.get("simulation", {}), "seed": task.seed}
        )
        _RUNNING = True
        try:
            result = simulate(robot, controller, task.scenario, settings, reference=task.reference)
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
