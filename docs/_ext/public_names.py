"""Register the package's public names (``tdefx_pin.simulate``) as aliases of their objects.

The API reference documents each object once, under the module that defines it
(``tdefx_pin.simulator.simulate``), while users write the names ``tdefx_pin`` and
``tdefx_pin.sweep`` re-export. So that a search of the site, a cross-reference
(``:func:`tdefx_pin.simulate```) or another project's intersphinx finds them, every such name
(and a class's members under it) is entered in the Python domain as an alias of the documented
object: the same page and anchor, marked ``aliased`` as Sphinx marks a ``:canonical:`` name,
so no object is described twice. Runs once all pages are read (``env-updated``).
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any

#: The packages whose ``__all__`` users import from.
PUBLIC = ("tdefx_pin", "tdefx_pin.sweep")


def _documented(objects: dict[str, Any], obj: object, name: str) -> str | None:
    """The documented name of ``obj`` (its defining module's, or another exporting module's)."""
    canonical = f"{getattr(obj, '__module__', '')}.{getattr(obj, '__qualname__', name)}"
    if canonical in objects:
        return canonical
    homes = sorted(n for n in objects if n.endswith(f".{name}") and n.count(".") >= 2)
    return next((h for h in homes if _resolves(h) is obj), None)


def _resolves(dotted: str) -> object:
    module, _, attr = dotted.rpartition(".")
    try:
        return getattr(importlib.import_module(module), attr, None)
    except ImportError:
        return None


def add_aliases(app: Any, env: Any) -> list[str]:
    """Enter ``package.name`` (and ``package.name.member``) for every public class/function."""
    from sphinx.domains.python import ObjectEntry

    objects = env.get_domain("py").objects
    for package in PUBLIC:
        module = importlib.import_module(package)
        for name in module.__all__:
            obj = getattr(module, name, None)
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue  # constants are data, not API objects
            alias, documented = f"{package}.{name}", _documented(objects, obj, name)
            if documented is None or documented == alias:
                continue
            for full, entry in list(objects.items()):
                if full == documented or full.startswith(f"{documented}."):
                    target = alias + full[len(documented) :]
                    if target not in objects:
                        objects[target] = ObjectEntry(
                            entry.docname, entry.node_id, entry.objtype, True
                        )
    return []


def setup(app: Any) -> dict[str, Any]:
    """The Sphinx extension."""
    app.connect("env-updated", add_aliases)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
