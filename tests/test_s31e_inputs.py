"""Session 31e: inputs that used to be skipped, unchecked or worded wrongly."""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path
from types import SimpleNamespace

import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError, ParameterError, RobotLoadError
from tdefx_pin.integrity import DelayError, check_delays
from tdefx_pin.parameters import ParamSpec
from tdefx_pin.robot import robot_statuses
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


ROOT = Path(__file__).resolve().parents[1]


def _recorded() -> dict[str, tuple[str, str]]:
    """name -> (status, flags) as ``tdefx-sim --list`` prints them."""
    rows, _ = robot_statuses()
    return {name: (status, flags) for name, status, flags, _ in rows}


def test_the_arms_guide_says_of_each_arm_what_its_record_says() -> None:
    """The arms that "converge with default settings" run as given, those said to need
    substeps are recorded so, and the guide prints no per-robot substep count itself."""
    text = " ".join((ROOT / "docs" / "guide" / "arms.md").read_text().split())
    record = _recorded()
    listed = re.search(r"one row per arm: (.*?) all converge with default settings", text)
    assert listed is not None
    names = [n for n in re.findall(r"[a-z][a-z0-9_]+", listed.group(1)) if n in record]
    assert {"ur3", "panda", "so101"} <= set(names)
    assert [n for n in names if record[n][0] != "runs"] == []
    needing = re.search(r"and ([a-z0-9_ ]+) with the substeps `--list` names", text)
    assert needing is not None
    for name in re.findall(r"[a-z][a-z0-9_]+", needing.group(1).replace(" and ", " ")):
        assert record[name][0] == "needs" and "--substeps" in record[name][1], name
    assert re.search(r"runs with --substeps \d", text) is None


def test_the_gallery_runs_each_arm_at_its_recorded_substeps() -> None:
    """docs/arms.md (scripts/arm_gallery.py): an arm recorded as needing --substeps N is
    listed at N and not untrusted; every other arm at 1."""
    record = _recorded()
    rows = [line.split("|")[1:-1] for line in (ROOT / "docs" / "arms.md").read_text().splitlines()
            if line.startswith("| ") and not line.startswith("| arm ")]  # fmt: skip
    assert len(rows) >= 10
    for cells in rows:
        arm, substeps, status = cells[0].strip(), int(cells[4]), cells[5].strip()
        flags = record.get(arm, ("runs", ""))[1].split()
        want = int(flags[flags.index("--substeps") + 1]) if "--substeps" in flags else 1
        assert (substeps, status) == (want, "ok"), arm


@pytest.mark.parametrize(
    "table", [{"tdc": {"kappa1": 4.0}}, {"tdc.kappa1": 4.0}], ids=["table", "dotted"]
)
def test_a_table_of_a_law_that_does_not_run_is_key_checked(table) -> None:
    """[controller.tdc] kappa1 is refused while tdefxfsmc runs, not when tdc runs one day."""
    with pytest.raises(ConfigError, match=r"unknown tdc parameter 'kappa1'\. Valid choices: alpha"):
        tp.resolve_spec(TWO_LINK, config={"controller": table})


def test_a_plain_config_key_is_checked_like_set_for_the_laws_that_run() -> None:
    """[controller] kp: refused for tdefxfsmc (as --set kp is), used by tdc and --compare."""
    with pytest.raises(ConfigError, match=r"unknown controller parameter 'kp'.*of tdefxfsmc"):
        tp.resolve_spec(TWO_LINK, config={"controller": {"kp": 4.0}})
    with pytest.raises(ConfigError, match=r"unknown sets= key 'kp'"):
        tp.resolve_spec(TWO_LINK, sets=["kp=4"])
    assert (
        tp.resolve_spec(
            TWO_LINK, controller="tdc", config={"controller": {"kp": 4.0}}
        ).controller_params["kp"]
        == 4.0
    )
    spec = tp.resolve_spec(TWO_LINK, config={"controller": {"kp": 4.0}}, known=("tdc",))
    assert "kp" not in spec.controller_params


def test_a_sidecar_table_of_another_law_is_checked_but_its_plain_keys_serve_any_law(
    arm: Path,
) -> None:
    """The sidecar's plain alpha still serves every law that declares it (ctc runs without);
    a wrong key in its [controller.tdc] is refused while tdefxfsmc runs."""
    sidecar = arm.with_suffix(".toml")
    sidecar.write_text("[controller]\nalpha = 0.6\n")
    robot = tp.load_robot(arm)
    assert tp.resolve_spec(robot, controller="tdc").controller_params["alpha"] == 0.6
    assert "alpha" not in tp.resolve_spec(robot, controller="ctc").controller_params
    sidecar.write_text("[controller.tdc]\nkappa1 = 4\n")
    with pytest.raises(ConfigError, match=r"unknown tdc parameter 'kappa1'"):
        tp.resolve_spec(tp.load_robot(arm))


def _delays(z: int, d: int, aligned: bool = True) -> SimpleNamespace:
    return SimpleNamespace(sensor_delay=z, tde_delay=d, tde_aligned=aligned)


def test_aligned_tde_refuses_a_sensor_plus_tde_delay_not_shorter_than_the_run() -> None:
    """With tde_aligned the first measured pair is at step z + d: 300 + 300 of 500 never."""
    with pytest.raises(
        DelayError,
        match=r"sensor_delay \+ tde_delay = 600 control periods is "
        r"not shorter than the run \(500 steps.*<= 250",
    ):
        check_delays(_delays(300, 300), 500, 1e-4)
    check_delays(_delays(300, 300, aligned=False), 500, 1e-4)  # the pair is at k - d then
    check_delays(_delays(249, 250), 500, 1e-4)


def test_aligned_tde_warns_for_a_sum_above_half_the_run(caplog) -> None:
    """240 + 240 of 500 steps: each alone is under half, their sum is not."""
    with caplog.at_level("WARNING", logger="tdefx_pin.integrity"):
        check_delays(_delays(240, 240), 500, 1e-4)
        check_delays(_delays(240, 240, aligned=False), 500, 1e-4)
    assert [r.getMessage().split(" control")[0] for r in caplog.records] == [
        "sensor_delay + tde_delay = 480"
    ]


def test_a_run_too_short_for_any_tde_delay_asks_for_more_steps() -> None:
    """One step: tde_delay >= 1 cannot be halved to fit, so the advice is more steps."""
    with pytest.raises(DelayError) as err:
        check_delays(_delays(0, 1), 1, 0.05)
    assert "<= 0" not in str(err.value)
    assert "give a longer duration or a shorter dt (more steps)" in str(err.value)
    with pytest.raises(DelayError, match=r"give tde_delay <= 2 \(half the run\)"):
        check_delays(_delays(0, 5), 5, 0.01)


def test_a_non_finite_value_of_an_unbounded_parameter_says_it_must_be_finite() -> None:
    """No "valid range any finite number": the range of an unbounded spec is "finite"."""
    spec = ParamSpec("viscous", 0.5, unit="N m s/rad", doc="b")
    with pytest.raises(ParameterError) as err:
        spec.validate(float("nan"), "scenario")
    assert str(err.value) == (
        "scenario parameter 'viscous' = nan is not a finite number: it must be finite, in "
        "N m s/rad (b)"
    )
    with pytest.raises(ParameterError, match=r"= inf is outside its valid range > 0 \(g\)$"):
        ParamSpec("k", 1.0, 0.0, doc="g").validate(float("inf"), "tdc")


def test_a_urdf_declaring_an_external_entity_is_refused_as_such(tmp_path: Path) -> None:
    """Nothing expands there: the reason is the external entity (another file read)."""
    link = "<link name='a'/></robot>"
    for i, name in enumerate(("&e;", "x")):
        urdf = tmp_path / f"ext{i}.urdf"
        urdf.write_text('<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY e SYSTEM '
                        f'"file:///etc/passwd">]>\n<robot name="{name}">{link}')  # fmt: skip
        with pytest.raises(RobotLoadError, match=r"declares an external XML entity \(refused: "
                                                 r"a URDF may not read other files"):  # fmt: skip
            tp.load_robot(urdf)


def test_a_fault_after_the_last_step_warns_that_it_never_acts(caplog) -> None:
    """As payload_time does: fault_time 0.2 s in a 0.05 s run would silently do nothing."""
    robot = tp.load_robot(TWO_LINK)
    ctrl = tp.make_controller("tdc", robot)
    with caplog.at_level("WARNING", logger="tdefx_pin.engine.runner"):
        tp.simulate(robot, ctrl, "fault", scenario_params={"fault_time": 0.049}, duration=0.05)
        assert "never acts" not in caplog.text
        tp.simulate(robot, ctrl, "fault", scenario_params={"fault_time": 0.2}, duration=0.05)
    assert "fault_time = 0.2 s is after the run's last control step (t = 0.0499 s): the " \
           "fault never acts" in caplog.text  # fmt: skip


def test_compare_frame_is_float64_with_nan_for_metrics_that_do_not_exist() -> None:
    """A run shorter than the transient has no after-transient metrics: NaN, not None."""
    pytest.importorskip("pandas")
    robot = tp.load_robot(TWO_LINK)
    ctrls = [tp.make_controller("tdc", robot), tp.make_controller("ctc", robot)]
    frame = tp.compare(robot, ctrls, duration=0.02).to_dataframe()
    metrics = frame.drop(columns="status")
    assert set(metrics.dtypes.astype(str)) == {"float64"}
    late = [c for c in metrics.columns if c.endswith("_after_transient")]
    assert late and metrics[late].isna().all().all()
    assert list(frame.select_dtypes("number").columns) == list(metrics.columns)


def test_a_comparison_says_its_late_fault_once(caplog) -> None:
    """Every run of a comparison shares the scenario: one line for all (review 31), as the
    other notices of a comparison."""
    robot = tp.load_robot(TWO_LINK)
    ctrls = [tp.make_controller("tdc", robot), tp.make_controller("ctc", robot)]
    with caplog.at_level("WARNING", logger="tdefx_pin.engine.runner"):
        tp.compare(robot, ctrls, "fault", scenario_params={"fault_time": 0.2}, duration=0.02)
    assert caplog.text.count("the fault never acts") == 1, caplog.text
