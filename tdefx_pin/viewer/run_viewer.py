"""RunViewer: watch a run (or a saved result directory) in Meshcat, live or as static HTML."""

from __future__ import annotations

import logging
import signal
import threading
import time
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any

from ..exceptions import ConfigError, ViewerError
from ..packaged import packaged_robot
from ..result import SimulationResult, atomic_write
from ..robot import Robot, is_urdf_path, load_robot
from ..run_dir import output_write_error
from ..spec import RunSpec, load_spec_robot
from ..spec.data import TRUSTED_DATA
from ..stop import clear_stop
from ..wording import label
from .scene import Scene, SceneOptions, build_scene
from .server import MeshcatConnection, MeshcatServer
from .static_html import render_html
from .visuals import end_effector_frame

__all__ = ["RunViewer", "check_html_path"]

log = logging.getLogger(__name__)


class RunViewer:
    """Show a run in Meshcat: the arm, a ghost arm on the reference, end-effector traces.

    Typical use (a notebook or a script)::

        from tdefx_pin.viewer import RunViewer

        viewer = RunViewer.from_directory("out")   # summary.json + timeseries.npz
        viewer.save_html("run.html")               # one self-contained file, no server
        url = viewer.serve()                       # a loopback-only Meshcat server
        print(url)                                 # open it in a browser
        viewer.close()                             # stops the server

    The scene is built once, on first use, and the same commands feed the server and the file.

    Args:
        result: The run (``q``, ``q_ref`` and ``t`` are used).
        robot: The robot of the run; default: loaded from the result's ``robot_source``.
        options: Display options (speed, frame rate, ghost, traces, traced frame, loop).
    """

    def __init__(
        self,
        result: SimulationResult,
        robot: Robot | None = None,
        options: SceneOptions | None = None,
    ) -> None:
        self.result = result
        self.robot = robot if robot is not None else _robot_of(result)
        _check_same_arm(result, self.robot)
        self.options = options or SceneOptions()
        if self.options.ee_frame is not None:  # at once, not when the page is first drawn
            end_effector_frame(self.robot.model, self.options.ee_frame)
        self._scene: Scene | None = None
        self._server: MeshcatServer | None = None
        self._connection: MeshcatConnection | None = None
        self.url: str | None = None

    @classmethod
    def from_directory(
        cls,
        directory: str | Path,
        robot: Robot | str | Path | None = None,
        options: SceneOptions | None = None,
    ) -> RunViewer:
        """A viewer of a result saved with ``--out DIR`` / ``SimulationResult.save``.

        Args:
            directory: The folder holding ``summary.json`` and ``timeseries.npz``.
            robot: A Robot, URDF path or example-robot-data name; default: the summary's
                ``robot_source`` (a relative URDF path is tried from the current folder).
            options: Display options.
        """
        result = SimulationResult.load(directory)
        if robot is not None and not isinstance(robot, Robot):
            robot = load_robot(robot)
        return cls(result, robot, options)

    @property
    def scene(self) -> Scene:
        """The recorded scene (built on first access)."""
        if self._scene is None:
            a = self.result.arrays
            self._scene = build_scene(self.robot, a["t"], a["q"], a.get("q_ref"), self.options)
        return self._scene

    def html(self) -> str:
        """The static page: self-contained, opens from file:// with no server and offline."""
        scene = self.scene
        return render_html(scene.commands, f"tdefx-sim: {self.robot.name}", scene.shared)

    def save_html(self, path: str | Path) -> Path:
        """Write :meth:`html` to ``path`` as a unit.

        The page goes to a temporary sibling that is renamed over ``path`` once complete: a
        full disk or an interrupt leaves the previous file (if any) as it was, and no
        temporary file.

        Raises:
            ConfigError: The file cannot be written (the message is one line); an
                :class:`~tdefx_pin.run_dir.OutputWriteError` for a full disk, a file-size
                limit or an I/O error (a fault, not the path).
        """
        out = check_html_path(path)
        data = self.html().encode("utf-8")
        try:
            atomic_write(out, lambda f: f.write(data))  # replaces the name, never a link's target
        except OSError as exc:
            raise output_write_error(out, exc, f"{label('--html ', '')}file") from None
        log.info("wrote %s (%.1f MB)", out, len(data) / 1e6)
        return out

    def serve(self, zmq_url: str | None = None, timeout: float = 10.0) -> str:
        """Send the scene to a Meshcat server and return the URL of its page.

        Args:
            zmq_url: A running ``meshcat-server`` to use (e.g. ``tcp://127.0.0.1:6000``);
                default: start one bound to 127.0.0.1, owned by this viewer.
            timeout: Seconds to wait for each answer of the server.

        Raises:
            ViewerError: The server cannot be started or does not answer.
        """
        scene = self.scene
        self.close()
        try:
            if zmq_url is None:
                self._server = MeshcatServer()
                zmq_url = self._server.zmq_url
            self._connection = MeshcatConnection(zmq_url, timeout)
            url = self._connection.web_url() if self._server is None else self._server.web_url
            delete = _delete_root()
            self._connection.send([delete, *scene.commands])
        except BaseException:
            self.close()
            raise
        self.url = url
        return url

    @property
    def server_pid(self) -> int | None:
        """Process id of the server this viewer started, None if none is running."""
        return None if self._server is None else self._server.pid

    def hold(self) -> None:
        """Block until Ctrl-C (or SIGTERM, or the server exits), then :meth:`close`.

        For a server started by :meth:`serve`; returns at once when attached to an external
        server or when nothing is served.
        """
        if self._server is None:
            return
        restore = _terminate_as_interrupt()
        try:
            while self._server is not None and self._server.alive():
                time.sleep(0.2)
            if self._server is not None:
                log.warning("the meshcat server exited by itself")
        except KeyboardInterrupt:  # the way a held viewer ends: answered, not a stop to report
            clear_stop()
        finally:
            restore()
            self.close()

    def close(self) -> None:
        """Close the connection and stop the server this viewer started (if any)."""
        if self._connection is not None:
            self._connection.close()
            self._connection = None
        if self._server is not None:
            self._server.stop()
            self._server = None
        self.url = None

    def __enter__(self) -> RunViewer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def check_html_path(path: str | Path) -> Path:
    """``path`` as a Path if its folder exists and it is a regular file or does not exist.

    Raises:
        ConfigError: It is a symbolic link, a directory or another non-regular file (a
            device, a FIFO), or its parent folder does not exist.
    """
    out = Path(path)
    what = label("--html", "save_html() path")
    if out.is_symlink():
        raise ConfigError(
            f"{what} {str(out)!r} is a symbolic link; the page is never written through a link "
            "(its target is left untouched): give the real file name, or a new one"
        )
    if out.is_dir():
        raise ConfigError(f"{what} {str(out)!r} is a directory; give a file name such as run.html")
    if not out.parent.is_dir():
        raise ConfigError(f"{what} {str(out)!r}: folder {str(out.parent)!r} does not exist")
    if out.exists() and not out.is_file():  # /dev/null, a FIFO: never renamed over
        raise ConfigError(
            f"{what} {str(out)!r} exists and is not a regular file; give a file name such as "
            "run.html"
        )
    return out


def _robot_of(result: SimulationResult) -> Robot:
    """The run's arm as it ran: its spec's (locks, gravity, armature), else ``robot_source``.

    Raises:
        ConfigError: The result names no robot, or its URDF file is gone (the message names
            ``view(robot=...)``, where the arm can be given).
    """
    spec = result.summary.get("spec")
    if isinstance(spec, dict) and spec.get("robot"):
        # read for its robot only: the controller is never built here
        run_spec = RunSpec.from_dict(spec, allow_plugin=TRUSTED_DATA)
        _refuse_gone_urdf(run_spec.robot.source)
        return load_spec_robot(run_spec)
    source = result.summary.get("robot_source")
    if not source:
        raise ConfigError(
            "the result does not name its robot (no robot_source in summary.json); "
            "pass robot= (a Robot, URDF path or example-robot-data name)"
        )
    _refuse_gone_urdf(source)
    return load_robot(source)


def _refuse_gone_urdf(source: str) -> None:
    """Refuse a recorded URDF path that no longer exists, saying where to give the arm.

    A shipped robot's name (``two_link``) is a URDF path to :func:`is_urdf_path` but no file
    of the working folder: it is loaded by name, never refused here.
    """
    if packaged_robot(source) is not None:
        return
    if is_urdf_path(source) and not Path(source).expanduser().exists():
        raise ConfigError(
            f"the run's URDF file {source!r} no longer exists; give the arm it ran on as "
            "result.view(robot=...) (a Robot, URDF path or example-robot-data name)"
        )


def _check_same_arm(result: SimulationResult, robot: Robot) -> None:
    """Refuse to animate ``result`` on an arm whose joints are not the run's (by name).

    Raises:
        ViewerError: The result records other joint names than ``robot`` has.
    """
    names = result.summary.get("joint_names")
    if not isinstance(names, list) or list(names) == list(robot.joint_names):
        return
    ran = result.summary.get("robot", "its arm")
    raise ViewerError(
        f"the result is a run of {ran} (joints {_names(names)}), not of {robot.name} (joints "
        f"{_names(robot.joint_names)}): give the arm it ran on as view(robot=...)"
    )


def _names(names: Any) -> str:
    """A list of joint names for a message, at most about 120 characters."""
    text = ", ".join(str(n) for n in names)
    return text if len(text) <= 120 else text[:117] + "..."


def _delete_root() -> Any:
    """A command that clears this package's part of a (possibly reused) server's scene."""
    from .recorder import CommandRecorder
    from .scene import ROOT_NODE

    recorder = CommandRecorder()
    recorder.visualizer()[ROOT_NODE].delete()
    return recorder.commands[0]


def _terminate_as_interrupt() -> Any:
    """Make SIGTERM raise KeyboardInterrupt (main thread only); returns the undo function."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def handler(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    return lambda: signal.signal(signal.SIGTERM, previous)
