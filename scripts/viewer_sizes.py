"""Measure the viewer: scene build time, static HTML size, time until drawn in Chromium.

Usage: python scripts/viewer_sizes.py [--no-browser]

Robots: the paper's arm on its paper run (10 s, uncertain scenario), and ur5 and panda on a
10 s synthetic motion around their home posture (their gains are not tuned yet). Prints one
line per robot.
"""

from __future__ import annotations

import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import tdefx_pin as tp
from tdefx_pin.viewer import RunViewer

ROOT = Path(__file__).resolve().parents[1]
warnings.simplefilter("ignore", DeprecationWarning)


def runs() -> list[tuple[str, tp.Robot, tp.SimulationResult]]:
    two = tp.load_robot(ROOT / "robots" / "two_link.urdf")
    paper = tp.simulate(two, tp.make_controller("tdefxfsmc"), "uncertain", duration=10.0)
    out = [("two_link (paper run)", two, paper)]
    for name in ("ur5", "panda"):
        robot = tp.load_robot(name)
        t = np.arange(0.0, 10.0 + 1e-9, 1e-3)
        q = robot.q_home + 0.3 * np.sin(2 * np.pi * 0.2 * t)[:, None]
        result = tp.SimulationResult(arrays={"t": t, "q": q, "q_ref": q + 0.05})
        out.append((f"{name} (synthetic)", robot, result))
    return out


def drawn_seconds(url: str, n_meshes: int) -> float:
    from playwright.sync_api import sync_playwright

    count = """(n) => { const v = viewer.scene_tree.children.meshcat?.children.tdefx?.children
      .robot?.children.visuals; if (!v) return false; let k = 0;
      v.object.traverse(o => { if (o.isMesh) k++; }); return k >= n; }"""
    args = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=args)
        page = browser.new_page(viewport={"width": 800, "height": 600})
        start = time.perf_counter()
        page.goto(url)
        page.wait_for_function(count, arg=n_meshes, timeout=120_000)
        elapsed = time.perf_counter() - start
        browser.close()
    return elapsed


def main() -> None:
    browser = "--no-browser" not in sys.argv
    with tempfile.TemporaryDirectory() as tmp:
        for label, robot, result in runs():
            viewer = RunViewer(result, robot)
            start = time.perf_counter()
            scene = viewer.scene
            build = time.perf_counter() - start
            path = viewer.save_html(Path(tmp) / f"{robot.name}.html")
            line = (
                f"{label:22s} frames {len(scene.timeline):4d}  meshes {len(scene.visuals):2d}  "
                f"build {build:5.2f} s  html {path.stat().st_size / 1e6:6.2f} MB"
            )
            if browser:
                seconds = drawn_seconds(path.as_uri(), len(scene.visuals))
                line += f"  drawn from file:// in {seconds:.2f} s"
            print(line, flush=True)


if __name__ == "__main__":
    main()
