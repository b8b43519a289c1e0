"""--compare, --plot, user controllers (module:Class), parameter routing, the fixed-time bound."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.cli import main
from tdefx_pin.compare import COMPARE_COLUMNS
from tdefx_pin.controllers import controller_params
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.spec import robot_sidecar

from .conftest import ROOT, TWO_LINK

EXAMPLE = ROOT / "scripts" / "example_controller.py"


@pytest.mark.slow
def test_compare_all_six_writes_table_csv_dirs_and_figure(tmp_path, capsys):
    """The acceptance run, shortened: all six settle and stay below 1e-2 rad after t = 1.2 s
    (the largest is ctc's 1.7e-3; 2 s and 2.1 s, the run this was, give 1.1e-3)."""
    out, fig = tmp_path / "D", tmp_path / "cmp.png"
    argv = [str(TWO_LINK), "--compare", "--duration", "1.3", "--set", "transient=1.2",
            "--out", str(out), "--plot", str(fig)]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "RMS e late" in text and "tde-nftsmc" in text
    with (out / "compare.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["controller"] for r in rows[::2]] == list(tp.CONTROLLERS)
    assert [r["joint"] for r in rows[:2]] == ["joint1", "joint2"]
    assert set(rows[0]) == {"controller", "joint", "status", *(k for k, _, _ in COMPARE_COLUMNS)}
    for row in rows:
        assert row["status"] == "ok"
        assert float(row["max_abs_error_after_transient"]) < 1e-2, row["controller"]
        has_tde = not tp.CONTROLLERS[row["controller"]].needs_model
        assert (row["tde_rms_error"] != "") == has_tde
    for name in tp.CONTROLLERS:
        summary = json.loads((out / name / "summary.json").read_text())
        assert summary["controller"] == name and summary["status"] == "ok"
        j1 = next(r for r in rows if r["controller"] == name and r["joint"] == "joint1")
        assert float(j1["rms_error"]) == summary["metrics"]["rms_error"][0]
        with np.load(out / name / "timeseries.npz") as npz:
            assert all(np.all(np.isfinite(npz[k])) for k in npz.files)
    assert fig.stat().st_size > 10_000
    loaded = tp.Comparison.load(out)
    assert list(loaded.results) == list(tp.CONTROLLERS)


def test_compare_subset_in_python_has_one_row_per_controller_and_joint(two_link):
    cmp = tp.compare(two_link, [tp.TDC(), tp.TDC(kp=100.0), tp.CTC()], "nominal", duration=0.05)
    assert list(cmp.results) == ["tdc", "tdc-2", "ctc"]
    rows = cmp.rows()
    assert len(rows) == 6
    assert rows[4]["tde_rms_error"] is None and rows[0]["tde_rms_error"] is not None
    late = [r["max_abs_torque_after_transient"] for r in rows]
    assert late == [None] * 6  # 0.05 s never reaches the 1 s window


def test_compare_flags_route_parameters_per_controller(tmp_path):
    out = tmp_path / "o"
    argv = [str(TWO_LINK), "--controllers", "tdc,ctc", "--duration", "0.02", "--quiet",
            "--set", "kp=100", "--set", "ctc.kp=50", "--set", "model_error=0.1",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    tdc = json.loads((out / "tdc" / "summary.json").read_text())["parameters"]["controller"]
    ctc = json.loads((out / "ctc" / "summary.json").read_text())["parameters"]["controller"]
    assert tdc["kp"] == 100.0 and ctc["kp"] == 50.0 and ctc["model_error"] == 0.1


def test_sidecar_gains_of_one_law_do_not_leak_into_another(two_link):
    # two_link.toml sets k1 = 0.09 for tdefxfsmc; afxsmc's k1 must keep its own default.
    table = robot_sidecar(two_link)["controller"]
    assert controller_params(tp.AFxSMC, table) == {}
    assert controller_params(tp.TDEFxFSMC, table)["k1"] == 0.09


def test_controller_params_precedence():
    sidecar = {"tdc": {"kp": 1.0}, "kd": 2.0}
    config = {"kp": 3.0}
    sets = {"ctc.kp": 4.0}
    assert controller_params(tp.TDC, sidecar, config, sets) == {"kp": 3.0, "kd": 2.0}
    assert controller_params(tp.CTC, sidecar, config, sets) == {"kp": 4.0, "kd": 2.0}
    assert controller_params(tp.TDC, {"kp": 5.0, "tdc.kp": 6.0}) == {"kp": 6.0}
    with pytest.raises(ConfigError, match="Did you mean 'kappa1'"):
        controller_params(tp.TDC, {"kapa1": 1.0})
    with pytest.raises(ConfigError, match="unknown tdc parameter 'kappa1'"):
        controller_params(tp.TDC, {"tdc.kappa1": 1.0})
    with pytest.raises(ConfigError, match="Valid choices: aftfosmc"):
        controller_params(tp.TDC, {"pid.kp": 1.0})


# --- bring your own controller -------------------------------------------------------------


def test_example_controller_runs_through_the_cli(tmp_path, capsys):
    out = tmp_path / "mine"
    argv = [str(TWO_LINK), "--controller", f"{EXAMPLE}:PDTDE", "--set", "kp=400",
            "--set", "kd=40", "--duration", "1.2", "--out", str(out),
            "--plot", str(tmp_path / "mine.svg")]  # fmt: skip
    assert main(argv) == 0
    assert (tmp_path / "mine.svg").read_text().startswith("<?xml")
    s = json.loads((out / "summary.json").read_text())
    assert s["controller"] == "pd-tde" and s["parameters"]["controller"]["kp"] == 400.0
    assert s["controller_provides"]["psi_hat"] is True  # its TDE is scored against the truth
    m = s["metrics"]
    assert max(m["max_abs_error_after_transient"]) < 1e-3
    assert max(m["tde_rms_error_after_transient"]) < 1e-2
    assert "pd-tde on two_link" in capsys.readouterr().out


def test_example_controller_from_python_and_as_a_module(two_link, monkeypatch):
    cls = tp.load_controller_class(f"{EXAMPLE}:PDTDE")
    assert issubclass(cls, tp.Controller)
    r = tp.simulate(two_link, cls(kp=50.0), "nominal", duration=0.05)
    assert r.status == "ok" and r.summary["parameters"]["controller"]["kp"] == 50.0
    monkeypatch.syspath_prepend(str(EXAMPLE.parent))
    assert tp.load_controller_class("example_controller:PDTDE").name == "pd-tde"


@pytest.mark.parametrize(
    "spec,needle",
    [
        ("scripts/nope.py:X", "does not exist"),
        (f"{EXAMPLE}:Nope", "has no class 'Nope'. Controllers in it: PDTDE"),
        ("tdefx_pin.robot:Robot", "is not a controller"),
        ("tdefx_pin.controllers:Controller", "is not a controller"),
        ("no_such_module_xyz:C", "cannot import controller module"),
        ("pid", "or your own as module:Class"),
    ],
)
def test_bad_controller_spec_exits_2_with_one_line(spec, needle, capsys):
    assert main([str(TWO_LINK), "--controller", spec, "--duration", "0.01"]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1


def test_bad_plot_path_is_rejected_before_running(tmp_path, capsys):
    assert main([str(TWO_LINK), "--plot", str(tmp_path / "x.gif")]) == 2
    assert ".png, .pdf or .svg" in capsys.readouterr().err
    assert main([str(TWO_LINK), "--plot", str(tmp_path / "no" / "x.png")]) == 2


# --- figures -------------------------------------------------------------------------------


def main_axes(fig):
    """The grid panels (insets have no subplot spec)."""
    return [ax for ax in fig.axes if ax.get_subplotspec() is not None]


def test_single_run_figure_has_the_paper_panels(paper_run, tmp_path):
    import matplotlib.pyplot as plt

    fig = paper_run.plot().figure
    axes = main_axes(fig)
    assert len(axes) == 8  # 4 panels × 2 joints
    labels = [ax.get_ylabel() for ax in axes[::2]]
    assert labels[0] == "position q [rad]" and labels[1] == "tracking error ε [rad]"
    assert labels[2] == "torque u [N·m]" and "Psi" in labels[3]
    tde = axes[6]
    assert {line.get_label() for line in tde.lines} >= {r"$\Psi$ (truth, RNEA)"}
    fig.savefig(tmp_path / "f.png")
    assert fig.number in plt.get_fignums()  # made through pyplot: plt.show()/savefig() see it
    plt.close(fig)


def test_tde_only_figure(paper_run):
    from tdefx_pin.plotting import plot_tde

    assert len(main_axes(paper_run.plot(joints=[1]).figure)) == 4
    assert len(main_axes(plot_tde(paper_run).figure)) == 2


# --- the fixed-time bound of theory §7 -------------------------------------------------------


def test_fixed_time_bound_against_a_hand_computation():
    """Paper gains, n = 2, ω = 0.5, each term written out as in (3.15), (3.25), (3.34)."""
    b = tp.fixed_time_bound(tp.TDEFxFSMC().params, n_dof=2, omega=0.5)
    k1 = 30.5 * 2**0.95
    k2 = 30.5 * 2 ** (-0.05) * 2**1.05
    t1 = 2 / (k1 * 0.5 * 0.1) + 2 / (k2 * 0.5 * 0.1)
    kt1, kt2 = 0.09 * 2**0.85, 0.09 * 2 ** (-0.05) * 2**1.05
    t2 = 1 / (kt1 * (1 - 0.85)) + 1 / (kt2 * (1.05 - 1))
    kb1, kb2 = 5.05 * 2**0.85, 10.3 * 2 ** (-0.05) * 2**1.05
    t3 = 1 / (kb1 * 0.15) + 1 / (kb2 * 0.05)
    assert b.t1 == pytest.approx(t1, rel=1e-12)
    assert b.t2 == pytest.approx(t2, rel=1e-12)
    assert b.t3 == pytest.approx(t3, rel=1e-12)
    assert b.total == pytest.approx(t1 + t2 + t3, rel=1e-12)
    assert 150 < b.total < 160  # theory §7: "over 100 s" with the paper's gains
    half = tp.fixed_time_bound(tp.TDEFxFSMC().params, n_dof=2, omega=0.25)
    assert half.t1 == pytest.approx(2 * b.t1) and half.t2 == b.t2


def test_fixed_time_bound_rejects_what_the_proof_excludes():
    with pytest.raises(tp.ParameterError, match="omega"):
        tp.fixed_time_bound(tp.TDEFxFSMC().params, 2, omega=1.0)
    with pytest.raises(tp.ParameterError, match="scalar"):
        tp.fixed_time_bound({**tp.TDEFxFSMC().params, "k1": (0.1, 0.2)}, 2)
    assert math.isfinite(tp.fixed_time_bound(tp.TDEFxFSMC().params, 7).total)


# --- output: compare.csv and the per-controller folders are one unit ----------------------


def test_comparison_files_are_one_unit(two_link, tmp_path):
    import shutil

    out, other = tmp_path / "D", tmp_path / "other"
    cmp = tp.compare(two_link, [tp.TDC(), tp.CTC()], "nominal", duration=0.02)
    cmp.save(out)
    loaded = tp.Comparison.load(out)
    assert list(loaded.results) == ["tdc", "ctc"]
    assert loaded.to_csv() == (out / "compare.csv").read_text()
    tp.compare(two_link, [tp.TDC(kp=50.0)], "nominal", duration=0.02).save(other)
    shutil.rmtree(out / "tdc")
    shutil.copytree(other / "tdc", out / "tdc")  # each folder is a whole run, but not this table's
    with pytest.raises(ConfigError, match="files of two comparisons"):
        tp.Comparison.load(out)
    cmp.save(out)  # saving again replaces the mixed directory as a whole
    assert tp.Comparison.load(out).to_csv() == cmp.to_csv()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["D", "other"]


def test_footer_of_an_interrupted_run_says_when_it_stopped(two_link):
    from tdefx_pin.compare import format_comparison

    cmp = tp.compare(two_link, [tp.make_controller("tdc")], "nominal", duration=0.02)
    summary = cmp.results["tdc"].summary
    summary["status"], summary["divergence"] = "interrupted", None  # as Ctrl-C leaves it
    text = format_comparison(cmp)
    assert "tdc: interrupted at t = 0.02 s (stopped)" in text and "nan" not in text
