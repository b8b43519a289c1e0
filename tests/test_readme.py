"""The README's Python quickstart runs as printed, and names what it promises."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _quickstart() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    return section


def test_the_python_quickstart_runs(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    pytest.importorskip("xarray")
    (code,) = re.findall(r"```python\n(.*?)```", _quickstart(), flags=re.S)
    assert len(code.strip().splitlines()) <= 12  # a quickstart, not a tutorial
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, "README.md quickstart", "exec"), namespace)
    assert namespace["result"].status == "ok"
    assert list(namespace["cmp"].results) == ["tdefxfsmc", "tdc"]
    assert (tmp_path / "run.png").read_bytes().startswith(b"\x89PNG")


def test_the_quickstart_names_the_extras_and_the_packaged_arm():
    section = _quickstart()
    for extra in ("`fast`", "`plot`", "`data`", "`sweep`"):
        assert extra in section, extra
    assert "`tdefx-sim two_link`" in section and "`tdefx-sim robots/two_link.urdf`" in section


def test_the_readme_quotes_the_compile_figure_the_notice_says():
    """One figure for the first run's compile (measured by scripts/startup_time.py)."""
    from tdefx_pin.compile_notice import COMPILE_NOTICE, FIRST_RUN_COMPILE_CPU_S

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    quoted = re.findall(r"one-off compile of about (\d+) CPU s", readme)
    assert quoted == [str(FIRST_RUN_COMPILE_CPU_S)]
    assert f"about {FIRST_RUN_COMPILE_CPU_S} CPU s" in COMPILE_NOTICE
