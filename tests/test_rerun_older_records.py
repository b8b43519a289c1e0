"""``--rerun`` of a summary an earlier version wrote: the forms it recorded in are its own.

Two records changed form on 2026-12-25 (the arrays did not): ``parameters.scenario`` holds
counts as integers, flags as true/false and ``measure_side`` as its word (earlier: 3.0, 1.0,
0.0), and a profile's per-period value is marked ``converted`` in a new wording, also when its
count is the profile's, with ``lengthened`` when the run's one period is longer than the
source's (earlier: ``converted`` only when the count changed, in the old wording, never
``lengthened``). A rerun of an earlier file with the same arrays said "did not reproduce"
(exit 3) over these forms alone. The earlier forms are written here as those versions wrote
them (their wording literally, not by the function the rerun uses), and an edited value in
either place still fails.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tdefx_pin.cli import main
from tdefx_pin.rerun import spec_differences

from .conftest import TWO_LINK

OLD_CONVERTED = (
    "1 periods of the profile's dt = 0.001 s are 10 periods of this run's dt = 0.0001 s "
    "(0.001 s): the source's duration kept"
)  # what versions before 2026-12-25 wrote for panda's 1 ms latency at --dt 1e-4


def _run(tmp_path, argv: list[str]) -> dict:
    out = tmp_path / "run"
    assert main([*argv, "--quiet", "--out", str(out)]) == 0
    return json.loads((out / "summary.json").read_text())


def _rerun(tmp_path, data: dict, capsys) -> tuple[int, str]:
    path = tmp_path / "older.json"
    path.write_text(json.dumps(data))
    capsys.readouterr()
    code = main(["--rerun", str(path), "--quiet", "--force", "--out", str(tmp_path / "again")])
    return code, capsys.readouterr().err


def _scenario_as_floats(data: dict) -> None:
    scen = data["parameters"]["scenario"]
    sides = {"link": 0.0, "motor": 1.0}
    for key, value in scen.items():
        if isinstance(value, bool) or isinstance(value, int):
            scen[key] = float(value)
        elif key == "measure_side":
            scen[key] = sides[value]


def _rerun_in_the_other_mode(tmp_path, data: dict) -> subprocess.CompletedProcess[str]:
    """Rerun ``data`` with the engine's other mode (its digest differs: the rounding excuse)."""
    path = tmp_path / "older.json"
    path.write_text(json.dumps(data))
    other = "1" if data["engine"] == "python" else "0"
    argv = [sys.executable, "-m", "tdefx_pin", "--rerun", str(path), "--quiet", "--force",
            "--out", str(tmp_path / "again")]  # fmt: skip
    return subprocess.run(argv, capture_output=True, text=True, timeout=600, check=False,
                          env={**os.environ, "TDEFX_PIN_FAST": other})  # fmt: skip


def test_an_earlier_summarys_float_scenario_values_pass_as_rounding(tmp_path) -> None:
    """Where the digest differs (the other engine mode), the description is compared: an
    earlier file's 0.0 for ``measure_side`` is the word "link" it stands for."""
    argv = [str(TWO_LINK), "--duration", "0.2", "--scenario", "uncertain"]  # long enough to
    data = _run(tmp_path, argv)  # round differently in the two engine modes
    assert data["parameters"]["scenario"]["measure_side"] == "link"
    _scenario_as_floats(data)
    assert data["parameters"]["scenario"]["measure_side"] == 0.0
    assert "coulomb" not in data["parameters"]["scenario"]  # friction is not a part
    data["parameters"]["scenario"].update(coulomb=0.5, payload_mass=0.5)  # never acted either
    same = _rerun_in_the_other_mode(tmp_path, data)
    assert same.returncode == 0 and "may round differently" in same.stderr, same.stderr
    data["parameters"]["scenario"]["measure_side"] = 1.0  # motor: not what ran
    edited = _rerun_in_the_other_mode(tmp_path, data)
    assert edited.returncode == 3, edited.stderr
    assert 'parameters.scenario.measure_side: recorded "motor"' in edited.stderr, edited.stderr


@pytest.fixture(scope="module")
def panda_profiled(tmp_path_factory) -> dict:
    """A panda run with its real profile at --dt 1e-4 (the latency: 1 of 1 ms = 10 periods)."""
    out = tmp_path_factory.mktemp("panda") / "run"
    argv = ["panda", "--profile", "real", "--dt", "1e-4", "--duration", "0.002"]
    assert main([*argv, "--quiet", "--out", str(out)]) == 0
    return json.loads((out / "summary.json").read_text())


def _as_before(data: dict) -> dict:
    """``data`` with its profile marks as versions before the ``lengthened`` mark wrote them."""
    old = json.loads(json.dumps(data))
    values = old["spec"]["profile"]["values"]
    for entry in values.values():
        if "converted" in entry and entry["used"] == entry["value"]:
            for mark in ("converted", "used", "lengthened"):
                entry.pop(mark, None)
    values["scenario.sensor_delay"]["converted"] = OLD_CONVERTED
    return old


def test_an_earlier_summarys_profile_marks_reproduce(tmp_path, capsys, panda_profiled) -> None:
    entry = panda_profiled["spec"]["profile"]["values"]["scenario.sensor_delay"]
    assert entry["used"] == 10 and entry["converted"] != OLD_CONVERTED  # the wording changed
    old = _as_before(panda_profiled)
    assert old != panda_profiled
    assert _rerun(tmp_path, old, capsys) == (0, "")
    edited = json.loads(json.dumps(old))
    edited["spec"]["profile"]["values"]["scenario.sensor_delay"]["converted"] = (
        OLD_CONVERTED.replace("10 periods", "20 periods")
    )
    code, err = _rerun(tmp_path, edited, capsys)
    assert code == 3 and "spec.profile.values.scenario.sensor_delay.converted" in err, err


@pytest.mark.parametrize("scenario", ["uncertain", "uncertain,friction", "saturation,noise"])
def test_a_runs_spec_and_its_recorded_scenario_values_agree(tmp_path, scenario) -> None:
    """The spec holds validation's floats, the record each value's kind: the same values."""
    data = _run(tmp_path, [str(TWO_LINK), "--duration", "0.01", "--scenario", scenario])
    assert spec_differences(data) == []
    _scenario_as_floats(data)  # an earlier version's record
    assert spec_differences(data) == []


def test_an_edited_recorded_scenario_value_is_said_though_the_arrays_match(
    tmp_path, capsys, panda_profiled
) -> None:
    """With the same arrays the description is not compared; the spec's own check says it."""
    assert spec_differences(panda_profiled) == []
    data = json.loads(json.dumps(panda_profiled))
    data["parameters"]["scenario"]["measure_side"] = "motor"
    assert spec_differences(data) == [
        'spec.scenario.params.measure_side is "link", the recorded run ran with "motor"'
    ]
    _, err = _rerun(tmp_path, data, capsys)
    assert "its spec was edited since the recorded run: spec.scenario.params.measure_side" in err
