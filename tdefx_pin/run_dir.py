"""A run's directory written as one unit, and the lock that keeps a second run out of it.

Guarantee (POSIX, the directory and its parent on one filesystem):

* The files of a run are written into a temporary sibling ``.NAME.tdefx-tmp/new``, flushed to
  disk (files and directories ``fsync``-ed), and only then moved into place. On Linux one
  ``renameat2(RENAME_EXCHANGE)`` swaps the new directory with the old one: at every instant
  ``NAME`` is the whole previous result or the whole new one. Where the exchange is not
  available (another OS, some network filesystems) the old directory is renamed aside, the new
  one renamed in and the old one removed: ``NAME`` is then absent for the moment between the two
  renames, but never holds files of two runs; the next writer restores the old directory if a
  kill landed in that moment.
* SIGINT and SIGTERM that arrive while the files are written are held until they are complete,
  then delivered (a second Ctrl-C cannot cost the rows of an interrupted run).
* SIGKILL, a power cut or a full disk leave at most the siblings ``.NAME.tdefx-tmp`` and
  ``.NAME.tdefx-lock``; they are recognised and removed by the next writer of ``NAME`` (which
  holds the lock, so they belong to no live run; a fixed name, so the check costs one ``stat``).
  The scratch folder carries an owner mark (``.tdefx-owner``); only a real directory of this
  user (``lstat``: never a link) holding nothing but ``new``/``old`` is removed, and ``old`` is
  moved back only from a marked folder (:func:`recover`).
* No file is opened through a symbolic link: the lock file with ``O_NOFOLLOW`` (and refused if
  it is not a plain file of its own: a FIFO, a hard link), the result files with
  ``O_CREAT | O_EXCL | O_NOFOLLOW``; a planted link is one error line, its target untouched
  (a dangling one creates nothing).
* ``.NAME.tdefx-lock`` beside the directory is ``flock``-ed by the writer from the check before
  the run until the files are in place: a second run on the same directory is refused at once.
* The whole directory is replaced, so stale files of an earlier run (a comparison's
  per-controller folders) cannot survive ``--force``. A directory that holds anything other
  than a run's files is refused rather than deleted.

Test hook: with ``TDEFX_PIN_PAUSE=POINT:FILE`` in the environment the writer creates ``FILE``
when it reaches the named point and waits until ``FILE`` is removed, so tests can deliver a
signal at a known point instead of after a sleep. Points: ``between-files`` (the first file is
written in the temporary directory), ``before-commit``, ``after-aside`` (fallback only),
``after-swap`` (the new result is in place, the old one not yet removed).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import logging
import os
import re
import shutil
import signal
import stat
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from .exceptions import ConfigError
from .safe_io import SymlinkRefusedError, file_kind, open_no_follow
from .wording import out_directory

__all__ = [
    "OutLock",
    "OutLockedError",
    "OutputWriteError",
    "ResultWriteError",
    "deferred_signals",
    "is_write_fault",
    "output_write_error",
    "pause_point",
    "prepare_out",
    "refuse_dangling_link",
    "space_remedy",
    "write_file",
    "write_run_dir",
]

log = logging.getLogger(__name__)

#: The files a run (or a comparison) writes into its directory.
RUN_FILES = ("summary.json", "timeseries.npz", "compare.csv")
#: Temporaries of the per-file writer of earlier versions (``mkstemp`` names) and its probe.
_LEGACY_TMP = re.compile(r"^\.(summary\.json|timeseries\.npz|compare\.csv)\.[A-Za-z0-9_]{8}$")
_LEGACY_PROBE = ".tdefx-write-test"
PAUSE_ENV = "TDEFX_PIN_PAUSE"
_PAUSE_LIMIT_S = 600.0
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)
#: The file by which the writer marks its scratch folder as its own (see :func:`recover`).
OWNER_MARK = ".tdefx-owner"


class OutLockedError(ConfigError):
    """Another run holds the lock of the output directory."""


class ResultWriteError(ConfigError):
    """A computed result could not be written into its directory (which is left unchanged)."""


class OutputWriteError(ConfigError):
    """An output file (``--html``, ``--plot``) failed to write for a fault, not for its path.

    A full disk or quota, a file-size limit or an I/O error (:func:`is_write_fault`):
    ``tdefx-sim`` exits 3, not 2 (bad input), and keeps the results it saved before.
    """


def _lock_path(target: Path) -> Path:
    return target.parent / f".{target.name}.tdefx-lock"


def _resolve(directory: str | Path) -> Path:
    """The real path of ``directory`` (symlinks followed; it need not exist)."""
    return Path(os.path.realpath(Path(directory).expanduser()))


_HELD: dict[str, tuple[int, int]] = {}  # lock path -> (thread id, depth), this process
_HELD_GUARD = threading.Lock()


class OutLock:
    """An exclusive, non-blocking ``flock`` on ``.NAME.tdefx-lock`` beside a run directory.

    Re-entrant in the thread that holds it (the CLI locks ``--out`` before the run and the
    save inside it locks again). Released when the process dies, whatever the signal.
    """

    def __init__(self, directory: str | Path) -> None:
        self.target = _resolve(directory)
        self.path = _lock_path(self.target)
        self._fd: int | None = None

    def acquire(self) -> OutLock:
        """Take the lock and remove temporaries that killed runs left beside the directory.

        Raises:
            OutLockedError: Another run (process or thread) is writing there.
            OSError: The parent directory cannot be created or written.
        """
        key, me = str(self.path), threading.get_ident()
        with _HELD_GUARD:
            owner = _HELD.get(key)
            if owner is not None and owner[0] == me:
                _HELD[key] = (me, owner[1] + 1)
                return self
            if owner is not None:
                raise self._locked("another thread of this process")
        self.target.parent.mkdir(parents=True, exist_ok=True)
        while True:
            fd = open_no_follow(self.path, os.O_RDWR | os.O_CREAT | _NONBLOCK, what="lock file")
            try:
                _check_lock_file(self.path, os.fstat(fd))
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 64, 0).decode(errors="replace").strip()
                os.close(fd)
                raise self._locked(f"process {holder}" if holder else "another process") from None
            except BaseException:
                os.close(fd)
                raise
            try:  # the holder before us may have unlinked the file after we opened it
                now = os.lstat(self.path)
                same = now.st_ino == os.fstat(fd).st_ino and now.st_dev == os.fstat(fd).st_dev
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        with _HELD_GUARD:
            _HELD[key] = (me, 1)
        try:
            recover(self.target)
        except BaseException:
            self.release()
            raise
        return self

    def _locked(self, who: str) -> OutLockedError:
        return OutLockedError(
            f"another run is writing to {str(self.target)!r} ({who} holds "
            f"{self.path.name}); wait for it to finish or choose another {out_directory()}"
        )

    def release(self) -> None:
        """Drop the lock (and its file, unless an outer holder in this thread keeps it)."""
        key = str(self.path)
        with _HELD_GUARD:
            owner = _HELD.get(key)
            if owner is None:
                return
            if owner[1] > 1:
                _HELD[key] = (owner[0], owner[1] - 1)
                return
            del _HELD[key]
        if self._fd is not None:
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()  # while still locked: a waiting opener re-checks the inode
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> OutLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def _check_lock_file(path: Path, st: os.stat_result) -> None:
    """Refuse a lock file that is not a plain file of its own (a FIFO, a hard link elsewhere).

    A hard link to another file would have that file truncated and overwritten with a PID.
    """
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(
            f"lock file {str(path)!r} is {file_kind(st.st_mode)}, not a file this tool made; "
            f"remove it or choose another {out_directory()}"
        )
    if st.st_nlink > 1:
        raise ConfigError(
            f"lock file {str(path)!r} is a hard link to another file ({st.st_nlink} names), "
            "which this tool never makes and never writes through; remove it or choose "
            f"another {out_directory()}"
        )


def _work_dir(target: Path) -> Path:
    """The writer's scratch folder beside ``target`` (``new`` and ``old`` go in it)."""
    return target.parent / f".{target.name}.tdefx-tmp"


def recover(target: Path) -> bool:
    """Remove what a killed writer of ``target`` left beside it (call with the lock held).

    ``old`` in the scratch folder while ``target`` is missing is a kill between the two renames
    of the fallback commit: it is renamed back, so the previous result comes back whole. Only
    what this tool made is moved or removed: the scratch folder must be a real directory (not
    a link, checked with ``lstat``) of this user holding only ``new``, ``old`` and the owner
    mark; ``old`` is restored only from a folder with the mark, and only if it is a real
    directory of a run's files. Anything else is refused and left as it is.

    Returns:
        Whether there was anything to remove.

    Raises:
        ConfigError: The scratch folder (or what it holds) was not made by this tool.
        OSError: It cannot be removed.
    """
    work = _work_dir(target)
    try:
        st = os.lstat(work)
    except FileNotFoundError:
        return False
    marked = _check_scratch(work, st)
    old = work / "old"
    if os.path.lexists(old) and not os.path.lexists(target):
        if not marked:
            raise ConfigError(
                f"{str(work)!r} holds 'old', a previous result, but not the mark of this "
                f"tool's scratch folders ({OWNER_MARK}): if it is yours, move it back yourself "
                f"(mv {str(old)!r} {str(target)!r}), else remove the folder"
            )
        os.rename(old, target)
        log.warning("restored the previous result in %s (an earlier save was killed)", target)
    else:
        log.warning("removed the temporary folder %s that a killed earlier run left", work)
    shutil.rmtree(work, ignore_errors=True)
    if os.path.lexists(work):
        raise OSError(errno.EEXIST, "cannot remove a killed run's temporary folder", str(work))
    return True


def _check_scratch(work: Path, st: os.stat_result) -> bool:
    """Refuse a scratch folder this tool did not make; whether it carries the owner mark."""

    def refuse(why: str) -> ConfigError:
        return ConfigError(
            f"{str(work)!r} {why}, so it is not a scratch folder this tool made; it is left as "
            f"it is: remove it after a look, or choose another {out_directory()}"
        )

    if stat.S_ISLNK(st.st_mode):
        raise SymlinkRefusedError(
            f"scratch folder {str(work)!r} is a symbolic link, which this tool never creates; "
            "it is left as it is (and its target untouched): remove the link, or choose "
            f"another {out_directory()}"
        )
    if not stat.S_ISDIR(st.st_mode):
        raise refuse(f"is {file_kind(st.st_mode)}")
    if st.st_uid != os.geteuid():
        raise refuse(f"belongs to another user (uid {st.st_uid})")
    entries = sorted(os.listdir(work))
    for name in entries:
        mode = os.lstat(work / name).st_mode
        if name == OWNER_MARK and stat.S_ISREG(mode):
            continue
        if name not in ("new", "old"):
            raise refuse(f"holds {name!r}")
        if not stat.S_ISDIR(mode):
            raise refuse(f"holds {name!r}, which is {file_kind(mode)}")
        if name == "old":
            _, foreign = survey(work / name)
            if foreign:
                raise refuse(f"holds 'old' with files that are not a run's ({foreign[0]})")
    return OWNER_MARK in entries


def _make_scratch(target: Path) -> Path:
    """Create the scratch folder beside ``target`` with the owner mark and an empty ``new``.

    ``mkdir`` fails on anything already at the name, a link too; the mark is created with
    ``O_EXCL | O_NOFOLLOW`` relative to the folder just made.
    """
    work = _work_dir(target)
    work.mkdir()  # from here on the folder is ours: removed again if the rest fails
    try:
        fd = os.open(work, os.O_RDONLY | os.O_DIRECTORY | getattr(os, "O_NOFOLLOW", 0))
        try:
            mark = open_no_follow(OWNER_MARK, os.O_WRONLY, 0o644, what="scratch mark",
                                  dir_fd=fd, exclusive=True)  # fmt: skip
            with os.fdopen(mark, "wb") as f:
                f.write(f"tdefx-pin scratch folder of {target.name} ({os.getpid()})\n".encode())
            os.mkdir("new", dir_fd=fd)
        finally:
            os.close(fd)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    return work / "new"


def survey(target: Path) -> tuple[list[str], list[str]]:
    """What ``target`` holds: (a run's result files, entries that are not a run's).

    A run's entries are ``summary.json``, ``timeseries.npz``, ``compare.csv``, per-controller
    folders holding only the first two, and temporaries of earlier versions of the writer.
    """
    results: list[str] = []
    foreign: list[str] = []
    if not target.is_dir():
        return results, foreign
    for entry in sorted(target.iterdir()):
        name = entry.name
        if _LEGACY_TMP.match(name) or name == _LEGACY_PROBE:
            continue
        if name in RUN_FILES and entry.is_file() and not entry.is_symlink():
            results.append(name)
        elif entry.is_dir() and not entry.is_symlink() and _is_run_folder(entry):
            first = RUN_FILES[0] if (entry / RUN_FILES[0]).exists() else RUN_FILES[1]
            results.append(f"{name}/{first}")
        else:
            foreign.append(name)
    return results, foreign


def _is_run_folder(folder: Path) -> bool:
    names = [p.name for p in folder.iterdir()]
    kept = [n for n in names if not _LEGACY_TMP.match(n)]
    return bool(kept) and all(n in RUN_FILES[:2] for n in kept)


def _check_target(target: Path, label: str, error: type[ConfigError], given: str) -> None:
    """Refuse a directory that the run cannot replace as a whole (``given``: as named)."""
    if os.path.lexists(target) and not target.is_dir():
        raise error(f"{label} {given!r} exists and is not a directory")
    try:
        cwd: Path | None = Path.cwd().resolve()
    except OSError:  # the current directory was removed: it cannot be the target
        cwd = None
    if cwd is not None and (target == cwd or target in cwd.parents):
        raise error(
            f"{label} {given!r} is (or contains) the current directory; a run's results "
            "replace their directory as a whole: give a directory of their own, e.g. run1"
        )
    try:
        _, foreign = survey(target)
    except OSError as exc:
        raise error(f"{label} {given!r} cannot be read ({exc.strerror or exc})") from None
    if foreign:
        shown = ", ".join(foreign[:5]) + (", ..." if len(foreign) > 5 else "")
        raise error(
            f"{label} {given!r} holds files that are not a run's results ({shown}); a "
            "run's directory is replaced as a whole: choose a new or empty directory"
        )


def prepare_out(directory: str | Path, force: bool, label: str = "--out") -> OutLock:
    """Lock ``directory`` before a run and check that the run's results can replace it.

    Nothing is created but the parent folders and the lock file: the directory itself appears
    only when the results are complete.

    Raises:
        OutLockedError: Another run is writing there.
        ConfigError: Not a directory, holds a result and ``force`` is false, holds other files,
            is the current directory, or cannot be written.
    """
    refuse_dangling_link(directory, label)
    lock = OutLock(directory)
    try:
        lock.acquire()
    except OutLockedError:
        raise
    except OSError as exc:
        raise ConfigError(
            f"{label} {str(directory)!r} is not writable ({exc.strerror or exc}); "
            "choose another directory"
        ) from None
    try:
        _check_target(lock.target, label, ConfigError, str(directory))
        old, _ = survey(lock.target)
        if old and not force:
            raise ConfigError(
                f"{label} {str(directory)!r} already holds the results of a run "
                f"({', '.join(old)}); choose another directory or add --force to replace them"
            )
    except BaseException:
        lock.release()
        raise
    return lock


def refuse_dangling_link(directory: str | Path, label: str = "--out") -> None:
    """Refuse ``directory`` if it or a folder above it is a link to nothing.

    Following it would create the directory the link names, a place the user did not give;
    a link made to an existing directory is fine (its directory is replaced as a whole).

    Raises:
        ConfigError: A dangling link on the path (named, with its target).
    """
    path = Path(directory).expanduser()
    for part in (path, *path.parents):
        if part.is_symlink() and not part.exists():
            where = "" if part == path else f": {str(part)!r}"
            raise ConfigError(
                f"{label} {str(directory)!r} is a link to nothing{where} (it names "
                f"{os.readlink(part)!r}, which does not exist) and this tool creates no link's "
                "target; create the directory it names first, or give a real path"
            )


def pause_point(point: str) -> None:
    """Test hook: wait at ``point`` while the file named by ``TDEFX_PIN_PAUSE`` exists."""
    spec = os.environ.get(PAUSE_ENV, "")
    name, _, flag = spec.partition(":")
    if name != point or not flag:
        return
    Path(flag).write_text(f"{os.getpid()}\n")
    deadline = time.monotonic() + _PAUSE_LIMIT_S
    while os.path.exists(flag) and time.monotonic() < deadline:
        time.sleep(0.005)


_DEFER_DEPTH = [0]


@contextlib.contextmanager
def deferred_signals(doing: str = "the results are written") -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP for the duration of the block, then deliver them.

    Python-level handlers are swapped (so it works whichever thread the kernel picks); only
    in the main thread, the only one that runs signal handlers. Nested uses are one block.
    A signal the program ignores (``SIG_IGN``) is left as it is.
    ``doing``: what the block does, in the warning a held signal logs.
    """
    if threading.current_thread() is not threading.main_thread() or _DEFER_DEPTH[0]:
        yield
        return
    held: list[int] = []

    def hold(signum: int, frame: Any) -> None:
        held.append(signum)
        log.warning(
            "%s received while %s: stopping once they are complete",
            signal.Signals(signum).name, doing,
        )  # fmt: skip

    stops = [getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n)]
    # an ignored signal stays ignored (nohup, a supervisor): nothing to hold or deliver
    stops = [s for s in stops if signal.getsignal(s) is not signal.SIG_IGN]
    previous = {s: signal.signal(s, hold) for s in stops}
    _DEFER_DEPTH[0] += 1
    try:
        yield
    finally:
        _DEFER_DEPTH[0] -= 1
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        for number in dict.fromkeys(held):
            signal.raise_signal(number)  # now with the program's own handler (KeyboardInterrupt)


def write_file(path: Path, write: Callable[[Any], Any]) -> None:
    """Create ``path`` (it must not exist), fill it through ``write(f)`` and flush it to disk."""

    def opener(name: str, flags: int) -> int:
        return open_no_follow(name, flags, what="result file", exclusive=True)

    with open(path, "xb", opener=opener) as f:  # O_CREAT | O_EXCL | O_NOFOLLOW
        write(f)
        f.flush()
        os.fsync(f.fileno())


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step (Linux ``renameat2``); False where that is not available."""
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _commit(new: Path, target: Path) -> None:
    """Move the complete ``new`` directory to ``target``; the old one ends in ``new``'s folder."""
    pause_point("before-commit")
    if not os.path.lexists(target):
        os.rename(new, target)
    elif not _exchange(new, target):  # (after an exchange ``new`` holds the old result)
        old = new.parent / "old"
        os.rename(target, old)
        pause_point("after-aside")
        try:
            os.rename(new, target)
        except BaseException:
            os.rename(old, target)
            raise


def write_run_dir(directory: str | Path, fill: Callable[[Path], None]) -> Path:
    """Write a run's directory as one unit: ``fill(tmp)`` writes the files, then one commit.

    Args:
        directory: The run's directory; replaced as a whole if it holds an earlier result.
        fill: Writes every file of the run into the (empty) folder it is given.

    Returns:
        The directory (as given).

    Raises:
        ResultWriteError: The directory (or a folder above it) is a link to nothing, is locked
            by another run, holds other files, or the files cannot be written (full disk,
            permissions); the directory is left unchanged and nothing is created.
    """
    out = Path(directory)
    try:  # every writer, not only the CLI's --out: following it would create the link's target
        refuse_dangling_link(out, "result directory")
    except ConfigError as exc:
        raise ResultWriteError(str(exc)) from None
    with deferred_signals():
        try:
            lock = OutLock(out).acquire()
        except ConfigError as exc:
            raise ResultWriteError(str(exc)) from None
        except OSError as exc:
            raise _write_error(out, exc, existed=os.path.lexists(out)) from None
        try:
            target = lock.target
            _check_target(target, "result directory", ResultWriteError, str(out))
            existed = target.is_dir()
            try:
                new = _make_scratch(target)  # (what is at its name and not ours stays)
            except OSError as exc:
                raise _write_error(out, exc, existed) from None
            except SymlinkRefusedError as exc:  # a link planted since the checks
                raise ResultWriteError(str(exc)) from None
            try:
                os.chmod(new, target.stat().st_mode & 0o7777 if existed else 0o777 & ~_umask())
                fill(new)
                for sub in [p for p in new.iterdir() if p.is_dir()] + [new]:
                    _fsync_dir(sub)
                _commit(new, target)
                _fsync_dir(target.parent)
                pause_point("after-swap")
            except OSError as exc:
                raise _write_error(out, exc, existed) from None
            except SymlinkRefusedError as exc:
                raise ResultWriteError(str(exc)) from None
            finally:
                shutil.rmtree(_work_dir(target), ignore_errors=True)  # old, or an unfinished new
        finally:
            lock.release()
    return out


def space_remedy(exc: BaseException | None) -> str | None:
    """What frees room for a write that failed with ``exc``, or ``None`` if room is not why.

    Only a full disk or quota (``ENOSPC``, ``EDQUOT``) asks to free some space, and a
    file-size limit (``EFBIG``) to raise it; any other error (a permission, a read-only
    file system) is not about space.
    """
    code = exc.errno if isinstance(exc, OSError) else None
    if code in (errno.ENOSPC, errno.EDQUOT):
        return "free some space"
    if code == errno.EFBIG:
        return "raise the file-size limit (ulimit -f)"
    return None


def is_write_fault(exc: BaseException | None) -> bool:
    """Whether a write that failed with ``exc`` failed for the machine, not for its path.

    The errors :func:`space_remedy` answers (a full disk or quota, a file-size limit) and an
    I/O error (``EIO``) are faults (exit 3); any other (a missing folder, a permission, a
    read-only file system) is about the path the user gave (exit 2).
    """
    return space_remedy(exc) is not None or (isinstance(exc, OSError) and exc.errno == errno.EIO)


def output_write_error(path: Path, exc: OSError, what: str) -> ConfigError:
    """The one line for an output file ``path`` that could not be written (nothing was).

    Args:
        path: The file.
        exc: Why.
        what: How the remedy names the file (``"--html file"``, ``"--plot file"``).

    Returns:
        An :class:`OutputWriteError` for a fault (:func:`is_write_fault`), else a
        :class:`~tdefx_pin.exceptions.ConfigError`.
    """
    remedy = space_remedy(exc)
    why = exc.strerror or str(exc) if remedy else os_error_text(exc)
    kind = OutputWriteError if is_write_fault(exc) else ConfigError
    return kind(
        f"cannot write {str(path)!r}: {why}; {remedy + ' or ' if remedy else ''}choose a "
        f"writable {what} (nothing was written)"
    )


def os_error_text(exc: OSError) -> str:
    """``exc`` in words with its code, e.g. ``Permission denied (EACCES)``."""
    name = errno.errorcode.get(exc.errno) if exc.errno is not None else None
    text = exc.strerror or str(exc)
    return f"{text} ({name})" if name else text


def _write_error(out: Path, exc: OSError, existed: bool) -> ResultWriteError:
    kept = "the previous result there is unchanged" if existed else "nothing was written there"
    remedy = space_remedy(exc)
    if remedy is not None:
        return ResultWriteError(
            f"cannot write results to {str(out)!r}: {exc.strerror or exc}; {kept}; "
            f"{remedy} or choose another {out_directory()}"
        )
    return ResultWriteError(
        f"cannot write results to {str(out)!r}: {os_error_text(exc)}; {kept}; "
        f"choose a writable {out_directory()}"
    )


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
