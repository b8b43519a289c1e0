"""Recording Meshcat commands instead of sending them, so one scene feeds a server and a file.

A :class:`CommandRecorder` stands in for meshcat's ``ViewerWindow``: a ``meshcat.Visualizer``
built on it (and Pinocchio's ``MeshcatVisualizer`` on top) packs each command exactly as the
real window would and keeps it. The recorded list is then sent to a live server
(:class:`~tdefx_pin.viewer.server.MeshcatConnection`) or written into a static HTML page
(:func:`~tdefx_pin.viewer.static_html.render_html`), in the same order.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["Command", "CommandRecorder"]


@dataclass(frozen=True)
class Command:
    """One packed Meshcat command.

    Attributes:
        kind: ``set_object``, ``set_transform``, ``set_property``, ``set_animation``, ...
        path: The scene path it applies to (``/meshcat/...``; empty for animations).
        data: The msgpack bytes the viewer's JavaScript decodes.
    """

    kind: str
    path: str
    data: bytes


@dataclass
class CommandRecorder:
    """A window-like sink for ``meshcat.Visualizer`` that records instead of sending."""

    commands: list[Command] = field(default_factory=list)

    def send(self, command: Any) -> None:
        """Pack ``command`` like ``meshcat.visualizer.ViewerWindow.send`` and keep it."""
        import umsgpack

        lowered = command.lower()
        self.commands.append(
            Command(str(lowered["type"]), str(lowered["path"]), umsgpack.packb(lowered))
        )

    def visualizer(self) -> Any:
        """A ``meshcat.Visualizer`` (root path ``/meshcat``) that records into this object."""
        import meshcat

        return meshcat.Visualizer(window=self)

    @property
    def size(self) -> int:
        """Total packed size in bytes."""
        return sum(len(c.data) for c in self.commands)
