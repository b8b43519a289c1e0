"""Session 31 (fixer s31b): Python-plugin controllers -- a controller file that imports a module
beside it (its folder is never searched: the line names the folder to put on PYTHONPATH)."""

from __future__ import annotations

from . import Case, ends_before_the_engine

_NOALPHA = b"""import numpy as np
import tdefx_pin as tp
import plugins


class NoAlpha(tp.Controller):
    name = "noalpha"

    def reset(self, n_dof, dt, horizon):
        self.n = n_dof

    def compute(self, meas, ref):
        return tp.ControlOutput(u=plugins.zeros(self.n))
"""

_PLUGINS = b"""import numpy as np


def zeros(n):
    return np.zeros(n)
"""

CASES = ends_before_the_engine([
    Case(id="s31b-plugin-sibling-module",
         what="a controller file plug/noalpha.py that does `import plugins` (plug/plugins.py)",
         args=("{two_link}", "--controller", "plug/noalpha.py:NoAlpha", "--duration", "0.01",
               "--out", "{tmp}/out"),
         files={"plug/noalpha.py": _NOALPHA, "plug/plugins.py": _PLUGINS},
         message="importing controller file 'plug/noalpha.py' failed: ModuleNotFoundError: No "
                 "module named 'plugins'; 'plugins' is beside it in 'plug', but a controller "
                 "file's folder is not searched: run with PYTHONPATH=plug"),
])  # fmt: skip
