"""Session 30's second outside check (lead): a plugin's PARAMS that take a setting's name or
repeat one, caught where the law is first made (they captured --duration and --set silently)."""

from __future__ import annotations

from pathlib import Path

from . import Case, ends_before_the_engine


def _plugin(params: str) -> bytes:
    """A zero-torque plugin law declaring ``params`` (the text of its PARAMS tuple)."""
    return f"""import numpy as np
import tdefx_pin as tp
from tdefx_pin.parameters import ParamSpec


class Clash(tp.Controller):
    name = "clash"
    PARAMS = ({params})

    def reset(self, n_dof, dt, horizon):
        self.n = n_dof

    def compute(self, meas, ref):
        return tp.ControlOutput(u=np.zeros(self.n))
""".encode()


CASES = ends_before_the_engine([
    Case(id="s30lead-plugin-param-named-duration",
         what="a plugin's ParamSpec named duration (a simulation setting) with --duration 0.1",
         args=("{two_link}", "--controller", "{tmp}/clash.py:Clash", "--duration", "0.1",
               "--out", "{tmp}/out"),
         files={"clash.py": _plugin('ParamSpec("duration", 10.0, 0.0, None),')},
         message="Clash.PARAMS: 'duration' is already a simulation setting's name"),
    Case(id="s30lead-plugin-param-named-viscous",
         what="a plugin's ParamSpec named viscous (a scenario setting)",
         args=("{two_link}", "--controller", "{tmp}/clash.py:Clash", "--duration", "0.01",
               "--out", "{tmp}/out"),
         files={"clash.py": _plugin('ParamSpec("viscous", 100.0, 0.0, None),')},
         message="Clash.PARAMS: 'viscous' is already a scenario setting's name"),
    Case(id="s30lead-plugin-param-twice", what="a plugin's PARAMS declaring kp twice",
         args=("{two_link}", "--controller", "{tmp}/clash.py:Clash", "--duration", "0.01",
               "--out", "{tmp}/out"),
         files={"clash.py": _plugin('ParamSpec("kp", 1.0), ParamSpec("kp", 2.0)')},
         message="Clash.PARAMS declares 'kp' twice"),
    Case(id="s30lead-plugin-param-dotted", what="a plugin's ParamSpec named a.b",
         args=("{two_link}", "--controller", "{tmp}/clash.py:Clash", "--duration", "0.01",
               "--out", "{tmp}/out"),
         files={"clash.py": _plugin('ParamSpec("a.b", 1.0),')},
         message="ParamSpec 'a.b': a parameter's name is a Python identifier"),
])  # fmt: skip

_WRONG_SHAPE = b"""import numpy as np
import tdefx_pin as tp


class WrongShape(tp.Controller):
    name = "wrong-shape"

    def reset(self, n_dof, dt, horizon):
        self.n = n_dof

    def compute(self, meas, ref):
        return tp.ControlOutput(u=np.zeros((self.n, 1)))
"""


def _saved_without_figure(tmp: Path) -> None:
    """The failed run is saved; no figure file, not even a temporary one."""
    assert (tmp / "out" / "summary.json").is_file()
    assert sorted(p.name for p in tmp.iterdir()) == ["out", "ws.py"]


CASES += [
    Case(id="s30lead-plot-of-a-run-with-no-rows", program="tdefx-sim", exit=3,
         what="--plot of a run whose law breaks its contract at step 0 (no logged row)",
         args=("{two_link}", "--controller", "{tmp}/ws.py:WrongShape", "--duration", "0.01",
               "--out", "{tmp}/out", "--plot", "{tmp}/p.png"),
         files={"ws.py": _WRONG_SHAPE},
         message="the run logged no rows: no --plot, --html or --meshcat view",
         check=_saved_without_figure,
         kept="summary.json and timeseries.npz of the failed run; no figure (a warning says so)"),
]  # fmt: skip
