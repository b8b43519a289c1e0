"""A controller object runs in one call at a time: a concurrent second call is refused.

The run keeps its state in the object; two threads sharing one object interleaved their steps
and both came out wrong with status ok. The second is now refused in one line, the first is
the run it would have been alone, and separate objects run concurrently as before.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError

DURATION = 0.05


@pytest.fixture(scope="module")
def robot() -> tp.Robot:
    return tp.load_robot("two_link")


def _second_call_while_the_first_runs(robot: tp.Robot, call) -> tuple[object, BaseException]:
    """Run ``call()`` in a thread while a simulate() with the same TDC object is in its loop."""
    ctrl = tp.TDC()
    in_loop, tried = threading.Event(), threading.Event()
    caught: list[BaseException] = []

    def hold(report: tp.Progress) -> None:  # the first run's progress: wait for the second
        if report.stage == "running" and not in_loop.is_set():
            in_loop.set()
            tried.wait(60)

    def second() -> None:
        in_loop.wait(60)
        try:
            call(ctrl)
        except BaseException as exc:  # handed to the test
            caught.append(exc)
        finally:
            tried.set()

    thread = threading.Thread(target=second)
    thread.start()
    first = tp.simulate(robot, ctrl, "nominal", duration=DURATION, progress=hold)
    thread.join(60)
    assert caught, "the second call was not refused"
    return first, caught[0]


def test_a_second_simulate_with_a_running_object_is_refused(robot: tp.Robot) -> None:
    first, err = _second_call_while_the_first_runs(
        robot, lambda ctrl: tp.simulate(robot, ctrl, "nominal", duration=DURATION)
    )
    assert isinstance(err, ConfigError) and "\n" not in str(err)
    assert "already in a run" in str(err) and "make_controller('tdc'" in str(err)
    alone = tp.simulate(robot, tp.TDC(), "nominal", duration=DURATION)
    for key in ("q", "u", "psi_hat"):
        assert np.array_equal(first.arrays[key], alone.arrays[key])


def test_compare_with_a_running_object_is_refused(robot: tp.Robot) -> None:
    _, err = _second_call_while_the_first_runs(
        robot, lambda ctrl: tp.compare(robot, [ctrl], "nominal", duration=DURATION)
    )
    assert isinstance(err, ConfigError) and "already in a run" in str(err)


def test_separate_objects_run_at_once_and_the_object_is_free_after(robot: tp.Robot) -> None:
    results: list[tp.SimulationResult] = []
    threads = [
        threading.Thread(target=lambda: results.append(
            tp.simulate(robot, tp.TDC(), "nominal", duration=DURATION)))
        for _ in range(2)
    ]  # fmt: skip
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert len(results) == 2 and np.array_equal(results[0].arrays["u"], results[1].arrays["u"])
    ctrl = tp.TDC()
    tp.simulate(robot, ctrl, "nominal", duration=0.01)
    tp.simulate(robot, ctrl, "nominal", duration=0.01)  # released after each call
    with pytest.raises(ConfigError):  # a run that fails still releases it
        tp.simulate(robot, ctrl, "nominal", duration=-1.0)
    tp.simulate(robot, ctrl, "nominal", duration=0.01)
