"""Bad input, divergence, interruption, atomic and deterministic outputs, through the real CLI."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from .conftest import TWO_LINK


def run_cli(*argv, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "tdefx_pin", *argv],
        capture_output=True, text=True, timeout=timeout, check=False,
    )  # fmt: skip


def assert_user_error(proc, needle):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert needle in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    assert len(proc.stderr.strip().splitlines()) <= 2


def test_bad_names_and_paths(tmp_path):
    assert_user_error(run_cli(str(tmp_path / "nope.urdf")), "does not exist")
    assert_user_error(run_cli("ur55"), "Did you mean 'ur5'")
    assert_user_error(run_cli("talos"), "floating base")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert_user_error(run_cli(str(TWO_LINK), "--out", str(blocker)), "not a directory")
    bad_toml = tmp_path / "bad.toml"
    bad_toml.write_text("[simulation\nduration = 1")
    assert_user_error(run_cli(str(TWO_LINK), "--config", str(bad_toml)), "not valid TOML")
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[simulatoin]\nduration = 1\n")
    assert_user_error(run_cli(str(TWO_LINK), "--config", str(unknown)), "Did you mean 'simulation'")


def test_unwritable_out(tmp_path):
    # /proc/version is a file even for root, so nothing can be created below it
    assert_user_error(run_cli(str(TWO_LINK), "--out", "/proc/version/out"), "not writable")
    if os.geteuid() != 0:  # a read-only directory stops only non-root users
        locked = tmp_path / "ro"
        locked.mkdir()
        locked.chmod(0o500)
        assert_user_error(run_cli(str(TWO_LINK), "--out", str(locked / "x")), "not writable")


def test_existing_results_are_not_mixed(tmp_path):
    out = tmp_path / "o"
    assert run_cli(str(TWO_LINK), "--duration", "0.01", "--out", str(out)).returncode == 0
    assert_user_error(run_cli(str(TWO_LINK), "--duration", "0.02", "--out", str(out)), "--force")
    proc = run_cli(str(TWO_LINK), "--duration", "0.02", "--out", str(out), "--force")
    assert proc.returncode == 0
    assert json.loads((out / "summary.json").read_text())["duration"] == 0.02
    nested = tmp_path / "n"
    (nested / "tdc").mkdir(parents=True)
    (nested / "tdc" / "summary.json").write_text("{}")  # a comparison's run, no compare.csv
    assert_user_error(run_cli(str(TWO_LINK), "--duration", "0.01", "--out", str(nested)),
                      "tdc/summary.json")  # fmt: skip


def test_missing_mesh_is_a_warning_not_an_error(tmp_path):
    text = TWO_LINK.read_text().replace(
        '<geometry><sphere radius="0.05"/></geometry>',
        '<geometry><mesh filename="missing/nowhere.stl"/></geometry>',
        1,
    )
    path = tmp_path / "two_link_mesh.urdf"
    path.write_text(text)
    proc = run_cli(str(path), "--duration", "0.01")
    assert proc.returncode == 0, proc.stderr


def test_divergence_exits_3_with_finite_partial_results(tmp_path):
    out = tmp_path / "d"
    proc = run_cli(str(TWO_LINK), "--set", "alpha=40", "--duration", "3", "--out", str(out))
    assert proc.returncode == 3 and "Traceback" not in proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "diverged"
    assert s["divergence"]["time"] > 0 and s["divergence"]["joint"] in ("joint1", "joint2")
    with np.load(out / "timeseries.npz") as npz:
        assert all(np.all(np.isfinite(npz[k])) for k in npz.files)
        assert len(npz["t"]) > 0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interruption_keeps_partial_results(tmp_path, sig):
    out = tmp_path / "i"
    argv = [str(TWO_LINK), "--duration", "60", "--out", str(out), "--debug"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "tdefx_pin", *argv],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    lines = []
    for line in proc.stderr:  # wait until the control loop runs, whatever the machine's load
        lines.append(line)
        if "control loop started" in line:
            break
    time.sleep(1.0)
    proc.send_signal(sig)
    stderr = "".join(lines) + proc.stderr.read()
    proc.wait(timeout=60)
    assert proc.returncode == 3, stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted"
    assert 0 < s["simulated_time"] < 60
    assert "Traceback" not in stderr


def test_same_seed_gives_bit_identical_files(tmp_path):
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        assert (
            run_cli(
                str(TWO_LINK), "--duration", "0.05", "--seed", "7", "--out", str(out)
            ).returncode
            == 0
        )
    assert (outs[0] / "timeseries.npz").read_bytes() == (outs[1] / "timeseries.npz").read_bytes()
    s = [json.loads((o / "summary.json").read_text()) for o in outs]
    assert s[0]["seed"] == 7 and s[0]["parameters"] == s[1]["parameters"]


def test_no_half_written_files_after_a_crash(tmp_path, monkeypatch):
    import tdefx_pin as tp
    from tdefx_pin import result as result_module

    robot = tp.load_robot(TWO_LINK)
    res = tp.simulate(robot, tp.TDEFxFSMC(), duration=0.01)
    res.save(tmp_path)
    before = (tmp_path / "summary.json").read_bytes()

    def boom(f, arrays):
        f.write(b"partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(result_module, "_write_npz", boom)
    with pytest.raises(tp.ConfigError, match="No space left"):
        res.save(tmp_path)
    assert (tmp_path / "summary.json").read_bytes() == before
    assert sorted(p.name for p in Path(tmp_path).iterdir()) == ["summary.json", "timeseries.npz"]
    with np.load(tmp_path / "timeseries.npz") as npz:
        assert "t" in npz.files


def test_subclassed_scenario_is_simulated_as_written(two_link):
    """The compiled engine hard-codes the paper's f~ + d~: a subclass must not take it."""
    import dataclasses

    import pinocchio as pin

    import tdefx_pin as tp
    from tdefx_pin.scenarios import Scenario, make_scenario

    class Gusty(Scenario):
        def uncertainty(self, theta, dq, t):
            return super().uncertainty(theta, dq, t) + 5.0 * np.sin(20.0 * t)

    base = make_scenario("uncertain", 2, {})
    gusty = Gusty(**{f.name: getattr(base, f.name) for f in dataclasses.fields(Scenario)})
    res = tp.simulate(two_link, tp.TDEFxFSMC(), gusty, duration=0.05, log_every=1)
    assert res.summary["engine"] == "numpy"
    model, data = two_link.model, two_link.model.createData()
    a = res.arrays
    for t, q, dq, ddq, u in zip(a["t"], a["q"], a["dq"], a["ddq"], a["u"], strict=True):
        tau = pin.rnea(model, data, q, dq, ddq) + gusty.uncertainty(q, dq, t)
        assert np.max(np.abs(tau - u)) < 1e-9 * max(1.0, np.max(np.abs(u)))


def test_numpy_diagnostics_of_a_plugin_are_saved(two_link, tmp_path):
    import tdefx_pin as tp

    class Chatty(tp.TDEFxFSMC):
        name = "chatty"

        def diagnostics(self):
            return {"gain": np.array([1.0, np.inf]), "flag": np.bool_(True), "n": np.int64(3)}

    res = tp.simulate(two_link, Chatty(), duration=0.01)
    res.save(tmp_path)
    m = json.loads((tmp_path / "summary.json").read_text())["metrics"]
    assert m["gain"] == [1.0, None] and m["flag"] is True and m["n"] == 3


def test_stopped_runs_claim_no_settling_time_and_files_are_ordinary(tmp_path):
    out = tmp_path / "s"
    proc = run_cli(str(TWO_LINK), "--set", "alpha=1e7", "--duration", "0.05", "--out", str(out))
    assert proc.returncode == 3
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "diverged" and s["metrics"]["settling_time"] == [None, None]
    umask = os.umask(0)
    os.umask(umask)
    for name in ("summary.json", "timeseries.npz"):
        assert (out / name).stat().st_mode & 0o777 == 0o666 & ~umask
