"""Session 31e: inputs that used to be skipped, unchecked or worded wrongly."""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.sidecar import sidecar_file

TWO_LINK = Path(__file__).resolve().parents[1] / "robots" / "two_link.urdf"


@pytest.fixture
def arm(tmp_path: Path) -> Path:
    """The paper's arm copied alone into a folder (no sidecar beside it)."""
    urdf = tmp_path / "two_link.urdf"
    shutil.copy(TWO_LINK, urdf)
    return urdf


@pytest.mark.parametrize(
    ("make", "kind"),
    [
        (os.mkfifo, "a FIFO (named pipe)"),
        (lambda p: p.symlink_to("/dev/zero"), "a character device"),
        (Path.mkdir, "a directory"),
        (lambda p: p.symlink_to(p.parent / "missing.toml"), "a symbolic link to a file that"),
    ],
)
def test_a_sidecar_that_is_not_a_regular_file_is_refused(arm: Path, make, kind: str) -> None:
    """load_robot refuses it (never opening a FIFO), rather than loading the bare URDF."""
    make(arm.with_suffix(".toml"))
    assert sidecar_file(arm) == arm.with_suffix(".toml")
    with pytest.raises(ConfigError, match=f"robot sidecar .*two_link.toml. is {re.escape(kind)}"):
        tp.load_robot(arm)


def test_no_sidecar_and_a_linked_regular_sidecar_still_load(arm: Path, tmp_path: Path) -> None:
    """Nothing at the name: no sidecar; a link to a regular sidecar: read (armature 0.5)."""
    assert sidecar_file(arm) is None
    assert tp.load_robot(arm).sidecar is None
    arm.with_suffix(".toml").symlink_to(TWO_LINK.with_suffix(".toml"))
    robot = tp.load_robot(arm)
    assert list(robot.model.armature) == [0.5, 0.5]
