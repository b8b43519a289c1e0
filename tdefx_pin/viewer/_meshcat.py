"""Lazy imports of meshcat and Pinocchio's Meshcat visualizer, with one clear failure message."""

from __future__ import annotations

import warnings
from typing import Any

from ..exceptions import ViewerError

__all__ = ["import_meshcat", "pinocchio_meshcat"]

_INSTALL = "pip install meshcat"


def import_meshcat() -> Any:
    """``import meshcat`` (and its geometry and animation modules) or raise ViewerError.

    meshcat 0.3.2 imports ``zmq.eventloop.ioloop``, which warns DeprecationWarning; the warning
    is silenced here so that ``-W error`` runs do not fail on a harmless import.
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.animation
            import meshcat.geometry
    except ImportError as exc:
        raise ViewerError(f"the Meshcat viewer needs meshcat ({_INSTALL}): {exc}") from None
    return meshcat


def pinocchio_meshcat() -> Any:
    """Pinocchio's ``pinocchio.visualize.meshcat_visualizer`` module."""
    import_meshcat()
    try:
        from pinocchio.visualize import meshcat_visualizer
    except ImportError as exc:  # pragma: no cover - pin ships it
        raise ViewerError(f"Pinocchio's Meshcat visualizer cannot be imported: {exc}") from None
    return meshcat_visualizer
