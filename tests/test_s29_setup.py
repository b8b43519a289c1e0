"""A checkout's path to the shipped arm, given outside the checkout, names the by-name call.

``tdefx-sim robots/two_link.urdf`` is the README's main job from a clone's root; from any
other folder the path does not exist, and the message says that the arm ships with the
package (``tdefx-sim two_link``, ``load_robot('two_link')``); a missing file of no shipped
name keeps the general hint.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import tdefx_pin as tp


def test_the_cli_names_the_shipped_arm_for_a_checkout_path_elsewhere(tmp_path: Path) -> None:
    args = [sys.executable, "-m", "tdefx_pin", "robots/two_link.urdf", "--out", "run"]
    proc = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert "ships with the package" in lines[0] and lines[0].endswith("tdefx-sim two_link")


def test_python_names_load_robot_for_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(tp.TdefxError, match=r"load_robot\('planar_3link'\)$"):
        tp.load_robot("robots/planar_3link.urdf")


def test_a_missing_file_of_no_shipped_name_keeps_the_general_hint(tmp_path: Path) -> None:
    with pytest.raises(tp.TdefxError) as err:
        tp.load_robot(str(tmp_path / "robots" / "my_arm.urdf"))
    assert "Give a path to a .urdf file" in str(err.value)
    assert "ships with the package" not in str(err.value)
