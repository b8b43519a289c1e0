"""Reading TOML files (robot sidecars and ``--config`` files) with clear errors."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .exceptions import ConfigError, unknown_choice

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["SECTIONS", "check_keys", "read_toml"]

#: Sections a sidecar or ``--config`` file may hold.
SECTIONS: tuple[str, ...] = (
    "robot",
    "initial",
    "reference",
    "simulation",
    "controller",
    "scenario",
)


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file whose top level may only hold :data:`SECTIONS` tables."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            data = tomllib.load(f)
    except FileNotFoundError:
        raise ConfigError(f"config file {str(path)!r} does not exist") from None
    except OSError as exc:
        raise ConfigError(f"cannot read config file {str(path)!r}: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config file {str(path)!r} is not valid TOML: {exc}") from None
    check_keys(data, SECTIONS, f"section in {path.name}")
    for name, section in data.items():
        if not isinstance(section, dict):
            raise ConfigError(f"{path.name}: [{name}] must be a table, got {section!r}")
    return data


def check_keys(table: Mapping[str, Any], valid: Iterable[str], what: str) -> None:
    """Raise :class:`ConfigError` naming the first key of ``table`` not in ``valid``."""
    valid = tuple(valid)
    for key in table:
        if key not in valid:
            raise ConfigError(unknown_choice(what, key, valid))


def merge(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    """Merge two two-level config dicts; ``top`` wins key by key inside each section."""
    out = {k: dict(v) for k, v in base.items()}
    for k, v in top.items():
        out.setdefault(k, {}).update(v)
    return out
