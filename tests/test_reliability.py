"""Bad input, divergence, interruption, atomic and deterministic outputs, through the real CLI."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tdefx_pin.run_dir import OutLock

from .catalogue.run_files import signal_held, start_paused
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
    """Ctrl-C (or SIGTERM) in the loop keeps the rows, and a second one during the save too."""
    out, flag = tmp_path / "i", tmp_path / "flag"
    argv = [str(TWO_LINK), "--duration", "60", "--out", str(out), "--debug"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "tdefx_pin", *argv],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "TDEFX_PIN_PAUSE": f"between-files:{flag}"},
    )  # fmt: skip
    lines = []
    for line in proc.stderr:  # wait until the control loop runs, whatever the machine's load
        lines.append(line)
        if "control loop started" in line:
            break
    time.sleep(1.0)
    proc.send_signal(sig)
    for line in proc.stderr:  # the run stops and starts writing its rows
        lines.append(line)
        if "run interrupted at" in line:
            break
    while not flag.exists() and proc.poll() is None:
        time.sleep(0.01)
    lines.append(signal_held(proc, sig))  # the second one, during the save
    flag.unlink()
    stderr = "".join(lines) + proc.stderr.read()
    proc.wait(timeout=60)
    assert proc.returncode == 3, stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted"
    assert 0 < s["simulated_time"] < 60
    assert "Traceback" not in stderr
    from tdefx_pin import SimulationResult

    assert len(SimulationResult.load(out).arrays["t"]) > 0  # the rows, of this very run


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


def test_full_disk_in_python_keeps_the_old_result_and_no_temporary(tmp_path, monkeypatch):
    import tdefx_pin as tp
    from tdefx_pin import result as result_module

    robot = tp.load_robot(TWO_LINK)
    res = tp.simulate(robot, tp.TDEFxFSMC(), duration=0.01)
    out = tmp_path / "r"
    res.save(out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def boom(f, arrays, *comment):
        f.write(b"partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(result_module, "_write_npz", boom)
    with pytest.raises(tp.ConfigError, match=r"No space left.*previous result there is unchanged"):
        res.save(out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]  # no temporary, no lock file
    tp.SimulationResult.load(out)


def _mount_tmpfs(path, size):
    path.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                          capture_output=True, text=True, check=False)  # fmt: skip
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")


def test_full_disk_keeps_the_old_result_and_saves_the_run_elsewhere(tmp_path):
    disk, rescue = tmp_path / "disk", tmp_path / "rescue"
    rescue.mkdir()
    _mount_tmpfs(disk, "200k")
    try:
        out = disk / "o"
        assert run_cli(str(TWO_LINK), "--duration", "0.01", "--out", str(out)).returncode == 0
        before = {p.name: p.read_bytes() for p in out.iterdir()}
        proc = subprocess.run(
            # 0.5 s logged at every step: a 1.1 MB timeseries.npz for the 200 kB disk
            [sys.executable, "-m", "tdefx_pin", str(TWO_LINK), "--duration", "0.5", "--log-every",
             "1", "--out", str(out), "--force", "--quiet"],
            capture_output=True, text=True, timeout=300, check=False,
            env={**os.environ, "TMPDIR": str(rescue)},
        )  # fmt: skip
        assert proc.returncode == 3, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
        assert "No space left on device" in proc.stderr
        assert "previous result there is unchanged" in proc.stderr
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
        assert sorted(p.name for p in disk.iterdir()) == ["o"]  # no half file, no temporary
        (saved,) = rescue.iterdir()
        assert f"saved to {saved} instead" in proc.stderr
        import tdefx_pin as tp

        assert tp.SimulationResult.load(saved).summary["duration"] == 0.5
    finally:
        subprocess.run(["umount", str(disk)], check=False)


def _temporaries(folder):
    return sorted(p.name for p in folder.iterdir() if ".tdefx-" in p.name)


def _cli(*argv):
    return [sys.executable, "-m", "tdefx_pin", str(TWO_LINK), "--quiet", *argv]


def test_sigkill_between_the_two_files_keeps_the_old_result_whole(tmp_path):
    """Today's bug: a new timeseries.npz beside the old summary.json after --force."""
    import tdefx_pin as tp

    out = tmp_path / "o"
    assert run_cli(str(TWO_LINK), "--duration", "0.01", "--out", str(out)).returncode == 0
    old = tp.SimulationResult.load(out)
    proc = start_paused(_cli("--duration", "0.02", "--out", str(out), "--force"),
                        "between-files", tmp_path / "flag")  # fmt: skip
    proc.kill()
    proc.communicate(timeout=60)
    kept = tp.SimulationResult.load(out)  # refuses files of two runs
    assert kept.summary == old.summary
    np.testing.assert_array_equal(kept.arrays["u"], old.arrays["u"])
    assert len(_temporaries(tmp_path)) == 2  # .o.tdefx-tmp (the unfinished run) and .o.tdefx-lock
    (tmp_path / "flag").unlink()
    assert run_cli(str(TWO_LINK), "--duration", "0.03", "--out", str(out), "--force",
                   "--quiet").returncode == 0  # fmt: skip
    assert _temporaries(tmp_path) == []
    assert tp.SimulationResult.load(out).summary["duration"] == 0.03


def test_sigkill_after_the_swap_leaves_the_new_result_and_a_temporary_the_next_run_removes(
    tmp_path,
):
    import tdefx_pin as tp

    out = tmp_path / "o"
    assert run_cli(str(TWO_LINK), "--duration", "0.01", "--out", str(out)).returncode == 0
    proc = start_paused(_cli("--duration", "0.02", "--out", str(out), "--force"),
                        "after-swap", tmp_path / "flag")  # fmt: skip
    proc.kill()
    proc.communicate(timeout=60)
    (tmp_path / "flag").unlink()
    assert tp.SimulationResult.load(out).summary["duration"] == 0.02
    assert _temporaries(tmp_path)
    with OutLock(out):
        pass
    assert _temporaries(tmp_path) == []
    assert tp.SimulationResult.load(out).summary["duration"] == 0.02


FALLBACK = """
import sys
import tdefx_pin.run_dir as run_dir
run_dir._exchange = lambda a, b: False  # as on a filesystem without renameat2
from tdefx_pin.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_fallback_commit_killed_between_its_renames_gets_the_old_result_back(tmp_path):
    import tdefx_pin as tp

    out = tmp_path / "o"
    assert run_cli(str(TWO_LINK), "--duration", "0.01", "--out", str(out)).returncode == 0
    old = tp.SimulationResult.load(out).summary
    argv = [sys.executable, "-c", FALLBACK, *_cli("--duration", "0.02", "--out", str(out),
                                                  "--force")[3:]]  # fmt: skip
    proc = start_paused(argv, "after-aside", tmp_path / "flag")
    proc.kill()
    proc.communicate(timeout=60)
    (tmp_path / "flag").unlink()
    assert not out.exists()  # the moment between the two renames
    with OutLock(out):  # the next writer restores the old result first
        assert tp.SimulationResult.load(out).summary == old
    assert _temporaries(tmp_path) == []
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr  # and the fallback commit itself works
    assert tp.SimulationResult.load(out).summary["duration"] == 0.02
    assert _temporaries(tmp_path) == []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_the_save_costs_no_row(tmp_path, sig):
    """Today a second Ctrl-C while an interrupted run is saved deletes every row."""
    import tdefx_pin as tp

    out = tmp_path / "o"
    proc = start_paused(_cli("--duration", "0.05", "--log-every", "1", "--out", str(out)),
                        "between-files", tmp_path / "flag")  # fmt: skip
    signal_held(proc, sig)
    proc.send_signal(signal.SIGINT)  # and another one
    (tmp_path / "flag").unlink()
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    assert "Traceback" not in err
    res = tp.SimulationResult.load(out)
    assert res.summary["status"] == "ok" and len(res.arrays["t"]) == 500
    assert _temporaries(tmp_path) == []


def test_a_second_run_on_a_busy_out_is_refused(tmp_path):
    import tdefx_pin as tp

    out = tmp_path / "o"
    first = start_paused(_cli("--duration", "0.02", "--out", str(out)), "before-commit",
                         tmp_path / "flag")  # fmt: skip
    second = run_cli(str(TWO_LINK), "--duration", "0.01", "--out", str(out), "--force")
    assert_user_error(second, "another run is writing to")
    assert f"process {first.pid}" in second.stderr
    (tmp_path / "flag").unlink()
    first.communicate(timeout=120)
    assert first.returncode == 0
    assert tp.SimulationResult.load(out).summary["duration"] == 0.02
    assert _temporaries(tmp_path) == []


def test_force_replaces_the_whole_previous_result(tmp_path):
    from tdefx_pin.cli import main

    out = tmp_path / "o"
    base = [str(TWO_LINK), "--duration", "0.01", "--quiet", "--out", str(out)]
    assert main([*base, "--controllers", "tdc,ctc,tdefxfsmc"]) == 0
    assert main([*base, "--controllers", "tdc", "--force"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["compare.csv", "tdc"]
    assert main([*base, "--force"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "timeseries.npz"]
    assert _temporaries(tmp_path) == []


def test_load_refuses_files_of_two_runs(two_link, tmp_path):
    import shutil

    import tdefx_pin as tp

    a, b = tmp_path / "a", tmp_path / "b"
    tp.simulate(two_link, tp.TDC(), duration=0.01).save(a)
    tp.simulate(two_link, tp.TDC(), duration=0.02).save(b)
    shutil.copy(b / "timeseries.npz", a / "timeseries.npz")
    with pytest.raises(tp.ConfigError, match="holds files of two runs"):
        tp.SimulationResult.load(a)
    summary = json.loads((b / "summary.json").read_text())
    del summary["run_digest"]  # an old summary (no id) beside a new timeseries
    (b / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(tp.ConfigError, match=r"summary.json is of run \(none\)"):
        tp.SimulationResult.load(b)


def test_run_digest_is_the_same_in_both_files_and_for_equal_runs(two_link, tmp_path):
    import zipfile

    import tdefx_pin as tp

    ids = []
    for name in ("a", "b"):
        res = tp.simulate(two_link, tp.TDC(), duration=0.01, seed=3)
        res.save(tmp_path / name)
        with zipfile.ZipFile(tmp_path / name / "timeseries.npz") as zf:
            assert zf.comment.decode().endswith(res.summary["run_digest"])
        ids.append(json.loads((tmp_path / name / "summary.json").read_text())["run_digest"])
    assert ids[0] == ids[1] and len(ids[0]) == 32
    other = tp.simulate(two_link, tp.TDC(), duration=0.02, seed=3)
    other.save(tmp_path / "c")
    assert other.summary["run_digest"] != ids[0]


def test_subclassed_scenario_is_refused_not_silently_replaced(two_link):
    """The engine's plant kernels are the paper's f~ + d~ (and the declared scenario terms): a
    subclass that overrides uncertainty() would silently not run, so it is refused."""
    import dataclasses

    import tdefx_pin as tp
    from tdefx_pin.scenarios import Scenario, make_scenario

    class Gusty(Scenario):
        def uncertainty(self, theta, dq, t):
            return super().uncertainty(theta, dq, t) + 5.0 * np.sin(20.0 * t)

    base = make_scenario("uncertain", 2, {})
    gusty = Gusty(**{f.name: getattr(base, f.name) for f in dataclasses.fields(Scenario)})
    with pytest.raises(tp.ConfigError, match="Gusty overrides uncertainty"):
        tp.simulate(two_link, tp.TDEFxFSMC(), gusty, duration=0.05, log_every=1)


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


@pytest.mark.parametrize("full", ["out", "everywhere"])
def test_a_run_out_cannot_take_is_saved_elsewhere_or_said_lost(tmp_path, monkeypatch, capsys, full):
    import tempfile

    import tdefx_pin as tp
    from tdefx_pin import result as result_module
    from tdefx_pin.cli import main

    out, rescue = tmp_path / "o", tmp_path / "rescue"
    rescue.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(rescue))
    argv = [str(TWO_LINK), "--duration", "0.01", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real = result_module._write_npz
    disk = str(tmp_path / ".o.tdefx-tmp") if full == "out" else "/"

    def write(f, arrays, comment=b""):
        if f.name.startswith(disk):
            raise OSError(28, "No space left on device")
        real(f, arrays, comment)

    monkeypatch.setattr(result_module, "_write_npz", write)
    capsys.readouterr()
    assert main([*argv[:2], "0.02", *argv[3:], "--force"]) == 3
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "No space left on device; the previous result there is unchanged" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o", "rescue"]
    if full == "out":
        (saved,) = rescue.iterdir()
        assert f"this run was saved to {saved} instead" in err
        assert tp.SimulationResult.load(saved).summary["duration"] == 0.02
    else:
        assert "could not be saved anywhere else either and is lost" in err
        assert list(rescue.iterdir()) == []


def test_save_refuses_a_folder_with_other_files_and_leaves_them(two_link, tmp_path):
    import tdefx_pin as tp

    (tmp_path / "notes.txt").write_text("mine")
    res = tp.simulate(two_link, tp.TDC(), duration=0.01)
    with pytest.raises(tp.ConfigError, match=r"holds files that are not a run's results"):
        res.save(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_the_out_lock_is_released_once_the_files_are_complete(tmp_path, monkeypatch):
    """A viewer serving a finished run (until Ctrl-C) must not block the next run's --out."""
    from tdefx_pin import cli

    out, codes = tmp_path / "o", []

    def view(args, robot, result):
        codes.append(run_cli(str(TWO_LINK), "--duration", "0.01", "--out", str(out), "--force"))

    monkeypatch.setattr(cli, "_view", view)
    argv = [str(TWO_LINK), "--duration", "0.02", "--quiet", "--out", str(out),
            "--html", str(tmp_path / "run.html")]  # fmt: skip
    assert cli.main(argv) == 0
    assert codes[0].returncode == 0, codes[0].stderr


def test_atomic_write_removes_temporaries_of_killed_writers_only(tmp_path):
    from tdefx_pin.result import atomic_write

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    stale = tmp_path / f".summary.csv.tdefx-{dead.stdout.strip()}-abcd1234"
    live = tmp_path / f".summary.csv.tdefx-{os.getppid()}-abcd1234"  # a running process
    stale.write_bytes(b"half")
    live.write_bytes(b"being written")
    atomic_write(tmp_path / "summary.csv", lambda f: f.write(b"a,b\n"))
    assert sorted(p.name for p in tmp_path.iterdir()) == [live.name, "summary.csv"]
    assert (tmp_path / "summary.csv").read_bytes() == b"a,b\n"


def test_a_symlinked_out_stays_a_link_to_the_replaced_directory(two_link, tmp_path):
    import tdefx_pin as tp

    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to("real")
    for duration in (0.01, 0.02):
        tp.simulate(two_link, tp.TDC(), duration=duration).save(tmp_path / "link")
    assert (tmp_path / "link").is_symlink()
    assert tp.SimulationResult.load(tmp_path / "real").summary["duration"] == 0.02
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]
