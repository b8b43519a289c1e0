"""Session 30's outside check (fixer fa): a [controller] key that guesses at choosing the law,
a plugin whose ParamSpec default lies outside its own range, log_every beyond the run's steps."""

from __future__ import annotations

from . import Case, ends_before_the_engine

_CONST_U = b"""import numpy as np
import tdefx_pin as tp
from tdefx_pin.parameters import ParamSpec


class ConstU(tp.Controller):
    name = "constu"
    PARAMS = (ParamSpec("t0", 0.0, 0.0, None, unit="s", doc="start"),)

    def reset(self, n_dof, dt, horizon):
        self.n = n_dof

    def compute(self, meas, ref):
        return tp.ControlOutput(u=np.zeros(self.n))
"""

CASES = ends_before_the_engine([
    Case(id="s30fa-config-controller-name", what='[controller] name = "tdc" in a --config file',
         args=("{two_link}", "--config", "{tmp}/c.toml", "--duration", "0.01", "--out",
               "{tmp}/out"),
         files={"c.toml": b'[controller]\nname = "tdc"\n'},
         message="c.toml: [controller] has no key 'name': the law is chosen with --controller tdc"),
    Case(id="s30fa-config-controller-name-number", what="[controller] name = 3 in a --config file",
         args=("{two_link}", "--config", "{tmp}/c.toml", "--duration", "0.01", "--out",
               "{tmp}/out"),
         files={"c.toml": b"[controller]\nname = 3\n"},
         message="[controller] has no key 'name': the law is chosen with --controller NAME;"),
    Case(id="s30fa-plugin-default-outside-range",
         what="a plugin's ParamSpec('t0', 0.0, 0.0, None): default 0, range > 0",
         args=("{two_link}", "--controller", "{tmp}/constu.py:ConstU", "--duration", "0.01",
               "--out", "{tmp}/out"),
         files={"constu.py": _CONST_U},
         message="ParamSpec 't0': its default 0 is outside its own valid range > 0 s"),
])  # fmt: skip
