"""Inner kernels compile without numba's Python wrapper (issue 22 item 6, the first run's cost).

The package's kernels that only other kernels call are :class:`~tdefx_pin.engine.inner.
InnerKernel` dispatchers, compiled with ``no_cpython_wrapper``; the loop's entry kernels (and
the batch's, the SOE step) keep the wrapper; no kernel has numba's C-callable wrapper. A call
of an inner kernel from Python runs its twin (same numbers); a run never needs one.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from tdefx_pin.engine import batch, loop, rk4, sensing, soe
from tdefx_pin.engine import workspace as ws
from tdefx_pin.engine.jit import compiled
from tdefx_pin.laws import tdefxfsmc

from .conftest import ROOT

pytestmark = pytest.mark.skipif(not compiled(), reason="needs the compiled engine (numba)")


def test_inner_kernels_have_no_python_wrapper_and_entries_keep_it():
    from tdefx_pin.engine.inner import InnerKernel

    inners = (rk4.commit, rk4.plant_torque, sensing.sense, tdefxfsmc.law, loop.sense_step,
              batch.batch_step, batch.batch_log)  # fmt: skip
    for inner in inners:
        assert isinstance(inner, InnerKernel), inner
        assert inner.targetoptions["no_cpython_wrapper"] is True
        assert inner.targetoptions["no_cfunc_wrapper"] is True
    path = loop.RunPath(0, False, False, False)
    entries = [*loop.path_entries(path).values(), *batch.batch_entries(path).values()]
    called_from_python = [*entries, soe.soe_step]
    for entry in called_from_python:
        assert not isinstance(entry, InnerKernel), entry
        assert "no_cpython_wrapper" not in entry.targetoptions
        assert entry.targetoptions["no_cfunc_wrapper"] is True


def test_an_inner_kernel_called_from_python_runs_its_twin_with_the_same_numbers():
    n, rng = 3, np.random.default_rng(7)
    w = np.zeros(ws.qbase(n) + ws.QROWS * n)
    w[ws.N], w[ws.NQ] = n, n
    w[ws.HEADER : ws.qbase(n)] = rng.uniform(-2.0, 2.0, ws.ROWS * n)
    kind, jq = ws.HEADER + ws.JKIND * n, ws.HEADER + ws.JQ * n
    w[kind : kind + n], w[jq : jq + n] = ws.LINE, np.arange(n)
    q = ws.qbase(n) + ws.Q * n
    w[q : q + n] = rng.uniform(-2.0, 2.0, n)
    plain, tau = w.copy(), ws.HEADER + ws.TAU * n
    args = (q, ws.HEADER + ws.V * n, tau)
    rk4.uncertainty(w, *args)  # compiled, through the twin (no crash: numba's would)
    assert rk4.uncertainty._twin is not None
    assert not np.array_equal(w[tau : tau + n], plain[tau : tau + n])  # f̃ + d̃ was written
    rk4.uncertainty.py_func(plain, *args)
    np.testing.assert_allclose(w, plain, rtol=1e-15, atol=1e-300)  # libm's sin against numba's


#: Runs CLI jobs in one process; prints the inner kernels a twin was compiled for.
_TWINS = """
import json, sys, tempfile, importlib, pkgutil
import tdefx_pin
from tdefx_pin import cli
from tdefx_pin.engine.inner import InnerKernel
for job in json.loads(sys.argv[1]):
    assert cli.main([*job, "--quiet", "--out", tempfile.mkdtemp() + "/run"]) == 0
twins = set()
for mod in list(sys.modules.values()):
    if getattr(mod, "__name__", "").startswith("tdefx_pin."):
        for name, obj in vars(mod).items():
            if isinstance(obj, InnerKernel) and obj._twin is not None:
                twins.add(f"{mod.__name__}.{name}")
print(json.dumps(sorted(twins)))
"""


def test_runs_call_no_inner_kernel_from_python():
    """A run that called an inner kernel from Python would compile it twice and call it slowly."""
    jobs = [
        ["two_link", "--duration", "0.01"],
        ["two_link", "--duration", "0.01", "--controller", "ctc"],  # an acceleration law
        ["two_link", "--duration", "0.01", "--scenario", "friction"],
    ]
    args = [sys.executable, "-c", _TWINS, json.dumps(jobs)]
    proc = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == []
