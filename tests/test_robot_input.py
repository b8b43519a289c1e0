"""Robot input: names vs paths, the URDF tree check, resolved example-robot-data files, --list,
and the CLI papercuts around loading (--quiet, --plot, --debug)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pinocchio as pin
import pytest
from lxml import etree

import tdefx_pin as tp
from tdefx_pin import cli, urdf_check
from tdefx_pin.packaged import packaged_robot
from tdefx_pin.robot import is_urdf_path, robot_statuses
from tdefx_pin.spec import robot_spec_of
from tdefx_pin.sweep.cli import main as sweep_main
from tdefx_pin.urdf_check import MAX_URDF_BYTES, check_input_file, check_urdf_tree

from .catalogue.robot_trees import LOOP, TWO_PARENTS, chain, joint, robot
from .conftest import ROOT, TWO_LINK

sys.path.insert(0, str(ROOT / "scripts"))


def _tree(content: bytes, tmp_path: Path) -> None:
    check_urdf_tree(etree.fromstring(content), tmp_path / "t.urdf")


def test_a_robot_name_is_not_shadowed_by_a_local_entry(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ur5").mkdir()  # what `tdefx-sim ur5 --out ur5` used to leave behind
    (tmp_path / "panda").write_bytes(b"")  # what `tdefx-sim panda > panda` leaves behind
    assert not is_urdf_path("ur5") and not is_urdf_path("panda")
    assert tp.load_robot("ur5").nv == 6
    assert tp.load_robot("panda").nv == 7
    assert is_urdf_path("./ur5") and is_urdf_path(Path("ur5")) and is_urdf_path("x.urdf")
    with pytest.raises(tp.RobotLoadError, match="'ur5' is a directory"):
        tp.load_robot("./ur5")
    (tmp_path / "myarm").write_bytes(TWO_LINK.read_bytes())  # a file without a suffix
    assert is_urdf_path("myarm") and tp.load_robot("myarm").nv == 2
    assert not is_urdf_path("no_such_robot")
    (tmp_path / "two_link").mkdir()  # a shipped robot's name is its URDF, not the local folder
    assert is_urdf_path("two_link") and tp.load_robot("two_link").nv == 2
    # a run's recorded source (what sweep workers and --rerun load) is the same robot
    assert robot_spec_of(tp.load_robot("ur5")).source == "ur5"


def test_out_is_created_only_once_the_robot_has_loaded(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["ur55", "--out", "ur55"]) == 2
    assert "Did you mean 'ur5'" in capsys.readouterr().err
    assert not (tmp_path / "ur55").exists()
    assert cli.main(["ur5", "--out", "ur5", "--duration", "0.01", "--quiet"]) == 0
    assert (tmp_path / "ur5" / "summary.json").is_file()
    assert cli.main(["ur5", "--duration", "0.01", "--quiet"]) == 0  # the folder shadows nothing


def test_tree_check_finds_each_defect(tmp_path):
    _tree(chain(), tmp_path)  # the well-formed base case passes
    bad = {
        "child of two joints": TWO_PARENTS,
        "closed loop": LOOP,
        "to itself": robot("a", [joint("j1", "base", "a"), joint("j2", "a", "a")]),
        "has axis 0 0 0": chain(axis="0 0 0"),
        "lower limit 1 > upper limit 0.5": chain(lower="1", upper="0.5"),
        "is not finite": chain(extra='<dynamics damping="0" friction="inf"/>'),
        "is not a number": chain(lower="1_0"),  # Python's float() reads it; urdfdom does not
        "no <limit>": chain(kind="prismatic").replace(b'<limit lower="-1" upper="1" '
                                                       b'effort="10" velocity="1"/>', b""),
    }  # fmt: skip
    for message, content in bad.items():
        with pytest.raises(tp.RobotLoadError, match=message):
            _tree(content, tmp_path)
    _tree(chain(kind="continuous").replace(b"<limit", b"<!-- --><limit"), tmp_path)
    # a continuous joint needs no <limit>, and its lower/upper are not compared
    _tree(chain(kind="continuous", lower="2", upper="1"), tmp_path)


def test_every_example_robot_data_arm_passes_the_tree_check():
    """No false alarm on real files: every listed name's URDF passes (they load in Pinocchio)."""
    from example_robot_data.robots_loader import ROBOTS, getModelPath

    for name in tp.available_robots():
        path = packaged_robot(name)
        if path is None:
            loader = ROBOTS[name]
            rel = Path(loader.path) / loader.urdf_subpath / loader.urdf_filename
            path = Path(loader.model_path or getModelPath(str(rel))) / rel
        check_input_file(path)
        check_urdf_tree(etree.parse(str(path)).getroot(), path)


def test_example_robot_data_names_resolve_to_checked_files(tmp_path, monkeypatch):
    from example_robot_data.robots_loader import ROBOTS

    monkeypatch.setattr(ROBOTS["ur5"], "model_path", str(tmp_path))
    with pytest.raises(tp.RobotLoadError, match="reinstall example-robot-data"):
        tp.load_robot("ur5")
    urdf = tmp_path / "ur_description" / "urdf" / "ur5_robot.urdf"
    urdf.parent.mkdir(parents=True)
    with urdf.open("wb") as f:  # sparse: a 21 MB file without writing 21 MB
        f.truncate(MAX_URDF_BYTES + 2**20)
    with pytest.raises(tp.RobotLoadError, match=r"21\.0 MB; a URDF file may be at most 20 MB"):
        tp.load_robot("ur5")


def test_a_large_urdf_is_refused_before_it_is_read(tmp_path, monkeypatch):
    path = tmp_path / "big.urdf"
    with path.open("wb") as f:
        f.truncate(200 * 2**20)
    monkeypatch.setattr(urdf_check.os, "open", lambda *a: pytest.fail("the file was opened"))
    with pytest.raises(tp.RobotLoadError, match=r"200\.0 MB"):
        tp.load_robot(path)


def test_list_says_what_each_name_needs_and_is_instant(capsys, monkeypatch):
    # instant: read from the record of scripts/check_robots.py, no robot model is built
    for build in ("buildModelFromUrdf", "buildModelFromXML", "buildModelsFromUrdf"):
        monkeypatch.setattr(pin, build, lambda *a, **k: pytest.fail("--list built a model"))
    assert cli.main(["--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    plain = {line for line in lines if " " not in line}
    assert {"ur5", "panda", "kinova"} <= plain
    assert not {"baxter", "tiago_pro", "alex_psyonic_hands", "bravo7_gripper"} & plain
    hands = next(line for line in lines if line.startswith("alex_psyonic_hands "))
    assert "runs with --lock Left_index_q2,Left_middle_q2," in hands
    # the record covers every listed name of the installed example-robot-data
    rows, caveat = robot_statuses()
    assert caveat == "" and {s for _, s, _, _ in rows} <= {"runs", "needs", "fails"}
    # the names that load but whose default run is refused (URDF damping beyond RK4 at the
    # default step) say so, as tdefx-sim NAME would
    refused = {name for name, s, _, note in rows if s == "fails"}
    assert refused == {"allegro_left_hand", "allegro_right_hand", "tiago_no_hand"}
    for name in refused:
        line = next(line for line in lines if line.startswith(f"{name} "))
        assert "does not run: loads, but the default run is refused" in line
        assert "--substeps" in line


def test_list_record_matches_what_loading_does():
    """The recorded flags are what the names need (checked live on a few, fast names)."""
    import check_robots

    record = {name: rest for name, *rest in robot_statuses()[0]}
    for name in ("ur5", "baxter", "bravo7_gripper", "alex_psyonic_hands"):
        assert check_robots.check(name, duration=0.01) == tuple(record[name]), name
    _, flags, _ = record["alex_psyonic_hands"]
    with pytest.raises(tp.RobotLoadError, match="mimic"):
        tp.load_robot("alex_psyonic_hands")
    lock = flags.removeprefix("--lock ").split(",")
    assert tp.load_robot("alex_psyonic_hands", lock=lock).nv > 0


ZERO_EFFORT = chain(effort="0")


def test_quiet_prints_no_warnings(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_bytes(ZERO_EFFORT)
    argv = [sys.executable, "-m", "tdefx_pin", str(path), "--duration", "0.01"]
    loud = subprocess.run(argv, capture_output=True, text=True, check=False)
    assert loud.returncode == 0 and "zero effort limit" in loud.stderr
    quiet = subprocess.run([*argv, "--quiet"], capture_output=True, text=True, check=False)
    assert quiet.returncode == 0, quiet.stderr
    assert quiet.stderr == "" and quiet.stdout == ""


def test_plot_checks_for_matplotlib_before_the_run(monkeypatch, tmp_path, capsys):
    import tdefx_pin.simulator

    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    monkeypatch.setattr(tdefx_pin.simulator, "simulate", lambda *a, **k: pytest.fail("ran"))
    argv = [str(TWO_LINK), "--duration", "60", "--plot", str(tmp_path / "p.png")]
    assert cli.main(argv) == 2
    assert "--plot needs matplotlib" in capsys.readouterr().err


@pytest.mark.parametrize("main", [cli.main, sweep_main], ids=["tdefx-sim", "tdefx-sweep"])
def test_debug_keeps_exit_2_for_bad_input(main, tmp_path, capsys):
    path = tmp_path / "loop.urdf"
    path.write_bytes(LOOP)
    argv = [str(path), "--debug", *(["--out", str(tmp_path / "sw")] if main is sweep_main else [])]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and "RobotLoadError" in err
    assert err.rstrip().splitlines()[-1].endswith("remove one joint of the loop")


def test_the_read_itself_never_blocks_nor_reads_past_the_limit(tmp_path, monkeypatch):
    """A file swapped for a FIFO, or grown, after the first check (the check on the path)."""
    monkeypatch.setattr(urdf_check, "check_input_file", lambda *a: None)
    fifo = tmp_path / "arm.urdf"
    os.mkfifo(fifo)
    with pytest.raises(tp.RobotLoadError, match="is a FIFO"):
        urdf_check.read_input_file(fifo)  # would block forever without O_NONBLOCK
    big = tmp_path / "big.urdf"
    big.write_bytes(b"x" * 2000)
    with pytest.raises(tp.RobotLoadError, match="grew past"):
        urdf_check.read_input_file(big, limit=1000)
    assert urdf_check.read_input_file(big, limit=2000) == b"x" * 2000


def test_list_after_an_example_robot_data_upgrade(monkeypatch, capsys):
    """A record from another version is still used, with a note; unrecorded names are marked."""
    import tdefx_pin._robot_status as record

    monkeypatch.setattr(record, "CHECKED_VERSION", "0.0.1")
    monkeypatch.delitem(record.STATUS, "ur3")
    assert cli.main(["--list"]) == 0
    captured = capsys.readouterr()
    assert "checked with example-robot-data 0.0.1" in captured.err
    lines = captured.out.splitlines()
    assert "ur5" in lines and "ur3" not in lines
    assert any(line.startswith("ur3 ") and "not checked" in line for line in lines)


def test_a_broken_tree_is_refused_before_yourdfpy_is_imported(tmp_path):
    # yourdfpy's import (trimesh, scipy) costs ~1 s; the checks of our own come first, so a
    # missing file or a broken tree is refused in a fraction of that
    (tmp_path / "loop.urdf").write_bytes(LOOP)
    code = (
        "import sys, tdefx_pin as tp\n"
        "for path in sys.argv[1:]:\n"
        "    try:\n"
        "        tp.load_robot(path)\n"
        "    except tp.RobotLoadError as exc:\n"
        "        print(type(exc).__name__)\n"
        "print('yourdfpy' in sys.modules)\n"
    )
    paths = [str(tmp_path / "loop.urdf"), str(tmp_path / "missing.urdf")]
    proc = subprocess.run([sys.executable, "-c", code, *paths], capture_output=True, text=True,
                          timeout=120, check=True)  # fmt: skip
    assert proc.stdout.split() == ["RobotLoadError", "RobotLoadError", "False"], proc.stdout
    # and a good file needs no yourdfpy either: its rules are ours (tests/test_urdf_complete.py)
    proc = subprocess.run([sys.executable, "-c", code, str(TWO_LINK)], capture_output=True,
                          text=True, timeout=120, check=True)  # fmt: skip
    assert proc.stdout.split() == ["False"], proc.stdout
