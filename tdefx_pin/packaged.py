"""Robots that ship with the package: the paper's 2-DOF arm and the generated planar arms.

They live in ``tdefx_pin/robots/`` (package data, so an installed wheel has them; a checkout's
``robots/`` points there) as a URDF and its TOML sidecar each. ``load_robot("two_link")`` and
``tdefx-sim two_link`` find them by name from any folder.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = ["packaged_robot", "packaged_robots"]


def _folder() -> Path:
    return Path(str(files("tdefx_pin") / "robots"))


def packaged_robots() -> list[str]:
    """Names of the robots shipped with the package (``two_link``, ``planar_3link``, ...)."""
    folder = _folder()
    return sorted(p.stem for p in folder.glob("*.urdf")) if folder.is_dir() else []


def packaged_robot(name: str) -> Path | None:
    """The URDF path of the shipped robot ``name``, or None if no shipped robot has that name."""
    if name not in packaged_robots():
        return None
    return _folder() / f"{name}.urdf"
