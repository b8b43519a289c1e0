"""Follow-ups of a read-only review of this stop's fixes, each failing before its fix.

- A ``runs/`` folder that cannot be searched made ``--resume`` (and its dry run) die on a
  ``PermissionError`` traceback in the new planted-link check; the check leaves it to the
  writes, as before.
- Overlays found reference lines by their label: a result labelled "reference run" was taken
  for a reference (and could be lengthened as one). Reference lines carry a gid.
- The Dask workers' log level was set and restored per task: two tasks on two threads of one
  worker restored it under each other. It is restored when the last running task ends.
"""

from __future__ import annotations

import logging
import threading

import matplotlib
import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.sweep import backends, files

matplotlib.use("Agg")


def test_a_runs_folder_that_cannot_be_searched_is_left_to_the_writes(tmp_path, monkeypatch):
    runs = tmp_path / "runs"
    runs.mkdir()
    real = files.os.lstat

    def lstat(path, *a, **kw):
        if str(path).startswith(str(runs) + "/"):
            raise PermissionError(13, "Permission denied", str(path))
        return real(path, *a, **kw)

    monkeypatch.setattr(files.os, "lstat", lstat)
    files.check_own_dirs(runs, ["r0000", "r0001"])  # no traceback, nothing refused


def test_a_planted_run_folder_is_still_refused(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "r0001").symlink_to(tmp_path)
    with pytest.raises(tp.ConfigError, match="r0001 is a symbolic link"):
        files.check_own_dirs(runs, ["r0000", "r0001"])


def test_a_result_labelled_reference_is_not_taken_for_a_reference():
    robot = tp.load_robot("two_link")
    a = tp.simulate(robot, tp.TDC(), duration=0.05)
    b = tp.simulate(robot, tp.TDC(), duration=0.1)  # the same reference, longer
    plot = a.plot(panels=("q",), joints=["joint1"], label="reference run")
    b.plot(panels=("q",), joints=["joint1"], ax=plot.axes, label="again")
    ax = plot.axes.flat[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels == ["reference", "reference run", "again"], labels
    mine = ax.get_lines()[1]
    np.testing.assert_array_equal(mine.get_ydata(), a.arrays["q"][:, 0])  # not lengthened
    assert ax.get_lines()[2].get_color() != mine.get_color()  # two results, two colours
    ref = ax.get_lines()[0]
    np.testing.assert_array_equal(ref.get_xdata(), b.t)  # the reference lengthened to b's end
    matplotlib.pyplot.close("all")


def test_the_workers_level_is_restored_when_the_last_running_task_ends(monkeypatch):
    logger = logging.getLogger("tdefx_pin")
    monkeypatch.setattr(logger, "level", logging.WARNING)
    first_in, second_in, first_out = threading.Event(), threading.Event(), threading.Event()
    seen: dict[str, int] = {}

    def task(name):
        if name == "first":
            first_in.set()
            second_in.wait(10)
            seen["first"] = logger.level
            return "first"
        second_in.set()
        first_out.wait(10)
        seen["second, after the first ended"] = logger.level
        return "second"

    monkeypatch.setattr(backends, "hooked_run_task", task)

    def run(name):
        backends.leveled_run_task(name, logging.ERROR)
        if name == "first":
            first_out.set()

    threads = [threading.Thread(target=run, args=(n,)) for n in ("first", "second")]
    threads[0].start()
    first_in.wait(10)
    threads[1].start()
    for t in threads:
        t.join(20)
    assert seen == {"first": logging.ERROR, "second, after the first ended": logging.ERROR}
    assert logger.level == logging.WARNING  # the worker's own, once both ended
