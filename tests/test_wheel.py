"""The package as a user installs it: a wheel, used from a folder outside the checkout."""

from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

USER_SESSION = textwrap.dedent(
    """
    import json, sys
    import tdefx_pin as tp
    assert tp.__file__.startswith(sys.argv[1]), tp.__file__   # the wheel's copy, not the checkout
    robot = tp.load_robot("two_link")
    assert robot.gravity == 9.8 and list(robot.model.armature) == [0.5, 0.5]
    res = tp.simulate(robot, tp.make_controller("tdefxfsmc"), "uncertain", duration=0.05)
    df = res.to_dataframe()
    ds = res.to_xarray()
    print(json.dumps({
        "columns": list(df.columns[:3]), "q_unit": df.attrs["units"]["q.joint1"],
        "u_units": ds["u"].attrs["units"], "joints": list(ds["joint"].values),
        "repr_len": len(repr(res)), "names": tp.available_robots()[:4],
    }))
    """
)


@pytest.fixture(scope="session")
def wheel(tmp_path_factory, worker_id) -> Path:
    """The wheel, built once per pytest run: the first xdist worker to get here builds it in
    the folder the workers share, under a lock, and the others wait for it."""
    shared = tmp_path_factory.getbasetemp()
    if worker_id != "master":  # each worker's basetemp is a folder of this run's one
        shared = shared.parent
    out = shared / "wheel"
    with (shared / "wheel.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not out.is_dir():
            building = shared / "wheel.building"
            shutil.rmtree(building, ignore_errors=True)
            subprocess.run(
                [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w",
                 str(building), str(ROOT)], check=True, capture_output=True, timeout=600,
            )  # fmt: skip
            building.rename(out)
    (path,) = out.glob("tdefx_pin-*.whl")
    return path


def test_wheel_ships_the_robots(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for stem in ("two_link", "planar_3link", "planar_5link", "planar_7link"):
        assert f"tdefx_pin/robots/{stem}.urdf" in names
        assert f"tdefx_pin/robots/{stem}.toml" in names


def test_installed_wheel_works_outside_the_checkout(wheel, tmp_path):
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--quiet", "--target", str(site),
         str(wheel)], check=True, capture_output=True, timeout=600,
    )  # fmt: skip
    away = tmp_path / "elsewhere"
    away.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site)}
    proc = subprocess.run(
        [sys.executable, "-c", USER_SESSION, str(site)],
        cwd=away, env=env, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    import json

    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["columns"][0].startswith("ddq.") and got["q_unit"] == "rad"
    assert got["u_units"] == "N m" and got["joints"] == ["joint1", "joint2"]
    assert got["repr_len"] < 2000
    assert got["names"][0] == "planar_3link" and "two_link" in got["names"]
    cli = subprocess.run(
        [sys.executable, "-m", "tdefx_pin", "two_link", "--duration", "0.02"],
        cwd=away, env=env, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert cli.returncode == 0, cli.stderr[-3000:]
    assert "tdefxfsmc on two_link (2 DOF)" in cli.stdout
