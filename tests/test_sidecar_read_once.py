"""The robot's sidecar is read once, when the arm loads: runs use and record what was read.

It was read three times: by the loader (its ``[robot]`` table), again when a run resolved its
settings (its other sections, following a symbolic link even beside a ``--rerun``'s URDF) and
again when the run recorded the file's SHA-256. A sidecar edited, or replaced by a link,
between the load and the run made the run use settings of another file than the arm it ran,
and record a digest of bytes nobody parsed.
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import pytest

import tdefx_pin as tp
from tdefx_pin.spec import robot_sidecar

from .conftest import TWO_LINK

OTHER = """\
[robot]
gravity = 3.0
[initial]
q = [0.5, 0.5]
dq = [0.0, 0.0]
[controller]
alpha = 0.9
"""


@pytest.fixture
def arm(tmp_path: Path) -> Path:
    """A copy of the paper's arm and its sidecar."""
    urdf = tmp_path / "arm.urdf"
    shutil.copy(TWO_LINK, urdf)
    shutil.copy(TWO_LINK.with_suffix(".toml"), urdf.with_suffix(".toml"))
    return urdf


def _edit(toml: Path, how: str, tmp_path: Path) -> None:
    """Change the sidecar after the load: rewrite it, or replace it by a link to another."""
    if how == "rewritten":
        toml.write_text(OTHER)
        return
    other = tmp_path / "elsewhere.toml"
    other.write_text(OTHER)
    toml.unlink()
    toml.symlink_to(other)


@pytest.mark.parametrize("how", ["rewritten", "linked elsewhere"])
def test_a_sidecar_changed_after_the_load_changes_nothing_a_run_uses_or_records(
    arm: Path, tmp_path: Path, how: str
) -> None:
    toml = arm.with_suffix(".toml")
    read = toml.read_bytes()
    robot = tp.load_robot(arm)
    _edit(toml, how, tmp_path)
    assert robot_sidecar(robot)["initial"]["q"] == [2.1, 0.3]
    res = tp.simulate(robot, tp.TDEFxFSMC(), duration=1e-3)
    params = res.summary["parameters"]
    assert params["initial"]["q"] == pytest.approx([2.1, 0.3])
    assert params["controller"]["alpha"] == 0.6
    recorded = res.summary["inputs"]
    # the bytes the arm was built from, at the path they were read at (not the link's target)
    assert recorded[str(toml.absolute())] == hashlib.sha256(read).hexdigest()
    assert str(tmp_path / "elsewhere.toml") not in recorded


def test_the_robot_keeps_the_tables_and_the_digest_it_read(arm: Path) -> None:
    raw = arm.with_suffix(".toml").read_bytes()
    contents = tp.load_robot(arm).sidecar_contents
    assert contents is not None
    assert contents.sha256 == hashlib.sha256(raw).hexdigest()
    assert contents.robot == {"gravity": 9.8, "armature": [0.5, 0.5]}
    assert "robot" not in contents.sections and contents.sections["initial"]["q"] == [2.1, 0.3]
    assert tp.load_robot("ur5").sidecar_contents is None
