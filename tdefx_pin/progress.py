"""Progress of runs, comparisons and sweeps: one report type, one callback signature.

Every long call (:func:`tdefx_pin.simulate`, :func:`tdefx_pin.compare`,
:func:`tdefx_pin.sweep.run_sweep`) takes ``progress``, a callable that receives one
:class:`Progress` now and then. :class:`TqdmProgress` is a ready-made one that draws a
``tqdm`` bar (a widget in a notebook with ipywidgets installed, else a text bar)::

    bar = tp.TqdmProgress()
    tp.simulate(robot, ctrl, progress=bar)
    bar.close()
"""

from __future__ import annotations

import importlib.util as importlib_util
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Progress", "ProgressCallback", "TqdmProgress"]


@dataclass(frozen=True)
class Progress:
    """One progress report.

    Attributes:
        task: What is running: a run's controller name, or ``"sweep"``.
        done: Units done so far.
        total: Units in all.
        unit: ``"step"`` (control steps of a run) or ``"run"`` (runs of a sweep).
        stage: ``"preparing"`` (the loop's kernels load), ``"compiling"`` (numba compiles
            them: once per machine and after an update, tens of seconds; reported only when
            it really happens), ``"running"`` or ``"done"``.
        counts: For a sweep, the runs recorded so far by status.
    """

    task: str
    done: int
    total: int
    unit: str = "step"
    stage: str = "running"
    counts: Mapping[str, int] = field(default_factory=dict)


#: The signature of every ``progress`` argument.
ProgressCallback = Callable[[Progress], None]


def step_reporter(
    progress: ProgressCallback | None, task: str
) -> Callable[[int, int], None] | None:
    """Adapt ``progress`` to the loops' ``(done, total)`` calls for one run's steps."""
    if progress is None:
        return None
    return lambda done, total: progress(Progress(task, done, total, "step"))


def tqdm_class() -> Any:
    """``tqdm.auto.tqdm`` (a widget in a notebook) when ipywidgets is there, else a text bar.

    Without ipywidgets, ``tqdm.auto`` in a notebook warns ("IProgress not found") into the
    cell and falls back to text anyway; the text bar is taken directly instead.
    """
    if importlib_util.find_spec("ipywidgets") is None:
        from tqdm.std import tqdm
    else:
        from tqdm.auto import tqdm
    return tqdm


#: ``tqdm`` keywords a :class:`TqdmProgress` sets itself for each task's bar.
_PER_TASK = ("total", "unit", "desc")


def _check_tqdm_kwargs(kwargs: Mapping[str, Any]) -> None:
    """Refuse a keyword ``tqdm`` would refuse when the first bar is drawn (mid-run)."""
    import inspect

    from tqdm.std import tqdm

    from .exceptions import ConfigError, unknown_choice

    taken = set(inspect.signature(tqdm.__init__).parameters) - {"self", "iterable", "kwargs"}
    valid = (taken | {"display"}) - set(_PER_TASK)  # display: the notebook bar's own
    for key in kwargs:
        if key in _PER_TASK:
            raise ConfigError(f"TqdmProgress sets {key}= itself for each task's bar; drop it")
        if key not in valid:
            raise ConfigError(unknown_choice("tqdm argument of TqdmProgress", key, valid))


class TqdmProgress:
    """A :data:`ProgressCallback` that draws one ``tqdm`` bar per task.

    In a notebook the bar is a widget when ipywidgets is installed (``tqdm.auto``), else a
    text bar (:func:`tqdm_class`).

    Args:
        delay: Seconds before a bar appears (short runs show none).
        leave: Keep finished bars on screen.
        **tqdm_kwargs: Passed to ``tqdm`` (e.g. ``file=``, ``disable=``); checked here, not
            when the first bar is drawn mid-run.

    Raises:
        ConfigError: A keyword ``tqdm`` does not take, or one set per task (``total``,
            ``unit``, ``desc``).
    """

    def __init__(self, delay: float = 2.0, leave: bool = False, **tqdm_kwargs: Any) -> None:
        _check_tqdm_kwargs(tqdm_kwargs)
        self._kwargs = {"delay": delay, "leave": leave, "dynamic_ncols": True, **tqdm_kwargs}
        self._bars: dict[str, Any] = {}
        self._finished: set[str] = set()  # tasks whose bar closed at their total, before "done"

    def __call__(self, report: Progress) -> None:
        """Draw ``report`` on its task's bar (created on the first report of a task).

        A bar closes when its task reaches its total or reports ``"done"``; the ``"done"``
        report that follows a finished task's last step draws nothing (no second bar).
        """
        if report.task in self._finished:
            self._finished.discard(report.task)
            if report.stage == "done":
                return
        bar = self._bars.get(report.task)
        if bar is None:
            tqdm = tqdm_class()
            # no monitor thread: a sweep forks its batch workers only from a process that
            # runs no other thread (tdefx_pin.sweep.batch), and the bars here never stall
            tqdm.monitor_interval = 0
            bar = self._bars[report.task] = tqdm(
                total=report.total, unit=report.unit, desc=report.task, **self._kwargs
            )
        if report.stage == "compiling":
            bar.set_description_str(f"{report.task}: compiling kernels (first run on a machine)")
            bar.refresh()  # shown now, not after the bar's delay: the compile is the wait
        elif report.stage == "running":
            bar.set_description_str(report.task)
        if report.counts:
            bar.set_postfix(dict(report.counts), refresh=False)
        bar.update(report.done - bar.n)
        if report.stage == "done" or report.done >= report.total:
            bar.close()
            del self._bars[report.task]
            if report.stage != "done":
                self._finished.add(report.task)

    def close(self) -> None:
        """Close every bar still open (e.g. after Ctrl-C)."""
        for bar in self._bars.values():
            bar.close()
        self._bars.clear()
        self._finished.clear()
