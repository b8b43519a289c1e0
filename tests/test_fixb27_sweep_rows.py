"""A sweep's rows are checked against what a sweep writes, and a sweep.json that cannot plan
them is refused.

Before: a summary.csv row with a status no sweep writes (``bogus``) counted as done (``--resume``
kept it, ``load_sweep`` returned it); junk in sweep.json's ``seed``/``axes``/``samples``
silently switched off the check of the rows' seeds and varied values (outside tester
findings 16 and 10).
"""

from __future__ import annotations

import json
import logging

import pytest

from tdefx_pin.exceptions import ConfigError
from tdefx_pin.sweep import load_sweep
from tdefx_pin.sweep.cli import main

from .catalogue.sweeps import set_summary_cell
from .conftest import SWEEP_ARGS, copy_of


def test_a_row_with_a_status_no_sweep_writes_is_dropped_and_rerun(finished, tmp_path, caplog):
    out = copy_of(finished, tmp_path)
    set_summary_cell(out, "r0001", "status", "bogus")
    with caplog.at_level(logging.WARNING):
        df = load_sweep(out)
    assert list(df.index) == ["r0000", "r0002"]
    assert "(r0001)" in caplog.text and "'status' is 'bogus'" in caplog.text
    assert main([*SWEEP_ARGS, "--out", str(out), "--resume"]) == 0
    rows = {line.split(",")[0]: line.split(",")[1]
            for line in (out / "summary.csv").read_text().splitlines()[1:]}  # fmt: skip
    assert rows == {"r0000": "ok", "r0001": "ok", "r0002": "ok"}  # r0001 ran again


@pytest.mark.parametrize("status", ["ok", "untrusted", "diverged", "failed", "crashed"])
def test_every_status_a_sweep_writes_is_a_row(finished, tmp_path, status):
    out = copy_of(finished, tmp_path)
    set_summary_cell(out, "r0001", "status", status)
    assert list(load_sweep(out).index) == ["r0000", "r0001", "r0002"]


@pytest.mark.parametrize(("key", "value", "said"), [
    ("seed", "x", "its 'seed' is \"x\", not an integer >= 0"),
    ("seed", [0], "its 'seed' is [0], not an integer >= 0"),
    ("seed", True, "its 'seed' is true, not an integer >= 0"),
    ("samples", 0, "its 'samples' is 0, not an integer >= 1"),
    ("samples", None, "its 'samples' is null, not an integer >= 1"),
    ("axes", 5, "its 'axes' 5 cannot be read again"),
    ("axes", ["kappa1=oops"], "its axes plan 1 runs, it records 3"),
    ("axes", [["x"]], "its 'axes' [[\"x\"]] cannot be read again"),
])  # fmt: skip
def test_junk_in_sweep_json_refuses_the_folder_in_one_line(finished, tmp_path, key, value,
                                                           said):  # fmt: skip
    out = copy_of(finished, tmp_path)
    set_summary_cell(out, "r0001", "initial_error_scale", "99.0")  # a tampered row it must not pass
    recorded = json.loads((out / "sweep.json").read_text())
    recorded["identity"][key] = value
    (out / "sweep.json").write_text(json.dumps(recorded))
    with pytest.raises(ConfigError) as err:
        load_sweep(out)
    text = str(err.value)
    assert "is not a sweep.json written by tdefx-sweep" in text and said in text
    assert "\n" not in text


def test_an_honest_folder_still_drops_only_the_tampered_row(finished, tmp_path):
    out = copy_of(finished, tmp_path)
    set_summary_cell(out, "r0001", "initial_error_scale", "99.0")
    assert list(load_sweep(out).index) == ["r0000", "r0002"]
