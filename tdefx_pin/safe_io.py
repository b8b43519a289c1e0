"""Reading and creating files that come from outside (or sit where others can plant links).

Two guards every reader and writer of a run's or a sweep's files uses:

* :func:`read_json_file` reads a JSON file from outside (a ``summary.json`` given to
  ``--rerun``, a result folder, a sweep folder): a regular file only (a FIFO would block,
  ``/dev/zero`` never ends), at most ``max_bytes`` read, and nesting at most ``max_depth``
  deep, checked *before* the parser runs (``"[" * 100000`` would otherwise end in a
  ``RecursionError``). Every failure is one :class:`~tdefx_pin.exceptions.ConfigError` line.
* :func:`open_no_follow` opens a file for writing without following a symbolic link in its
  last component (``O_NOFOLLOW``; with ``exclusive`` also ``O_EXCL``), optionally relative to
  a directory descriptor: a link planted at the name of a lock, scratch or result file is
  refused (:class:`SymlinkRefusedError`) and its target is never touched; a dangling link
  creates nothing.
"""

from __future__ import annotations

import errno
import json
import os
import re
import stat
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import ConfigError
from .wording import out_directory

__all__ = [
    "MAX_JSON_DEPTH",
    "SymlinkRefusedError",
    "check_not_symlink",
    "file_kind",
    "json_depth",
    "open_no_follow",
    "parse_json_bytes",
    "read_json_file",
    "read_regular_file",
    "size_words",
]

#: Deepest nesting of arrays/objects accepted in a JSON file from outside (a run's summary
#: nests 4 deep, a sweep row 5; Python's parser recurses once per level).
MAX_JSON_DEPTH = 64

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
#: A JSON string literal (escapes included); brackets inside one do not nest.
_JSON_STRING = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*"', re.DOTALL)
_BRACKETS = b"[]{}"
_NOT_BRACKETS = bytes(b for b in range(256) if b not in _BRACKETS)


class SymlinkRefusedError(ConfigError):
    """A file the tool would create or write is a symbolic link (someone else's): refused."""


def file_kind(mode: int) -> str:
    """What a non-regular file is, in words (``"a FIFO (named pipe)"``, ``"a directory"``)."""
    for test, kind in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISLNK, "a symbolic link")):  # fmt: skip
        if test(mode):
            return kind
    return "not a regular file"


def _symlink_error(path: str | Path, what: str) -> SymlinkRefusedError:
    return SymlinkRefusedError(
        f"{what} {str(path)!r} is a symbolic link, which this tool never creates and never "
        "writes through; remove the link (its target is left untouched) or choose another "
        f"{out_directory()}"
    )


def check_not_symlink(path: str | Path, what: str, *, dir_fd: int | None = None) -> None:
    """Raise :class:`SymlinkRefusedError` if ``path`` is a symbolic link (``lstat``)."""
    try:
        mode = os.lstat(path, dir_fd=dir_fd).st_mode
    except FileNotFoundError:
        return
    if stat.S_ISLNK(mode):
        raise _symlink_error(path, what)


def open_no_follow(
    path: str | Path,
    flags: int,
    mode: int = 0o666,
    *,
    what: str = "file",
    dir_fd: int | None = None,
    exclusive: bool = False,
) -> int:
    """``os.open`` that never follows a symbolic link in the last component of ``path``.

    Args:
        path: The file (relative to ``dir_fd`` when given).
        flags: ``os.O_*`` flags (``O_NOFOLLOW`` and ``O_CLOEXEC`` are added).
        mode: Permission bits of a created file (before the umask).
        what: Names the file in the error message (``"lock file"``).
        dir_fd: Open relative to this directory descriptor (``openat``).
        exclusive: Create the file; it must not exist (``O_CREAT | O_EXCL``).

    Returns:
        The descriptor.

    Raises:
        SymlinkRefusedError: ``path`` is a symbolic link (dangling or not): nothing is
            opened or created, the link's target is untouched.
        OSError: Any other failure of ``open``.
    """
    flags |= _NOFOLLOW | _CLOEXEC
    if exclusive:
        flags |= os.O_CREAT | os.O_EXCL
    try:
        return os.open(path, flags, mode, dir_fd=dir_fd)
    except OSError as exc:
        if exc.errno == errno.ELOOP or (exc.errno == errno.EEXIST and _is_link(path, dir_fd)):
            raise _symlink_error(path, what) from None
        raise


def _is_link(path: str | Path, dir_fd: int | None) -> bool:
    try:
        return stat.S_ISLNK(os.lstat(path, dir_fd=dir_fd).st_mode)
    except OSError:
        return False


def read_regular_file(
    path: str | Path,
    max_bytes: int,
    what: str,
    *,
    follow: bool = True,
    kind_hint: str = "",
    size_hint: str = "give the right file",
) -> bytes:
    """The bytes of ``path`` if it is a regular file of at most ``max_bytes`` bytes.

    A directory, FIFO, device or socket is refused before it is opened, and at most
    ``max_bytes + 1`` bytes are ever read. With ``follow=False`` a symbolic link is refused
    too (for files inside a folder from outside, which a link could point anywhere).
    ``kind_hint`` ends the not-a-regular-file message (e.g. ``"; give a TOML file"``);
    ``size_hint`` ends the too-large one (empty: the caller adds its own fix). The limit is
    said in the unit it was set in (:func:`size_words`).

    Raises:
        ConfigError: Missing, a link (``follow=False``), not a regular file, unreadable, or
            larger than ``max_bytes``.
    """
    name = str(path)
    try:
        mode = (os.stat if follow else os.lstat)(path).st_mode
    except FileNotFoundError:
        if _is_link(path, None):
            raise ConfigError(
                f"{what} {name!r} is a symbolic link to a file that does not exist, not a "
                f"regular file{kind_hint}"
            ) from None
        raise ConfigError(f"{what} {name!r} does not exist") from None
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {name!r}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        raise ConfigError(f"{what} {name!r} is {file_kind(mode)}, not a regular file{kind_hint}")
    try:
        flags = os.O_RDONLY | _NONBLOCK | _CLOEXEC | (0 if follow else _NOFOLLOW)
        with os.fdopen(os.open(path, flags), "rb") as f:
            opened = os.fstat(f.fileno())
            if not stat.S_ISREG(opened.st_mode):  # replaced since the stat
                raise ConfigError(f"{what} {name!r} is not a regular file{kind_hint}")
            # read(n) reserves n bytes up front: ask for the file's size, not the limit
            data = f.read(min(max_bytes, opened.st_size) + 1)
            if opened.st_size < len(data) <= max_bytes:  # it grew since: read on to the limit
                data += f.read(max_bytes + 1 - len(data))
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {name!r}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        hint = f"; {size_hint}" if size_hint else ""
        raise ConfigError(
            f"{what} {name!r} is larger than {size_words(max_bytes)}, the most read{hint}"
        )
    return data


def size_words(n: int) -> str:
    """A size limit [bytes] in the unit it was set in: ``20 MiB`` (2^20 bytes), ``1 MB``.

    A whole number of MiB (``20 * 2**20``) in MiB, a whole number of MB (10^6 bytes) in MB,
    else in bytes: never a rounded number that is not the limit (``20.9715 MB``).
    """
    if n > 0 and n % 2**20 == 0:
        return f"{n // 2**20} MiB"
    if n > 0 and n % 10**6 == 0:
        return f"{n // 10**6} MB"
    return f"{n} bytes"


def json_depth(raw: bytes) -> int:
    """The deepest nesting of ``[``/``{`` in JSON text ``raw`` (string contents ignored).

    Linear time, no recursion: string literals are removed with one regular expression, the
    brackets left are summed as +1/-1 steps. For invalid JSON the number is still a bound
    the parser would recurse to at most.
    """
    brackets = _JSON_STRING.sub(b"", raw).translate(None, _NOT_BRACKETS)
    if not brackets:
        return 0
    a = np.frombuffer(brackets, dtype=np.uint8)
    steps = np.where((a == ord("[")) | (a == ord("{")), 1, -1).astype(np.int64)
    return int(np.cumsum(steps).max(initial=0))


def read_json_file(
    path: str | Path,
    *,
    max_bytes: int,
    max_depth: int = MAX_JSON_DEPTH,
    what: str = "JSON file",
    follow: bool = True,
) -> Any:
    """Parse the JSON file ``path``: a regular file, at most ``max_bytes``, ``max_depth`` deep.

    Args:
        path: The file.
        max_bytes: Largest size read [bytes].
        max_depth: Deepest nesting of arrays/objects accepted.
        what: Names the file in error messages (``"--rerun file"``).
        follow: Whether a symbolic link at ``path`` is followed (a path the user named) or
            refused (a file inside a folder from outside).

    Returns:
        The parsed value (``NaN``/``Infinity`` are read as floats, as Python writes them).

    Raises:
        ConfigError: Not readable as above, not UTF-8, nested too deep, or not valid JSON.
    """
    raw = read_regular_file(path, max_bytes, what, follow=follow)
    return parse_json_bytes(raw, str(path), max_depth=max_depth, what=what)


def parse_json_bytes(
    raw: bytes, name: str, *, max_depth: int = MAX_JSON_DEPTH, what: str = "JSON file"
) -> Any:
    """Parse JSON text ``raw`` (read from ``name``) with the bounds of :func:`read_json_file`."""
    depth = json_depth(raw)
    if depth > max_depth:
        raise ConfigError(
            f"{what} {name!r} nests arrays/objects {depth} deep, more than the {max_depth} "
            "accepted; it was not written by this tool: give the right file"
        )
    try:
        return json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what} {name!r} is not UTF-8 text: {exc}") from None
    except (ValueError, RecursionError) as exc:  # JSONDecodeError, int digit limit
        raise ConfigError(f"{what} {name!r} is not valid JSON: {exc}") from None
