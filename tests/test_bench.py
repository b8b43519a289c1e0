"""scripts/bench.py's pieces that decide what it reports (no timing is asserted here).

The peers' loops must be the same closed loop as tdefx_pin's (else the numbers printed beside
each other compare different things), a verdict must follow its limit, and ``--peers``
without MuJoCo must say how to install it.
"""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tdefx_pin as tp

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench():
    name = "tdefx_pin_bench_script"
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / "bench.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop(name, None)


def test_verdict_follows_the_limit_and_the_run(bench):
    assert bench.Target("x", 1.5, 2.0, 1.5).verdict(1.5) == "PASS"
    assert bench.Target("x", 1.51, 2.0, 1.5).verdict(1.5) == "FAIL"
    assert bench.Target("x", 1.51, 2.0, 1.5).verdict(2.0) == "PASS"
    assert bench.Target("x", math.nan, 2.0).verdict(2.0) == "FAIL"
    assert bench.Target("x", 1.0, 2.0, ok_run=False).verdict(2.0) == "FAIL"
    assert bench.Target("x", 1.0, 2.0).verdict(None) == "-"


def test_cells_cover_issue_12(bench):
    cells = bench.cells()
    keys = {c.key for c in cells}
    assert len(keys) == len(cells) == 6 * 2 * 2 + 1
    for arm in ("two_link", "panda"):
        for scenario in bench.SCENARIOS:
            for name in bench.CONTROLLERS:
                assert f"{arm}/{name}/{scenario}" in keys
    assert "kinova/tdefxfsmc/uncertain" in keys


def test_peers_without_mujoco_says_how_to_install():
    code = (
        "import sys, runpy\n"
        "sys.modules['mujoco'] = None\n"
        f"sys.argv = [{str(ROOT / 'scripts' / 'bench.py')!r}, '--peers', '--quick']\n"
        f"runpy.run_path(sys.argv[0], run_name='__main__')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)  # fmt: skip
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "pip install 'tdefx-pin[bench]'" in lines[0]
    assert "Traceback" not in res.stderr and res.stdout == ""


def _project_tdc(robot, duration):
    ctrl = tp.make_controller("tdc", robot=robot)
    res = tp.simulate(
        robot, ctrl, "nominal", duration=duration, scenario_params={"urdf_dynamics": False}
    )  # the peers have no friction
    p = {**res.summary["parameters"], "steps": int(res.summary["steps"])}
    return res, p, int(p["simulation"]["log_every"])


@pytest.mark.parametrize("arm", ["two_link", "panda"])
def test_hand_written_pinocchio_loop_is_the_project_loop(bench, arm):
    robot = tp.load_robot(bench.ARMS[arm])
    res, p, every = _project_tdc(robot, 0.03)
    _, q = bench.pinocchio_tdc(robot.model, p, every)
    assert q.shape == res.arrays["q"].shape
    np.testing.assert_allclose(q, res.arrays["q"], rtol=0, atol=1e-12)


@pytest.mark.parametrize("arm", ["two_link", "panda"])
def test_mujoco_model_is_the_project_plant_and_loop(bench, arm):
    pytest.importorskip("mujoco")
    robot = tp.load_robot(bench.ARMS[arm])
    m, qadr, dadr = bench.mujoco_model(robot)
    assert m.nv == robot.nv  # panda's fingers locked, as in tdefx_pin
    assert bench.aba_agreement(robot, m, qadr, dadr) < 1e-8
    res, p, every = _project_tdc(robot, 0.03)
    _, q = bench.mujoco_tdc(m, qadr, dadr, p, every)
    np.testing.assert_allclose(q, res.arrays["q"], rtol=0, atol=1e-9)


def test_update_docs_replaces_only_the_measured_block(bench, tmp_path):
    page = tmp_path / "page.md"
    page.write_text(f"intro\n{bench.BEGIN}\nold numbers\n{bench.END}\noutro\n")
    bench.update_docs({"page.md": "new numbers\n"}, root=tmp_path)
    assert page.read_text() == f"intro\n{bench.BEGIN}\nnew numbers\n{bench.END}\noutro\n"


def test_update_docs_refuses_a_page_without_markers_and_writes_nothing(bench, tmp_path):
    good, bad = tmp_path / "good.md", tmp_path / "bad.md"
    good.write_text(f"{bench.BEGIN}\nold\n{bench.END}\n")
    bad.write_text("no markers\n")
    with pytest.raises(SystemExit, match=r"bad\.md"):
        bench.update_docs({"good.md": "new\n", "bad.md": "new\n"}, root=tmp_path)
    assert good.read_text() == f"{bench.BEGIN}\nold\n{bench.END}\n"


def test_the_pages_bench_updates_have_their_markers(bench):
    for name in ("README.md", "docs/guide/performance.md"):
        text = (ROOT / name).read_text()
        assert text.count(bench.BEGIN) == 1 and text.count(bench.END) == 1, name
        assert text.index(bench.BEGIN) < text.index(bench.END)
