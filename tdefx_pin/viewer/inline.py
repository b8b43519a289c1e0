"""A run's animation shown inline in a notebook: the static page in an iframe.

:meth:`tdefx_pin.SimulationResult.view` returns an :class:`InlineView`. Jupyter (and the
myst-nb docs build) shows it through ``_repr_html_``: an ``<iframe srcdoc=...>`` holding the
same self-contained page ``--html`` writes (meshcat's viewer and the run's commands, gzip-
compressed and inlined; no server, nothing fetched). In a script, ``save_html(path)`` writes
that page and ``serve()`` starts a loopback-only live Meshcat server.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError
from ..robot import Robot, load_robot
from .run_viewer import RunViewer
from .scene import SceneOptions
from .timeline import check_fps, check_speed

__all__ = ["HEIGHT_RANGE", "InlineView", "check_height", "view_result"]

#: Heights accepted for the inline frame [CSS pixels].
HEIGHT_RANGE = (100, 4000)


class InlineView:
    """The static Meshcat animation of one run, as a notebook shows it.

    Args:
        viewer (~tdefx_pin.viewer.run_viewer.RunViewer): The run's viewer (its scene is built
            on first use, once).
        height: Height of the inline frame [CSS pixels]; its width is the cell's.

    Raises:
        ConfigError: ``height`` is not a whole number in :data:`HEIGHT_RANGE`.
    """

    def __init__(self, viewer: RunViewer, height: int = 420) -> None:
        self.viewer = viewer
        self.height = check_height(height)
        self._page: str | None = None

    def html(self) -> str:
        """The self-contained page (the one ``tdefx-sim --html`` writes), built once."""
        if self._page is None:
            self._page = self.viewer.html()
        return self._page

    def save_html(self, path: str | Path) -> Path:
        """Write the page to ``path`` as a unit.

        See :meth:`~tdefx_pin.viewer.run_viewer.RunViewer.save_html` (a symbolic link is
        refused; a full disk leaves the previous file).
        """
        return self.viewer.save_html(path)

    def serve(self, zmq_url: str | None = None) -> str:
        """Start (or attach to) a live Meshcat server and return its URL (``close()`` ends it)."""
        return self.viewer.serve(zmq_url)

    def close(self) -> None:
        """Stop the live server this view started, if any."""
        self.viewer.close()

    def _repr_html_(self) -> str:
        return (
            f'<iframe srcdoc="{html.escape(self.html(), quote=True)}" width="100%" '
            f'height="{self.height}" style="border:0" title="{html.escape(self._title())}">'
            "</iframe>"
        )

    def _title(self) -> str:
        return f"tdefx-sim animation of {self.viewer.robot.name}"

    def __repr__(self) -> str:
        scene = self.viewer.scene
        timeline = scene.timeline
        return (
            f"<InlineView of {self.viewer.robot.name}: {len(timeline)} frames at "
            f"{timeline.fps:g} fps over {timeline.duration:.3g} s of playback, "
            f"{len(self.html()) / 1e6:.2f} MB page>"
        )


def check_height(height: Any) -> int:
    """``height`` if it is a whole number of CSS pixels in :data:`HEIGHT_RANGE`.

    Raises:
        ConfigError: It is not.
    """
    low, high = HEIGHT_RANGE
    if isinstance(height, bool) or not isinstance(height, int) or not low <= height <= high:
        raise ConfigError(
            f"height must be a whole number of pixels in {low}..{high}, got {height!r} "
            "(e.g. result.view(height=480))"
        )
    return height


def view_result(
    result: Any,
    robot: Any,
    *,
    speed: float,
    fps: float,
    ghost: bool,
    traces: bool,
    ee_frame: str | None,
    loop: bool,
    height: int,
) -> InlineView:
    """:meth:`tdefx_pin.SimulationResult.view` of ``result`` (arguments and defaults: there).

    Raises:
        ConfigError: A bad option (``ee_frame`` not a frame of the robot included), or the run
            names no robot and ``robot`` is not given.
        ViewerError: meshcat is not installed, or ``q`` does not fit the robot.
    """
    for name, flag in (("ghost", ghost), ("traces", traces), ("loop", loop)):
        if not isinstance(flag, bool):
            raise ConfigError(f"view() takes {name} as True or False, got {flag!r}")
    if ee_frame is not None and not isinstance(ee_frame, str):
        raise ConfigError(f"view() takes ee_frame as a frame name (text), got {ee_frame!r}")
    options = SceneOptions(speed=check_speed(speed), fps=check_fps(fps), ghost=ghost,
                           traces=traces, ee_frame=ee_frame, loop=loop)  # fmt: skip
    check_height(height)  # every option before the robot loads
    if robot is not None and not isinstance(robot, Robot):
        robot = load_robot(robot)
    return InlineView(RunViewer(result, robot, options), height=height)
