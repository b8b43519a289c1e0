"""Reading a sweep folder's own files as untrusted input, and the folders a sweep writes into.

A sweep folder may come from elsewhere (copied, unpacked, shared), so its files are read as a
``--config`` file is: only a regular file, never through a symbolic link (``O_NOFOLLOW``), opened
without blocking (a FIFO would hang the reader), at most a bounded number of bytes (a link to
``/dev/zero`` never ends), and JSON nested at most :data:`~tdefx_pin.safe_io.MAX_JSON_DEPTH` deep
(checked before parsing). The folders a sweep writes into (``runs/``, ``runs/<id>/``) must be real
directories inside ``--out``: a planted link there would send a run's files elsewhere. The
guards are those of :mod:`tdefx_pin.safe_io`; this module words them for a sweep folder.
"""

from __future__ import annotations

import json
import os
import stat
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError
from ..safe_io import MAX_JSON_DEPTH, file_kind, json_depth, read_regular_file
from ..wording import another_out
from .spec import MAX_RUNS

__all__ = [
    "MAX_SUMMARY_CSV_BYTES",
    "MAX_SUMMARY_CSV_LINES",
    "MAX_SUMMARY_CSV_LINE_CHARS",
    "MAX_SWEEP_JSON_BYTES",
    "check_own_dirs",
    "own_dir",
    "read_json",
    "read_own",
]

#: The largest ``summary.csv`` read [bytes] (100000 runs of a 7-joint arm write about 300 MB).
MAX_SUMMARY_CSV_BYTES = 1_000_000_000
#: The most lines of a ``summary.csv`` read: its header and two rows of each of the most runs
#: (two sweeps that wrote into one folder at once); counted before the text is split.
MAX_SUMMARY_CSV_LINES = 2 * MAX_RUNS + 1
#: The longest line of ``summary.csv`` parsed [characters]; a longer one is dropped unparsed
#: (a row of a 7-joint arm is about 3 kB).
MAX_SUMMARY_CSV_LINE_CHARS = 1_000_000
#: The largest ``sweep.json`` read [bytes] (it holds the sweep's arguments: a few kB).
MAX_SWEEP_JSON_BYTES = 20_000_000


def _fix() -> str:
    """What to do about a file that is not the sweep's: ``move it away or choose another ...``."""
    return f"move it away or choose {another_out()}"


def read_own(path: Path, limit: int) -> bytes:
    """The bytes of the sweep file ``path``: a regular file (not a link) of at most ``limit``.

    Raises:
        FileNotFoundError: ``path`` does not exist (the caller decides what that means).
        ConfigError: A link, a FIFO, a device, a directory, unreadable, or over ``limit``.
    """
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise ConfigError(f"cannot read {path}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        raise ConfigError(
            f"cannot read {path}: it is {file_kind(mode)}, not a file written by "
            f"tdefx-sweep; {_fix()}"
        )
    return read_regular_file(path, limit, path.name, follow=False)


def read_json(path: Path, limit: int) -> Any:
    """The JSON value in the sweep file ``path`` (see :func:`read_own`).

    Raises:
        FileNotFoundError: ``path`` does not exist.
        ConfigError: As :func:`read_own`, or not UTF-8 JSON, or nested deeper than
            :data:`~tdefx_pin.safe_io.MAX_JSON_DEPTH`.
    """
    data = read_own(path, limit)
    depth = json_depth(data)
    if depth > MAX_JSON_DEPTH:
        raise ConfigError(
            f"{path} is not a {path.name} written by tdefx-sweep (nested {depth} deep, more "
            f"than the {MAX_JSON_DEPTH} read); {_fix()}"
        )
    try:
        return json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise ConfigError(
            f"{path} is not a {path.name} written by tdefx-sweep (not JSON); {_fix()}"
        ) from None


def own_dir(path: Path) -> Path:
    """Create the folder ``path`` of the sweep (its parent must be one); refuse a planted link.

    Raises:
        ConfigError: ``path`` exists and is a symbolic link or not a directory.
        OSError: It cannot be created (full disk, permissions).
    """
    try:
        os.mkdir(path)
        return path
    except FileExistsError:
        pass
    _refuse_planted(path, os.lstat(path).st_mode)
    return path


def check_own_dirs(runs: Path, run_ids: Iterable[str]) -> None:
    """Refuse, without creating anything, what :func:`own_dir` would refuse in a sweep.

    ``runs`` (a sweep's ``runs/``) and each ``runs/<id>/`` of ``run_ids`` that exists must be
    a real directory (not a symbolic link, whatever it points to): a ``--resume`` checks them
    before it runs anything, and ``--resume --dry-run`` makes the same check (the same line).

    Raises:
        ConfigError: The first such path that is a link or not a directory.
    """
    for path in (runs, *(runs / run_id for run_id in run_ids)):
        try:
            mode = os.lstat(path).st_mode
        except FileNotFoundError:
            if path == runs:
                return  # no runs/ yet: no run folder either
            continue
        except OSError:  # runs/ cannot be searched: nothing can be written through it either
            return  # (writing there fails with its own line)
        _refuse_planted(path, mode)


def _refuse_planted(path: Path, mode: int) -> None:
    if not stat.S_ISDIR(mode):
        raise ConfigError(
            f"{path} is {file_kind(mode)}, not a folder written by tdefx-sweep (a run's files "
            f"would go there); {_fix()}"
        )
