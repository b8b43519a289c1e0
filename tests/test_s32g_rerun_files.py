"""``--rerun``: the files a summary names are from outside (outside review 32, fixer s32g).

1. ``--rerun DIR`` read ``DIR/summary.json`` through a symbolic link (``SimulationResult.load``
   refuses one); the folder itself, and a file the user names, are the user's paths.
2. A ``spec.robot.source`` edited to a relative path or a link gave an internal ``RobotSpec``
   repr; one edited to ``/etc/passwd`` was parsed as a URDF. The recorded path is read once,
   never through a link, its SHA-256 checked before anything parses it, and those bytes are
   what the loader parses (a file swapped after the check is never parsed).
3. The too-large copy message said ``20.9715 MB`` (the docs: 20 MB, set as 20 MiB) and "give
   the right file; give it with".
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import pytest

import tdefx_pin as tp
import tdefx_pin.rerun as rerun_module
from tdefx_pin.cli import main
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.rerun import find_recorded_urdf
from tdefx_pin.result import run_digest_of
from tdefx_pin.spec import RunSpec
from tdefx_pin.spec.arm import robot_spec_of
from tdefx_pin.spec.build import build_run
from tdefx_pin.urdf_check import MAX_URDF_BYTES

ROOT = Path(__file__).resolve().parents[1]
TWO_LINK = ROOT / "robots" / "two_link.urdf"
THREE_LINK = ROOT / "robots" / "planar_3link.urdf"
REPRODUCED = "--rerun reproduced the recorded run"
FIX = "give the URDF with --rerun-urdf PATH"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A run of a copy of two_link at arm/arm.urdf, its summary as a run folder records it."""
    tmp = tmp_path_factory.mktemp("s32g")
    (tmp / "arm").mkdir()
    shutil.copyfile(TWO_LINK, tmp / "arm" / "arm.urdf")
    result = tp.simulate(tp.load_robot(tmp / "arm" / "arm.urdf"), tp.TDEFxFSMC(), duration=0.002)
    summary = json.loads(json.dumps(result.summary))
    summary["run_digest"] = run_digest_of(result.arrays)
    return tmp, summary


def _folder(tmp: Path, name: str, summary: dict) -> Path:
    run = tmp / name
    run.mkdir()
    (run / "summary.json").write_text(json.dumps(summary))
    return run


def _with_source(summary: dict, source: str) -> dict:
    edited = json.loads(json.dumps(summary))
    edited["spec"]["robot"]["source"] = source
    return edited


def _error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    return err


# --- 1: the summary of a run folder is never read through a link ------------------------------


def test_a_linked_summary_in_the_folder_is_refused_unread(recorded, capsys):
    tmp, _ = recorded
    (tmp / "elsewhere").mkdir()
    target = tmp / "elsewhere" / "s_real.json"
    target.write_text("{not json")  # read, it would be a JSON error
    (tmp / "s_sym").mkdir()
    (tmp / "s_sym" / "summary.json").symlink_to(target)
    capsys.readouterr()
    assert main(["--rerun", str(tmp / "s_sym"), "--quiet"]) == 2
    err = _error(capsys)
    assert "summary.json' is a symbolic link, not a regular file" in err
    assert "never read through a link" in err and "--rerun FILE" in err
    assert "JSON" not in err


def test_a_linked_folder_and_a_named_linked_file_are_the_users_paths(recorded, tmp_path, capsys):
    _, summary = recorded
    run = _folder(tmp_path, "o", summary)
    (tmp_path / "o_link").symlink_to(run)
    (tmp_path / "mine.json").symlink_to(run / "summary.json")
    for given in (tmp_path / "o_link", tmp_path / "mine.json"):
        capsys.readouterr()
        assert main(["--rerun", str(given)]) == 0, capsys.readouterr().err
        assert REPRODUCED in capsys.readouterr().out


# --- 2: the recorded URDF path: one clear line, read once, checked before parsing --------------


def test_a_relative_source_names_the_field_and_the_flag(recorded, capsys):
    tmp, summary = recorded
    run = _folder(tmp, "relative", _with_source(summary, "arm.urdf"))
    capsys.readouterr()
    assert main(["--rerun", str(run), "--quiet"]) == 2
    err = _error(capsys)
    digest = summary["inputs"][summary["spec"]["robot"]["source"]]
    assert "spec.robot.source 'arm.urdf' is a relative path" in err
    assert f"give the URDF with --rerun-urdf PATH (its sha256 is {digest[:12]}...)" in err
    assert "RobotSpec(" not in err
    # the flag it names fixes it (the digest recorded under the file's name checks it)
    relative = RunSpec.from_dict(_with_source(summary, "arm.urdf")["spec"])
    found = find_recorded_urdf(summary, relative, run / "summary.json", tmp / "arm" / "arm.urdf")
    spec, line = found.spec, found.line
    assert spec.robot.source == str((tmp / "arm" / "arm.urdf").resolve())
    assert line is not None and "(its sha256 is the recorded one)" in line


@pytest.mark.parametrize("kind", ["link", "through-link"])
def test_a_linked_source_is_not_followed(recorded, capsys, kind):
    tmp, summary = recorded
    real = (tmp / "arm" / "arm.urdf").resolve()
    if kind == "link":
        source = tmp / "arm" / "link.urdf"
        if not source.is_symlink():
            source.symlink_to(real)
    else:
        if not (tmp / "arm_dir").is_symlink():
            (tmp / "arm_dir").symlink_to(tmp / "arm")
        source = tmp / "arm_dir" / "arm.urdf"
    run = _folder(tmp, f"src-{kind}", _with_source(summary, str(source)))
    capsys.readouterr()
    assert main(["--rerun", str(run), "--quiet"]) == 2
    err = _error(capsys)
    how = "is a symbolic link" if kind == "link" else "runs through a link or '..'"
    assert f"spec.robot.source {str(source)!r} {how} (its real path is {str(real)!r})" in err
    assert "give the URDF with --rerun-urdf PATH" in err and "RobotSpec(" not in err


def test_a_foreign_file_as_source_is_refused_before_it_is_parsed(recorded, capsys, monkeypatch):
    tmp, summary = recorded
    foreign = tmp / "passwd"
    foreign.write_text("root:x:0:0:root:/root:/bin/bash\n")
    parsed = []
    from lxml import etree  # the XML parser every URDF goes through first

    real_fromstring = etree.fromstring
    monkeypatch.setattr(
        etree, "fromstring", lambda *a, **k: parsed.append(a) or real_fromstring(*a, **k)
    )
    run = _folder(tmp, "foreign", _with_source(summary, str(foreign)))
    capsys.readouterr()
    assert main(["--rerun", str(run), "--quiet"]) == 2
    err = _error(capsys)
    assert f"spec.robot.source {str(foreign)!r} is not a file the recorded run read" in err
    assert "Nothing was parsed" in err and "--rerun-urdf PATH" in err
    assert parsed == []


def test_a_source_that_is_not_a_regular_file_names_the_field_and_the_flag(recorded, capsys):
    tmp, summary = recorded
    (tmp / "a_dir").mkdir()
    source = str((tmp / "a_dir").resolve())
    run = _folder(tmp, "dir-source", _with_source(summary, source))
    capsys.readouterr()
    assert main(["--rerun", str(run), "--quiet"]) == 2
    err = _error(capsys)
    assert f"spec.robot.source {source!r} is a directory, not a regular file; {FIX}" in err


def test_without_any_recorded_digest_the_source_is_read_unchecked(recorded, capsys):
    tmp, summary = recorded
    stripped = {k: v for k, v in summary.items() if k != "inputs"}
    run = _folder(tmp, "no-inputs", stripped)
    capsys.readouterr()
    assert main(["--rerun", str(run), "--quiet"]) == 0
    err = capsys.readouterr().err
    source = summary["spec"]["robot"]["source"]
    assert f"the file records no sha256 of its URDF {source!r}: it is read unchecked" in err


def test_an_edited_urdf_that_does_not_load_says_it_is_not_the_recorded_file(tmp_path, capsys):
    shutil.copyfile(TWO_LINK, tmp_path / "arm.urdf")
    assert main([str(tmp_path / "arm.urdf"), "--duration", "0.002", "--quiet", "--out",
                 str(tmp_path / "o")]) == 0  # fmt: skip
    (tmp_path / "arm.urdf").write_text("<robot name='x'><link name='a'/>")  # broken XML
    capsys.readouterr()
    assert main(["--rerun", str(tmp_path / "o"), "--quiet"]) == 2
    err = _error(capsys)
    assert "arm.urdf' is not the file the recorded run read (sha256 " in err
    assert "and does not load: " in err and "not well-formed XML" in err


def test_the_copy_checked_is_the_copy_parsed(recorded, monkeypatch, capsys):
    """A copy swapped for another URDF right after its digest was checked is never parsed."""
    tmp, summary = recorded
    gone = _with_source(summary, str(tmp / "gone" / "arm.urdf"))
    gone["inputs"] = {str(tmp / "gone" / "arm.urdf"): summary["inputs"][
        summary["spec"]["robot"]["source"]]}  # fmt: skip
    run = _folder(tmp, "swapped", gone)
    copy = run / "arm.urdf"
    shutil.copyfile(TWO_LINK, copy)
    read = rerun_module.read_regular_file

    def read_then_swap(path, *args, **kwargs):
        raw = read(path, *args, **kwargs)
        if Path(path) == copy:  # the race: another arm in its place once it was checked
            copy.write_bytes(THREE_LINK.read_bytes())
        return raw

    monkeypatch.setattr(rerun_module, "read_regular_file", read_then_swap)
    capsys.readouterr()
    assert main(["--rerun", str(run), "--quiet"]) == 0, capsys.readouterr().err
    assert copy.read_bytes() == THREE_LINK.read_bytes()  # swapped indeed
    # the warnings are about what was parsed (the checked copy), not what the path holds now
    assert "what it reads changed" not in capsys.readouterr().err
    copy.write_bytes(TWO_LINK.read_bytes())
    found = rerun_module.find_recorded_urdf(gone, RunSpec.from_dict(gone["spec"]),
                                            run / "summary.json")  # fmt: skip
    assert found.data == TWO_LINK.read_bytes() != copy.read_bytes()  # what was checked


# --- 3: the size limit in the unit the docs use, and the fix said once --------------------------


def test_a_too_large_copy_says_the_limit_in_mib_and_the_fix_once(recorded):
    tmp, summary = recorded
    gone = _with_source(summary, str(tmp / "gone2" / "arm.urdf"))
    gone["inputs"] = {str(tmp / "gone2" / "arm.urdf"): "a" * 64}
    run = _folder(tmp, "large", gone)
    (run / "arm.urdf").write_bytes(b" " * (MAX_URDF_BYTES + 1))
    with pytest.raises(ConfigError) as err:
        find_recorded_urdf(gone, RunSpec.from_dict(gone["spec"]), run / "summary.json")
    text = str(err.value)
    assert "is larger than 20 MiB, the most read; give it with --rerun-urdf PATH" in text
    assert "give the right file" not in text and "20.97" not in text
    assert text.count("give it with") == 1


@pytest.mark.parametrize(("n", "words"), [(20 * 2**20, "20 MiB"), (20_000_000, "20 MB"),
                                          (1_000_000, "1 MB"), (1234, "1234 bytes")])  # fmt: skip
def test_size_words_says_a_limit_exactly(n, words):
    from tdefx_pin.safe_io import size_words

    assert size_words(n) == words


# --- the library's line for another robot than the spec's ---------------------------------------


def test_build_run_names_the_robot_field_that_differs(recorded):
    _, summary = recorded
    robot = tp.load_robot(TWO_LINK)
    spec = RunSpec.from_dict(summary["spec"])
    given = robot_spec_of(robot)
    other = dataclasses.replace(spec, robot=dataclasses.replace(given, gravity=3.0))
    with pytest.raises(ConfigError) as err:
        build_run(other, robot)
    text = str(err.value)
    assert f"robot.gravity is {given.gravity!r} for the robot given, 3.0 in the spec" in text
    assert "RobotSpec(" not in text and "source" not in text.split(";")[0]
