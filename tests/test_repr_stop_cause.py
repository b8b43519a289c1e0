"""A failed or diverged result says why in its notebook views (text and HTML)."""

from __future__ import annotations

import numpy as np
import pytest

import tdefx_pin as tp


class _Raising(tp.Controller):
    """Zero torque, then a ZeroDivisionError at its 101st step."""

    name = "raising_repr"

    def reset(self, n_dof: int, dt: float, horizon: int) -> None:
        self.k = 0

    def compute(self, meas, ref):
        self.k += 1
        if self.k > 100:
            raise ZeroDivisionError("division by zero")
        return tp.ControlOutput(u=np.zeros(len(meas.q)))


@pytest.fixture(scope="module")
def robot() -> tp.Robot:
    return tp.load_robot("two_link")


def test_a_failed_run_says_why(robot: tp.Robot) -> None:
    result = tp.simulate(robot, _Raising(), "nominal", duration=0.05)
    assert result.summary["status"] == "failed"
    cause = result.summary["failure"]["cause"]
    assert "ZeroDivisionError" in cause
    assert f"failed at t = {result.summary['failure']['time']:.4g} s: {cause}" in repr(result)
    assert "ZeroDivisionError" in result._repr_html_()


def test_a_diverged_run_says_why(robot: tp.Robot) -> None:
    result = tp.simulate(robot, tp.TDC(kp=1e12), "nominal", duration=0.05)
    record = result.summary["divergence"]
    assert result.summary["status"] == "diverged" and record["cause"]
    assert record["cause"] in repr(result) and "diverged at t = " in repr(result)
    assert "diverged at t = " in result._repr_html_()


def test_an_ok_run_has_no_cause_line(robot: tp.Robot) -> None:
    result = tp.simulate(robot, tp.TDC(), "nominal", duration=0.01)
    assert " at t = " not in repr(result) and " at t = " not in result._repr_html_()
