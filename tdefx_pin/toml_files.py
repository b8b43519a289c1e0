"""Reading TOML files (robot sidecars and ``--config`` files) with clear errors."""

from __future__ import annotations

import os
import stat
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .exceptions import ConfigError, unknown_choice

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["MAX_TOML_BYTES", "SECTIONS", "check_keys", "read_bounded", "read_toml"]

#: Largest TOML file read (sidecar or ``--config``) [bytes]; real ones are a few kB.
MAX_TOML_BYTES = 1_000_000

#: Sections a sidecar or ``--config`` file may hold.
SECTIONS: tuple[str, ...] = (
    "robot",
    "initial",
    "reference",
    "simulation",
    "controller",
    "scenario",
)


def read_toml(path: str | Path, what: str = "config file") -> dict[str, Any]:
    """Read a TOML file whose top level may only hold :data:`SECTIONS` tables.

    ``what`` names the file in error messages (``"config file"``, ``"robot sidecar"``).
    """
    path = Path(path)
    raw = read_bounded(path, MAX_TOML_BYTES, what)
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{what} {str(path)!r} is not valid TOML: {exc}") from None
    check_keys(data, SECTIONS, f"section in {path.name}")
    for name, section in data.items():
        if not isinstance(section, dict):
            raise ConfigError(f"{path.name}: [{name}] must be a table, got {section!r}")
    return data


def read_bounded(path: Path, limit: int, what: str) -> bytes:
    """The bytes of ``path`` if it is a regular file of at most ``limit`` bytes.

    A directory, FIFO, device or socket is refused before it is opened (a FIFO would block,
    ``/dev/zero`` never ends), and at most ``limit + 1`` bytes are ever read.

    Raises:
        ConfigError: Missing, not a regular file, unreadable, or larger than ``limit``.
    """
    name = str(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise ConfigError(f"{what} {name!r} does not exist") from None
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {name!r}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        kind = _kind(mode)
        raise ConfigError(f"{what} {name!r} is {kind}, not a regular file; give a TOML file")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):  # replaced since the stat
                raise ConfigError(f"{what} {name!r} is not a regular file; give a TOML file")
            data = f.read(limit + 1)
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {name!r}: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise ConfigError(
            f"{what} {name!r} is larger than {limit / 1e6:g} MB, the most read; "
            "a settings file is a few kB: give the right file"
        )
    return data


def _kind(mode: int) -> str:
    for test, kind in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):  # fmt: skip
        if test(mode):
            return kind
    return "not a regular file"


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
