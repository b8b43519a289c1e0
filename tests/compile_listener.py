"""Source text that a test's child process runs first to see what numba compiles.

It defines ``names`` (the qualified name of each function numba starts compiling, appended
in order) and ``Seen``, the ``numba:compile`` listener that fills it; the script that
follows installs it with ``event.install_listener("numba:compile", Seen())``.
"""

COMPILE_LISTENER = """
import json, sys, tempfile
from numba.core import event
names = []
class Seen(event.Listener):
    def on_start(self, ev):
        fn = ev.data["dispatcher"].py_func
        names.append(f"{fn.__module__}.{fn.__qualname__}")
    def on_end(self, ev):
        pass
"""
