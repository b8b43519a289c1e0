"""The result of a run: logged arrays, metadata and metrics; saves and reloads itself.

On disk (theory §8, a contract other tools read): ``summary.json`` and ``timeseries.npz``.
The two are one unit (:mod:`tdefx_pin.run_dir`): written into a temporary sibling directory
and moved into place in one step, so a crash, a signal or a full disk never leaves a half file
or files of two runs. Both carry the run's ``run_digest`` (SHA-256 of the logged arrays, so
equal runs still give byte-identical files): ``summary.json`` as a key, ``timeseries.npz`` as
its zip comment, and :meth:`SimulationResult.load` refuses a pair whose digests differ.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import json
import logging
import os
import stat
import tempfile
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .exceptions import ConfigError, UnknownKeyError, unknown_choice
from .frames import to_dataframe, to_xarray
from .reprs import result_html, result_text
from .run_dir import pause_point, write_file, write_run_dir
from .safe_io import file_kind, open_no_follow, read_json_file
from .wording import command_line, label

__all__ = ["MAX_SUMMARY_BYTES", "SUMMARY_FILE", "TIMESERIES_FILE", "SimulationResult"]

SUMMARY_FILE = "summary.json"
TIMESERIES_FILE = "timeseries.npz"
#: Largest ``summary.json`` read (:meth:`SimulationResult.load`, ``--rerun``) [bytes].
MAX_SUMMARY_BYTES = 20_000_000

#: Arrays of timeseries.npz that the contract fixes (more may be present).
log = logging.getLogger(__name__)

#: Prefix of the zip comment of timeseries.npz that carries the run digest.
_DIGEST_COMMENT = b"tdefx-pin run_digest="

CONTRACT_ARRAYS = ("t", "q", "q_ref", "dq", "dq_ref", "ddq", "ddq_meas", "u", "psi", "psi_hat", "s")


class Metrics(dict[str, Any]):
    """A run's metrics by name: a plain dict whose unknown name says what the names are."""

    def __missing__(self, key: Any) -> Any:
        raise UnknownKeyError(unknown_choice("metric", str(key), [str(k) for k in self]))


@dataclass(eq=False, repr=False)
class SimulationResult:
    """A finished (or stopped) run.

    Attributes:
        arrays: Logged time series by name, first axis = logged row (see theory §8).
        summary: Everything of ``summary.json``: run description, parameters, versions,
            ``status`` (``"ok"``, ``"diverged"``, ``"interrupted"``, ``"failed"``, ``"untrusted"``:
            the plant's energy balance did not close) and ``metrics``.
    """

    arrays: dict[str, NDArray[np.float64]]
    summary: dict[str, Any] = field(default_factory=dict)

    @property
    def status(self) -> str:
        """``"ok"``, ``"diverged"``, ``"interrupted"``, ``"failed"`` or ``"untrusted"``."""
        return str(self.summary.get("status", "ok"))

    @property
    def metrics(self) -> dict[str, Any]:
        """The metrics dict (per-joint lists and scalars), ``summary["metrics"]`` itself.

        A name it does not hold raises :class:`~tdefx_pin.exceptions.UnknownKeyError` (a
        ``KeyError``) with the close matches: ``metrics["rms_eror"]`` suggests ``rms_error``.
        """
        metrics = self.summary.get("metrics")
        if not isinstance(metrics, dict):
            return Metrics()
        if not isinstance(metrics, Metrics):
            metrics = self.summary["metrics"] = Metrics(metrics)
        return metrics

    def __getattr__(self, name: str) -> NDArray[np.float64]:
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    def save(self, directory: str | Path) -> Path:
        """Write ``summary.json`` and ``timeseries.npz`` as one unit into ``directory``.

        The directory is created, or replaced as a whole if it holds an earlier result (it
        must hold nothing else); ``summary["run_digest"]`` is set to the id written into both.

        Raises:
            ConfigError: If the directory is locked by another run, holds other files, or
                cannot be written (``ResultWriteError``; the directory is then unchanged).
        """
        return write_run_dir(directory, self.write_files)

    def write_files(self, folder: Path) -> None:
        """Write the two files into the empty ``folder`` (no atomicity: see :meth:`save`)."""
        digest = run_digest_of(self.arrays)
        summary = {**self.summary, "run_digest": digest}
        text = json.dumps(summary, indent=2, allow_nan=False) + "\n"  # fails before writing
        comment = _DIGEST_COMMENT + digest.encode()
        write_file(folder / TIMESERIES_FILE, lambda f: _write_npz(f, self.arrays, comment))
        pause_point("between-files")
        write_file(folder / SUMMARY_FILE, lambda f: f.write(text.encode()))
        self.summary = summary

    @classmethod
    def load(cls, directory: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save`.

        The folder may come from elsewhere, so its files are read as untrusted:
        ``summary.json`` bounded (:func:`tdefx_pin.safe_io.read_json_file`: a regular file of
        at most :data:`MAX_SUMMARY_BYTES`, nested at most 64 deep), ``timeseries.npz`` as
        :func:`read_series` reads it, neither through a symbolic link (the folder itself may
        be one: the caller named it). The digest of the arrays read is computed again and
        compared with the recorded ``run_digest``.

        Raises:
            ConfigError: A file is missing, unreadable, a symbolic link, not a regular file,
                too large or too deeply nested; the two files carry different run digests
                (they do not come from one run); the arrays are not the ones the digest
                names (changed after the run); or a key of ``summary.json`` has the wrong
                type or does not fit the arrays (:func:`check_summary_fields`, the key
                named). Files of versions before run digests (neither carries one) are read
                as they are.
        """
        d = Path(directory)
        try:
            summary = read_json_file(d / SUMMARY_FILE, max_bytes=MAX_SUMMARY_BYTES,
                                     what="result file", follow=False)  # fmt: skip
        except ConfigError as exc:
            raise ConfigError(f"cannot read a result from {str(d)!r}: {exc}") from None
        try:
            if not isinstance(summary, dict):
                raise ValueError(f"{SUMMARY_FILE} holds no JSON object")
            npz_path = d / TIMESERIES_FILE
            _check_series_kept(d, summary, npz_path)
            arrays, _ = read_series(
                npz_path,
                max_array_bytes=max_array_bytes(summary),
                check_comment=lambda comment: _check_one_run(d, summary.get("run_digest"), comment),
            )
        except ConfigError:  # of two runs (the comment's digest): refused unread, as it is
            raise
        except (OSError, ValueError, zipfile.BadZipFile) as exc:
            raise ConfigError(f"cannot read a result from {str(d)!r}: {exc}") from None
        _check_arrays(d, summary.get("run_digest"), arrays)
        try:
            check_summary_fields(summary, arrays)
        except ValueError as exc:
            raise ConfigError(
                f"cannot read a result from {str(d)!r}: {SUMMARY_FILE} {exc}"
            ) from None
        return cls(arrays=arrays, summary=summary)

    def __repr__(self) -> str:
        return result_text(self.summary, len(self.arrays.get("t", ())))

    def _repr_html_(self) -> str:
        return result_html(self.summary, len(self.arrays.get("t", ())))

    def __eq__(self, other: object) -> bool:
        """Equal when the summaries are equal and every array is equal (NaN equals NaN)."""
        if not isinstance(other, SimulationResult):
            return NotImplemented
        return (
            self.summary == other.summary
            and self.arrays.keys() == other.arrays.keys()
            and all(
                np.array_equal(a, other.arrays[k], equal_nan=True) for k, a in self.arrays.items()
            )
        )

    __hash__ = None  # type: ignore[assignment]  # mutable, compared by value

    def to_dataframe(self) -> Any:
        """The logged arrays as a pandas DataFrame indexed by ``t`` [s].

        Columns ``<array>.<joint>`` (``q.joint1``, ``psi_hat.joint2``), scalar arrays by name;
        units in ``df.attrs["units"]``. Needs ``pip install 'tdefx-pin[data]'``.
        """
        return to_dataframe(self.arrays, self.summary)

    def to_xarray(self) -> Any:
        """The logged arrays as an xarray Dataset on dims ``t`` and ``joint``.

        Every per-joint variable, q included, is on ``joint`` (``ds.q.sel(joint="joint2")``);
        one ``units`` string per variable, per-joint units in the ``joint_units`` and
        ``effort_units`` coordinates; the run's description is in ``attrs`` (see
        :func:`tdefx_pin.frames.to_xarray`). Needs ``pip install 'tdefx-pin[data]'``.
        """
        return to_xarray(self.arrays, self.summary)

    def plot(
        self,
        joints: Any = None,
        panels: Sequence[str] | None = None,
        *,
        ax: Any = None,
        axes: Any = None,
        label: str | None = None,
        t_max: float | None = None,
    ) -> Any:
        """Plot the run, one column per joint; returns a :class:`~tdefx_pin.plotting.ResultPlot`.

        Rows: position vs reference, tracking error, torque, Ψ vs Ψ̂ by default; ``panels``
        picks any of :data:`tdefx_pin.plotting.PANELS` (``"s"`` adds the sliding variable).
        ``joints`` by name (``["joint2"]``) or index from 0. ``ax`` (or ``axes``) draws into
        your own Axes (one, or ``len(panels) x len(joints)``), e.g. ``ax=earlier.axes`` to
        overlay runs: one zoom inset per Axes, one legend entry per run (``label``, default
        the controller). The handle holds ``figure``, ``axes``, ``lines``, ``insets`` and
        ``legend``; a notebook shows it as the figure. Needs matplotlib
        (``pip install 'tdefx-pin[plot]'``); never calls ``show()``.
        """
        from .plotting import DEFAULT_PANELS, plot_result

        panels = DEFAULT_PANELS if panels is None else panels  # () is refused, not the default
        return plot_result(self, joints, panels, t_max, ax=ax, axes=axes,
                           label=label)  # fmt: skip

    def view(
        self,
        robot: Any = None,
        *,
        speed: float = 1.0,
        fps: float = 30.0,
        ghost: bool = True,
        traces: bool = True,
        ee_frame: str | None = None,
        loop: bool = True,
        height: int = 420,
    ) -> Any:
        """The run's 3-D animation in Meshcat; a notebook shows it inline.

        Returns an :class:`~tdefx_pin.viewer.inline.InlineView`: Jupyter draws it as an iframe
        holding the static page (the arm, a ghost arm on the reference, end-effector traces;
        play and scrub in the Animations controls); in a script ``.save_html(path)`` writes
        the same page (what ``tdefx-sim --html`` writes) and ``.serve()`` starts a live
        loopback Meshcat server. Frames are the logged rows nearest to ``fps`` frames per
        playback second, each mesh is sent once and animated by its transforms.

        Args:
            robot: A Robot, URDF path or example-robot-data name; default: the run's
                ``robot_source``.
            speed: Simulated seconds per playback second (1 = real time, 0.25 = 4x slower).
            fps: Animation frames per playback second.
            ghost: Draw the semi-transparent arm on the reference.
            traces: Draw the desired (green) and actual (magenta) end-effector paths.
            ee_frame: Frame whose path is traced (default: the model's last body frame).
            loop: Repeat the animation.
            height: Height of the inline frame [CSS pixels].

        Raises:
            ConfigError: A bad option, or the run names no robot (or its URDF file is gone)
                and ``robot`` is not given.
            ViewerError: meshcat is not installed, or ``robot``'s joints are not the ones the
                run records (by name), or ``q`` does not fit the robot.
        """
        # the viewer is one layer up (it reads results): looked up on use, never at import
        inline = importlib.import_module("tdefx_pin.viewer.inline")
        return inline.view_result(self, robot, speed=speed, fps=fps, ghost=ghost, traces=traces,
                                  ee_frame=ee_frame, loop=loop, height=height)  # fmt: skip


_TEXT_KEYS = ("status", "robot", "robot_source", "controller", "scenario", "engine")
_COUNT_KEYS = ("n_dof", "nq", "nv", "steps", "seed")
_DICT_KEYS = ("metrics", "parameters", "controller_provides", "locked_joints", "versions",
              "inputs", "spec")  # fmt: skip


def check_summary_fields(summary: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> None:
    """Check the keys of a read ``summary.json`` that the accessors use (each optional).

    Text, counts, finite times, dicts, metrics of numbers (or lists of them), and the per-joint
    lists: ``joint_names`` (distinct text, one per column of the per-joint arrays, ``n_dof``
    of them), ``q_coordinates`` (distinct text, one per column of ``q``, ``nq`` of them),
    ``joint_units``/``effort_units`` (text, one per joint).

    Raises:
        ValueError: The first key that is wrong, named, with what it holds.
    """

    def bad(key: str, want: str) -> ValueError:
        return ValueError(f"key {key!r} must be {want}, got {_shown(summary[key])}")

    for key in _TEXT_KEYS:
        if key in summary and not isinstance(summary[key], str):
            raise bad(key, "text")
    for key in _COUNT_KEYS:
        if key in summary and not _is_count(summary[key]):
            raise bad(key, "an integer >= 0")
    for key in ("dt", "duration", "simulated_time"):
        if key in summary and summary[key] is not None and not _is_time(summary[key]):
            raise bad(key, "a finite number >= 0 [s]")
    for key in _DICT_KEYS:
        if key in summary and not isinstance(summary[key], dict):
            raise bad(key, "an object")
    for name, value in (summary.get("metrics") or {}).items():
        if not _is_metric(value):
            raise ValueError(f"metric {name!r} must be a number or a list of numbers, got "
                             f"{_shown(value)}")  # fmt: skip
    _check_joint_lists(summary, arrays, bad)


def _check_joint_lists(summary: dict[str, Any], arrays: dict[str, NDArray[Any]], bad: Any) -> None:
    per_joint = next((arrays[k] for k in ("u", "q_ref", "error") if k in arrays), None)
    n = per_joint.shape[1] if per_joint is not None and per_joint.ndim == 2 else None
    q = arrays.get("q")
    nq = q.shape[1] if q is not None and q.ndim == 2 else None
    expected = {"joint_names": n, "q_coordinates": nq, "joint_units": n, "effort_units": n}
    for key, count in expected.items():
        if key not in summary:
            continue
        value = summary[key]
        distinct = key in ("joint_names", "q_coordinates")
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise bad(key, "a list of text")
        if distinct and len(set(value)) != len(value):
            raise bad(key, "a list of distinct names")
        if count is not None and len(value) != count:
            raise bad(key, f"a list of {count} (the arrays' columns)")
    names = summary.get("joint_names")
    for key, count in (("n_dof", len(names) if isinstance(names, list) else n), ("nq", nq)):
        if key in summary and count is not None and summary[key] != count:
            raise bad(key, f"{count} (the arrays' columns)")


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_count(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _is_time(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and 0 <= v < float("inf")


def _is_number(v: Any) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def _is_metric(v: Any) -> bool:
    return _is_number(v) or (isinstance(v, list) and all(_is_number(x) for x in v))


def run_digest_of(arrays: dict[str, NDArray[np.float64]]) -> str:
    """The id of a run: SHA-256 (32 hex digits) of its arrays' names, dtypes, shapes, bytes."""
    digest = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        digest.update(a.data)  # C-contiguous: the bytes, without a copy
    return digest.hexdigest()[:32]


def memory_bytes() -> int | None:
    """This machine's physical memory [bytes], or None where the OS does not say."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def read_series(
    npz_path: Path,
    *,
    max_array_bytes: int | None = None,
    check_comment: Callable[[bytes], None] | None = None,
) -> tuple[dict[str, NDArray[Any]], bytes]:
    """The arrays of a result's ``timeseries.npz`` and its zip comment, read as untrusted.

    Only a regular file, never through a symbolic link, opened without blocking, with no
    pickled objects (``allow_pickle=False``). Before any array is unpacked:
    ``check_comment`` sees the zip comment (the run digest, so that a file of another run is
    refused unread), and each member's ``.npy`` header is read: the array it declares may
    not exceed ``max_array_bytes`` (what the run's summary allows), this machine's physical
    memory, or the bytes the member holds (the zip reader stops at each member's declared
    size, so a small file cannot unpack to more than it declares); all of them together at
    most physical memory, and at most :data:`MAX_SERIES_ARRAYS` of them.

    Raises:
        ValueError: A link, not a regular file, a refused comment, or an array too large.
        OSError, zipfile.BadZipFile: Missing, unreadable, or not a zip file.
    """
    mode = os.lstat(npz_path).st_mode
    if not stat.S_ISREG(mode):  # a link could point anywhere, a FIFO block, a device never end
        raise ValueError(f"{TIMESERIES_FILE} is {file_kind(mode)}, not a regular file")
    nonblocking = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0)  # a FIFO would hang the reader
    with os.fdopen(open_no_follow(npz_path, nonblocking, what=TIMESERIES_FILE), "rb") as f:
        if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):  # replaced since the lstat
            raise ValueError(f"{TIMESERIES_FILE} is not a regular file")
        with zipfile.ZipFile(f) as zf:
            comment = zf.comment
            if check_comment is not None:
                check_comment(comment)
            members, memory = zf.infolist(), memory_bytes()
            if len(members) > MAX_SERIES_ARRAYS:
                raise ValueError(
                    f"{TIMESERIES_FILE} holds {len(members)} arrays, more than the "
                    f"{MAX_SERIES_ARRAYS} a run logs; it is not a file this tool wrote"
                )
            limits = [b for b in (max_array_bytes, memory) if b is not None]
            total = sum(_check_member(zf, i, min(limits) if limits else None) for i in members)
            if memory is not None and total > memory:
                raise ValueError(
                    f"{TIMESERIES_FILE} holds {total / 1e9:.3g} GB of arrays, more than this "
                    f"machine's {memory / 1e9:.3g} GB of memory; it is not a file of this run"
                )
        f.seek(0)
        with np.load(f, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    return arrays, comment


#: The most arrays a ``timeseries.npz`` may hold (a run logs about 25).
MAX_SERIES_ARRAYS = 64


def _check_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, limit: int | None) -> int:
    """The bytes a member's ``.npy`` header declares; refused above what it holds or ``limit``."""
    with zf.open(info) as member:
        version = np.lib.format.read_magic(member)
        read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                       else np.lib.format.read_array_header_2_0)  # fmt: skip
        shape, _, dtype = read_header(member)
    declared = int(np.prod(shape, dtype=np.float64)) * dtype.itemsize
    if declared > info.file_size:
        raise ValueError(
            f"{TIMESERIES_FILE}: {info.filename} declares {declared:.3g} bytes but holds "
            f"{info.file_size}; it is not a file this tool wrote"
        )
    if limit is not None and declared > limit:
        raise ValueError(
            f"{TIMESERIES_FILE}: {info.filename} holds {declared / 1e9:.3g} GB, more than "
            f"the {limit / 1e9:.3g} GB its run can have logged or this machine's memory "
            "holds; it is not a file of this run"
        )
    return declared


def max_array_bytes(summary: dict[str, Any]) -> int | None:
    """The most bytes one logged array of the run ``summary`` describes can hold, if it says.

    A run logs at most one row per control step plus the initial one (``steps`` + 1 rows)
    of at most max(``nq``, ``nv``) float64 columns; None when the summary lacks these.
    """
    counts = [summary.get(k) for k in ("steps", "nq", "nv")]
    ints = [c for c in counts if isinstance(c, int) and not isinstance(c, bool) and c >= 0]
    if len(ints) != len(counts):
        return None
    steps, nq, nv = ints
    return (steps + 1) * max(nq, nv, 1) * 8


def _check_series_kept(d: Path, summary: dict[str, Any], npz_path: Path) -> None:
    """Refuse, with the option to ask for, a sweep run's folder that holds no series."""
    sweep = summary.get("sweep")
    if not isinstance(sweep, dict) or os.path.lexists(npz_path):
        return
    run_id = sweep.get("run_id", d.name)
    raise ConfigError(
        f"cannot read a result from {str(d)!r}: sweep run {run_id} kept no time series "
        f"(no {TIMESERIES_FILE}; a sweep keeps them only when asked): run the sweep again "
        "with SweepSpec(..., keep_series=True) (tdefx-sweep --keep-series); its metrics are "
        "the run's row of load_sweep(<sweep folder>)"
    )


def _check_one_run(d: Path, summary_id: Any, comment: bytes) -> None:
    npz_id = (
        comment[len(_DIGEST_COMMENT) :].decode(errors="replace")
        if comment.startswith(_DIGEST_COMMENT)
        else None
    )
    if summary_id is None and npz_id is None:
        log.debug("%s: files without run digests (written before they existed)", d)
        return
    if summary_id != npz_id:
        fix = "re-run into this directory with --force" if command_line() else "save a run into it"
        raise ConfigError(
            f"{str(d)!r} holds files of two runs: {SUMMARY_FILE} is of run "
            f"{summary_id or '(none)'} and {TIMESERIES_FILE} of run {npz_id or '(none)'}; "
            f"{fix}, or load another one"
        )


def _check_arrays(d: Path, recorded: Any, arrays: dict[str, NDArray[np.float64]]) -> None:
    """Refuse arrays whose digest is not the ``run_digest`` recorded with them."""
    if recorded is None:  # files of versions before run digests
        return
    actual = run_digest_of(arrays)
    if actual != recorded:
        raise ConfigError(
            f"{str(d)!r}: the arrays of {TIMESERIES_FILE} have digest {actual}, not the "
            f"run_digest {recorded} both files record: they were changed after the run; "
            + label("re-run it (--rerun DIR/summary.json)",
                    "run it again (tp.run_spec(tp.RunSpec.from_dict(summary['spec'])))")
            + " or load another result"
        )  # fmt: skip


def _write_npz(f: Any, arrays: dict[str, NDArray[np.float64]], comment: bytes = b"") -> None:
    """``np.savez_compressed`` with fixed zip timestamps: same arrays, same bytes."""
    with zipfile.ZipFile(f, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.comment = comment
        for name in sorted(arrays):
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            with zf.open(info, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asarray(arrays[name]), allow_pickle=False)


def atomic_write(path: Path, write: Any) -> None:
    """Write one file ``path`` through ``write(f)`` on a temporary file, then rename it in.

    For single files (the sweep's tables); a run's files go through
    :func:`tdefx_pin.run_dir.write_run_dir`, which makes them one unit. The temporary is
    ``.NAME.tdefx-PID-XXXX``; one whose process no longer exists (a SIGKILLed writer on this
    machine) is removed by the next write of ``NAME``.
    """
    _remove_dead_temporaries(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tdefx-{os.getpid()}-", dir=path.parent)
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)  # mkstemp makes 0600; results are ordinary files
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        dir_fd = os.open(path.parent, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(dir_fd)  # the rename itself survives a power cut
        finally:
            os.close(dir_fd)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _remove_dead_temporaries(path: Path) -> None:
    """Remove ``.NAME.tdefx-PID-*`` beside ``path`` whose writer process has ended."""
    prefix = f".{path.name}.tdefx-"
    try:
        names = [n for n in os.listdir(path.parent) if n.startswith(prefix)]
    except OSError:
        return
    for name in names:
        pid_text = name[len(prefix) :].split("-", 1)[0]
        if not pid_text.isdigit() or _alive(int(pid_text)):
            continue
        with contextlib.suppress(OSError):
            (path.parent / name).unlink()
            log.warning("removed %s, left by a writer that was killed", path.parent / name)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. another user's process
        return True
    return True
