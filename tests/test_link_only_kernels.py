"""Inner kernels are link-only: IR their entry kernels optimise and emit (issue 22 item 6).

An inner kernel's code library (:class:`tdefx_pin.engine.inner.LinkOnlyLibrary`) holds IR and
the environment globals numba's runtime reads, no machine code; the entry kernels that link
it emit it. Checked in fresh processes on empty ``NUMBA_CACHE_DIR`` folders: a run's inner
kernels have no code of their own while its entries do; the environment reaches an inner
kernel called from an entry, compiled and loaded from the cache; a new run path compiled
over cached inner kernels gives the arrays of the same path compiled from scratch, bit for
bit; and no kernel is compiled twice on the paper's run (a literal argument would
specialise it once per value).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tdefx_pin.engine.jit import SPEED_MODULES, compiled

from .conftest import ROOT

pytestmark = pytest.mark.skipif(not compiled(), reason="needs the compiled engine (numba)")


def _python(code: str, cache: Path, *args: str, cwd: Path = ROOT) -> str:
    """Run ``code`` in a fresh interpreter on the kernel cache ``cache``; its stdout."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    proc = subprocess.run(
        [sys.executable, "-c", code, *args], env=env, cwd=cwd, capture_output=True, text=True,
        timeout=900, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


#: An inner kernel that reads its environment (print boxes its argument), two entries.
_ENV_MODULE = """
import numba
from tdefx_pin.engine.inner import inner_kernel

def _shout(x):
    print("inner sees", x)
    return x + 1.0

shout = inner_kernel(_shout, {"cache": True, "no_cfunc_wrapper": True})

@numba.njit(cache=True)
def twice(x):
    return shout(x) * 2.0

@numba.njit(cache=True)
def less(x):
    return shout(x) - 1.0
"""


#: Two inner kernels that call each other (numba's run-time linker resolves the calls).
_RECURSIVE_MODULE = """
import numba
from tdefx_pin.engine.inner import inner_kernel

def _even(n):
    return True if n == 0 else odd(n - 1)

def _odd(n):
    return False if n == 0 else even(n - 1)

even = inner_kernel(_even, {"cache": True, "no_cfunc_wrapper": True})
odd = inner_kernel(_odd, {"cache": True, "no_cfunc_wrapper": True})

@numba.njit(cache=True)
def even_of(n):
    return even(n)

@numba.njit(cache=True)
def odd_of(n):
    return odd(n)
"""


def test_mutually_recursive_inner_kernels_run(tmp_path: Path) -> None:
    """Compiled in one process (numba resolves the calls with its run-time linker).

    A later process that loads them from numba's cache fails in numba itself, with numba's own
    pipeline or plain ``njit`` alike (LLVM: symbol ``.numba.unresolved$...`` not found).
    """
    (tmp_path / "recmod.py").write_text(_RECURSIVE_MODULE)
    code = "import recmod; print(recmod.even_of(11), recmod.odd_of(7))"
    assert _python(code, tmp_path / "cache", cwd=tmp_path).split() == ["False", "True"]


def test_the_environment_reaches_an_inner_kernel_compiled_and_loaded(tmp_path: Path) -> None:
    (tmp_path / "envmod.py").write_text(_ENV_MODULE)
    cache = tmp_path / "cache"
    first = _python("import envmod; print(envmod.twice(1.5))", cache, cwd=tmp_path)
    assert first.split() == ["inner", "sees", "1.5", "5.0"]
    code = "import envmod; print(envmod.less(1.5)); print(envmod.shout.stats.cache_hits.total())"
    second = _python(code, cache, cwd=tmp_path)  # `less` compiled over the cached `shout`
    assert second.split() == ["inner", "sees", "1.5", "1.5", "1"]


#: Runs the paper's arm briefly; prints the kernels' libraries and signature counts as JSON.
_LIBRARIES = """
import json, sys
import tdefx_pin as tp
from tdefx_pin.engine.inner import InnerKernel, LinkOnlyLibrary
tp.simulate(tp.load_robot("two_link"), tp.TDEFxFSMC(), "uncertain", duration=0.01)
from tdefx_pin.engine import loop
def row(cres):
    lib = cres.library
    return [type(lib).__name__, lib.get_pointer_to_function(cres.fndesc.llvm_func_name) != 0]
inner, entries, sigs, sized, passes = {}, {}, {}, {}, set()
package = [m for m in list(sys.modules.values()) if m.__name__.startswith("tdefx_pin.")]
for mod in package:
    for name, obj in list(vars(mod).items()):
        if hasattr(obj, "overloads") and obj.overloads:
            sigs[f"{mod.__name__}.{name}"] = len(obj.overloads)
            for cres in obj.overloads.values():
                (inner if isinstance(obj, InnerKernel) else entries)[name] = row(cres)
                if isinstance(obj, InnerKernel):  # compiled for size: LLVM's optsize on it
                    own = cres.library.get_function(cres.fndesc.llvm_func_name)
                    where = f"{obj.py_func.__module__}.{obj.py_func.__qualname__}"
                    sized[where] = b"optsize" in list(own.attributes)
                    ran = cres.metadata["pipeline_times"]["nopython"]
                    passes.update(key.split("_", 1)[1] for key in ran)
for key, fn in loop.path_entries(loop.RunPath(0, False, False, False)).items():
    for cres in fn.overloads.values():
        entries[key] = row(cres)
import gc
from numba.core.registry import CPUDispatcher
others = {}  # what numba compiled on its own for the kernels (an @overload's implementation)
for obj in gc.get_objects():
    if isinstance(obj, CPUDispatcher) and not isinstance(obj, InnerKernel):
        name = obj.py_func.__qualname__
        if obj.py_func.__module__.startswith("tdefx_pin.") and "path_entries" not in name:
            for cres in obj.overloads.values():
                others[name] = row(cres)
print(json.dumps({"inner": inner, "entries": entries, "sigs": sigs, "others": others,
                  "sized": sized, "passes": sorted(passes)}))
"""


def test_a_first_run_gives_inner_kernels_no_code_and_compiles_each_once(tmp_path: Path) -> None:
    out = json.loads(_python(_LIBRARIES, tmp_path / "cache").splitlines()[-1])
    assert len(out["inner"]) >= 30, out["inner"]  # the paper's run links ~50 inner kernels
    assert {tuple(row) for row in out["inner"].values()} == {("LinkOnlyLibrary", False)}
    assert "control_step" in out["entries"] and "stage1" in out["entries"]
    for name in ("control_step", "stage1", "stage2", "stage3", "log_row"):
        assert out["entries"][name] == ["JITCodeLibrary", True], name
    assert {k: v for k, v in out["sigs"].items() if v > 1} == {}
    # the law's implementation numba compiles for law_by_number is inlined: no code of its own
    assert out["others"] == {"_law_by_number_typed.<locals>.one": ["LinkOnlyLibrary", False]}
    # the laws and the SOE step compiled for speed, the engine's other kernels for size
    fast = {name for name in out["sized"] if name.startswith(SPEED_MODULES)}
    assert "tdefx_pin.laws.tdefxfsmc.law" in fast and "tdefx_pin.engine.soe.advance" in fast
    assert {name for name, size in out["sized"].items() if not size} == fast
    # numba's passes for what no kernel holds (closures, with, literal_unroll...) did not run
    assert {"nopython_type_inference", "dead_branch_prune", "inline_overloads"} <= set(
        out["passes"]
    )
    assert not {"inline_closure_likes", "with_lifting", "literal_unroll", "nopython_rewrites",
                "inline_inlinables", "find_literally"} & set(out["passes"])  # fmt: skip


#: Runs the CLI job given as JSON and saves its time series as .npy files into argv[2].
_RUN = """
import json, sys
import numpy as np
from tdefx_pin import cli
assert cli.main([*json.loads(sys.argv[1]), "--quiet", "--out", sys.argv[2]]) == 0
with np.load(sys.argv[2] + "/timeseries.npz") as z:
    for key in z.files:
        np.save(f"{sys.argv[2]}/{key}.npy", z[key])
"""


def test_a_new_path_over_cached_inner_kernels_gives_the_same_arrays(tmp_path: Path) -> None:
    friction = json.dumps(["two_link", "--scenario", "friction", "--duration", "0.05"])
    plain = json.dumps(["two_link", "--duration", "0.05"])
    warm, cold = tmp_path / "warm", tmp_path / "cold"
    _python(_RUN, warm, plain, str(tmp_path / "p"))  # fills `warm` with the inner kernels
    _python(_RUN, warm, friction, str(tmp_path / "a"))  # new entries over the cached ones
    _python(_RUN, cold, friction, str(tmp_path / "b"))  # the same path, compiled from scratch
    keys = sorted(p.name for p in (tmp_path / "b").glob("*.npy"))
    assert keys and keys == sorted(p.name for p in (tmp_path / "a").glob("*.npy"))
    for key in keys:
        a, b = np.load(tmp_path / "a" / key), np.load(tmp_path / "b" / key)
        assert a.tobytes() == b.tobytes(), key


def test_numbas_usual_pipeline_gives_the_same_arrays(tmp_path: Path) -> None:
    """TDEFX_PIN_LINK_ONLY=0 (or a numba without the members) finalises each kernel alone."""
    job = json.dumps(["two_link", "--duration", "0.05"])
    _python(_RUN, tmp_path / "c1", job, str(tmp_path / "a"))
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "c2"), "TDEFX_PIN_LINK_ONLY": "0"}
    check = (
        "from tdefx_pin.engine import inner, rk4\n"
        "kinds = {type(c.library).__name__ for c in rk4.commit.overloads.values()}\n"
        "print(inner.link_only(), *kinds)"
    )
    args = [sys.executable, "-c", _RUN + check, job, str(tmp_path / "b")]
    proc = subprocess.run(args, env=env, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.split() == ["False", "JITCodeLibrary"]  # each kernel finalised alone
    for key in sorted(p.name for p in (tmp_path / "a").glob("*.npy")):
        a, b = np.load(tmp_path / "a" / key), np.load(tmp_path / "b" / key)
        assert a.tobytes() == b.tobytes(), key
