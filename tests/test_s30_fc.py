"""outside30 findings: the atlas's real-profile rows (a refused removal), the panda command filter.

- scripts/robustness_study.py: a profile entry whose removal the package refuses at plan time
  (xarm7 without its armature needs substeps = 212) was swallowed with every later removal,
  and the row then said "none alone" having tried none.
"""

from __future__ import annotations

import importlib.util
import logging
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "robustness_study.py"

#: The plan-time refusal run_sweep raises for xarm7 --profile real --vary armature=0.
REFUSAL = (
    "run r0000 (armature=0.0): the plant's damping/stiffness (fastest mode 1.488e+04 1/s on the "
    "sampled poses, h_rk·|μ| = 29.8 at dt/substeps = 0.002 s) is beyond RK4's stability (|R| > "
    "1; 2.785 for a damper): the passive terms would pump energy into the arm; use substeps=212 "
    "or dt=3.77358490566e-05"
)


@pytest.fixture(scope="module")
def rs():
    spec = importlib.util.spec_from_file_location("robustness_study_s30_fc", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def _run(variant: str, tracks: bool, err: float) -> dict:
    return {"variant": variant, "tracks": tracks, "status": "ok", "max_err": err,
            "reason": "ok" if tracks else "> band"}  # fmt: skip


def _quiet_run_real(rs, cell):
    logger = logging.getLogger("tdefx_pin")  # run_cell quiets it (a worker's): put it back
    level = logger.level
    try:
        return rs.run_cell(cell, {"steps": 3, "duration": 3.0, "transient": 1.0, "band": 1e-2})
    finally:
        logger.setLevel(level)


def test_a_refused_removal_is_an_entry_and_the_other_removals_still_run(rs, monkeypatch):
    from tdefx_pin.exceptions import ConfigError

    tried = []

    def fake_real_sweep(cell, key, off, opts, res):
        tried.append(key)
        if key == "armature":
            raise ConfigError(REFUSAL)
        res.runs.append({**_run(key or "", False, 0.027), "level": math.nan})
        return False

    monkeypatch.setattr(rs, "_real_sweep", fake_real_sweep)
    res = _quiet_run_real(rs, rs.Cell("xarm7", "ctc", rs.REAL_PROFILE))
    # every effect entry of the xarm7 profile that is not off is tried, in file order; substeps
    # (an integration setting) is not an effect to remove
    assert tried == [None, "armature", "sensor_delay", "dt"]
    assert res.error == ""
    assert [x["variant"] for x in res.runs] == ["", "armature", "sensor_delay", "dt"]
    refused = res.runs[1]
    assert refused["status"] == "refused" and refused["tracks"] is False
    assert refused["reason"] == "needs substeps = 212"
    assert rs.ran(res) == 3


def test_a_refused_all_on_run_is_the_cells_error(rs, monkeypatch):
    from tdefx_pin.exceptions import ConfigError

    def fake_real_sweep(cell, key, off, opts, res):
        raise ConfigError("profile cannot run")

    monkeypatch.setattr(rs, "_real_sweep", fake_real_sweep)
    res = _quiet_run_real(rs, rs.Cell("xarm7", "ctc", rs.REAL_PROFILE))
    assert res.runs == [] and res.error == "ConfigError: profile cannot run"
    assert (
        rs.real_row("xarm7", "ctc", res)
        == "| xarm7 | ctc | ConfigError: profile cannot run | | | |"
    )


def _rows(rs, runs):
    r = rs.CellResult("xarm7", "ctc", "real", runs=runs)
    opts = {"real_arms": ["xarm7"], "laws": ["ctc"], "duration": 3.0}
    lines = rs._real_rows({("xarm7", "ctc", "real"): r}, opts)
    return next(x for x in lines if x.startswith("| xarm7 | ctc |"))


def test_none_alone_only_when_every_removal_ran(rs):
    refused = rs.refused_run("armature", REFUSAL)
    row = _rows(rs, [_run("", False, 0.0264), refused, _run("sensor_delay", False, 0.027),
                     _run("dt", False, 0.027)])  # fmt: skip
    assert "none alone" not in row
    assert "| 0.0264 | no | none of those that ran (−armature refused, not tried) |" in row
    assert row.endswith("| −armature: refused (needs substeps = 212); −sensor_delay: 0.027; "
                        "−dt: 0.027 |")  # fmt: skip
    # every removal ran and none tracks: "none alone"
    row = _rows(rs, [_run("", False, 0.0264), _run("sensor_delay", False, 0.027)])
    assert "| no | none alone | −sensor_delay: 0.027 |" in row
    # a removal that tracks is named even when another one was refused
    row = _rows(rs, [_run("", False, 0.0264), refused, _run("dt", True, 1e-4)])
    assert "| no | `dt` | −armature: refused (needs substeps = 212); −dt: 0.0001 |" in row


def test_a_refusal_without_a_named_setting_keeps_its_first_line(rs):
    cli = "...; use --substeps 212 ([simulation] substeps = 212) or --dt 3.77e-05"
    assert rs.refused_run("armature", cli)["reason"] == "needs substeps = 212"
    entry = rs.refused_run("coulomb", "coulomb must be >= 0\nsecond line")
    assert entry["reason"] == "coulomb must be >= 0" and entry["error"].endswith("second line")


OLD_PAGE = """# Robustness atlas

Generated by `python scripts/robustness_study.py` on 2026-12-24 08:17 UTC in 912 s wall.

## panda

| knob | tdc |
|---|---|
| dt | 0.001 … 0.002 (band) |

## Real profiles: all effects together, then each one removed

old intro

| arm | law | all on | tracks | fix | each |
|---|---|---|---|---|---|
| xarm7 | ctc | 0.0264 | no | none alone |  |

## Figures

![atlas](figures/robustness_atlas.png)

## Re-running a cell

| arm | law | knob | wall [s] | runs | commands |
|---|---|---|---|---|---|
| panda | tdc | dt | 9.0 | 4 | `tdefx-sweep panda ...` |
| xarm7 | ctc | real | 0.3 | 1 | `old` |
"""


def test_real_only_replaces_that_section_and_its_rows_and_keeps_the_rest(rs):
    xarm = rs.CellResult("xarm7", "ctc", "real", wall_s=2.5, commands=["a", "b", "c"], runs=[
        _run("", False, 0.0264), rs.refused_run("armature", REFUSAL),
        _run("sensor_delay", False, 0.027)])  # fmt: skip
    ur5 = rs.CellResult("ur5", "ctc", "real", wall_s=8.0, commands=["d"],
                        runs=[_run("", True, 1e-3)])  # fmt: skip
    opts = {"real_arms": ["xarm7", "ur5"], "laws": ["ctc"], "duration": 3.0, "workers": 2}
    meta = {"date": "2026-12-24 16:00 UTC", "wall": 60.0, "load": (3.0, 0, 0),
            "versions": {"tdefx-pin": "0.1.0"}}  # fmt: skip
    new = rs.splice_real(OLD_PAGE, [xarm, ur5], opts, meta)
    lines = new.split("\n")
    # the rest of the page is kept as it was
    keep = OLD_PAGE.split("## Real profiles")[0].split("\n")[3:-1]  # up to its blank line
    assert lines[3 : 3 + len(keep)] == keep
    assert "![atlas](figures/robustness_atlas.png)" in lines
    assert "| panda | tdc | dt | 9.0 | 4 | `tdefx-sweep panda ...` |" in lines
    # the section: new rows only, and what the re-run was
    section = new.split("## Real profiles")[1].split("## Figures")[0]
    assert "old intro" not in section and "| none alone |" not in section
    assert "−armature: refused (needs substeps = 212)" in section
    assert (
        "--real-only` on 2026-12-24 16:00 UTC in 60 s wall (3 runs in 3 sweeps, 1 removal "
        "refused before running"
    ) in section
    assert "| ur5 | ctc | 0.001 | yes |" in section
    # the re-run table: xarm7's row replaced in place (2 runs ran, 3 sweeps), ur5's appended
    table = new.split("## Re-running a cell")[1].strip().split("\n")
    assert table[-2:] == ["| xarm7 | ctc | real | 2.5 | 2 | `a`<br>`b`<br>`c` |",
                          "| ur5 | ctc | real | 8.0 | 1 | `d` |"]  # fmt: skip
    assert "`old`" not in new
    # the header says when the section was re-run, once, also after a second re-run
    again = rs.splice_real(new, [xarm, ur5], opts, {**meta, "date": "2026-12-24 17:00 UTC"})
    head = again.split("\n")[2]
    assert head.startswith("Generated by `python scripts/robustness_study.py` on 2026-12-24 08:17")
    assert head.count("re-run alone") == 1 and head.endswith(
        "on 2026-12-24 17:00 UTC (`--real-only`)."
    )
    assert again.count("| xarm7 | ctc | real |") == 1 and again.count("| ur5 | ctc | real |") == 1


def test_real_only_refuses_a_page_without_the_section(rs):
    meta = {"date": "d", "wall": 1.0, "load": (0.0,), "versions": {"tdefx-pin": "0"}}
    with pytest.raises(SystemExit, match="no '## Real profiles' section"):
        rs.splice_real("# page\n\nGenerated by x.\n", [], {"real_arms": [], "laws": []}, meta)


# ------------------------------------------------------------------ panda's command filter


def _libfranka_lowpass(sample_time: float, y: float, y_last: float, cutoff: float) -> float:
    """libfranka's franka::lowpassFilter (src/lowpass_filter.cpp), transcribed."""
    gain = sample_time / (sample_time + (1.0 / (2.0 * math.pi * cutoff)))
    return gain * y + (1 - gain) * y_last


def test_the_panda_profiles_lag_has_libfrankas_gain_per_period():
    """The profile said "libfranka's 100 Hz filter" but its lag at 100 Hz has gain 0.4665 per
    1 ms period, libfranka's filter 0.3859 (equal to the lag at 77.6 Hz)."""
    import numpy as np

    from tdefx_pin.engine.drive import current_loop
    from tdefx_pin.profiles import load_profile

    prof = load_profile("real", "panda")
    f_c = prof.sections["scenario"]["current_bandwidth"]
    h = prof.sections["simulation"]["dt"]
    assert h == 1e-3  # libfranka's 1 kHz loop: the equivalence is for this period
    b = current_loop.pack(np.array([float(f_c)]), h)
    y, ref = np.zeros(1), 0.0
    current_loop.step(b, np.zeros(1), y)  # the drive starts at its first setpoint, 0
    for _ in range(20):  # a unit step: both recursions from 0 towards 1
        current_loop.step(b, np.ones(1), y)
        ref = _libfranka_lowpass(h, 1.0, ref, 100.0)
        assert abs(y[0] - ref) < 2e-6  # 77.596 Hz is ln(1 + 0.2 pi)/(2 pi ms) to 5 digits
    # the closed form the source quotes
    assert abs(f_c - math.log(1 + 2 * math.pi * 100.0 * h) / (2 * math.pi * h)) < 5e-4
    source = prof.sources["scenario.current_bandwidth"]
    assert "77.596 Hz" in source and "0.38587" in source and "not reported" in source


def test_the_packages_own_refusal_names_the_setting_it_needs(rs, tmp_path):
    """The refusal the atlas meets (xarm7's damping without armature at its 2 ms RK4 step)."""
    from tdefx_pin.exceptions import TdefxError
    from tdefx_pin.sweep import SweepSpec, parse_axis, run_sweep

    spec = SweepSpec("xarm7", [parse_axis("armature=0")], controller="ctc", scenario="uncertain",
                     simulation={"duration": 0.1}, profile="real")  # fmt: skip
    with pytest.raises(TdefxError) as info:
        run_sweep(spec, tmp_path / "sw", backend="serial")
    assert rs.refused_run("armature", str(info.value))["reason"] == "needs substeps = 212"
