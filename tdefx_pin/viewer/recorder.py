"""Recording Meshcat commands instead of sending them, so one scene feeds a server and a file.

A :class:`CommandRecorder` stands in for meshcat's ``ViewerWindow``: a ``meshcat.Visualizer``
built on it (and Pinocchio's ``MeshcatVisualizer`` on top) packs each command exactly as the
real window would and keeps it. The recorded list is then sent to a live server
(:class:`~tdefx_pin.viewer.server.MeshcatConnection`) or written into a static HTML page
(:func:`~tdefx_pin.viewer.static_html.render_html`), in the same order.

Scene ids: meshcat gives every geometry, material, texture and object a ``uuid.uuid1()`` when
it is created, which carries the writing host's MAC address and the time, so two pages of the
same run differed and each named the machine that wrote it. The recorder replaces every such
id in a command, as the command is packed, by a version-5 UUID of the scene path it is sent to
and the order in which the recorder first met the id (the same meshcat id, e.g. meshcat's one
shared default material, keeps one new id across commands). The installed meshcat is left as
it is; only the recorded bytes change, so a page, and the scene a live server gets, is the same
on every machine and every run of the same result.
"""

from __future__ import annotations

import re
import uuid
from dataclasses import dataclass, field
from typing import Any

__all__ = ["SCENE_ID_NAMESPACE", "Command", "CommandRecorder"]

#: The namespace of the recorder's scene ids (``uuid5(SCENE_ID_NAMESPACE, "<path>#<n>")``).
SCENE_ID_NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "https://tdefx-pin/viewer/scene-ids")

#: A canonical UUID string, as ``str(uuid.uuid1())`` writes one (the form meshcat's ids take).
_UUID_TEXT = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")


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
    _ids: dict[str, str] = field(default_factory=dict, repr=False)

    def send(self, command: Any) -> None:
        """Pack ``command`` like ``meshcat.visualizer.ViewerWindow.send`` and keep it.

        meshcat's time-and-MAC ids in the command are replaced by reproducible ones first (see
        the module's docstring).
        """
        import umsgpack

        lowered = command.lower()
        path = str(lowered["path"])
        lowered = self._reproducible_ids(lowered, path)
        self.commands.append(Command(str(lowered["type"]), path, umsgpack.packb(lowered)))

    def _reproducible_ids(self, value: Any, path: str) -> Any:
        """``value`` (a lowered command or a part of one) with every UUID string replaced.

        A string that is a whole canonical UUID becomes ``uuid5(SCENE_ID_NAMESPACE,
        "<path>#<n>")``, ``n`` counting the distinct ids this recorder has replaced; a UUID met
        again gets the id it got the first time. Anything else is returned as it is.
        """
        if isinstance(value, dict):
            return {k: self._reproducible_ids(v, path) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return type(value)(self._reproducible_ids(v, path) for v in value)
        if isinstance(value, str) and _UUID_TEXT.fullmatch(value):
            if value not in self._ids:
                name = f"{path}#{len(self._ids)}"
                self._ids[value] = str(uuid.uuid5(SCENE_ID_NAMESPACE, name))
            return self._ids[value]
        return value

    def visualizer(self) -> Any:
        """A ``meshcat.Visualizer`` (root path ``/meshcat``) that records into this object."""
        import meshcat

        return meshcat.Visualizer(window=self)

    @property
    def size(self) -> int:
        """Total packed size in bytes."""
        return sum(len(c.data) for c in self.commands)
