"""A first run whose kernel cache cannot be written still runs: one warning, no traceback.

numba writes each compiled kernel to its disk cache as part of the compile, and a write fault
there (a full disk, a file-size limit) ended the first run on a machine in numba's
``OSError: [Errno 27] File too large`` traceback, exit 1, though the cache only spares later
runs the compile. Only the write faults are tolerated: another error of the cache still raises.
"""

from __future__ import annotations

import errno
import logging
import os
import subprocess
import sys

import pytest

from tdefx_pin.engine.jit import compiled

from .conftest import ROOT, TWO_LINK

pytestmark = pytest.mark.skipif(not compiled(), reason="plain Python writes no kernel cache")


def _small_files() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_FSIZE, (10240, 10240))  # numba's cache files: larger


def test_a_first_run_that_cannot_write_the_kernel_cache_runs_and_says_so(tmp_path) -> None:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "TDEFX_PIN_FAST": "1"}
    argv = [sys.executable, "-m", "tdefx_pin", str(TWO_LINK), "--duration", "0.01",
            "--set", "transient=0", "--out", str(tmp_path / "o")]  # fmt: skip
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=900, env=env, cwd=ROOT,
                          preexec_fn=_small_files, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    said = [ln for ln in proc.stderr.splitlines() if "kernel cache cannot be written" in ln]
    assert said == ["WARNING tdefx_pin.engine.kernel_cache: numba's kernel cache cannot be "
                    "written (File too large): the kernels are compiled for this process "
                    "only, and the next run compiles them again"], proc.stderr  # fmt: skip
    assert "status: ok" in proc.stdout


def _a_kernel(x: float) -> float:
    return x + 1.0


@pytest.mark.parametrize("code", [errno.EINVAL, errno.ENOENT])
def test_another_error_of_the_cache_still_raises(monkeypatch, code) -> None:
    from numba.core.caching import FunctionCache

    from tdefx_pin.engine.kernel_cache import FaultTolerantCache

    def fails(self, sig, data):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(FunctionCache, "save_overload", fails)
    with pytest.raises(OSError) as info:
        FaultTolerantCache(_a_kernel).save_overload((), None)
    assert info.value.errno == code


def test_a_write_fault_is_a_warning(monkeypatch, caplog) -> None:
    from numba.core.caching import FunctionCache

    from tdefx_pin.engine import kernel_cache

    def full(self, sig, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(FunctionCache, "save_overload", full)
    monkeypatch.setattr(kernel_cache, "WARNED", [])
    with caplog.at_level(logging.WARNING, logger="tdefx_pin.engine.kernel_cache"):
        for _ in range(3):
            kernel_cache.FaultTolerantCache(_a_kernel).save_overload((), None)
    assert [r.getMessage()[:48] for r in caplog.records] == [
        "numba's kernel cache cannot be written (No space"
    ]  # said once
