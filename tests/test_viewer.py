"""The Meshcat viewer without a browser: frames, scene content, HTML, server process, CLI."""

from __future__ import annotations

import logging
import re
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin.cli import main
from tdefx_pin.exceptions import ConfigError, ViewerError
from tdefx_pin.viewer import RunViewer, SceneOptions, build_scene, make_timeline
from tdefx_pin.viewer.scene import ACTUAL_TRACE, DESIRED_TRACE, GHOST_NODE, ROBOT_NODE
from tdefx_pin.viewer.server import MeshcatServer

from .conftest import TWO_LINK
from .viewer_tools import (
    animation_clips,
    children,
    decode,
    float_array,
    listening_sockets,
    pid_alive,
    track,
    two_link_tip,
)

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.fixture(scope="module")
def short_run(two_link: tp.Robot) -> tp.SimulationResult:
    return tp.simulate(two_link, tp.make_controller("tdefxfsmc"), "uncertain", duration=0.5)


# --- frames -----------------------------------------------------------------------------------


@pytest.mark.parametrize("speed", [1.0, 0.5, 3.0])
def test_timeline_plays_simulated_time_at_the_requested_speed(speed):
    t = np.arange(0, 2.0 + 1e-12, 1e-3)
    tl = make_timeline(t, speed=speed, fps=30)
    assert tl.rows[0] == 0 and tl.rows[-1] == len(t) - 1
    assert np.all(np.diff(tl.rows) > 0)
    np.testing.assert_allclose(tl.times, (t[tl.rows] - t[0]) / speed)
    assert tl.duration == pytest.approx(2.0 / speed)
    # about fps frames per playback second, never more than one frame per logged row
    gaps = np.diff(tl.times)
    assert np.all(gaps <= 1 / 30 + 1e-3 / speed + 1e-12)
    assert abs(np.median(gaps) - 1 / 30) <= 0.5e-3 / speed + 1e-12


def test_timeline_with_coarse_logs_uses_every_row():
    t = np.arange(0, 1.0 + 1e-12, 0.1)  # 10 Hz log < 30 fps
    tl = make_timeline(t, speed=1.0, fps=30)
    np.testing.assert_array_equal(tl.rows, np.arange(len(t)))
    np.testing.assert_allclose(tl.times, t)
    assert len(make_timeline([0.0], 1.0, 30)) == 1


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_timeline_rejects_bad_speed(bad):
    with pytest.raises(ConfigError, match="speed"):
        make_timeline([0.0, 1.0], speed=bad)
    with pytest.raises(ViewerError, match="no logged rows"):
        make_timeline([], speed=1.0)


# --- scene content ----------------------------------------------------------------------------


def test_traces_follow_the_closed_form_end_effector(two_link, short_run):
    a = short_run.arrays
    scene = build_scene(two_link, a["t"], a["q"], a["q_ref"])
    assert scene.ee_frame == "tip"
    objs = {c.path: decode(c)["object"] for c in scene.commands if c.kind == "set_object"}
    for path, q in ((ACTUAL_TRACE, a["q"]), (DESIRED_TRACE, a["q_ref"])):
        obj = objs[f"/meshcat/{path}"]
        assert obj["object"]["type"] == "Line"
        points = float_array(obj["geometries"][0]["data"]["attributes"]["position"])
        np.testing.assert_allclose(points, two_link_tip(q), atol=1e-6)
    colors = {
        p: objs[f"/meshcat/{p}"]["materials"][0]["color"] for p in (ACTUAL_TRACE, DESIRED_TRACE)
    }
    assert colors[ACTUAL_TRACE] != colors[DESIRED_TRACE]


def test_animation_moves_arm_and_ghost_through_the_logged_states(two_link, short_run):
    a = short_run.arrays
    opts = SceneOptions(speed=0.5, fps=40)
    scene = build_scene(two_link, a["t"], a["q"], a["q_ref"], opts)
    tl = scene.timeline
    clips = animation_clips(scene.commands)
    # link2_1 is the sphere at the tip of link 2: its keyframes are the end-effector positions
    for node, q in ((ROBOT_NODE, a["q"]), (GHOST_NODE, a["q_ref"])):
        times, pos = track(clips[f"/meshcat/{node}/visuals/link2_1"], "position")
        np.testing.assert_allclose(times, tl.times, atol=1e-9)
        np.testing.assert_allclose(pos, two_link_tip(q[tl.rows]), atol=1e-9)
        _, quat = track(clips[f"/meshcat/{node}/visuals/link2_1"], "quaternion")
        np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-12)
    assert times[-1] == pytest.approx((a["t"][-1] - a["t"][0]) / 0.5)
    # the base box never moves: no clip, no ghost copy
    assert f"/meshcat/{ROBOT_NODE}/visuals/base_link_0" not in clips
    assert not any(c.path.startswith(f"/meshcat/{GHOST_NODE}/visuals/base") for c in scene.commands)
    ghost = [
        decode(c)["object"]["materials"][0]
        for c in scene.commands
        if c.kind == "set_object" and c.path.startswith(f"/meshcat/{GHOST_NODE}/")
    ]
    assert len(ghost) == 4 and all(m["transparent"] and 0 < m["opacity"] < 1 for m in ghost)
    names = ("base_link_0", "link1_0", "link1_1", "link2_0", "link2_1")
    assert scene.visuals == [f"/meshcat/{ROBOT_NODE}/visuals/{n}" for n in names]


TETRA_STL = """solid t
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0 2 0
  vertex 2 0 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 2 0 0
  vertex 0 0 2
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 0 2
  vertex 0 2 0
 endloop
endfacet
facet normal 1 1 1
 outer loop
  vertex 2 0 0
  vertex 0 2 0
  vertex 0 0 2
 endloop
endfacet
endsolid t
"""


def _arm_urdf(tmp_path, visuals: str) -> tp.Robot:
    (tmp_path / "tetra.stl").write_text(TETRA_STL)
    (tmp_path / "corrupt.stl").write_bytes(bytes(range(256)) * 3)
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(f"""<robot name="arm">
  <link name="base"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="l"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <link name="l">
    <inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
    {visuals}
  </link>
</robot>""")
    return tp.load_robot(urdf)


def test_scaled_mesh_keeps_its_scale_and_the_ghost_matches_it(tmp_path):
    robot = _arm_urdf(
        tmp_path,
        """<visual><origin xyz="0.5 0 0"/>
      <geometry><mesh filename="tetra.stl" scale="0.25 0.25 0.25"/></geometry></visual>""",
    )
    t = np.linspace(0, 1, 101)
    q = np.linspace(0, 1.5, 101)[:, None]
    scene = build_scene(robot, t, q, q + 0.3)
    name = "/visuals/l_0"
    (first,) = [
        decode(c)["matrix"]
        for c in scene.commands
        if c.kind == "set_transform" and c.path == f"/meshcat/{ROBOT_NODE}{name}"
    ][-1:]
    m = np.array(first).reshape(4, 4).T
    np.testing.assert_allclose(np.linalg.norm(m[:3, :3], axis=0), 0.25, atol=1e-12)
    # keyframes are rigid poses (the scale stays on the node), along the arc of radius 0.5
    clips = animation_clips(scene.commands)
    _, pos = track(clips[f"/meshcat/{ROBOT_NODE}{name}"], "position")
    ang = q[scene.timeline.rows, 0]
    np.testing.assert_allclose(pos[:, :2], 0.5 * np.stack([np.cos(ang), np.sin(ang)], 1), atol=1e-9)
    # the ghost is drawn from Pinocchio's (already scaled) triangles, with no extra scale
    (ghost,) = [
        decode(c)["object"]
        for c in scene.commands
        if c.kind == "set_object" and c.path == f"/meshcat/{GHOST_NODE}{name}"
    ]
    vertices = float_array(ghost["geometries"][0]["data"]["attributes"]["position"])
    np.testing.assert_allclose(vertices.max(axis=0), 0.5, atol=1e-6)
    ghost_tf = [
        decode(c)["matrix"]
        for c in scene.commands
        if c.kind == "set_transform" and c.path == f"/meshcat/{GHOST_NODE}{name}"
    ][-1]
    np.testing.assert_allclose(
        np.linalg.norm(np.array(ghost_tf).reshape(4, 4).T[:3, :3], axis=0), 1.0, atol=1e-12
    )


def test_missing_and_corrupt_meshes_give_one_warning_and_the_rest_is_drawn(tmp_path, caplog):
    robot = _arm_urdf(
        tmp_path,
        """
      <visual><geometry><mesh filename="gone.stl"/></geometry></visual>
      <visual><geometry><mesh filename="corrupt.stl"/></geometry></visual>
      <visual><origin xyz="0.5 0 0"/><geometry><sphere radius="0.1"/></geometry></visual>
      <visual><geometry><mesh filename="tetra.stl" scale="0.1 0.1 0.1"/></geometry></visual>""",
    )
    caplog.set_level(logging.WARNING)
    scene = build_scene(robot, np.linspace(0, 1, 11), np.zeros((11, 1)), np.zeros((11, 1)))
    records = [r for r in caplog.records if r.name.startswith("tdefx_pin.viewer")]
    assert len(records) == 1
    message = records[0].getMessage()
    assert "gone.stl (not found)" in message and "corrupt.stl (unreadable" in message
    assert len(scene.problems) == 2
    assert len(scene.visuals) == 2  # the sphere and the good mesh


def test_html_is_self_contained(tmp_path, two_link, short_run):
    viewer = RunViewer(short_run, two_link)
    path = viewer.save_html(tmp_path / "run.html")
    text = path.read_text()
    assert "new MeshCat.Viewer(" in text and "viewer.connect" not in text
    assert not re.search(r"""(src|href)\s*=\s*["']""", text), "the page must not load anything"
    encoded = re.findall(r'^    "([A-Za-z0-9+/=]+)"', text, flags=re.M)
    assert len(encoded) == len(viewer.scene.commands)


def test_from_directory_replays_a_saved_run(tmp_path, short_run):
    short_run.save(tmp_path / "run")
    viewer = RunViewer.from_directory(tmp_path / "run")
    assert viewer.robot.name == "two_link"
    assert viewer.scene.timeline.rows[-1] == len(short_run.arrays["t"]) - 1
    del short_run.summary["robot_source"]
    short_run.save(tmp_path / "anonymous")
    with pytest.raises(ConfigError, match="robot_source"):
        RunViewer.from_directory(tmp_path / "anonymous")
    assert RunViewer.from_directory(tmp_path / "anonymous", robot=TWO_LINK).robot.nq == 2


# --- server process ---------------------------------------------------------------------------


def _refused(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) != 0


def test_server_listens_on_loopback_only_and_is_gone_after_stop():
    first = MeshcatServer()
    second = MeshcatServer()  # the first holds the default ports: the second reports others
    try:
        for server in (first, second):
            sockets = listening_sockets(server.pid)
            assert len(sockets) == 2, sockets
            assert {addr for addr, _ in sockets} == {"127.0.0.1"}
            ports = {port for _, port in sockets}
            assert ports == {int(re.search(r":(\d+)", u).group(1)) for u in
                             (server.zmq_url, server.web_url)}  # fmt: skip
        assert first.web_url != second.web_url and first.zmq_url != second.zmq_url
    finally:
        pids = [first.pid, second.pid]
        first.stop()
        second.stop()
    assert not any(pid_alive(p) for p in pids)
    assert all(_refused(int(re.search(r":(\d+)", u).group(1))) for u in (first.web_url,))


def test_serve_attaches_to_a_running_server_and_leaves_it_running(two_link, short_run):
    external = MeshcatServer()
    try:
        with RunViewer(short_run, two_link) as viewer:
            assert viewer.serve(zmq_url=external.zmq_url) == external.web_url
            assert viewer.server_pid is None
            viewer.hold()  # nothing of ours to hold: returns at once
        assert external.alive()
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            unused = s.getsockname()[1]
        with pytest.raises(ViewerError, match="no meshcat server answered"):
            RunViewer(short_run, two_link).serve(f"tcp://127.0.0.1:{unused}", timeout=0.5)
    finally:
        external.stop()


@pytest.mark.slow
def test_server_exits_when_its_parent_is_killed():
    code = (
        "from tdefx_pin.viewer.server import MeshcatServer\n"
        "s = MeshcatServer(); print(s.pid, flush=True)\n"
        "import time; time.sleep(60)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    server_pid = int(parent.stdout.readline())
    assert pid_alive(server_pid)
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 5
    while pid_alive(server_pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not pid_alive(server_pid)


# --- command line -----------------------------------------------------------------------------


def test_cli_writes_html_and_serves_without_holding(tmp_path, capsys):
    html = tmp_path / "run.html"
    argv = [str(TWO_LINK), "--duration", "0.2", "--html", str(html), "--meshcat", "--no-hold"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert html.stat().st_size > 100_000 and f"animation written to {html}" in out
    assert re.search(r"^http://127\.0\.0\.1:\d+/static/$", out, flags=re.M)
    assert not any("_meshcat_server" in _cmdline(p) for p in children(_pid()))


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--no-hold"], "go with --meshcat"),
        (["--zmq-url", "tcp://127.0.0.1:6000"], "go with --meshcat"),
        (["--html", "no/such/folder/x.html"], "does not exist"),
        (["--meshcat", "--speed", "0"], "--speed must be > 0"),
    ],
)
def test_cli_rejects_bad_viewer_flags_before_running(extra, message, capsys):
    assert main([str(TWO_LINK), "--duration", "5", *extra]) == 2
    out, err = capsys.readouterr()
    assert message in err and err.count("\n") == 1
    assert "RMS error" not in out  # rejected before the run, not after


def _pid() -> int:
    import os

    return os.getpid()


def _cmdline(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read().decode(errors="replace")
    except OSError:
        return ""


def test_cli_sends_to_a_running_server_and_returns(capsys):
    external = MeshcatServer()
    try:
        argv = [str(TWO_LINK), "--duration", "0.2", "--meshcat", "--zmq-url", external.zmq_url]
        assert main(argv) == 0
        assert external.web_url in capsys.readouterr().out.splitlines()
        assert external.alive()
    finally:
        external.stop()


@pytest.mark.slow
def test_server_survives_many_browser_connections():
    """meshcat's own launcher hangs after ~500 connections (it logs each into an unread pipe)."""
    import asyncio

    from tornado.websocket import websocket_connect

    from tdefx_pin.viewer.server import MeshcatConnection

    server = MeshcatServer()
    ws_url = server.web_url.replace("http://", "ws://").removesuffix("static/")

    async def connect_many(n: int) -> None:
        for _ in range(n):
            ws = await asyncio.wait_for(websocket_connect(ws_url), timeout=5)
            ws.close()

    try:
        asyncio.run(connect_many(1500))
        connection = MeshcatConnection(server.zmq_url, timeout=5)
        assert connection.web_url() == server.web_url
        connection.close()
    finally:
        server.stop()
