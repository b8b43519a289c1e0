"""numba's kernel cache is dropped when any kernel source of the package changes.

numba checks only a kernel's own file: a caller whose inlined callee changed in another file
would load its old machine code and compute with the old callee.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tdefx_pin.engine.jit import drop_stale_cache


@pytest.fixture(autouse=True)
def _cache_beside_the_sources(monkeypatch: pytest.MonkeyPatch) -> None:
    """These tests use the default cache folders (NUMBA_CACHE_DIR: tests/test_startup.py)."""
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)


def _package(tmp_path: Path) -> Path:
    pkg = tmp_path / "pkg"
    (pkg / "engine" / "__pycache__").mkdir(parents=True)
    (pkg / "engine" / "callee.py").write_text("@kernel\ndef f(x):\n    return x + 1.0\n")
    (pkg / "engine" / "caller.py").write_text("@kernel\ndef g(x):\n    return f(x)\n")
    (pkg / "cli.py").write_text("print('no kernel here')\n")
    return pkg


def _cached(pkg: Path) -> list[str]:
    return sorted(p.name for p in pkg.rglob("*.nb[ic]"))


def _compile(pkg: Path) -> None:
    for name in ("caller.g-1.py311.nbi", "caller.g-1.py311.0.nbc"):
        (pkg / "engine" / "__pycache__" / name).write_bytes(b"machine code")


def test_an_unchanged_package_keeps_its_kernels(tmp_path: Path) -> None:
    pkg = _package(tmp_path)
    drop_stale_cache(pkg)
    _compile(pkg)
    assert drop_stale_cache(pkg) is False
    assert len(_cached(pkg)) == 2


def test_a_changed_callee_in_another_file_drops_the_callers_cache(tmp_path: Path) -> None:
    pkg = _package(tmp_path)
    drop_stale_cache(pkg)
    _compile(pkg)
    (pkg / "engine" / "callee.py").write_text("@kernel\ndef f(x):\n    return x + 2.0\n")
    assert drop_stale_cache(pkg) is True
    assert _cached(pkg) == []
    _compile(pkg)
    assert drop_stale_cache(pkg) is False  # the new digest was recorded


def test_a_change_outside_the_kernel_sources_keeps_the_cache(tmp_path: Path) -> None:
    pkg = _package(tmp_path)
    drop_stale_cache(pkg)
    _compile(pkg)
    (pkg / "cli.py").write_text("print('edited')\n")
    assert drop_stale_cache(pkg) is False
    assert len(_cached(pkg)) == 2


def test_a_new_kernel_module_in_a_subpackage_counts(tmp_path: Path) -> None:
    pkg = _package(tmp_path)
    drop_stale_cache(pkg)
    _compile(pkg)
    (pkg / "engine" / "drive").mkdir()
    (pkg / "engine" / "drive" / "lag.py").write_text("@kernel\ndef h(x):\n    return x\n")
    assert drop_stale_cache(pkg) is True
    assert _cached(pkg) == []


def test_a_change_to_how_kernels_are_compiled_drops_the_cache(tmp_path: Path) -> None:
    """engine/inner.py decorates no kernel but decides how they are compiled and cached."""
    pkg = _package(tmp_path)
    (pkg / "engine" / "inner.py").write_text("LINK_ONLY = True\n")
    drop_stale_cache(pkg)
    _compile(pkg)
    (pkg / "engine" / "inner.py").write_text("LINK_ONLY = False\n")
    assert drop_stale_cache(pkg) is True
    assert _cached(pkg) == []
