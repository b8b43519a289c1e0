"""Session 30, fixer fb: the outside tester's messages (outside30) on reruns, mimic offsets,
energy-balance advice, the Dask guard line, repeated names and small wording."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tdefx_pin.cli import main
from tdefx_pin.metric_table import METRICS, round_off_metrics
from tdefx_pin.rerun import Reproduction, metrics_gap, round_off_differences

# -- 1. a rerun that did not reproduce: the gap of the scored metrics, not of a residual ------

_RECORDED = {"rms_error": [1.58694907344, 0.5], "max_abs_torque": [1977.94767, 3.0],
             "rnea_residual": 4.5e-13, "energy_balance_residual": 1e-11,
             "rnea_residual_relative": 2.3e-16, "wall_time_s": 1.0}  # fmt: skip
_NOW = {**_RECORDED, "rms_error": [1.58694907342, 0.5], "max_abs_torque": [1977.94760, 3.0],
        "rnea_residual": 2.3e-13, "energy_balance_residual": 2e-11, "wall_time_s": 9.0}  # fmt: skip


def test_the_round_off_checks_are_the_residuals_the_plant_checks_itself_with():
    assert set(round_off_metrics()) == {
        "rnea_residual", "rnea_residual_relative", "energy_balance_residual",
        "energy_balance_residual_relative",
    }  # fmt: skip
    # a scored metric (tracking, torque, TDE, the TDE stability margin) is never one
    scored = {m.name for m in METRICS if not m.round_off}
    assert {"rms_error", "max_abs_torque", "tde_rms_error", "tde_condition_max"} <= scored


def test_the_metrics_gap_leaves_out_the_round_off_checks():
    gap, where = metrics_gap(_RECORDED, _NOW)
    expected = (1977.94767 - 1977.94760) / 1977.94767  # the largest scored difference
    assert where == "max_abs_torque[0]" and gap == pytest.approx(expected, rel=1e-6)
    assert gap < 1e-7  # not rnea_residual's 0.49 nor the energy balance's 0.5
    assert round_off_differences(_RECORDED, _NOW) == ("rnea_residual", "energy_balance_residual")
    # only the round-off checks differ: the scored metrics are the same
    only = {**_RECORDED, "rnea_residual": 9e-13}
    assert metrics_gap(_RECORDED, only) == (0.0, "")


def test_the_line_names_the_scored_gap_and_the_checks_apart():
    gap = metrics_gap(_RECORDED, _NOW)
    checks = round_off_differences(_RECORDED, _NOW)
    line = Reproduction(False, "aa", "bb", ("inputs.x: recorded 1, this run 2",), False, gap,
                        round_off_differs=checks).line()  # fmt: skip
    assert "the scored metrics differ by at most 3.5e-08 relative, in max_abs_torque[0]" in line
    assert "0.5" not in line and "0.49" not in line
    assert ("the round-off self-checks rnea_residual, energy_balance_residual differ too, "
            "rounding-sized by design") in line  # fmt: skip
    same = Reproduction(False, "aa", "bb", (), False, (0.0, ""), round_off_differs=checks).line()
    assert "the scored metrics are the same; the round-off self-checks" in same


def _summary(tmp_path: Path) -> dict:
    assert main(["two_link", "--duration", "0.02", "--quiet", "--out", str(tmp_path / "o")]) == 0
    return json.loads((tmp_path / "o" / "summary.json").read_text())


def test_a_rerun_whose_residual_alone_was_recorded_otherwise_says_so(tmp_path, capsys):
    summary = _summary(tmp_path)
    del summary["run_digest"]  # then the metrics decide
    summary["metrics"]["rnea_residual"] = 2 * (summary["metrics"]["rnea_residual"] or 1e-13)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(summary))
    capsys.readouterr()
    assert main(["--rerun", str(path), "--quiet", "--out", str(tmp_path / "r")]) == 3
    err = capsys.readouterr().err
    assert "the scored metrics are the same; the round-off self-checks rnea_residual" in err
    assert "relative, in rnea_residual" not in err


# -- 2. the energy-balance advice says what the step explains ---------------------------------


def test_the_untrusted_advice_says_how_much_the_step_should_lower_the_residual():
    from tdefx_pin.integrity import ENERGY_TOLERANCE, fitting_substeps, untrusted_advice

    rel = 25.3 * ENERGY_TOLERANCE  # outside30: a model residual that no step changes
    for substeps in (1, 3, 12):
        fit = fitting_substeps(substeps, None, rel)
        line = untrusted_advice(substeps, 1e-4, None, rel)
        drop = (fit / substeps) ** 4
        assert f"about {drop:.3g}-fold there" in line  # RK4: the residual falls as h^4
        assert "if it stays the same, the step is not the cause" in line
        # the advised step is what RK4's h^4 needs to close this residual, with a margin
        assert rel / drop <= ENERGY_TOLERANCE


def test_a_mimic_offset_at_the_bound_loads_and_one_above_is_refused(tmp_path):
    import tdefx_pin as tp
    from tdefx_pin.exceptions import RobotLoadError
    from tdefx_pin.urdf_check import MAX_BODY_VALUE

    from .catalogue.mimic import arm, mimic

    for offset, ok in ((MAX_BODY_VALUE, True), (-MAX_BODY_VALUE, True), (1.5e9, False),
                       (-1e300, False)):  # fmt: skip
        path = tmp_path / f"o{offset:g}.urdf"
        path.write_bytes(arm(j3=mimic("j2", offset=repr(offset))))
        if ok:
            assert tp.load_robot(path).model.nv == 2
        else:
            with pytest.raises(RobotLoadError, match="is out of range"):
                tp.load_robot(path)


# -- 3. an unguarded script on a local Dask cluster: the guard hint only ----------------------


def test_a_local_dask_cluster_that_did_not_start_names_the_guard_only(monkeypatch):
    distributed = pytest.importorskip("dask.distributed")
    from tdefx_pin.exceptions import ConfigError
    from tdefx_pin.sweep.backends import DaskBackend

    class NoNanny:  # what distributed raises when the spawned workers end at the guard
        def __init__(self, **kwargs: object) -> None:
            raise RuntimeError("Nanny failed to start.")

    monkeypatch.setattr(distributed, "LocalCluster", NoNanny)
    with pytest.raises(ConfigError) as err:
        DaskBackend(workers=2)
    text = str(err.value)
    assert text.startswith("the local Dask cluster's workers did not start (Nanny failed")
    assert 'if __name__ == "__main__":' in text
    assert "scheduler" not in text and "tcp://" not in text  # no scheduler was asked for


def test_an_unreachable_dask_scheduler_still_names_its_address(monkeypatch):
    distributed = pytest.importorskip("dask.distributed")
    from tdefx_pin.exceptions import ConfigError
    from tdefx_pin.sweep.backends import DaskBackend

    def refused(address: str, timeout: str) -> None:
        raise OSError(f"Timed out trying to connect to {address}")

    monkeypatch.setattr(distributed, "Client", refused)
    with pytest.raises(
        ConfigError,
        match=r"^cannot connect to the Dask scheduler "
        r"'tcp://10\.0\.0\.1:8786': Timed out .* tcp://HOST:PORT",
    ):
        DaskBackend(workers=2, scheduler="tcp://10.0.0.1:8786")


# -- 4. small wording: the workers a sweep started, ... ---------------------------------------


def _two_runs():
    from tdefx_pin.sweep import SweepSpec, parse_axis

    from .conftest import TWO_LINK

    return SweepSpec(robot=str(TWO_LINK), axes=[parse_axis("alpha=0.5,0.6")],
                     simulation={"duration": 0.01})  # fmt: skip


@pytest.mark.parametrize(("backend", "workers", "said"), [
    ("process", 10000, "process (2 workers)"),  # at most one worker per run starts
    ("process", None, "process (2 workers)"),  # a default pool too (>= 2 cores here or not)
    ("batch", 50, "batch (2 workers)"),
])  # fmt: skip
def test_a_sweep_reports_the_workers_it_started(tmp_path, backend, workers, said, monkeypatch):
    from tdefx_pin.sweep import backends, run_sweep

    monkeypatch.setattr(backends, "default_workers", lambda: 64)  # a big machine
    report = run_sweep(_two_runs(), tmp_path / "o", backend=backend, workers=workers)
    assert report.counts == {"ok": 2} and report.backend == said


@pytest.mark.parametrize("name", ["uncertain,uncertain", "noise,uncertain,noise", "noise, noise"])
def test_a_repeated_scenario_name_is_refused_from_python(name):
    import tdefx_pin as tp
    from tdefx_pin.scenarios import make_scenario, parse_scenario_names

    twice = "uncertain" if name.startswith("uncertain") else "noise"
    robot = tp.load_robot("two_link")
    for call in (lambda: parse_scenario_names(name), lambda: make_scenario(name, 2),
                 lambda: tp.simulate(robot, tp.TDC(), name, duration=0.01)):  # fmt: skip
        with pytest.raises(tp.ConfigError, match=f"names '{twice}' twice; give each effect once"):
            call()
    assert parse_scenario_names("noise,uncertain") == ("uncertain", "noise")  # order: SCENARIOS


@pytest.mark.parametrize(("size", "shown"), [(21_000_400, "20.03"), (20 * 2**20 + 1, "20.000001"),
                                             (21 * 2**20, "21.0")])  # fmt: skip
def test_a_urdf_above_the_size_limit_is_said_to_be_above_it(tmp_path, size, shown):
    import tdefx_pin as tp
    from tdefx_pin.urdf_check import MAX_URDF_BYTES

    path = tmp_path / "big.urdf"
    with open(path, "wb") as f:
        f.truncate(size)  # sparse: the check reads the size, not the file
    with pytest.raises(tp.RobotLoadError) as err:
        tp.load_robot(path)
    assert f"is {shown} MB; a URDF file may be at most 20 MB" in str(err.value)
    assert float(shown) > MAX_URDF_BYTES / 2**20  # the number printed is above the limit


def _arm_with_mesh(folder: Path, filename: str) -> Path:
    """The paper's arm with a visual mesh ``filename`` on its first link, in ``folder``."""
    from .conftest import TWO_LINK

    text = TWO_LINK.read_text()
    visual = f'<visual><geometry><mesh filename="{filename}"/></geometry></visual>'
    head, link, rest = text.partition('<link name="link1">')
    assert link, "two_link.urdf has a link1"
    (folder / "arm.urdf").write_text(head + link + visual + rest)
    return folder / "arm.urdf"


def test_a_fifo_as_a_mesh_is_not_a_regular_file_not_missing(tmp_path):
    import os

    import tdefx_pin as tp
    from tdefx_pin.viewer.visuals import load_visual_model

    (tmp_path / "meshes").mkdir()
    os.mkfifo(tmp_path / "meshes" / "fifo.stl")
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "package.xml").write_text("<package/>")
    os.mkfifo(tmp_path / "pkg" / "pipe.stl")
    fifo = "not a regular file: a FIFO (named pipe)"
    cases = (("meshes/fifo.stl", fifo), ("package://pkg/pipe.stl", fifo),
             ("meshes/none.stl", "not found"))  # fmt: skip
    for i, (name, what) in enumerate(cases):
        robot = tp.load_robot(_arm_with_mesh(tmp_path, name))
        out = tmp_path / f"copies{i}"
        out.mkdir()
        _, problems = load_visual_model(robot, out)  # returns at once: the FIFO is never opened
        assert problems == [f"{name} ({what})"]


def test_a_comparison_with_a_profile_prints_the_single_runs_profile_line(tmp_path, capsys):
    base = ["ur5", "--profile", "real", "--duration", "0.01"]

    def profile_lines(argv: list[str]) -> list[str]:
        capsys.readouterr()
        main(argv)  # (ur5's runs go beyond its effort limits: the status is not the point)
        return [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("profile ")]

    single = profile_lines(base)
    assert len(single) == 1 and single[0].startswith("profile real (ur5): ")
    assert profile_lines([*base, "--controllers", "tdc,ctc"]) == single
    # a later layer's override is named in the compare's line as in the single run's
    over = profile_lines([*base, "--set", "substeps=3"])
    assert over != single and "overridden by a later layer" in over[0]
    assert profile_lines([*base, "--set", "substeps=3", "--controllers", "tdc,ctc"]) == over
    assert profile_lines(["two_link", "--duration", "0.01", "--controllers", "tdc,ctc"]) == []
