"""The viewer in a real headless Chromium (Debian's /usr/bin/chromium driven by Playwright).

Each test waits until the arm's meshes exist in the page, then compares a screenshot with a
negative control: the same page, same animation time, with the arm hidden. The arm's link
colours (blue links, orange joints) must be there with the arm and (nearly) absent without it.
Without Chromium or Playwright these tests skip; .ci/run sets TDEFX_REQUIRE_BROWSER=1 so that
they fail instead.
"""

from __future__ import annotations

import io
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.viewer import RunViewer

from .conftest import TWO_LINK
from .viewer_tools import (
    CHROMIUM_ARGS,
    COUNT_ARM_MESHES,
    SECRET,
    arm_pixels,
    arm_urdf,
    browser_or_skip,
    children,
    collada,
    listening_sockets,
    mesh_visual,
    node_position,
    pid_alive,
    show_frame,
    two_link_tip,
)

pytestmark = [pytest.mark.browser, pytest.mark.filterwarnings("ignore::DeprecationWarning")]

N_ARM_VISUALS = 5  # robots/two_link.urdf: base box, 2 cylinders, 2 spheres


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    executable = browser_or_skip()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=executable, headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


TIP_SPHERE = ["meshcat", "tdefx", "robot", "visuals", "link2_1"]


def _arm_visible(
    browser: Any, url: str, time_s: float, shots: Path, q: np.ndarray | None = None
) -> dict[str, dict[str, int]]:
    """Pixel counts of the arm's colours with the arm shown and hidden, at one animation time.

    With ``q`` (the run's logged configurations), also check that the animation puts the tip
    sphere where the closed form puts the tip, at the first and the last logged row.
    """
    page = browser.new_page(viewport={"width": 800, "height": 600})
    try:
        page.goto(url)
        page.wait_for_function(f"() => ({COUNT_ARM_MESHES})() >= {N_ARM_VISUALS}", timeout=30_000)
        page.add_style_tag(content=".dg { display: none !important; }")  # the controls panel
        if q is not None:
            for t, row in ((0.0, 0), (1e6, -1)):  # seek clamps to the clip's end
                show_frame(page, t)
                tip = node_position(page, TIP_SPHERE)
                np.testing.assert_allclose(tip, two_link_tip(q[[row]])[0], atol=1e-5)
        counts = {}
        for label, visible in (("arm", True), ("control", False)):
            show_frame(page, time_s, robot_visible=visible)
            png = page.screenshot(path=str(shots / f"{label}.png"))
            counts[label] = arm_pixels(png)
        return counts
    finally:
        page.close()


def _assert_arm_shown(counts: dict[str, dict[str, int]]) -> None:
    arm, control = counts["arm"], counts["control"]
    # measured at 800x600: arm 929-1122 blue and 202-239 orange pixels, control 41-42 and 2-5
    assert arm["blue"] > 500 and arm["orange"] > 100, counts
    assert control["blue"] < 0.1 * arm["blue"] and control["orange"] < 0.1 * arm["orange"], counts


@pytest.fixture(scope="module")
def run(two_link: tp.Robot) -> tp.SimulationResult:
    return tp.simulate(two_link, tp.make_controller("tdefxfsmc"), "uncertain", duration=1.0)


def test_live_page_shows_the_arm(browser, two_link, run, tmp_path):
    with RunViewer(run, two_link) as viewer:
        url = viewer.serve()
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/static/", url)
        counts = _arm_visible(browser, url, 1.0, tmp_path, run.arrays["q"])
    _assert_arm_shown(counts)


def test_static_html_shows_the_arm(browser, two_link, run, tmp_path):
    path = RunViewer(run, two_link).save_html(tmp_path / "run.html")
    counts = _arm_visible(browser, path.resolve().as_uri(), 0.0, tmp_path, run.arrays["q"])
    _assert_arm_shown(counts)


def test_acceptance_cli_html(browser, tmp_path):
    html = tmp_path / "F.html"
    cmd = [sys.executable, "-m", "tdefx_pin", str(TWO_LINK), "--duration", "1", "--html", str(html)]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    _assert_arm_shown(_arm_visible(browser, html.resolve().as_uri(), 1.0, tmp_path))


def test_acceptance_cli_live_loopback_and_ctrl_c(browser, tmp_path):
    cmd = [sys.executable, "-m", "tdefx_pin", str(TWO_LINK), "--duration", "1", "--meshcat"]
    cli = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    servers: list[int] = []
    try:
        url = None
        for line in cli.stdout:
            if line.startswith("http"):
                url = line.strip()
                break
        assert url is not None and re.fullmatch(r"http://127\.0\.0\.1:\d+/static/", url)
        servers = children(cli.pid)
        assert len(servers) == 1
        for pid in (cli.pid, servers[0]):
            assert {addr for addr, _ in listening_sockets(pid)} <= {"127.0.0.1"}
        assert len(listening_sockets(servers[0])) == 2
        _assert_arm_shown(_arm_visible(browser, url, 1.0, tmp_path))
        start = time.monotonic()
        cli.send_signal(signal.SIGINT)
        assert cli.wait(timeout=10) == 0
        stopped_in = time.monotonic() - start
    finally:
        if cli.poll() is None:
            cli.kill()
            cli.wait()
        for pid in servers:
            if pid_alive(pid):
                os.kill(pid, signal.SIGKILL)
    assert stopped_in < 10
    deadline = time.monotonic() + 2
    while any(pid_alive(p) for p in servers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(pid_alive(p) for p in servers)


def test_static_html_of_a_mesh_robot_keeps_its_mesh_colours(browser, tmp_path):
    """ur5's Collada meshes: grey links and blue joint caps, as their materials say."""
    from PIL import Image

    robot = tp.load_robot("ur5")
    t = np.linspace(0.0, 0.5, 51)
    q = robot.q_home + 0.3 * np.sin(2 * np.pi * t)[:, None]
    result = tp.SimulationResult(arrays={"t": t, "q": q, "q_ref": q + 0.1})
    path = RunViewer(result, robot).save_html(tmp_path / "ur5.html")
    page = browser.new_page(viewport={"width": 800, "height": 600})
    try:
        page.goto(path.resolve().as_uri())
        page.wait_for_function(f"() => ({COUNT_ARM_MESHES})() >= 7", timeout=60_000)
        page.add_style_tag(content=".dg { display: none !important; }")
        page.evaluate("""() => { for (const n of ["reference", "traces"])
            viewer.scene_tree.find(["meshcat", "tdefx", n]).object.visible = false; }""")
        shots = []
        for visible in (True, False):
            show_frame(page, 0.25, robot_visible=visible)
            png = page.screenshot(path=str(tmp_path / f"ur5_{visible}.png"))
            shots.append(np.asarray(Image.open(io.BytesIO(png)).convert("RGB")))
    finally:
        page.close()
    arm, control = shots
    changed = np.abs(arm.astype(int) - control.astype(int)).sum(-1) > 30
    hsv = np.asarray(Image.fromarray(arm).convert("HSV"), dtype=float)
    blue = (hsv[..., 1] > 64) & (hsv[..., 0] * 360 / 255 > 180) & (hsv[..., 0] * 360 / 255 < 240)
    # measured: 26,000 changed pixels, 6,955 of them blue (joint caps)
    assert changed.sum() > 8000
    assert (blue & changed).sum() > 2000


#: (width, height) of every loaded texture image under the arm's visuals node ``l_1``.
TEXTURE_SIZES = """() => {
  const n = viewer.scene_tree.find(["meshcat", "tdefx", "robot", "visuals", "l_1"]);
  const sizes = [];
  n.object.traverse(o => {
    for (const m of [].concat(o.material || [])) {
      const image = m.map && m.map.image;
      if (image && image.width) sizes.push([image.width, image.height]);
    }
  });
  return sizes;
}"""


@pytest.mark.parametrize("version", ["1.4", "1.5"])
def test_static_html_shows_an_inside_texture_and_fetches_nothing(browser, tmp_path, version):
    """A Collada texture from inside the robot's folder is drawn; one from outside is not
    fetched (the page makes no request but its own file and data: URIs)."""
    from PIL import Image

    robot_dir = tmp_path / "robot"
    (robot_dir / "meshes").mkdir(parents=True)
    Image.new("RGB", (4, 2), (255, 0, 0)).save(robot_dir / "meshes" / "red.png")
    (tmp_path / "secret.png").write_bytes(SECRET)
    dae = collada(["red.png", "../../secret.png"], version)
    (robot_dir / "meshes" / "part.dae").write_text(dae)
    robot = tp.load_robot(arm_urdf(robot_dir, mesh_visual("meshes/part.dae")))
    t = np.linspace(0, 1, 5)
    result = tp.SimulationResult(arrays={"t": t, "q": np.zeros((5, 1)), "q_ref": np.zeros((5, 1))})
    path = RunViewer(result, robot).save_html(tmp_path / "run.html")
    page = browser.new_page(viewport={"width": 400, "height": 300})
    requests: list[str] = []
    page.on("request", lambda r: requests.append(r.url))
    try:
        page.goto(path.resolve().as_uri())
        page.wait_for_function(f"() => ({TEXTURE_SIZES})().length > 0", timeout=30_000)
        sizes = page.evaluate(TEXTURE_SIZES)
    finally:
        page.close()
    assert [4, 2] in sizes
    assert all(u == path.resolve().as_uri() or u.startswith("data:") for u in requests), requests
