"""The CLI as a user runs it: contract files, exit codes, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from tdefx_pin.cli import main

from .conftest import TWO_LINK

SUMMARY_KEYS = {
    "robot", "n_dof", "controller", "scenario", "dt", "duration", "parameters", "seed",
    "versions", "metrics", "status",
}  # fmt: skip
PER_JOINT = (
    "rms_error", "rms_error_after_transient", "max_abs_error", "settling_time", "max_abs_torque",
    "torque_total_variation", "tde_rms_error", "tde_max_abs_error", "tde_relative_error",
)  # fmt: skip
SCALARS = ("rnea_residual", "tde_condition_max", "wall_time_s", "control_steps_per_s")
ARRAYS_NQ = ("q", "q_ref")
ARRAYS_NV = ("dq", "dq_ref", "ddq", "ddq_meas", "u", "psi", "psi_hat", "s")


def test_main_writes_the_contract_files(tmp_path, capsys):
    out = tmp_path / "run"
    code = main([str(TWO_LINK), "--duration", "0.3", "--out", str(out), "--log-every", "5"])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= summary.keys()
    assert summary["status"] == "ok" and summary["n_dof"] == 2 and summary["dt"] == 1e-4
    m = summary["metrics"]
    for key in PER_JOINT:
        assert len(m[key]) == 2, key
    for key in SCALARS:
        assert isinstance(m[key], float), key
    assert m["transient_window_s"][0] == 1.0
    with np.load(out / "timeseries.npz") as npz:
        rows = len(npz["t"])
        assert rows == 600
        for key in ARRAYS_NQ + ARRAYS_NV:
            assert npz[key].shape == (rows, 2), key
    text = capsys.readouterr().out
    assert "RMS error, whole run" in text and "TDE relative error" in text


def test_set_and_config_override_the_sidecar(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[simulation]\nduration = 0.05\n[controller]\nalpha = 0.5\nkappa1 = 4.0\n")
    out = tmp_path / "o"
    argv = [str(TWO_LINK), "--config", str(cfg), "--set", "kappa1=3", "--set", "viscous=1,2"]
    assert main([*argv, "--out", str(out), "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["duration"] == 0.05
    assert s["parameters"]["controller"]["alpha"] == 0.5
    assert s["parameters"]["controller"]["kappa1"] == 3.0
    assert s["parameters"]["scenario"]["viscous"] == [1.0, 2.0]


@pytest.mark.parametrize(
    "argv,needle",
    [
        (
            ["--controller", "pid"],
            "Valid choices: aftfosmc, afxsmc, ctc, tdc, tde-nftsmc, tdefxfsmc",
        ),
        (
            ["--scenario", "windy"],
            "Valid choices: fault, friction, noise, nominal, payload, saturation, uncertain",
        ),
        (["--set", "kapa1=3"], "Did you mean 'kappa1'"),
        (["--set", "mu1=1.5"], "'mu1' = 1.5 is outside its valid range (0, 1)"),
        (["--set", "alpha=abc"], "not a number"),
        (["--set", "alpha=0.1,0.2,0.3"], "3 values but the robot has 2 joints"),
        (["--duration", "-1"], "'duration' must be > 0"),
        (["--duration", "nan"], "finite number"),
        (["--dt", "0.5", "--duration", "0.1"], "choose dt <= duration"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, needle, capsys):
    assert main([str(TWO_LINK), *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_bad_robot_inputs(tmp_path, capsys):
    assert main([str(tmp_path / "missing.urdf")]) == 2
    assert "does not exist" in capsys.readouterr().err
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    assert main([str(broken)]) == 2
    assert "not well-formed XML" in capsys.readouterr().err
    assert main(["ur55"]) == 2
    assert "Did you mean 'ur5'" in capsys.readouterr().err
    assert main(["talos"]) == 2
    assert "floating base" in capsys.readouterr().err


def test_unwritable_out_exits_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main([str(TWO_LINK), "--duration", "0.01", "--out", str(blocker)]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_diverged_run_exits_3_and_keeps_results(tmp_path):
    out = tmp_path / "diverged"
    argv = [str(TWO_LINK), "--set", "alpha=40", "--duration", "3", "--out", str(out), "--quiet"]
    assert main(argv) == 3
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "diverged" and s["divergence"]["cause"]
    assert s["tde_stability"]["sampled_condition_max"] > 1
    with np.load(out / "timeseries.npz") as npz:
        assert all(np.all(np.isfinite(npz[k])) for k in npz.files)


def test_list_and_python_dash_m(capsys):
    assert main(["--list"]) == 0
    assert "ur5" in capsys.readouterr().out.split()
    proc = subprocess.run(
        [sys.executable, "-m", "tdefx_pin", str(TWO_LINK), "--duration", "0.01"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "status: ok" in proc.stdout
