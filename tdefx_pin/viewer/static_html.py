"""A self-contained static HTML page of recorded Meshcat commands (opens from file://, offline).

The page inlines meshcat's viewer script (``main.min.js`` from the meshcat wheel) and the
commands as base64 strings, decoded and applied synchronously in recording order. (meshcat's
own ``static_html()`` needs a running server and applies commands through asynchronous
``fetch()`` calls; this page needs neither.)
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

from ..exceptions import ViewerError
from .recorder import Command

__all__ = ["render_html", "viewer_script"]

_TEMPLATE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{script}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = [
{commands}
  ];
  function bytes(b64) {{
    var s = atob(b64), a = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
    return a;
  }}
  for (var i = 0; i < commands.length; i++) viewer.handle_command_bytearray(bytes(commands[i]));
}})();
</script>
</body>
</html>
"""


def viewer_script() -> str:
    """The text of meshcat's bundled viewer script (``viewer/dist/main.min.js``).

    Raises:
        ViewerError: The meshcat package or its viewer script is missing.
    """
    from ._meshcat import import_meshcat

    meshcat = import_meshcat()
    path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ViewerError(
            f"meshcat's viewer script {path} is unreadable ({exc.strerror or exc}); "
            "reinstall it with `pip install --force-reinstall meshcat`"
        ) from None


def render_html(commands: list[Command], title: str = "tdefx-sim") -> str:
    """The full page for ``commands``.

    Args:
        commands: Recorded commands, applied in this order when the page loads.
        title: The page title.
    """
    script = viewer_script()
    if "</script" in script.lower():  # pragma: no cover - would break the inline script
        raise ViewerError("meshcat's viewer script cannot be inlined (it contains </script>)")
    lines = ",\n".join(f'    "{base64.b64encode(c.data).decode("ascii")}"' for c in commands)
    return _TEMPLATE.format(title=html.escape(title), script=script, commands=lines)
