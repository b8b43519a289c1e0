"""Session 31a: a resume that finds its files by content, not by where they sit.

- A sweep's ``sweep.json`` records its input files by role (URDF, sidecar, plugin file): a
  resume after the folder holding the URDF and the sweep was renamed (byte-identical files)
  continues it; an edited file is still refused, naming the file and where it was.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil

import pytest

from tdefx_pin.exceptions import ConfigError
from tdefx_pin.sweep import SweepSpec, parse_axis, read_rows, run_sweep

from .conftest import TWO_LINK

_AXES = [parse_axis("kd=30,40")]


def _project(folder):
    """A project folder with a copy of two_link (URDF and sidecar)."""
    folder.mkdir()
    shutil.copy(TWO_LINK, folder / "two_link.urdf")
    shutil.copy(TWO_LINK.with_suffix(".toml"), folder / "two_link.toml")
    return folder / "two_link.urdf"


def _interrupt(out):
    """Leave ``out`` as a sweep stopped after its first run: one row, one run folder."""
    lines = (out / "summary.csv").read_text().splitlines(keepends=True)
    (out / "summary.csv").write_text("".join(lines[:2]))
    for run in sorted((out / "runs").iterdir())[1:]:
        shutil.rmtree(run)


def _spec(urdf):
    return SweepSpec(robot=str(urdf), axes=_AXES, controller="tdc", simulation={"duration": 0.02})


def test_a_resume_after_the_project_folder_was_renamed_continues_the_sweep(tmp_path):
    urdf = _project(tmp_path / "proj")
    run_sweep(_spec(urdf), tmp_path / "proj" / "sw", backend="serial")
    _interrupt(tmp_path / "proj" / "sw")
    os.rename(tmp_path / "proj", tmp_path / "moved")
    moved = tmp_path / "moved"
    report = run_sweep(_spec(moved / "two_link.urdf"), moved / "sw", backend="serial",
                       resume=True)  # fmt: skip
    assert (report.skipped, report.counts) == (1, {"ok": 1})
    assert [r["run_id"] for r in read_rows(moved / "sw")] == ["r0000", "r0001"]
    record = json.loads((moved / "sw" / "sweep.json").read_text())["inputs"]
    assert record["urdf"]["path"] == str((moved / "two_link.urdf").resolve())  # where it is now


def test_a_resume_from_elsewhere_of_a_relative_path_naming_another_file_is_refused(
    tmp_path, monkeypatch
):
    urdf = _project(tmp_path / "a")
    _project(tmp_path / "b")
    other = tmp_path / "b" / "two_link.urdf"
    other.write_text(other.read_text().replace('<mass value="0.15"/>', '<mass value="9.0"/>', 1))
    out = tmp_path / "sw"
    monkeypatch.chdir(tmp_path / "a")
    run_sweep(_spec("two_link.urdf"), out, backend="serial")
    _interrupt(out)
    monkeypatch.chdir(tmp_path / "b")  # "two_link.urdf" is b's 9 kg arm here
    with pytest.raises(ConfigError) as err:
        run_sweep(_spec("two_link.urdf"), out, backend="serial", resume=True)
    then = hashlib.sha256(urdf.read_bytes()).hexdigest()
    now = hashlib.sha256(other.read_bytes()).hexdigest()
    assert str(err.value) == (
        f"resume=True: two_link.urdf changed since the sweep started (was {urdf.resolve()}, "
        f"sha256 {then[:12]} then, sha256 {now[:12]} now): start a new sweep in another folder"
    )
    assert len(read_rows(out)) == 1  # nothing ran


def _as_written_before(out, robot):
    """Rewrite ``out/sweep.json`` as session 30 wrote it: the robot and inputs by path."""
    record = json.loads((out / "sweep.json").read_text())
    record["identity"]["robot"] = robot
    record["inputs"] = {e["path"]: e["sha256"] for e in record["inputs"].values()}
    (out / "sweep.json").write_text(json.dumps(record))


def test_a_sweep_json_that_records_its_inputs_by_path_resumes_after_a_move(tmp_path):
    urdf = _project(tmp_path / "proj")
    run_sweep(_spec(urdf), tmp_path / "proj" / "sw", backend="serial")
    _interrupt(tmp_path / "proj" / "sw")
    _as_written_before(tmp_path / "proj" / "sw", str(urdf.resolve()))
    os.rename(tmp_path / "proj", tmp_path / "moved")
    moved = tmp_path / "moved"
    report = run_sweep(_spec(moved / "two_link.urdf"), moved / "sw", backend="serial",
                       resume=True)  # fmt: skip
    assert (report.skipped, report.counts) == (1, {"ok": 1})
    record = json.loads((moved / "sw" / "sweep.json").read_text())
    assert set(record["inputs"]) == {"urdf", "sidecar"}  # rewritten by role
    assert record["identity"]["robot"] == "two_link.urdf"


def test_a_built_in_robot_by_name_resumes_when_the_package_sits_elsewhere(tmp_path):
    spec = SweepSpec(robot="two_link", axes=_AXES, controller="tdc",
                     simulation={"duration": 0.02})  # fmt: skip
    out = tmp_path / "sw"
    run_sweep(spec, out, backend="serial")
    _interrupt(out)
    record = json.loads((out / "sweep.json").read_text())
    assert record["identity"]["robot"] == "two_link"
    for entry in record["inputs"].values():  # as a reinstall elsewhere leaves it
        entry["path"] = "/old/venv/site-packages/tdefx_pin/robots/" + entry["path"].split("/")[-1]
    (out / "sweep.json").write_text(json.dumps(record))
    report = run_sweep(spec, out, backend="serial", resume=True)
    assert (report.skipped, report.counts) == (1, {"ok": 1})
    # and a session-30 record of it (by path) too
    _interrupt(out)
    _as_written_before(out, "two_link")
    record = json.loads((out / "sweep.json").read_text())
    record["inputs"] = {f"/old/venv/{i}.x": d for i, d in enumerate(record["inputs"].values())}
    (out / "sweep.json").write_text(json.dumps(record))
    report = run_sweep(spec, out, backend="serial", resume=True)
    assert (report.skipped, report.counts) == (1, {"ok": 1})


def test_a_sweep_json_by_path_whose_urdf_was_edited_is_refused_in_one_line(tmp_path):
    urdf = _project(tmp_path / "proj")
    out = tmp_path / "proj" / "sw"
    run_sweep(_spec(urdf), out, backend="serial")
    _interrupt(out)
    _as_written_before(out, str(urdf.resolve()))
    then = hashlib.sha256(urdf.read_bytes()).hexdigest()
    urdf.write_text(urdf.read_text().replace('<mass value="0.15"/>', '<mass value="9.0"/>', 1))
    now = hashlib.sha256(urdf.read_bytes()).hexdigest()
    with pytest.raises(ConfigError) as err:  # in place: the path names it
        run_sweep(_spec(urdf), out, backend="serial", resume=True)
    assert str(err.value) == (
        f"resume=True: {urdf.resolve()} changed since the sweep started (sha256 {then[:12]} "
        f"then, sha256 {now[:12]} now): start a new sweep in another folder"
    )
    os.rename(tmp_path / "proj", tmp_path / "moved")  # moved as well: the digests name it
    moved = tmp_path / "moved"
    with pytest.raises(ConfigError) as err:
        run_sweep(_spec(moved / "two_link.urdf"), moved / "sw", backend="serial", resume=True)
    side = hashlib.sha256(TWO_LINK.with_suffix(".toml").read_bytes()).hexdigest()
    recorded = ", ".join(f"sha256 {d[:12]}" for d in sorted([then, side]))
    assert str(err.value) == (
        f"resume=True: {(moved / 'two_link.urdf').resolve()} changed since the sweep started "
        f"(sha256 {now[:12]} now; the files it read then: {recorded}): start a new sweep in "
        "another folder"
    )
    assert len(read_rows(moved / "sw")) == 1


_LAW = '''
import tdefx_pin as tp
from tdefx_pin.parameters import ParamSpec


class Law(tp.Controller):
    """PD + TDE, file plugin of the test (GAIN written below)."""

    name = "law-s31a"
    alpha_key = "alpha"
    PARAMS = (ParamSpec("alpha", 0.6, 0.0, None, per_joint=True, unit="kg m^2", doc="gain"),
              ParamSpec("kd", 40.0, 0.0, None, unit="1/s", doc="damping"))

    def reset(self, n_dof, dt, horizon):
        self.alpha = self.per_joint("alpha", n_dof)

    def compute(self, meas, ref):
        psi_hat = meas.ddq - meas.u_prev / self.alpha
        accel = ref.ddq - self.scalar("kd") * meas.derror - GAIN * meas.error
        return tp.ControlOutput(u=self.alpha * (accel - psi_hat), psi_hat=psi_hat)


GAIN = 400.0
'''


def test_a_file_plugin_given_by_absolute_path_resumes_after_a_move_and_not_once_edited(
    tmp_path,
):
    urdf = _project(tmp_path / "proj")
    (tmp_path / "proj" / "law.py").write_text(_LAW)

    def spec(folder):
        law = f"{folder / 'law.py'}:Law"
        return SweepSpec(robot=str(folder / "two_link.urdf"), axes=_AXES, controller=law,
                         simulation={"duration": 0.02})  # fmt: skip

    run_sweep(spec(urdf.parent), tmp_path / "proj" / "sw", backend="serial")
    _interrupt(tmp_path / "proj" / "sw")
    os.rename(tmp_path / "proj", tmp_path / "moved")
    moved = tmp_path / "moved"
    report = run_sweep(spec(moved), moved / "sw", backend="serial", resume=True)
    assert (report.skipped, report.counts) == (1, {"ok": 1})
    assert json.loads((moved / "sw" / "sweep.json").read_text())["identity"]["controller"] == (
        "law.py:Law"
    )
    _interrupt(moved / "sw")
    law = moved / "law.py"
    then = hashlib.sha256(law.read_bytes()).hexdigest()
    law.write_text(_LAW.replace("GAIN = 400.0", "GAIN = 900.0"))
    now = hashlib.sha256(law.read_bytes()).hexdigest()
    with pytest.raises(ConfigError) as err:
        run_sweep(spec(moved), moved / "sw", backend="serial", resume=True)
    assert str(err.value) == (
        f"resume=True: {law.resolve()} changed since the sweep started (sha256 {then[:12]} "
        f"then, sha256 {now[:12]} now): start a new sweep in another folder"
    )


# --- R7: no more workers than runs to do, by default too ----------------------------------------


def test_a_local_dask_cluster_by_default_starts_no_more_workers_than_runs(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    import tdefx_pin.sweep.backends as backends

    monkeypatch.setattr(backends, "default_workers", lambda: 3)  # a 3-core machine
    spec = SweepSpec(robot="two_link", axes=_AXES, controller="tdc",
                     simulation={"duration": 0.02})  # fmt: skip
    report = run_sweep(spec, tmp_path / "sw", backend="dask")
    assert report.backend == "dask (local cluster, 2 workers)"  # 2 runs: 2 processes
    assert report.counts == {"ok": 2}


def test_the_workers_to_start_are_capped_to_the_runs_except_where_none_are_started(monkeypatch):
    import tdefx_pin.sweep.backends as backends
    from tdefx_pin.sweep.runner import workers_to_start

    monkeypatch.setattr(backends, "default_workers", lambda: 8)
    assert workers_to_start("process", None, None, 2) == 2
    assert workers_to_start("dask", None, None, 20) == 8
    assert workers_to_start("dask", None, None, 0) == 1  # a resume with nothing left
    assert workers_to_start("process", 5, None, 3) == 3
    assert workers_to_start("batch", None, None, 2) is None  # its default: one worker
    assert workers_to_start("batch", 4, None, 2) == 2
    assert workers_to_start("dask", None, "tcp://h:8786", 2) is None  # a cluster's own


# --- --resume --dry-run checks as --resume does ------------------------------------------------


def test_a_resume_dry_run_refuses_an_edited_urdf_as_the_resume_does(tmp_path, capsys):
    from tdefx_pin.sweep.cli import main as sweep_main

    urdf = _project(tmp_path / "proj")
    out = tmp_path / "sw"
    args = [str(urdf), "--vary", "kd=30,40", "--controller", "tdc", "--duration", "0.02",
            "--backend", "serial", "--out", str(out), "--quiet"]  # fmt: skip
    assert sweep_main(args) == 0
    _interrupt(out)
    assert sweep_main([*args, "--resume", "--dry-run"]) == 0
    listed, counted = capsys.readouterr().out.splitlines()
    assert (listed.split()[0], listed.split()[-1]) == ("r0001", "kd=40.0")  # the run left
    assert counted == "2 runs, 1 done: --resume would run 1"
    urdf.write_text(urdf.read_text().replace('<mass value="0.15"/>', '<mass value="9.0"/>', 1))
    before = (out / "summary.csv").read_bytes()
    assert sweep_main([*args, "--resume", "--dry-run"]) == 2
    dry = capsys.readouterr()
    assert sweep_main([*args, "--resume"]) == 2
    real = capsys.readouterr()
    assert "changed since the sweep started" in dry.err
    assert dry.err == real.err and dry.out == ""
    assert (out / "summary.csv").read_bytes() == before


# --- R9: one reading of a list of names ---------------------------------------------------------

_TWICE = re.compile(r"(?P<what>\S+) '(?P<text>[^']*)' names '(?P<name>[^']*)' twice; give each "
                    r"(?P<noun>\w+) once, e.g. (?P<example>\S+)")  # fmt: skip
_EMPTY = re.compile(r"(?P<what>\S+) '(?P<text>[^']*)' has an empty name; give names separated by "
                    r"commas, e.g. (?P<example>\S+)\. Valid choices: (?P<choices>.+)")  # fmt: skip


def _refusal(call):
    with pytest.raises(ConfigError) as err:
        call()
    return str(err.value)


@pytest.mark.parametrize(
    ("text", "twice"), [("tdc,ctc,tdc", "tdc"), ("ctc, ctc", "ctc"), ("pd,tdc,pd,tdc", "pd")]
)
def test_controllers_and_scenarios_named_twice_are_refused_alike(text, twice):
    from tdefx_pin.cli import listed_controllers
    from tdefx_pin.scenarios import parse_scenario_names

    scenarios = text.replace("tdc", "uncertain").replace("ctc", "noise").replace("pd", "payload")
    effect = twice.replace("tdc", "uncertain").replace("ctc", "noise").replace("pd", "payload")
    for call, what, shown, name, noun in (
        (lambda: listed_controllers(text), "--controllers", text, twice, "controller"),
        (lambda: parse_scenario_names(scenarios), "scenario", scenarios, effect, "effect"),
    ):
        m = _TWICE.fullmatch(_refusal(call))
        assert m is not None, _refusal(call)
        assert (m["what"], m["text"], m["name"], m["noun"]) == (what, shown, name, noun)


def test_controllers_and_scenarios_with_an_empty_name_are_refused_alike():
    from tdefx_pin.cli import listed_controllers
    from tdefx_pin.controllers import CONTROLLERS
    from tdefx_pin.scenarios import SCENARIOS, parse_scenario_names

    for call, what, choices in (
        (lambda: listed_controllers("tdc,,ctc"), "--controllers", CONTROLLERS),
        (lambda: parse_scenario_names("uncertain,"), "scenario", SCENARIOS),
    ):
        m = _EMPTY.fullmatch(_refusal(call))
        assert m is not None, _refusal(call)
        assert m["what"] == what
        assert m["choices"].split(", ") == sorted(choices)
    assert listed_controllers(" tdc , ctc") == ["tdc", "ctc"]  # each name stripped


def test_a_sidecar_removed_or_added_since_the_sweep_started_is_named_by_its_role(
    tmp_path, monkeypatch
):
    urdf = _project(tmp_path / "proj")
    monkeypatch.chdir(tmp_path / "proj")
    out = tmp_path / "proj" / "sw"
    run_sweep(_spec(urdf), out, backend="serial")
    _interrupt(out)
    sidecar = urdf.with_suffix(".toml")
    digest = hashlib.sha256(sidecar.read_bytes()).hexdigest()
    sidecar.rename(tmp_path / "kept.toml")
    with pytest.raises(ConfigError) as err:
        run_sweep(_spec(urdf), out, backend="serial", resume=True)
    assert str(err.value) == (
        f"resume=True: the sweep read the sidecar two_link.toml when it started (sha256 "
        f"{digest[:12]}) and reads none now: start a new sweep in another folder"
    )
    # a sweep of the arm without its sidecar, resumed once it has one
    run_sweep(_spec(urdf), tmp_path / "bare", backend="serial")
    _interrupt(tmp_path / "bare")
    (tmp_path / "kept.toml").rename(sidecar)
    with pytest.raises(ConfigError) as err:
        run_sweep(_spec(urdf), tmp_path / "bare", backend="serial", resume=True)
    assert str(err.value) == (
        f"resume=True: two_link.toml is read now (the sidecar, sha256 {digest[:12]}) but was not "
        "when the sweep started: start a new sweep in another folder"
    )


@pytest.mark.parametrize(
    "inputs",
    [{"urdf": {"path": 3, "sha256": "ab"}}, {"robot": {"path": "/a", "sha256": "ab"}},
     ["urdf"], {"urdf": "ab", "sidecar": {"path": "/a", "sha256": "ab"}}],
)  # fmt: skip
def test_a_damaged_inputs_record_is_refused_in_one_line(tmp_path, inputs):
    urdf = _project(tmp_path / "proj")
    out = tmp_path / "sw"
    run_sweep(_spec(urdf), out, backend="serial")
    record = json.loads((out / "sweep.json").read_text())
    record["inputs"] = inputs
    (out / "sweep.json").write_text(json.dumps(record))
    with pytest.raises(ConfigError) as err:
        run_sweep(_spec(urdf), out, backend="serial", resume=True)
    assert str(err.value) == (
        f"resume=True: {out / 'sweep.json'} is not a sweep.json written by tdefx-sweep (damaged "
        "inputs); move the folder away to start again, or choose another folder"
    )


def test_a_rerun_of_a_built_in_robot_from_another_install_names_no_changed_file():
    import tdefx_pin as tp
    from tdefx_pin.rerun import changed_inputs

    robot = tp.load_robot("two_link")
    spec = tp.resolve_spec(robot, controller="tdc")
    urdf = hashlib.sha256(open(robot.urdf_path, "rb").read()).hexdigest()
    side = hashlib.sha256(open(robot.sidecar, "rb").read()).hexdigest()
    old = "/old/venv/site-packages/tdefx_pin/robots/"
    moved = {"inputs": {old + "two_link.urdf": urdf, old + "two_link.toml": side}}
    assert changed_inputs(moved, robot, spec) == []
    edited = {"inputs": {old + "two_link.urdf": "0" * 64, old + "two_link.toml": side}}
    assert changed_inputs(edited, robot, spec) == [
        f"{os.path.realpath(robot.urdf_path)} is read now but was not by the recorded run",
        f"{old}two_link.urdf, read by the recorded run, is not read now",
    ]


def test_a_rerun_record_whose_inputs_are_not_paths_and_digests_is_said_not_a_crash():
    """A summary.json is data from outside: an ``inputs`` entry holding a list or a number
    (review 31) made the digest comparison raise TypeError (unhashable) with a traceback."""
    import tdefx_pin as tp
    from tdefx_pin.rerun import changed_inputs

    robot = tp.load_robot("two_link")
    spec = tp.resolve_spec(robot, controller="tdc")
    side = hashlib.sha256(open(robot.sidecar, "rb").read()).hexdigest()
    urdf = os.path.realpath(robot.urdf_path)
    record = {"inputs": {urdf: ["a", "list"], os.path.realpath(robot.sidecar): side, "n": 3}}
    assert changed_inputs(record, robot, spec) == [
        "the recorded inputs have 2 entries that are not a path and its sha256",
        f"{urdf} is read now but was not by the recorded run",  # its entry was no record
    ]
