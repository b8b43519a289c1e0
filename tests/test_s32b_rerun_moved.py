"""``--rerun`` of a run folder moved or copied elsewhere (outside review 32).

A run records its URDF by absolute path (``spec.robot.source``) and SHA-256 (``inputs``). On
another machine, or after the folder moved with its arm, that path is gone and the rerun failed
on it. Now the URDF is the one ``--rerun-urdf`` names, or a copy of the recorded name in the run
folder, or the shipped robot of that name, each used only if its SHA-256 is the recorded one;
else one line names the missing file, its digest and the flag. The summary is data from
outside: only the folder the user named is looked in, never through a link, reads bounded.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.rerun import find_recorded_urdf
from tdefx_pin.result import run_digest_of
from tdefx_pin.spec import RunSpec

ROOT = Path(__file__).resolve().parents[1]
TWO_LINK = ROOT / "robots" / "two_link.urdf"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A run of a copy of two_link at arm/arm.urdf whose arm/ folder then moved away."""
    tmp = tmp_path_factory.mktemp("moved")
    (tmp / "arm").mkdir()
    shutil.copyfile(TWO_LINK, tmp / "arm" / "arm.urdf")
    robot = tp.load_robot(tmp / "arm" / "arm.urdf")
    result = tp.simulate(robot, tp.TDEFxFSMC(), duration=0.002)
    summary = json.loads(json.dumps(result.summary))
    summary["run_digest"] = run_digest_of(result.arrays)  # as the run folder records it
    (tmp / "arm").rename(tmp / "moved")
    return tmp, summary


def _spec(summary):
    return RunSpec.from_dict(summary["spec"])


def _folder(tmp, name):
    run = tmp / name
    run.mkdir()
    return run / "summary.json"


def test_the_recorded_path_is_gone_and_nothing_checks_out(recorded):
    tmp, summary = recorded
    source = summary["spec"]["robot"]["source"]
    assert source == str(tmp / "arm" / "arm.urdf") and not Path(source).exists()
    path = _folder(tmp, "bare")
    with pytest.raises(ConfigError) as err:
        find_recorded_urdf(summary, _spec(summary), path)
    text = str(err.value)
    assert f"the URDF {source!r}, is not there" in text
    digest = summary["inputs"][source]
    assert f"give it with --rerun-urdf PATH (its sha256 is {digest[:12]}...)" in text
    assert f"or copy it into {str(path.parent)!r}" in text


def test_a_copy_in_the_run_folder_with_the_recorded_digest_is_read(recorded):
    tmp, summary = recorded
    path = _folder(tmp, "copied")
    shutil.copyfile(TWO_LINK, path.parent / "arm.urdf")
    found = find_recorded_urdf(summary, _spec(summary), path)
    spec, line = found.spec, found.line
    assert spec.robot.source == str(path.parent.resolve() / "arm.urdf")
    assert line is not None and "is not there; reading" in line
    assert spec.robot.lock == _spec(summary).robot.lock  # only where the file is changes
    again = tp.simulate(tp.spec.load_spec_robot(spec), tp.TDEFxFSMC(), duration=0.002)
    assert run_digest_of(again.arrays) == summary["run_digest"]


@pytest.mark.parametrize("kind", ["edited", "link", "folder"])
def test_a_copy_that_is_not_the_recorded_file_is_refused(recorded, kind):
    tmp, summary = recorded
    path = _folder(tmp, f"bad-{kind}")
    copy = path.parent / "arm.urdf"
    if kind == "edited":
        copy.write_bytes(TWO_LINK.read_bytes() + b"<!-- edited -->\n")
    elif kind == "link":  # to the very file: still not followed
        copy.symlink_to(tmp / "moved" / "arm.urdf")
    else:
        copy.mkdir()
    with pytest.raises(ConfigError) as err:
        find_recorded_urdf(summary, _spec(summary), path)
    text = str(err.value)
    assert "give it with --rerun-urdf PATH" in text and "\n" not in text
    said = {"edited": "is not the file it read (sha256 ", "link": "is a symbolic link",
            "folder": "is a directory"}  # fmt: skip
    assert said[kind] in text


def test_without_a_recorded_digest_no_copy_is_trusted(recorded):
    tmp, summary = recorded
    path = _folder(tmp, "nodigest")
    shutil.copyfile(TWO_LINK, path.parent / "arm.urdf")
    stripped = {k: v for k, v in summary.items() if k != "inputs"}
    with pytest.raises(ConfigError, match="records no sha256 of it to check a copy against"):
        find_recorded_urdf(stripped, _spec(summary), path)
    # named by the user, it is read, and a warning (shown even with --quiet) says unchecked
    found = find_recorded_urdf(stripped, _spec(summary), path, tmp / "moved" / "arm.urdf")
    spec, line = found.spec, found.line
    assert line is None and found.warning is not None and "not checked" in found.warning
    assert spec.robot.source == str((tmp / "moved" / "arm.urdf").resolve())


def test_the_named_urdf_must_be_the_recorded_one(recorded):
    tmp, summary = recorded
    path = _folder(tmp, "named")
    found = find_recorded_urdf(summary, _spec(summary), path, tmp / "moved" / "arm.urdf")
    spec, line = found.spec, found.line
    assert spec.robot.source == str((tmp / "moved" / "arm.urdf").resolve())
    assert line is not None and "(its sha256 is the recorded one)" in line
    other = ROOT / "robots" / "planar_3link.urdf"
    with pytest.raises(ConfigError, match="is not the URDF the recorded run read"):
        find_recorded_urdf(summary, _spec(summary), path, other)


def test_the_shipped_robot_of_the_recorded_name_and_digest_is_read(recorded):
    """A run of ``robots/two_link.urdf`` from another install: the path names that install."""
    tmp, summary = recorded
    gone = "/another/install/robots/two_link.urdf"
    edited = json.loads(json.dumps(summary))
    edited["spec"]["robot"]["source"] = gone
    edited["inputs"] = {gone: summary["inputs"][summary["spec"]["robot"]["source"]]}
    found = find_recorded_urdf(edited, _spec(edited), _folder(tmp, "shipped"))
    spec, line = found.spec, found.line
    assert Path(spec.robot.source).name == "two_link.urdf"
    assert Path(spec.robot.source).read_bytes() == TWO_LINK.read_bytes()
    assert line is not None and repr(gone) in line


def test_a_present_recorded_path_and_a_robot_by_name_are_left_alone(recorded, tmp_path):
    _, summary = recorded
    here = json.loads(json.dumps(summary))
    here["spec"]["robot"]["source"] = str(TWO_LINK.resolve())
    sidecar = TWO_LINK.with_suffix(".toml")  # read by a run of two_link, so recorded
    here["inputs"][str(sidecar.resolve())] = hashlib.sha256(sidecar.read_bytes()).hexdigest()
    spec = _spec(here)
    found = find_recorded_urdf(here, spec, tmp_path / "summary.json")
    assert (found.spec, found.line) == (spec, None)
    assert found.data == TWO_LINK.read_bytes()  # the bytes checked, which the loader parses
    named = json.loads(json.dumps(summary))
    named["spec"]["robot"]["source"] = "two_link"
    assert find_recorded_urdf(named, _spec(named), tmp_path / "summary.json").line is None
    with pytest.raises(ConfigError, match="ran the robot 'two_link' by name: drop --rerun-urdf"):
        find_recorded_urdf(named, _spec(named), tmp_path / "summary.json", TWO_LINK)


def test_the_command_line_reruns_a_moved_folder_with_its_copy(tmp_path):
    (tmp_path / "arm").mkdir()
    shutil.copyfile(TWO_LINK, tmp_path / "arm" / "arm.urdf")
    run = [sys.executable, "-m", "tdefx_pin"]
    first = subprocess.run([*run, str(tmp_path / "arm" / "arm.urdf"), "--duration", "0.002",
                            "--quiet", "--out", str(tmp_path / "o")], capture_output=True,
                           text=True, timeout=600)  # fmt: skip
    assert first.returncode == 0, first.stderr
    shutil.move(tmp_path / "o", tmp_path / "elsewhere")
    shutil.move(tmp_path / "arm" / "arm.urdf", tmp_path / "elsewhere" / "arm.urdf")
    again = subprocess.run([*run, "--rerun", str(tmp_path / "elsewhere")], capture_output=True,
                           text=True, timeout=600)  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert "--rerun reproduced the recorded run" in again.stdout
    assert "is not there; reading" in again.stderr
