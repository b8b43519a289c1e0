"""``--rerun``: the sidecar beside the rerun's URDF is from outside too (outside review, s32i).

The URDF of a moved run folder (``DIR/<stem>.urdf``) and of the recorded path was read never
through a link and checked by SHA-256, but the sidecar beside it (``<stem>.toml``) was read by
the loader through links: ``run/arm.toml`` linked to a file outside was parsed, its real path
printed. Now a linked (or non-regular) sidecar there is refused unread, one line, exit 2; one
whose SHA-256 is not the recorded sidecar's is refused; and one the recorded run did not read is
refused (it would change the arm: gravity, armature, locks, initial state).
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest

import tdefx_pin as tp
from tdefx_pin.cli import main
from tdefx_pin.result import run_digest_of

ROOT = Path(__file__).resolve().parents[1]
TWO_LINK = ROOT / "robots" / "two_link.urdf"
SIDECAR = TWO_LINK.with_suffix(".toml")
REPRODUCED = "--rerun reproduced the recorded run"


def _run(tmp: Path, with_sidecar: bool) -> dict:
    """The summary of a run of a copy of two_link at arm/arm.urdf (and its sidecar)."""
    (tmp / "arm").mkdir()
    shutil.copyfile(TWO_LINK, tmp / "arm" / "arm.urdf")
    if with_sidecar:
        shutil.copyfile(SIDECAR, tmp / "arm" / "arm.toml")
    result = tp.simulate(tp.load_robot(tmp / "arm" / "arm.urdf"), tp.TDEFxFSMC(), duration=0.002)
    summary = json.loads(json.dumps(result.summary))
    summary["run_digest"] = run_digest_of(result.arrays)
    return summary


def _moved(tmp: Path, summary: dict, name: str) -> Path:
    """A run folder ``name`` holding the summary and its URDF copy; arm/ moved away."""
    run = tmp / name
    run.mkdir()
    (run / "summary.json").write_text(json.dumps(summary))
    shutil.copyfile(TWO_LINK, run / "arm.urdf")
    return run


def _error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    return err


@pytest.fixture(scope="module")
def with_sidecar(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("s32i_side")
    summary = _run(tmp, with_sidecar=True)
    assert any(k.endswith("arm.toml") for k in summary["inputs"])  # the run recorded it
    (tmp / "arm").rename(tmp / "gone")
    return tmp, summary


def test_a_linked_sidecar_in_a_moved_folder_is_refused_unread(with_sidecar, capsys):
    tmp, summary = with_sidecar
    run = _moved(tmp, summary, "linked")
    outside = tmp / "outside.toml"
    outside.write_text("[simulation]\nnot_a_key = 1\n")  # parsed, it would be an unknown key
    (run / "arm.toml").symlink_to(outside)
    capsys.readouterr()
    assert main(["--rerun", str(run), "--quiet"]) == 2
    err = _error(capsys)
    assert "the robot sidecar" in err and "is a symbolic link" in err, err
    assert str(outside) not in err and "not_a_key" not in err  # not followed, not parsed


def test_the_recorded_sidecar_copied_along_reruns(with_sidecar, capsys):
    tmp, summary = with_sidecar
    run = _moved(tmp, summary, "copied")
    shutil.copyfile(SIDECAR, run / "arm.toml")
    capsys.readouterr()
    assert main(["--rerun", str(run)]) == 0, capsys.readouterr().err
    assert REPRODUCED in capsys.readouterr().out


def test_an_edited_sidecar_is_refused_with_both_digests(with_sidecar, capsys):
    tmp, summary = with_sidecar
    run = _moved(tmp, summary, "edited")
    (run / "arm.toml").write_bytes(SIDECAR.read_bytes() + b"\n# edited\n")
    capsys.readouterr()
    assert main(["--rerun", str(run), "--quiet"]) == 2
    err = _error(capsys)
    recorded = hashlib.sha256(SIDECAR.read_bytes()).hexdigest()
    assert "is not the sidecar the recorded run read" in err and recorded[:12] in err, err


def test_a_sidecar_the_run_did_not_read_is_refused(tmp_path, capsys):
    summary = _run(tmp_path, with_sidecar=False)
    assert not any(k.endswith(".toml") for k in summary["inputs"])
    (tmp_path / "arm").rename(tmp_path / "gone")
    run = _moved(tmp_path, summary, "added")
    shutil.copyfile(SIDECAR, run / "arm.toml")
    capsys.readouterr()
    assert main(["--rerun", str(run), "--quiet"]) == 2
    err = _error(capsys)
    assert "is not a file the recorded run read (it read no sidecar" in err, err
    (run / "arm.toml").unlink()  # without it, the folder reruns
    assert main(["--rerun", str(run)]) == 0, capsys.readouterr().err


def test_a_linked_sidecar_at_the_recorded_path_is_refused(tmp_path, capsys):
    summary = _run(tmp_path, with_sidecar=True)
    sidecar = tmp_path / "arm" / "arm.toml"
    sidecar.unlink()
    outside = tmp_path / "outside.toml"
    shutil.copyfile(SIDECAR, outside)  # even the very bytes: a link there is not followed
    sidecar.symlink_to(outside)
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text(json.dumps(summary))
    capsys.readouterr()
    assert main(["--rerun", str(run), "--quiet"]) == 2
    err = _error(capsys)
    assert "the robot sidecar" in err and "is a symbolic link" in err, err


def test_a_sidecar_swapped_for_a_link_after_the_check_is_not_followed(
    with_sidecar, monkeypatch, capsys
):
    """The loader reads the sidecar again: beside a rerun's URDF, never through a link either."""
    import tdefx_pin.rerun as rerun_module

    tmp, summary = with_sidecar
    run = _moved(tmp, summary, "swapped")
    shutil.copyfile(SIDECAR, run / "arm.toml")
    outside = tmp / "outside_same.toml"
    shutil.copyfile(SIDECAR, outside)  # the very bytes: followed, the rerun would pass
    real_read = rerun_module.read_regular_file

    def read_then_swap(path, *args, **kwargs):  # the rerun's check reads the sidecar, then...
        raw = real_read(path, *args, **kwargs)
        if Path(path) == run / "arm.toml":
            (run / "arm.toml").unlink()
            (run / "arm.toml").symlink_to(outside)
        return raw

    monkeypatch.setattr(rerun_module, "read_regular_file", read_then_swap)
    capsys.readouterr()
    assert main(["--rerun", str(run), "--quiet"]) == 2
    err = _error(capsys)
    assert "robot sidecar" in err and "is a symbolic link" in err, err
