"""``result.view(robot=...)`` refuses another arm; the gone-URDF and sweep-run messages (F10).

``view`` checked only the width of ``q`` (and only once the scene was drawn): a result of one
arm animated another of the same ``nq`` without a word. A result whose URDF is gone pointed at
``tdefx-sim --list`` instead of ``view(robot=...)``; loading a sweep run kept without series
said "cannot read a result from '...':" twice.
"""

from __future__ import annotations

import shutil

import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ViewerError
from tdefx_pin.sweep import SweepSpec, parse_axis, run_sweep

from .conftest import TWO_LINK


def _renamed_copy(tmp_path, old: str, new: str) -> str:
    text = TWO_LINK.read_text()
    path = tmp_path / "renamed.urdf"
    path.write_text(text.replace(f'"{old}"', f'"{new}"'))
    return str(path)


def test_view_refuses_an_arm_with_other_joints(tmp_path, two_link):
    run = tp.simulate(two_link, tp.TDC(), duration=0.02)
    other = tp.load_robot(_renamed_copy(tmp_path, "joint2", "elbow"))
    assert other.nq == two_link.nq and other.joint_names != two_link.joint_names
    with pytest.raises(ViewerError) as err:
        run.view(robot=other)
    text = str(err.value)
    assert text == (
        "the result is a run of two_link (joints joint1, joint2), not of renamed "
        "(joints joint1, elbow): give the arm it ran on as view(robot=...)"
    )
    pytest.importorskip("meshcat")
    assert run.view(robot=two_link) is not None  # the same arm: accepted


def test_view_of_a_result_whose_urdf_is_gone_names_view_robot(tmp_path):
    urdf = tmp_path / "gone.urdf"
    shutil.copy(TWO_LINK, urdf)
    run = tp.simulate(tp.load_robot(urdf), tp.TDC(), duration=0.02)
    run.save(tmp_path / "res")
    urdf.unlink()
    loaded = tp.SimulationResult.load(tmp_path / "res")
    with pytest.raises(tp.ConfigError) as err:
        loaded.view()
    text = str(err.value)
    assert f"the run's URDF file {str(urdf)!r} no longer exists" in text
    assert "result.view(robot=...)" in text and "--list" not in text


def test_view_of_a_shipped_robot_by_name_works_from_any_folder(tmp_path, monkeypatch):
    """The docs' tutorial: load_robot("two_link") runs, then view() from the docs folder."""
    pytest.importorskip("meshcat")
    run = tp.simulate(tp.load_robot("two_link"), tp.TDC(), duration=0.02)
    assert run.summary["spec"]["robot"]["source"] == "two_link"  # a name, not a file here
    monkeypatch.chdir(tmp_path)
    assert run.view() is not None


def test_a_sweep_run_without_series_says_cannot_read_once(tmp_path):
    spec = SweepSpec(TWO_LINK, [parse_axis("initial_error_scale=1")],
                     simulation={"duration": 0.02})  # fmt: skip
    run_sweep(spec, tmp_path / "sw", backend="serial")
    with pytest.raises(tp.ConfigError) as err:
        tp.SimulationResult.load(tmp_path / "sw" / "runs" / "r0000")
    text = str(err.value)
    assert text.count("cannot read a result from") == 1
    assert "sweep run r0000 kept no time series" in text and "keep_series=True" in text
