"""scripts/robustness_study.py: the breaking-point search, the band, the page, a smoke run.

The atlas itself (docs/robustness.md) takes ~15 min; what is checked here is the code that
turns runs into breaking points (on synthetic monotone predicates with a known threshold),
the band classification of summary.csv rows, the "not measured" path of a knob this build
lacks, the real-profile rows (every entry of the profile file removed alone, the removal that
lets a law track named), and a ``--quick`` run whose printed re-run command gives back the
number on its page.
"""

from __future__ import annotations

import csv
import importlib.util
import logging
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "robustness_study.py"


@pytest.fixture(scope="module")
def rs():
    spec = importlib.util.spec_from_file_location("robustness_study_script", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


class Counting:
    """A monotone predicate "level below threshold tracks" that records its calls."""

    def __init__(self, threshold: float, descending: bool = False) -> None:
        self.threshold, self.descending, self.calls = threshold, descending, []

    def __call__(self, levels: list[float]) -> list[bool]:
        self.calls.append(list(levels))
        if self.descending:
            return [v > self.threshold for v in levels]
        return [v < self.threshold for v in levels]


# ------------------------------------------------------------------ band classification


def test_classify_band_and_status(rs):
    assert rs.classify({"status": "ok", "max_abs_error_after_transient": "0.004"}, 1e-2) == (
        True,
        "ok",
    )
    assert rs.classify({"status": "ok", "max_abs_error_after_transient": "0.01"}, 1e-2)[0]
    assert rs.classify({"status": "ok", "max_abs_error_after_transient": "0.0100001"}, 1e-2) == (
        False,
        "> band",
    )
    # a diverged run breaks whatever its (partial) error says
    row = {"status": "diverged", "max_abs_error_after_transient": "1e-6"}
    assert rs.classify(row, 1e-2) == (False, "diverged")
    assert rs.classify({"status": "failed", "max_abs_error_after_transient": ""}) == (
        False,
        "failed",
    )
    for text in ("", "nan", "inf"):
        assert rs.classify({"status": "ok", "max_abs_error_after_transient": text}) == (
            False,
            "nan",
        )


# ------------------------------------------------------------------ breaking-point search


@settings(max_examples=60, deadline=None)
@given(exponent=st.floats(min_value=-5.9, max_value=-1.1), steps=st.integers(0, 5))
def test_search_brackets_a_log_threshold(rs, exponent, steps):
    grid = [10.0**k for k in range(-6, 0)]
    threshold = 10.0**exponent
    pred = Counting(threshold)
    b = rs.find_breaking_point(grid, pred, steps)
    assert b.good < threshold <= b.bad
    # one sweep of the whole grid, then one single level per bisection step
    assert pred.calls[0] == grid
    assert all(len(c) == 1 for c in pred.calls[1:]) and len(pred.calls) == 1 + steps
    # each step halves the bracket in log: a decade becomes 10^(1/2^steps)
    assert math.log10(b.bad / b.good) == pytest.approx(2.0**-steps, rel=1e-9)
    assert not b.non_monotone
    assert [ok for _, ok in b.evaluations] == [v < threshold for v, _ in b.evaluations]


def test_search_integer_levels_end_adjacent(rs):
    snap = rs.snapper(rs.Knob("d", "delay", "sensor_delay", (1, 3), integer=True), 3.0)
    pred = Counting(37.0)
    b = rs.find_breaking_point([1, 3, 10, 30, 100, 300], pred, 20, "log", snap)
    assert (b.good, b.bad) == (36.0, 37.0)
    assert len(pred.calls) < 1 + 20  # stops when no integer is left between
    assert all(float(v).is_integer() for c in pred.calls for v in c)


def test_search_descending_encoder_counts(rs):
    knob = next(k for k in rs.knobs() if k.name == "encoder_counts")
    pred = Counting(3000.0, descending=True)
    b = rs.find_breaking_point(knob.grid, pred, 3, knob.space, rs.snapper(knob, 3.0))
    assert b.good > 3000.0 >= b.bad
    assert b.good <= 2**12 and b.bad >= 2**10


def test_search_dt_levels_divide_the_run(rs):
    knob = next(k for k in rs.knobs() if k.name == "dt")
    pred = Counting(0.0137)
    b = rs.find_breaking_point(knob.grid, pred, 4, knob.space, rs.snapper(knob, 3.0))
    assert b.good < 0.0137 <= b.bad
    for v, _ in b.evaluations:
        steps = 3.0 / v
        assert abs(steps - round(steps)) < 1e-9 * steps


def test_search_edges_and_non_monotone(rs):
    grid = [1.0, 2.0, 4.0, 8.0]
    held = rs.find_breaking_point(grid, lambda lv: [True] * len(lv), 3)
    assert (held.good, held.bad) == (8.0, None)
    broke = rs.find_breaking_point(grid, lambda lv: [False] * len(lv), 3)
    assert (broke.good, broke.bad) == (None, 1.0) and len(broke.evaluations) == 4
    # tracks at 1, fails at 2, tracks again at 4: flagged, bracket at the first failure
    odd = rs.find_breaking_point(grid, lambda lv: [v in (1.0, 4.0) for v in lv], 0)
    assert (odd.good, odd.bad, odd.non_monotone) == (1.0, 2.0, True)


def test_midpoints(rs):
    assert rs.midpoint(1e-4, 1e-2, "log") == pytest.approx(1e-3)
    assert rs.midpoint(0.0, 4.0, "log") == 2.0  # no geometric mean with 0
    # model error below 0: geometric in the nominal factor 1 + e
    assert rs.midpoint(-0.3, -0.9, "factor") == pytest.approx(math.sqrt(0.7 * 0.1) - 1.0)
    assert rs.midpoint(5.0, 6.0, "log", lambda v: float(round(v))) is None
    with pytest.raises(ValueError, match="unknown bisection space"):
        rs.midpoint(1.0, 2.0, "linear")


def test_severity_ratio(rs):
    assert rs.severity_ratio(1e-3, 1e-5) == pytest.approx(100.0)
    assert rs.severity_ratio(2**10, 2**17, descending=True) == pytest.approx(128.0)
    assert rs.severity_ratio(-0.9, -0.2, space="factor") == pytest.approx(
        math.log(0.1) / math.log(0.8)
    )


# ------------------------------------------------------------------ the page


def test_unavailable_knob_is_reported_not_measured(rs):
    knob = rs.Knob("bogus", "a knob this build lacks", "no_such_setting", (1.0, 2.0))
    why = rs.knob_available(knob, rs.PAPER_ARM, "tdc", 0.5)
    assert "no_such_setting" in why
    real = next(k for k in rs.knobs() if k.name == "noise_q")
    assert rs.knob_available(real, rs.PAPER_ARM, "tdc", 0.5) == ""
    opts = {"quick": True, "workers": 1, "duration": 1.0, "transient": 0.5, "steps": 1,
            "band": 1e-2, "arms": [rs.PAPER_ARM], "laws": ["tdc"], "knobs": ["noise_q"],
            "data": "/tmp/x"}  # fmt: skip
    meta = {"date": "d", "wall": 1.0, "load": (0.0, 0.0, 0.0), "machine": "m", "figures": [],
            "versions": {k: "v" for k in ("tdefx-pin", "pin", "numpy", "numba",
                                          "example-robot-data")}}  # fmt: skip
    text = rs.page([], {"noise_q": "unknown key"}, opts, meta)
    row = "| sensor noise on q, σ_q [rad] (σ_q̇ = 0) | not measured: noise_q not available |"
    assert row in text
    assert "- **noise_q**: not measured: noise_q not available in this build (unknown key)" in text


def test_quick_run_writes_a_page_whose_commands_reproduce_it(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    data = tmp_path / "data"
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", "--data", str(data), "--laws", "ctc",
         "--knobs", "dt", "--workers", "1"],
        capture_output=True, text=True, timeout=180, env=env, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    text = (data / "robustness_quick.md").read_text()
    assert "|ε| ≤ 0.01 rad" in text and "## robots/two_link.urdf" in text
    assert (data / "figures" / "robustness_atlas.png").stat().st_size > 10_000
    base = re.search(r"\| robots/two_link.urdf \| ctc \| ok \| ([0-9.e+-]+) \|", text)
    assert base, text
    # the page's own command for the baseline cell, through the real CLI, gives its number
    cmd = re.search(r"\| two_link \| ctc \| baseline \|[^`]*`(tdefx-sweep [^`]*)`", text)
    assert cmd, text
    out = tmp_path / "rerun"
    words = cmd.group(1).split()
    words[words.index("--out") + 1] = str(out)
    words[0] = str(Path(sys.executable).parent / "tdefx-sweep")
    rerun = subprocess.run([*words, "--quiet"], capture_output=True, text=True, timeout=120,
                           env=env, cwd=ROOT)  # fmt: skip
    assert rerun.returncode == 0, rerun.stderr[-2000:]
    with open(out / "summary.csv", newline="") as f:
        (row,) = list(csv.DictReader(f))
    assert f"{float(row['max_abs_error_after_transient']):.3g}" == base.group(1)
    # the dt cell: a bracket whose ends are both dt levels that divide the 1 s run
    cell = re.search(r"\| control period dt[^|]*\| ([0-9.e-]+) … ([0-9.e-]+)", text)
    assert cell, text
    assert float(cell.group(1)) < float(cell.group(2))


# ------------------------------------------------------------------ real-profile rows


def _toml_entries(path: Path) -> list[tuple[str, object]]:
    """The profile file's entries, read independently of tdefx_pin.profiles."""
    try:
        import tomllib
    except ImportError:  # pragma: no cover  (Python 3.10)
        import tomli as tomllib
    data = tomllib.loads(path.read_text())
    data.pop("profile")
    return [(key, entry["value"]) for table in data.values() for key, entry in table.items()]


def test_real_rows_remove_every_entry_of_the_profile_file(rs):
    profiles = rs.real_profiles()
    assert {"panda", "ur5", "xarm7"} <= set(profiles)
    for arm, prof in profiles.items():
        entries = _toml_entries(ROOT / "tdefx_pin" / "profiles" / f"{arm}_real.toml")
        entries = [(k, v) for k, v in entries if k != "substeps"]  # integration, not the arm
        got = rs.removals(prof)
        assert [(k, v) for k, _, v in got] == entries
        for key, off, _ in got:
            assert off == (1e-4 if key == "dt" else 0.0)
    # the armature knob's typical level is the profile file's largest joint value
    knob = next(k for k in rs.knobs() if k.name == "armature")
    panda = dict(_toml_entries(ROOT / "tdefx_pin" / "profiles" / "panda_real.toml"))
    assert knob.typical_for("panda") == max(panda["armature"])
    assert "drake" in knob.typical_note and rs.PAPER_ARM not in knob.typical


def _run(variant: str, tracks: bool, err: float) -> dict:
    return {"variant": variant, "tracks": tracks, "status": "ok", "max_err": err}


def test_real_row_names_the_single_removal_that_lets_it_track(rs):
    broken = rs.CellResult("panda", "tdc", "real", runs=[
        _run("", False, 5.0), _run("armature", False, 2.0),
        _run("torque_rate_limit", True, 3e-4), _run("dt", False, 4.0)])  # fmt: skip
    fine = rs.CellResult("ur5", "tdc", "real", runs=[_run("", True, 1e-3),
                                                     _run("dt", False, 0.5)])  # fmt: skip
    opts = {"real_arms": ["panda", "ur5"], "laws": ["tdc"], "duration": 3.0}
    lines = rs._real_rows({("panda", "tdc", "real"): broken, ("ur5", "tdc", "real"): fine},
                          opts)  # fmt: skip
    panda = next(x for x in lines if x.startswith("| panda | tdc |"))
    assert "| 5 | no | `torque_rate_limit` |" in panda and "−armature: 2;" in panda
    ur5 = next(x for x in lines if x.startswith("| ur5 | tdc |"))
    assert "| yes | — (tracks with every effect) | −dt: 0.5 |" in ur5


def test_a_knob_whose_own_base_breaks_is_no_breaking_point(rs, monkeypatch):
    """Backlash runs on an elastic arm: if that arm breaks with no backlash at all, the cell says
    so and leaves the first-to-break ranking (it read 'fails at 1e-05' when B = 0.1 diverged)."""
    knob = next(k for k in rs.knobs() if k.name == "backlash")
    assert knob.base_level == 0.0
    levels_run = []

    def fake_sweep(cell, k, levels, opts, res):
        levels_run.append(list(levels))
        res.runs.append({"level": levels[0], "tracks": False, "reason": "diverged"})
        return [False] * len(levels)

    monkeypatch.setattr(rs, "_sweep", fake_sweep)
    logger = logging.getLogger("tdefx_pin")  # run_cell quiets it (a worker's): put it back
    level = logger.level
    try:
        res = rs.run_cell(rs.Cell("ur5", "tdefxfsmc", "backlash"), {"steps": 3, "duration": 3.0})
    finally:
        logger.setLevel(level)
    assert levels_run == [[0.0]] and res.base_breaks == "diverged" and res.runs == []
    assert rs._ratio(res, knob) is None
    assert rs._cell_text(res, knob, knob.grid[-1]) == "— (its base, backlash = 0, breaks: diverged)"
