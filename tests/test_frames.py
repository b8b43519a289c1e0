"""Results as tables: DataFrame / xarray names and units by joint type, short reprs, equality."""

from __future__ import annotations

import builtins

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError

pd = pytest.importorskip("pandas")
xr = pytest.importorskip("xarray")

# A 2-joint arm whose second joint is prismatic (slides along x) and a continuous-joint arm.
from .mixed_arm import MIXED  # noqa: E402


def run_arm(tmp_path, first: str = "revolute") -> tp.SimulationResult:
    path = tmp_path / f"mixed_{first}.urdf"
    path.write_text(MIXED.format(first=first))
    robot = tp.load_robot(path)
    ctrl = tp.make_controller("tdc", robot=robot)
    return tp.simulate(robot, ctrl, "nominal", duration=0.05, log_every=5)


def test_dataframe_of_the_paper_run(paper_run):
    df = paper_run.to_dataframe()
    arrays = paper_run.arrays
    assert df.index.name == "t"
    np.testing.assert_array_equal(df.index.to_numpy(), arrays["t"])
    np.testing.assert_array_equal(df["psi_hat.joint2"].to_numpy(), arrays["psi_hat"][:, 1])
    np.testing.assert_array_equal(df["q.joint1"].to_numpy(), arrays["q"][:, 0])
    np.testing.assert_array_equal(df["rnea_residual"].to_numpy(), arrays["rnea_residual"])
    expected = 1 + sum(1 if a.ndim == 1 else a.shape[1] for k, a in arrays.items() if k != "t")
    assert len(df.columns) + 1 == expected  # every logged column, t as the index
    units = df.attrs["units"]
    assert units["q.joint1"] == "rad" and units["u.joint2"] == "N m"
    assert units["ddq.joint1"] == "rad/s^2" and units["dq.joint2"] == "rad/s"
    assert units["t"] == "s" and units["tde_condition"] == "1"


def test_units_follow_the_joint_type(tmp_path):
    res = run_arm(tmp_path)
    assert res.summary["joint_units"] == ["rad", "m"]
    assert res.summary["effort_units"] == ["N m", "N"]
    units = res.to_dataframe().attrs["units"]
    assert units["q.slider"] == "m" and units["dq.slider"] == "m/s"
    assert units["u.slider"] == "N" and units["u.shoulder"] == "N m"
    ds = res.to_xarray()
    assert list(ds["joint_units"].values) == ["rad", "m"]
    assert list(ds["effort_units"].values) == ["N m", "N"]
    # a unit that differs by joint is no comma-joined list but named by those coordinates
    assert "units" not in ds["u"].attrs and ds["u"].attrs["units_per_joint"] == "effort_units"
    assert ds["dq"].attrs["units_per_joint"] == "joint_units/s"
    assert ds["q"].attrs["units_per_joint"] == "joint_units"
    assert ds["t"].attrs["units"] == "s" and ds["tde_condition"].attrs["units"] == "1"
    for name, var in ds.variables.items():
        assert "," not in var.attrs.get("units", ""), name
        assert ("units" in var.attrs) != ("units_per_joint" in var.attrs) or var.dtype.kind in "OUT"


def test_continuous_joint_has_cos_sin_columns(tmp_path):
    res = run_arm(tmp_path, first="continuous")
    assert res.summary["q_coordinates"] == ["shoulder.cos", "shoulder.sin", "slider"]
    df = res.to_dataframe()
    q = res.arrays["q"]
    np.testing.assert_array_equal(df["q.shoulder.sin"].to_numpy(), q[:, 1])
    assert df.attrs["units"]["q.shoulder.cos"] == "1"
    np.testing.assert_allclose(df["q.shoulder.cos"] ** 2 + df["q.shoulder.sin"] ** 2, 1.0)
    ds = res.to_xarray()
    assert ds["q"].dims == ("t", "joint")  # the angle, beside the slider's position
    np.testing.assert_array_equal(ds.q.sel(joint="shoulder"), np.arctan2(q[:, 1], q[:, 0]))
    np.testing.assert_array_equal(ds.q.sel(joint="slider"), q[:, 2])
    assert ds["q_circle"].dims == ("t", "continuous_joint", "circle")
    assert list(ds["continuous_joint"].values) == ["shoulder"]
    np.testing.assert_array_equal(
        ds.q_circle.sel(continuous_joint="shoulder", circle="sin"), q[:, 1]
    )
    np.testing.assert_array_equal(
        ds.q_circle.sel(continuous_joint="shoulder", circle="cos"), q[:, 0]
    )
    assert ds["q_circle"].attrs["units"] == "1"
    # the joint coordinate is the same for every variable: the reference is in the same frame
    np.testing.assert_array_equal(
        ds.q_ref.sel(joint="shoulder"),
        np.arctan2(res.arrays["q_ref"][:, 1], res.arrays["q_ref"][:, 0]),
    )


def test_xarray_dims_units_and_metadata(paper_run):
    ds = paper_run.to_xarray()
    assert ds["dq"].dims == ("t", "joint") and ds["q"].dims == ("t", "joint")
    assert "coordinate" not in ds.dims and "q_circle" not in ds  # no continuous joint
    np.testing.assert_array_equal(ds.q.sel(joint="joint2").values, paper_run.arrays["q"][:, 1])
    assert ds["q"].attrs["units"] == "rad" and ds["u"].attrs["units"] == "N m"
    assert list(ds["joint"].values) == ["joint1", "joint2"]
    for name, var in ds.data_vars.items():
        assert "units" in var.attrs, name
    assert ds["psi"].attrs["units"] == "rad/s^2" and ds["t"].attrs["units"] == "s"
    assert ds.attrs["controller"] == "tdefxfsmc" and ds.attrs["robot"] == "two_link"
    np.testing.assert_array_equal(ds["u"].sel(joint="joint2").values, paper_run.arrays["u"][:, 1])


def test_short_reprs(paper_run, tmp_path):
    text = repr(paper_run)
    assert len(text) < 2000
    for needle in ("tdefxfsmc", "two_link", "uncertain", "status ok", "RMS error after"):
        assert needle in text
    assert "array(" not in text
    page = paper_run._repr_html_()
    assert "<table>" in page and "joint2" in page and len(page) < 4000
    mixed = repr(run_arm(tmp_path))  # rad and m joints: the unit of each kind
    assert "max |error| [rad; m on slider]" in mixed and "settling time [s]" in mixed


def test_equality_does_not_raise(paper_run, tmp_path):
    paper_run.save(tmp_path / "r")
    loaded = tp.SimulationResult.load(tmp_path / "r")
    assert loaded == paper_run
    changed = tp.SimulationResult(
        arrays={k: v.copy() for k, v in loaded.arrays.items()}, summary=loaded.summary
    )
    changed.arrays["u"][3, 1] += 1e-12
    assert changed != paper_run
    assert paper_run != "not a result"


def test_missing_pandas_names_the_extra(paper_run, monkeypatch):
    real = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name == "pandas":
            raise ImportError("no pandas")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    with pytest.raises(ConfigError, match=r"tdefx-pin\[data\]"):
        paper_run.to_dataframe()


def test_robot_and_comparison_reprs(two_link):
    text = repr(two_link)
    assert len(text) < 2000 and "two_link" in text and "2 DOF" in text
    assert "joint1 [" in text and "rad" in text and "gravity 9.8 m/s^2" in text
    panda = tp.load_robot("panda")  # 7 joints, fingers locked
    assert "locked: panda_finger_joint1" in repr(panda) and len(repr(panda)) < 2000
    ctrls = [tp.make_controller(n, robot=two_link) for n in ("tdc", "ctc")]
    cmp = tp.compare(two_link, ctrls, "uncertain", duration=0.05)
    assert repr(cmp).count("status ok") == 2 and len(repr(cmp)) < 2000
    df = cmp.to_dataframe()
    assert list(df.index.names) == ["controller", "joint"] and len(df) == 4
    assert df["rms_error"].dtype.kind == "f"
    assert df.loc[("tdc", "joint2"), "rms_error"] == cmp.results["tdc"].metrics["rms_error"][1]
    assert "<table" in cmp._repr_html_()


def test_console_report_units_follow_the_joint_type(tmp_path, paper_run):
    from tdefx_pin.report import format_summary

    mixed = format_summary(run_arm(tmp_path))
    assert "max |error|                               rad        m  " in mixed  # one per kind
    assert "prismatic joints slider" in mixed and "(|error| <= 0.01 rad or m)" in mixed
    paper = format_summary(paper_run)
    assert "|m" not in paper and "max |torque|                         N m " in paper


def test_a_comparison_is_one_dataset_on_a_controller_dimension(two_link, paper_run):
    ctrls = [tp.make_controller(n, robot=two_link) for n in ("tdc", "ctc")]
    cmp = tp.compare(two_link, ctrls, "uncertain", duration=0.05)
    ds = cmp.to_xarray()
    assert ds.sizes["controller"] == 2 and list(ds["controller"].values) == ["tdc", "ctc"]
    assert ds["error"].dims == ("controller", "t", "joint")
    for name, result in cmp.results.items():
        got = ds.error.sel(controller=name, joint="joint2").values
        np.testing.assert_array_equal(got, result.arrays["error"][:, 1])
    assert list(ds["status"].values) == ["ok", "ok"]
    # ctc has no TDE: no condition logged, NaN in the stack; tdc's is its own
    assert "tde_condition" not in cmp.results["ctc"].arrays
    assert np.isnan(ds.tde_condition.sel(controller="ctc")).all()
    np.testing.assert_array_equal(
        ds.tde_condition.sel(controller="tdc"), cmp.results["tdc"].arrays["tde_condition"]
    )
    assert ds.attrs["robot"] == "two_link" and "controller" not in ds.attrs
    # runs of different lengths align on t: the shorter is NaN after its last row
    short = tp.simulate(two_link, tp.make_controller("tdefxfsmc"), "uncertain", duration=1.0)
    mixed = tp.Comparison({"long": paper_run, "short": short}).to_xarray()
    n = len(short.arrays["t"])
    assert mixed.sizes["t"] == len(paper_run.arrays["t"]) > n
    assert np.isnan(mixed.u.sel(controller="short").values[n:]).all()
    np.testing.assert_array_equal(mixed.u.sel(controller="short").values[:n], short.arrays["u"])
