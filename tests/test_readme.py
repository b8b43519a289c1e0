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


def _printed_block() -> list[str]:
    """The lines the README shows the main job printing (the block with the residuals)."""
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("RNEA consistency residual:"))
    start = max(i for i in range(at) if lines[i].startswith("```"))
    end = min(i for i in range(at, len(lines)) if lines[i].startswith("```"))
    return lines[start + 1 : end]


def test_the_main_jobs_printout_is_the_one_the_readme_shows(tmp_path):
    """Every line a user sees, but the wall time and the output paths (machine, folder)."""
    from tdefx_pin import cli
    from tdefx_pin.engine.jit import compiled

    if not compiled():
        pytest.skip("the README shows the numba engine's printout")
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cli.main([str(ROOT / "robots" / "two_link.urdf"), "--out", str(tmp_path)]) == 0
    skip = ("wall time", "results written")
    shown = [line for line in _printed_block() if not line.startswith(skip)]
    printed = [line for line in out.getvalue().splitlines() if not line.startswith(skip)]
    assert [_rounding_level(line) for line in printed] == [_rounding_level(x) for x in shown]
    for a, b in zip(printed, shown, strict=True):  # the residuals: rounding, machine-dependent
        if a.startswith(ROUNDING_LEVEL):
            for x, y in zip(_numbers(a), _numbers(b), strict=True):
                assert y / 3 <= x <= 3 * y, (a, b)


#: Printed lines whose values are rounding-level (the last bits of a CPU's arithmetic).
ROUNDING_LEVEL = ("RNEA consistency residual", "plant energy balance residual")
_NUMBER = re.compile(r"\d\.\d+e[-+]\d+")


def _numbers(line: str) -> list[float]:
    return [float(x) for x in _NUMBER.findall(line)]


def _rounding_level(line: str) -> str:
    """``line`` with its rounding-level numbers left out (compared within a factor of 3)."""
    return _NUMBER.sub("#", line) if line.startswith(ROUNDING_LEVEL) else line
