"""Helpers for the viewer tests: decoding recorded commands, sockets of a process, pixels."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import umsgpack

from tdefx_pin.viewer.recorder import Command


def two_link_tip(q: np.ndarray) -> np.ndarray:
    """Closed form of robots/two_link.urdf: arm in the x-z plane, l1 = l2 = 1, q = 0 along +x."""
    q1, q12 = q[:, 0], q[:, 0] + q[:, 1]
    return np.stack([np.cos(q1) + np.cos(q12), np.zeros(len(q)), np.sin(q1) + np.sin(q12)], 1)


def decode(cmd: Command) -> dict[str, Any]:
    return umsgpack.unpackb(cmd.data)


def float_array(packed: dict[str, Any]) -> np.ndarray:
    """A meshcat ``pack_numpy_array`` dict back to an (n, itemSize) float32 array."""
    return np.frombuffer(packed["array"].data, dtype=np.float32).reshape(-1, packed["itemSize"])


def animation_clips(commands: list[Command]) -> dict[str, dict[str, Any]]:
    """Path -> clip of the (single) recorded set_animation command."""
    (anim,) = [decode(c) for c in commands if c.kind == "set_animation"]
    return {a["path"]: a["clip"] for a in anim["animations"]}


def track(clip: dict[str, Any], name: str) -> tuple[np.ndarray, np.ndarray]:
    """(times [s], values) of one track of a clip."""
    (tr,) = [t for t in clip["tracks"] if t["name"] == f".{name}"]
    times = np.array([k["time"] for k in tr["keys"]]) / clip["fps"]
    return times, np.array([k["value"] for k in tr["keys"]])


def listening_sockets(pid: int) -> list[tuple[str, int]]:
    """(local address, port) of every TCP socket in LISTEN state owned by ``pid`` (Linux /proc)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = []
    for table, width in (("tcp", 8), ("tcp6", 32)):
        lines = Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]
        for line in lines:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state != "0A" or inode not in inodes:  # 0A = LISTEN
                continue
            addr_hex, port_hex = local.split(":")
            found.append((_address(addr_hex, width), int(port_hex, 16)))
    return found


def _address(hex_addr: str, width: int) -> str:
    raw = bytes.fromhex(hex_addr)
    if width == 8:
        return ".".join(str(b) for b in raw[::-1])
    words = [raw[i : i + 4][::-1] for i in range(0, 16, 4)]
    return ":".join(b.hex() for b in words)


def pid_alive(pid: int) -> bool:
    """Whether a process (not a zombie) with this pid exists."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def children(pid: int) -> list[int]:
    """Pids whose parent is ``pid``."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            if ppid == pid:
                out.append(int(d.name))
    return out


CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-dev-shm-usage",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--no-first-run",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
]


def browser_or_skip() -> str:
    """Skip (or fail, under TDEFX_REQUIRE_BROWSER=1 as in .ci/run) without Chromium+Playwright."""
    missing = None
    if shutil.which(CHROMIUM) is None:
        missing = f"{CHROMIUM} (apt-get install chromium)"
    else:
        try:
            import playwright.sync_api  # noqa: F401
        except ImportError:
            missing = "playwright (pip install '.[test]')"
    if missing:
        if os.environ.get("TDEFX_REQUIRE_BROWSER") == "1":
            pytest.fail(f"browser tests need {missing}")
        pytest.skip(f"browser tests need {missing}")
    return CHROMIUM


#: Visible meshes under the arm's visuals node (the page defines a global ``viewer``).
COUNT_ARM_MESHES = """() => {
  const v = viewer.scene_tree.children.meshcat?.children.tdefx?.children.robot?.children.visuals;
  if (!v) return 0;
  let k = 0;
  v.object.traverse(o => { if (o.isMesh && o.visible) k++; });
  return k;
}"""


def show_frame(page: Any, time: float, robot_visible: bool = True) -> None:
    """Pause the animation at ``time``, show or hide the arm, and wait for two rendered frames."""
    page.evaluate(
        """([t, visible]) => {
          viewer.animator.pause(); viewer.animator.seek(t);
          viewer.scene_tree.find(["meshcat", "tdefx", "robot"]).object.visible = visible;
          viewer.set_dirty();
        }""",
        [time, robot_visible],
    )
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")


def arm_pixels(png: bytes) -> dict[str, int]:
    """Pixel counts of robots/two_link.urdf's link colours in a screenshot, by hue.

    Links are blue (0.2, 0.45, 0.85), joint spheres orange (0.95, 0.55, 0.15); the background,
    grid and base box are grey, the ghost is green and the traces green and magenta.
    """
    from io import BytesIO

    from PIL import Image

    hsv = np.asarray(Image.open(BytesIO(png)).convert("RGB").convert("HSV"), dtype=float)
    hue, sat, val = hsv[..., 0] * 360 / 255, hsv[..., 1] / 255, hsv[..., 2] / 255
    coloured = (sat > 0.45) & (val > 0.25)
    return {
        "blue": int(np.sum(coloured & (hue > 200) & (hue < 230))),
        "orange": int(np.sum(coloured & (hue > 15) & (hue < 45))),
    }


def node_position(page: Any, path: list[str]) -> np.ndarray:
    """Where a scene node's origin is drawn, in the frame of ``/meshcat/tdefx`` (the world)."""
    return np.array(
        page.evaluate(
            """(path) => {
              const root = viewer.scene_tree.find(["meshcat", "tdefx"]).object;
              const node = viewer.scene_tree.find(path).object;
              root.updateMatrixWorld(true);
              const p = new MeshCat.THREE.Vector3();
              node.getWorldPosition(p);
              return root.worldToLocal(p).toArray();
            }""",
            path,
        )
    )
