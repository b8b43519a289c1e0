"""Runs that cannot or must not finish: logs too large to hold, plugin controllers that fail."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import Case, ends_before_the_engine

PLUGIN = b'''
import numpy as np
import tdefx_pin as tp


class Boom(tp.Controller):
    """A PD law that raises at its 26th step."""

    name = "boom"

    def reset(self, n_dof, dt, horizon):
        self.k = 0

    def compute(self, meas, ref):
        self.k += 1
        if self.k > 25:
            raise ValueError("the plugin broke")
        return tp.ControlOutput(u=-10.0 * meas.error - meas.derror)


class Wide(tp.Controller):
    """Returns one torque too many."""

    name = "wide"

    def reset(self, n_dof, dt, horizon):
        self.n = n_dof

    def compute(self, meas, ref):
        return tp.ControlOutput(u=np.zeros(self.n + 1))


class Late(tp.Controller):
    """Returns a list instead of a ControlOutput after 5 steps."""

    name = "late"

    def reset(self, n_dof, dt, horizon):
        self.k, self.n = 0, n_dof

    def compute(self, meas, ref):
        self.k += 1
        if self.k > 5:
            return [0.0] * self.n
        return tp.ControlOutput(u=np.zeros(self.n))


class BadReset(tp.Controller):
    name = "bad-reset"

    def reset(self, n_dof, dt, horizon):
        raise RuntimeError("no reset for you")

    def compute(self, meas, ref):
        return tp.ControlOutput(u=np.zeros(2))
'''
BROKEN_IMPORT = b"import numpy\nraise RuntimeError('broken at import')\n"


def _failed_with_rows(rows: int, steps: int):
    """Check: summary.json says failed after ``steps`` steps, timeseries.npz has ``rows`` rows."""

    def check(tmp: Path) -> None:
        summary = json.loads((tmp / "out" / "summary.json").read_text())
        assert summary["status"] == "failed", summary["status"]
        assert summary["steps"] == steps, summary["steps"]
        assert summary["failure"]["cause"], summary.get("failure")
        with np.load(tmp / "out" / "timeseries.npz") as npz:
            assert npz["t"].shape[0] == rows, npz["t"].shape
            assert np.all(np.isfinite(npz["u"]))

    return check


def _plugin(id: str, cls: str, message: str, exit: int, **kw) -> Case:
    return Case(
        id=f"run-plugin-{id}",
        what=kw.pop("what"),
        args=("{two_link}", "--controller", f"plugin.py:{cls}", "--duration", "0.01",
              "--log-every", "1", "--out", "{tmp}/out"),
        files={"plugin.py": PLUGIN},
        exit=exit,
        message=message,
        **kw,
    )  # fmt: skip


CASES = [
    Case(
        id="run-log-too-large",
        what="--duration 1e5 --controller tdc: a log of 1e8 rows x 35 values (28 GB)",
        args=("{two_link}", "--duration", "1e5", "--controller", "tdc"),
        message="use --log-every 131 or more",
        kept="nothing: refused before the run, naming the log size and the --log-every that fits",
    ),
    Case(
        id="run-log-every-step-too-large",
        what="--duration 1000 --log-every 1: a log of 1e7 rows x 35 values (2.8 GB)",
        args=("{two_link}", "--duration", "1000", "--log-every", "1"),
        message="use --log-every 2 or more",
        kept="nothing: refused before the run (metrics do not depend on --log-every)",
    ),
    _plugin(
        "raises",
        "Boom",
        "controller 'boom' raised ValueError in compute(): the plugin broke",
        3,
        what="a plugin controller that raises in compute() at its 26th step",
        kept="the 25 rows logged before the failure; summary.json with status failed and the cause",
        check=_failed_with_rows(25, 25),
    ),
    _plugin(
        "wrong-shape",
        "Wide",
        "u of shape (3,)",
        3,
        what="a plugin controller whose u has nv + 1 entries",
        kept="summary.json with status failed and the contract it broke (no rows)",
        check=_failed_with_rows(0, 0),
    ),
    _plugin(
        "not-an-output",
        "Late",
        "must return a tdefx_pin.ControlOutput",
        3,
        what="a plugin controller that returns a list instead of a ControlOutput at step 6",
        kept="the 5 rows logged before; status failed",
        check=_failed_with_rows(5, 5),
    ),
    _plugin(
        "reset-raises",
        "BadReset",
        "raised RuntimeError in reset(): no reset for you",
        2,
        what="a plugin controller whose reset() raises",
        kept="nothing: no step was run",
    ),
    Case(
        id="run-plugin-import-fails",
        what="a plugin module that raises while it is imported",
        args=("{two_link}", "--controller", "broken.py:X"),
        files={"broken.py": BROKEN_IMPORT},
        message="importing controller file 'broken.py' failed: RuntimeError: broken at import",
    ),
]
# The cases found before any kernel loads (the plain suite skips them), but these, which load it:
CASES = ends_before_the_engine(
    CASES,
    but=(
        "run-log-too-large",
        "run-log-every-step-too-large",
        "run-plugin-raises",
        "run-plugin-wrong-shape",
        "run-plugin-not-an-output",
        "run-plugin-reset-raises",
    ),
)
