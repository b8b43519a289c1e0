"""A batch compiles only the parts of the engine its runs use (issue 22 item 6, the first cost).

The batch's entry kernels are compiled per batch path (:func:`tdefx_pin.engine.batch.
batch_path`, :func:`~tdefx_pin.engine.batch.batch_entries`), as a run's are per run path: a
batch whose runs share one built-in law compiles that law alone (its number a literal), and
friction, elastic joints and drive stages only when one of its runs has them. Observed in a
fresh process on an empty ``NUMBA_CACHE_DIR`` through numba's ``numba:compile`` events. A batch
of runs with different laws keeps the run-time switch over ``laws[r]`` and runs each run as it
runs alone; each specialisation gives the arrays of the general path bit for bit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from tdefx_pin.engine import batch, loop
from tdefx_pin.engine.jit import compiled
from tdefx_pin.laws import LAWS
from tdefx_pin.spec import RunSpec
from tdefx_pin.sweep import SweepSpec, parse_axis, plan_sweep
from tdefx_pin.sweep.batch import prepare_engine
from tdefx_pin.sweep.worker import spec_robot

from .compile_listener import COMPILE_LISTENER
from .conftest import ROOT, TWO_LINK

pytestmark = pytest.mark.skipif(not compiled(), reason="the batch loop needs numba")

#: Runs a batch sweep (its CLI arguments as JSON) in this process; prints what numba compiled
#: and the inner kernels Python called (through their twins: a batch should call none).
_COMPILED = (
    COMPILE_LISTENER
    + """
from tdefx_pin.sweep import cli
with event.install_listener("numba:compile", Seen()):
    argv = [*json.loads(sys.argv[1]), "--backend", "batch", "--quiet"]
    assert cli.main([*argv, "--out", tempfile.mkdtemp() + "/sweep"]) == 0
from tdefx_pin.engine.inner import InnerKernel
twins = [f"{m.__name__}.{k}" for m in list(sys.modules.values())
         if getattr(m, "__name__", "").startswith("tdefx_pin.")
         for k, obj in vars(m).items() if isinstance(obj, InnerKernel) and obj._twin is not None]
print(json.dumps([sorted(set(names)), sorted(twins)]))
"""
)


def test_a_batch_of_one_law_compiles_that_law_alone_and_no_optional_part(tmp_path):
    argv = [str(TWO_LINK), "--vary", "initial_error_scale=0.5,1", "--duration", "0.01"]
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "TDEFX_PIN_FAST": "1"}
    proc = subprocess.run([sys.executable, "-c", _COMPILED, json.dumps(argv)], env=env,
                          capture_output=True, text=True, cwd=ROOT, timeout=900)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    names, twins = json.loads(proc.stdout.strip().splitlines()[-1])
    assert twins == []  # Python calls the batch's entry kernels alone
    assert any(n.startswith("tdefx_pin.engine.batch.batch_entries.") for n in names), names
    assert "tdefx_pin.engine.batch.batch_step" in names  # compiled, as an inner kernel
    assert "tdefx_pin.laws.tdefxfsmc.law" in names  # the batch's own law, and only it
    others = tuple(f"tdefx_pin.laws.{name}.law" for name in LAWS if name != "tdefxfsmc")
    parts = ("tdefx_pin.engine.friction.", "tdefx_pin.engine.drive.")  # drive: stages, elastic
    unused = [n for n in names if n.startswith((*others, *parts))]
    assert unused == [], f"the batch compiled kernels of parts it does not use: {unused}"
    assert "tdefx_pin.engine.loop.switch_law" not in names  # the law by its literal number


def _engines(controller: str, axes: str = "initial_error_scale=0.5,2", **kw):
    plan = plan_sweep(SweepSpec(str(TWO_LINK), [parse_axis(axes)], controller=controller,
                                simulation={"duration": 0.01, "log_every": 1}, **kw))  # fmt: skip
    specs = [RunSpec.from_dict(task.spec) for task in plan.tasks]
    return [prepare_engine(s, spec_robot(s))[1] for s in specs]


def test_the_batch_path_is_the_shared_law_and_every_part_any_run_has():
    one = _engines("tdefxfsmc")
    assert batch.batch_path(one) == loop.RunPath(0, False, False, False)
    mixed = _engines("tdefxfsmc") + _engines("tdc")
    assert batch.batch_path(mixed).law == batch.EACH_RUNS_LAW
    with_friction = _engines("tdc", scenario="uncertain,friction")[:1] + _engines("tdc")[:1]
    assert batch.batch_path(with_friction) == loop.RunPath(1, True, False, False)


def _same_outcomes(got, ref, rel: float) -> None:
    for a, b in zip(ref, got, strict=True):
        assert (a.done, a.rows, a.stop is None) == (b.done, b.rows, b.stop is None)
        for key, x in a.logs.items():
            column = a.logs["u"] if key == "rnea_residual" else x  # a rounding-level residual
            scale = np.nanmax(np.abs(column[: a.rows])) if a.rows else 1.0
            np.testing.assert_allclose(b.logs[key][: b.rows], x[: a.rows], rtol=0,
                                       atol=rel * scale)  # fmt: skip
        np.testing.assert_allclose(b.acc, a.acc, rtol=rel, atol=0)


def test_a_batch_of_two_laws_runs_each_run_as_it_runs_alone():
    """Runs of two torque laws in one batch: the run-time switch, each run its own law."""
    alone = [e.run() for e in _engines("tdefxfsmc") + _engines("tdc")]
    mixed = batch.BatchLoop(_engines("tdefxfsmc") + _engines("tdc"))
    assert mixed.path.law == batch.EACH_RUNS_LAW
    out = mixed.run().outcomes
    assert [o.done for o in out] == [100, 100, 100, 100]
    _same_outcomes(out, alone, rel=1e-9)  # M⁻¹ inverted from M (see the batch's docstring)
    assert not np.allclose(out[0].logs["u"][:100], out[2].logs["u"][:100])  # two laws indeed


@pytest.mark.parametrize("controller", ["tdefxfsmc", "ctc"])
def test_the_batch_path_gives_the_arrays_of_the_general_path(monkeypatch, controller):
    """The batch's own path against every law and part compiled in, bit for bit."""
    own = batch.BatchLoop(_engines(controller)).run().outcomes
    general = loop.RunPath(batch.EACH_RUNS_LAW, True, True, True)
    monkeypatch.setattr(batch, "batch_path", lambda engines: general)
    full_loop = batch.BatchLoop(_engines(controller))
    assert full_loop.path == general
    full = full_loop.run().outcomes
    for a, b in zip(own, full, strict=True):
        assert (a.done, a.rows, a.stop) == (b.done, b.rows, b.stop)
        assert sorted(a.logs) == sorted(b.logs)
        for key, x in a.logs.items():
            assert x.tobytes() == b.logs[key].tobytes(), key
        assert a.acc.tobytes() == b.acc.tobytes()
