"""``tdefx-sim --rerun``: read a recorded run safely; say whether running it again reproduced it.

A ``summary.json`` is data from outside. Reading it (:func:`read_recorded_run`) is bounded
(:func:`tdefx_pin.safe_io.read_json_file`), and a run whose controller is a plugin
(``path/file.py:Class`` or ``module:Class``: code) is refused unless the user names that plugin
on the command line (``--allow-plugin``): the file alone never makes the tool import code.

Every run records what it read (:func:`input_files`: the URDF, its sidecar, a plugin's file,
by SHA-256) and the package versions; before a rerun, :func:`changed_inputs` names the files
and versions that differ now. After it, :func:`reproduction` compares the new ``run_digest``
(the SHA-256 of the logged arrays) with the recorded one and, if they differ, names what in
the run's description differs (an edited spec value, an empty parameter table, a renamed
scenario, another engine mode or version).
"""

from __future__ import annotations

import hashlib
import inspect
import json
import logging
import math
import os
import stat
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .controllers import CONTROLLERS
from .exceptions import ConfigError
from .metric_table import round_off_metrics, timing_metrics
from .packaged import packaged_robot
from .result import MAX_SUMMARY_BYTES, run_digest_of
from .safe_io import parse_json_bytes, read_regular_file
from .sidecar import kept_contents
from .toml_files import MAX_TOML_BYTES
from .urdf_check import MAX_URDF_BYTES

if TYPE_CHECKING:
    from .controllers import Controller
    from .result import SimulationResult
    from .robot import Robot
    from .spec import RunSpec

__all__ = [
    "Reproduction",
    "RerunUrdf",
    "changed_inputs",
    "check_plugin_allowed",
    "find_recorded_urdf",
    "input_files",
    "interrupted_at",
    "load_rerun_robot",
    "read_recorded_run",
    "recorded_number_differences",
    "reproduction",
    "spec_differences",
]

log = logging.getLogger(__name__)

#: Top-level keys of ``summary.json`` that describe the run (what it ran with), compared key by
#: key when a rerun gives another ``run_digest``; the others are what it measured.
DESCRIPTION_KEYS = (
    "robot", "nq", "nv", "joint_names", "controller", "scenario", "dt",
    "duration", "seed", "parameters", "locked_joints", "effort_limit", "engine", "versions",
    "inputs", "model_edited_after_load",
)  # fmt: skip
#: Top-level keys of ``summary.json`` that are not numbers a rerun measures again: the
#: description (above), the spec it ran from, the digest itself, the path as the user typed it,
#: a sweep row's place in its sweep (id, values, worker) and a batch row's share of its batch's
#: time. Every other recorded key (status, metrics, TDE
#: stability, energy and RNEA residuals, ...) must be the rerun's, exactly (the timing metrics
#: left out): the digest covers only the arrays.
UNMEASURED_KEYS = (*DESCRIPTION_KEYS, "spec", "run_digest", "robot_source", "sweep",
                   "batch")  # fmt: skip
#: Keys of the description that a rerun of the same spec writes again from the arm and the
#: machine (not from the spec): recorded otherwise with the same arrays, the file was edited (the
#: effort limit is the denominator of a printed row) or names another engine mode than ran
#: (``TDEFX_PIN_FAST=0``/``1`` reruns it in the recorded one).
RECOMPUTED_KEYS = ("nq", "nv", "joint_names", "locked_joints", "effort_limit", "engine")
#: Relative difference of a recorded number from the rerun's that rounding may explain, where
#: it may (a batch-sweep row, the other engine mode: their digests differ by ~1e-15 relative).
ROUNDING_TOLERANCE = 1e-9
#: The same for a residual (RNEA, energy balance: rounding errors themselves, ~1e-12 J that
#: differ by ~1e-3 relative between engine modes): the same size, within a factor 2.
RESIDUAL_TOLERANCE = 0.5
_CHUNK = 1 << 20
_HASHES: dict[tuple[str, int, int, int], str] = {}  # (path, inode, size, mtime) -> sha256


def file_sha256(path: str | Path) -> str | None:
    """SHA-256 (hex) of a regular file, or ``None`` if it is missing or not a regular file.

    Cached by path, inode, size and modification time (a sweep hashes its URDF once).
    """
    try:
        st = os.stat(path)
    except OSError:
        return None
    if not stat.S_ISREG(st.st_mode):
        return None
    key = (str(path), st.st_ino, st.st_size, st.st_mtime_ns)
    if key not in _HASHES:
        digest = hashlib.sha256()
        try:
            with open(path, "rb") as f:
                while chunk := f.read(_CHUNK):
                    digest.update(chunk)
        except OSError:
            return None
        _HASHES[key] = digest.hexdigest()
    return _HASHES[key]


def input_files(robot: Robot, controller: Controller) -> dict[str, str]:
    """The files a run read, by absolute path: SHA-256 (hex).

    Its URDF, the URDF's sidecar, and the source file of a file plugin
    (``path/file.py:Class``, imported as a ``tdefx_user_*`` module). A ``module:Class``
    plugin is found on ``sys.path``, not read from a path the run was given, and
    :func:`changed_inputs` does not hash it, so it is not recorded either. The model is
    built without meshes (a run reads none); the viewer's meshes are not inputs.
    """
    return class_input_files(robot, type(controller))


def class_input_files(robot: Robot, cls: type[Controller]) -> dict[str, str]:
    """:func:`input_files` of a run of ``robot`` with a controller of class ``cls``."""
    return {entry["path"]: entry["sha256"] for entry in input_roles(robot, cls).values()}


#: The roles of a run's input files, in the order they are read (``sweep.json``'s keys).
INPUT_ROLES = ("urdf", "sidecar", "plugin")


def input_roles(robot: Robot, cls: type[Controller]) -> dict[str, dict[str, str]]:
    """The files a run of ``robot`` with a ``cls`` controller reads, by role.

    Role (``urdf``, ``sidecar``, ``plugin``: a file plugin's ``.py``) -> ``{"path": absolute
    path, "sha256": hex digest}``; a file that cannot be read is left out. The sidecar's digest
    is that of the bytes the loader parsed (:attr:`~tdefx_pin.robot.Robot.sidecar_contents`),
    not of a new read of a file that may have changed since. What a sweep
    records when it starts (``sweep.json``'s ``inputs``) and a resume compares by role and
    digest, wherever the files sit now (the path is for messages).
    """
    from .controllers.registry import PLUGIN_MODULE_PREFIX

    paths = {"urdf": Path(robot.urdf_path)}
    if robot.sidecar is not None:
        paths["sidecar"] = Path(robot.sidecar)
    if cls.__module__.startswith(PLUGIN_MODULE_PREFIX):
        try:
            paths["plugin"] = Path(inspect.getfile(cls))
        except (TypeError, OSError):  # defined in an interactive session: no file
            pass
    out: dict[str, dict[str, str]] = {}
    for role, path in paths.items():
        shown, digest = _input_digest(robot, role, path)
        if digest is not None:
            out[role] = {"path": shown, "sha256": digest}
    return out


def _input_digest(robot: Robot, role: str, path: Path,
                  parsed: str | None = None) -> tuple[str, str | None]:  # fmt: skip
    """``(path as recorded, SHA-256)`` of the input ``role`` of a run of ``robot`` at ``path``.

    The digest of the bytes the arm was built from where they were kept (``parsed``: the
    URDF's a rerun checked; the sidecar's the loader read), at the path they were read at (a
    link there may point elsewhere now); else the file's now (``None``: not a regular file),
    at its real path.
    """
    contents = kept_contents(robot) if role == "sidecar" else None
    if contents is not None:
        return str(path.absolute()), contents.sha256
    return str(path.resolve()), parsed if parsed is not None else file_sha256(path)


# -- before the rerun --------------------------------------------------------------------------


def read_recorded_run(path: Path, follow: bool = True) -> tuple[dict[str, Any], RunSpec]:
    """The recorded summary and its run specification (no code is imported here).

    ``follow``: whether ``path`` may be a symbolic link. The file the user names (``--rerun
    FILE``) may be one, as any path the user types; the ``summary.json`` of a run folder
    (``--rerun DIR``: ``follow=False``) is a file from outside, read only as a plain file
    (as :meth:`~tdefx_pin.result.SimulationResult.load` reads it), never through a link.
    The folder itself may be a link: the user named it.

    Raises:
        ConfigError: Not a bounded, regular JSON file holding a run specification; with
            ``follow=False``, a symbolic link.
    """
    from .spec import RunSpec
    from .spec.data import TRUSTED_DATA

    if not follow and os.path.islink(path):
        raise ConfigError(
            f"--rerun file {str(path)!r} is a symbolic link, not a regular file: a run folder's "
            "summary.json is never read through a link (it could point anywhere); if you "
            "trust the file it points to, give that file: --rerun FILE"
        )
    raw = read_regular_file(path, MAX_SUMMARY_BYTES, "--rerun file", follow=follow)
    try:
        data = parse_json_bytes(raw, str(path), what="file")
    except ConfigError as exc:
        raise ConfigError(f"--rerun {str(path)!r} is not a summary.json (JSON): {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("spec"), dict):
        raise ConfigError(
            f"--rerun {str(path)!r} holds no run specification ('spec'); give the "
            "summary.json of a run of this version"
        )
    # the caller checks a plugin against --allow-plugin (check_plugin_allowed), in its words
    return data, RunSpec.from_dict(data["spec"], allow_plugin=TRUSTED_DATA)


#: The flag that names a recorded run's URDF where it is now (a moved or copied run folder).
RERUN_URDF_FLAG = "--rerun-urdf"


@dataclass(frozen=True)
class RerunUrdf:
    """The URDF a rerun reads, found and read once (:func:`find_recorded_urdf`).

    Attributes:
        spec: The spec to rerun, its robot's source where the URDF is now.
        line: Which file is read when it is not the recorded path (None: the recorded one).
        data: The URDF's bytes, read once (bounded, never through a link the summary names)
            and checked before anything parses them; the loader parses these bytes, not the
            file again (:func:`load_rerun_robot`). None for a robot by name.
        warning: A line to print even with ``--quiet`` (the URDF read unchecked), or None.
        changed: ``sha256 ..., recorded ...`` when the recorded path holds another file than
            the run read (an edited URDF: run, and said before the run), else None.
    """

    spec: RunSpec
    line: str | None = None
    data: bytes | None = None
    warning: str | None = None
    changed: str | None = None

    @property
    def sha256(self) -> str | None:
        """SHA-256 (hex) of :attr:`data`, the bytes parsed; None for a robot by name."""
        return None if self.data is None else hashlib.sha256(self.data).hexdigest()


def find_recorded_urdf(recorded: Mapping[str, Any], spec: RunSpec, path: Path,
                       given: Path | None = None) -> RerunUrdf:  # fmt: skip
    """The URDF of the recorded run: where it is now, its bytes read once and checked.

    A run records its URDF by absolute, real path (``spec.robot.source``) and by SHA-256
    (``inputs``), not the file itself; a run folder moved or copied elsewhere (another
    machine) names a path that may not exist there. The URDF is then, in this order:

    - ``given`` (:data:`RERUN_URDF_FLAG`): the file the user names, whose SHA-256 must be the
      recorded one (without one recorded it cannot be checked, and the line says so);
    - else the recorded path, if it exists: never through a symbolic link (nor a path that
      is not its own real path: a run never records one), read bounded; its SHA-256 must be
      the one recorded for it (another one: the URDF was edited since, said before the run
      and in a load error), or one of the recorded ones, before anything parses it (a
      summary naming ``/etc/passwd`` is refused unparsed); without any recorded, the
      warning says it is read unchecked;
    - else, a regular file of the recorded file's name in the folder of ``path`` (the
      summary the user named), never through a symbolic link, read bounded, used only if
      its SHA-256 is the recorded one;
    - else the robot of that name shipped with the package (``two_link.urdf`` of another
      install), if its SHA-256 is the recorded one.

    Nothing else the file names is opened. A relative URDF path (which a run never records)
    is refused unread.

    Raises:
        ConfigError: The recorded URDF is not there and no checked copy is (what is missing
            and the flag that fixes it), the recorded path is a link, relative or holds a file
            the run did not read (the field, both values and the flag), ``given`` is not the
            recorded file, or ``given`` with a run of a robot by name.
    """
    source = spec.robot.source
    where = f"--rerun {str(path)!r}"
    if _is_robot_name(source):  # a robot by name (or a shipped one): nothing to find
        if given is not None:
            raise ConfigError(f"{RERUN_URDF_FLAG} is for a run of a URDF file; {where} ran the "
                              f"robot {source!r} by name: drop {RERUN_URDF_FLAG}")  # fmt: skip
        return RerunUrdf(spec)
    digest = _recorded_digest(recorded, source)
    if given is not None:
        raw = _given_urdf(given, digest, source)
        line = f"{where}: the recorded URDF {source!r} is read from {str(given)!r}" + (
            " (its sha256 is the recorded one)" if digest else
            " (the file records no sha256 of it: not checked)")  # fmt: skip
        moved = _with_source(spec, given.resolve())
        if digest is None:  # unchecked: a warning, shown even with --quiet
            return RerunUrdf(moved, data=raw, warning=line)
        return RerunUrdf(moved, line, raw)
    fix = f"give the URDF with {RERUN_URDF_FLAG} PATH" + (
        f" (its sha256 is {digest[:12]}...)" if digest else "")  # fmt: skip
    if not Path(source).is_absolute():
        raise ConfigError(
            f"{where}: spec.robot.source {source!r} is a relative path, which a run never "
            "records (it records its URDF's absolute path: the summary was edited?); nothing "
            f"was read: {fix}"
        )
    if os.path.lexists(source):
        at_path = _at_recorded_path(recorded, spec, where, fix)
        _check_rerun_sidecar(recorded, Path(source), where)
        return at_path
    found, raw = _copy_in_folder(path.parent, source, digest, where)
    if found.parent == path.parent.resolve():  # the folder's copy (not the shipped robot)
        _check_rerun_sidecar(recorded, found, where)
    line = (f"{where}: the recorded URDF {source!r} is not there; reading "
            f"{str(found)!r}, which holds it (sha256 {str(digest)[:12]}...)")  # fmt: skip
    return RerunUrdf(_with_source(spec, found), line, raw)


def _check_rerun_sidecar(recorded: Mapping[str, Any], urdf: Path, where: str) -> None:
    """Check the sidecar ``<stem>.toml`` beside the URDF a rerun reads, before anything reads it.

    The loader reads the sidecar beside the URDF (:func:`tdefx_pin.sidecar.sidecar_file`); a
    rerun's URDF sits where a summary or a moved folder puts it, so the sidecar there is a file
    from outside: it is refused if it is a symbolic link (or not a regular file), if the run
    recorded a sidecar (an ``inputs`` path ending ``.toml``) and its SHA-256 is another one, or
    if the run recorded its inputs but no sidecar. That last one is refused, not ignored: a
    sidecar sets the arm's gravity, armature, locked joints and initial state, so reading it
    would rerun another arm, and skipping a file that a plain run of that URDF reads would
    make the rerun differ from what the folder says. Without any recorded digest (an old
    summary) only links and non-regular files are refused; the URDF's warning already says
    nothing is checked.

    Raises:
        ConfigError: One of the above (the file, what is wrong and how to fix it).
    """
    toml = urdf.with_suffix(".toml")
    if not os.path.lexists(toml):
        return
    what = f"{where}: the robot sidecar"
    field = f"{what} {str(toml)!r}"
    fix = "remove or rename it, or run the URDF anew without --rerun"
    raw = read_regular_file(toml, MAX_TOML_BYTES, what, follow=False,
                            kind_hint=f" (--rerun never follows a link there): {fix}",
                            size_hint=fix)  # fmt: skip
    inputs = _recorded_digests(recorded)
    if not inputs:
        return
    sidecars = [d for k, d in inputs.items() if k.lower().endswith(".toml")]
    now = hashlib.sha256(raw).hexdigest()
    if not sidecars:
        raise ConfigError(f"{field} is not a file the recorded run read (it read no sidecar; "
                          f"one would change the arm and its initial state): {fix}")  # fmt: skip
    if now not in sidecars:
        raise ConfigError(f"{field} is not the sidecar the recorded run read (sha256 "
                          f"{now[:12]}..., recorded {sidecars[0][:12]}...): put that file "
                          f"back, or run the URDF anew without --rerun")  # fmt: skip


def _is_robot_name(source: str) -> bool:
    """Whether a recorded ``spec.robot.source`` names a robot (shipped or example-robot-data)."""
    from .robot import is_urdf_path

    return packaged_robot(source) is not None or not is_urdf_path(source)


def _with_source(spec: RunSpec, source: Path) -> RunSpec:
    return replace(spec, robot=replace(spec.robot, source=str(source)))


def _at_recorded_path(recorded: Mapping[str, Any], spec: RunSpec, where: str,
                      fix: str) -> RerunUrdf:  # fmt: skip
    """The URDF at the recorded (existing) path: read once, never through a link, checked."""
    source = spec.robot.source
    field = f"{where}: spec.robot.source {source!r}"
    real = os.path.realpath(source)
    if real != source:  # a run records Path.resolve(): a link or '..' there was written in
        how = "is a symbolic link" if os.path.islink(source) else "runs through a link or '..'"
        raise ConfigError(
            f"{field} {how} (its real path is {real!r}); a run records its URDF's real path "
            f"and --rerun never follows a link a summary names: {fix}"
        )
    raw = read_regular_file(source, MAX_URDF_BYTES, f"{where}: spec.robot.source",
                            follow=False, kind_hint=f"; {fix}", size_hint=fix)  # fmt: skip
    now = hashlib.sha256(raw).hexdigest()
    inputs = _recorded_digests(recorded)
    exact = inputs.get(source)
    if exact is not None:  # the run's own path: another file there is an edit, said
        changed = None if now == exact else f"sha256 {now[:12]}..., recorded {exact[:12]}..."
        return RerunUrdf(spec, data=raw, changed=changed)
    if now in inputs.values():  # the file another recorded path held (another spelling)
        return RerunUrdf(spec, data=raw)
    if inputs:
        return _not_read_by_the_run(field, now, inputs, fix)
    warning = (f"{where}: the file records no sha256 of its URDF {source!r}: it is read "
               "unchecked")  # fmt: skip
    return RerunUrdf(spec, data=raw, warning=warning)


def _not_read_by_the_run(field: str, now: str, inputs: Mapping[str, str], fix: str) -> Any:
    """Raise: the recorded URDF path holds a file none of whose recorded digests is its own."""
    named = ", ".join(repr(k) for k in list(inputs)[:2]) + (" ..." if len(inputs) > 2 else "")
    raise ConfigError(
        f"{field} is not a file the recorded run read (sha256 {now[:12]}...; its inputs "
        f"record {named}, with other digests): the summary was edited? Nothing was parsed: "
        f"set spec.robot.source back, or {fix}"
    )


def _recorded_digests(recorded: Mapping[str, Any]) -> dict[str, str]:
    """The file's ``inputs`` that are a path and a SHA-256 (hex, lower case)."""
    inputs = recorded.get("inputs")
    inputs = inputs if isinstance(inputs, Mapping) else {}
    out = {}
    for key, value in inputs.items():
        if isinstance(key, str) and (digest := _hex_digest(value)) is not None:
            out[key] = digest
    return out


def _hex_digest(value: Any) -> str | None:
    """``value`` as a SHA-256 in lower-case hex, or None if it is not one."""
    if not isinstance(value, str) or len(value) != 64:
        return None
    return value.lower() if all(c in "0123456789abcdefABCDEF" for c in value) else None


def load_rerun_robot(found: RerunUrdf, path: Path) -> Robot:
    """The arm of ``found.spec``, its URDF parsed from the bytes read and checked.

    Raises:
        RobotLoadError: The arm does not load; for a URDF edited since the run
            (``found.changed``) the line says so first.
    """
    from .exceptions import RobotLoadError
    from .spec import load_spec_robot

    try:
        return load_spec_robot(found.spec, found.data)
    except RobotLoadError as exc:
        if found.changed is None:
            raise
        raise RobotLoadError(
            f"--rerun {str(path)!r}: its URDF {found.spec.robot.source!r} is not the file the "
            f"recorded run read ({found.changed}) and does not load: {exc}"
        ) from None


def _recorded_digest(recorded: Mapping[str, Any], source: str) -> str | None:
    """The SHA-256 the file records for ``source`` (hex), or None (none, or not a digest)."""
    inputs = recorded.get("inputs")
    inputs = inputs if isinstance(inputs, Mapping) else {}
    digest = inputs.get(source)
    if digest is None:  # recorded under another spelling of its path: the one of its name
        named = [v for k, v in inputs.items()
                 if isinstance(k, str) and Path(k).name == Path(source).name]  # fmt: skip
        digest = named[0] if len(named) == 1 else None
    return _hex_digest(digest)


def _given_urdf(given: Path, digest: str | None, source: str) -> bytes:
    """The bytes of the URDF the user named with :data:`RERUN_URDF_FLAG`, checked by ``digest``."""
    raw = read_regular_file(given, MAX_URDF_BYTES, RERUN_URDF_FLAG)  # the user's own name: followed
    now = hashlib.sha256(raw).hexdigest()
    if digest is not None and now != digest:
        raise ConfigError(
            f"{RERUN_URDF_FLAG} {str(given)!r} is not the URDF the recorded run read (sha256 "
            f"{now[:12]}..., recorded {digest[:12]}... for {source!r}): give that file, or run "
            "this one anew without --rerun"
        )
    return raw


def _copy_in_folder(folder: Path, source: str, digest: str | None,
                    where: str) -> tuple[Path, bytes]:  # fmt: skip
    """The copy of the recorded URDF ``source`` in the run's ``folder``, and its bytes.

    Used only if its SHA-256 is ``digest``.
    """
    name = Path(source).name
    copy = folder / name
    fix = (f"give it with {RERUN_URDF_FLAG} PATH"
           + (f" (its sha256 is {digest[:12]}...)" if digest else "")
           + f" or copy it into {str(folder)!r}")  # fmt: skip
    missing = f"{where}: its robot, the URDF {source!r}, is not there (a run folder moved or "
    if digest is None:
        raise ConfigError(
            f"{missing}copied from elsewhere?) and the file records no sha256 of it to check a "
            f"copy against; give it with {RERUN_URDF_FLAG} PATH"
        )
    if not name or name in (".", "..") or not os.path.lexists(copy):
        shipped = packaged_robot(Path(name).stem) if name.endswith(".urdf") else None
        if shipped is not None:  # another install's: ours, if it holds the recorded file
            raw = read_regular_file(shipped, MAX_URDF_BYTES, "the shipped robot")
            if hashlib.sha256(raw).hexdigest() == digest:
                return shipped, raw
        raise ConfigError(f"{missing}copied from elsewhere?); {fix}")
    try:  # a file of the folder the user named: never through a link, bounded
        raw = read_regular_file(copy, MAX_URDF_BYTES, "its copy", follow=False, size_hint="")
    except ConfigError as exc:
        raise ConfigError(f"{missing}copied from elsewhere?) and {exc}; {fix}") from None
    now = hashlib.sha256(raw).hexdigest()
    if now != digest:
        raise ConfigError(
            f"{missing}copied from elsewhere?) and {str(copy)!r} is not the file it read "
            f"(sha256 {now[:12]}..., recorded {digest[:12]}...); {fix}"
        )
    return folder.resolve() / name, raw  # the folder as the user named it; the file not resolved


def is_plugin(controller: str) -> bool:
    """Whether a controller reference names code from outside (not a registered name)."""
    return controller not in CONTROLLERS


def check_plugin_allowed(spec: RunSpec, allowed: list[str] | None, path: Path) -> None:
    """Refuse a recorded plugin controller unless ``--allow-plugin`` names exactly that plugin.

    A file plugin is compared by its absolute path (as recorded), a module plugin by its
    ``module:Class`` text.

    Raises:
        ConfigError: The recorded controller is a plugin not named by ``allowed``.
    """
    from .spec import controller_ref

    if not is_plugin(spec.controller):
        return
    given = {controller_ref(a) for a in allowed or []}
    if spec.controller in given:
        return
    other = f" (--allow-plugin names {', '.join(sorted(given))!s})" if given else ""
    raise ConfigError(
        f"--rerun {str(path)!r}: the recorded controller is the plugin {spec.controller!r}, "
        f"which would import and run its code{other}; if you trust it, add --allow-plugin "
        f"{spec.controller}"
    )


def changed_inputs(recorded: Mapping[str, Any], robot: Robot, spec: RunSpec,
                   urdf_sha256: str | None = None) -> list[str]:  # fmt: skip
    """What the rerun reads that differs from the recorded run: files and package versions.

    Only the files this rerun reads are hashed (the recorded paths are data from outside):
    the URDF and sidecar of ``robot`` and, for a file plugin, its ``.py``. ``urdf_sha256``:
    the digest of the URDF bytes the robot was parsed from (:attr:`RerunUrdf.sha256`), used
    instead of reading the file again (it may have changed since). One phrase per
    difference; empty when everything is as recorded, or for files recorded before inputs
    were (nothing to compare). A file at another path than recorded that holds what a
    recorded file held (by digest) is no difference.
    """
    given = recorded.get("inputs")
    given = given if isinstance(given, Mapping) else {}
    # data from outside: only "path": "sha256" entries are a record; others are said, not used
    files = {k: v for k, v in given.items() if isinstance(k, str) and isinstance(v, str)}
    damaged = [f"the recorded inputs have {len(given) - len(files)} entries that are not a "
               "path and its sha256"] if len(files) < len(given) else []  # fmt: skip
    inputs = [("urdf", Path(robot.urdf_path), urdf_sha256)]  # what was parsed, not read again
    if robot.sidecar:
        inputs.append(("sidecar", Path(robot.sidecar), None))
    where, _, _ = spec.controller.rpartition(":")
    if is_plugin(spec.controller) and where.endswith(".py"):
        inputs.append(("plugin", Path(where), None))
    now = dict(_input_digest(robot, role, path, parsed) for role, path, parsed in inputs)
    # a file that sits elsewhere now (a built-in robot of another install) but holds what a
    # recorded one held is no change: compared by content
    same = set(now.values()) & set(files.values())
    out: list[str] = []
    for name, digest in now.items():
        old = files.get(name)
        if digest is not None and old is not None and old != digest:
            out.append(f"{name} changed (sha256 {str(old)[:12]}... now {digest[:12]}...)")
        elif digest is not None and old is None and files and digest not in same:
            out.append(f"{name} is read now but was not by the recorded run")
    out += [f"{name}, read by the recorded run, is not read now" for name in files
            if name not in now and files[name] not in same]  # fmt: skip
    return damaged + out + _changed_versions(recorded)


def _changed_versions(recorded: Mapping[str, Any]) -> list[str]:
    from ._version import package_versions

    versions = recorded.get("versions")
    if not isinstance(versions, Mapping):
        return []
    now = package_versions()
    return [f"{dist} {version} is now {now[dist]}" for dist, version in versions.items()
            if dist in now and now[dist] != version]  # fmt: skip


def spec_differences(recorded: Mapping[str, Any]) -> list[str]:
    """Where the file's ``spec`` disagrees with the description of the run it records.

    A spec edited after the run (a value changed, a parameter table emptied, the scenario
    renamed) no longer describes the recorded run: one phrase per disagreement.
    """
    from .scenarios import parse_scenario_names, recorded_params

    spec, params = recorded.get("spec"), recorded.get("parameters")
    if not isinstance(spec, Mapping) or not isinstance(params, Mapping):
        return []  # files of versions before either: nothing to compare

    def kinds(table: Any) -> Any:  # the spec holds validation's floats (measure_side 0.0)
        return recorded_params(table) if isinstance(table, Mapping) else table

    def terms(name: Any) -> Any:  # "saturation,noise" is the run recorded "noise,saturation"
        try:
            return ",".join(parse_scenario_names(name)) or "nominal"
        except (ConfigError, TypeError, AttributeError):  # not a name: compared as it is
            return name

    pairs = (
        ("spec.controller.params", _at(spec, "controller", "params"), params.get("controller")),
        ("spec.scenario.name", terms(_at(spec, "scenario", "name")),
         terms(recorded.get("scenario"))),
        ("spec.scenario.params", kinds(_at(spec, "scenario", "params")),
         kinds(params.get("scenario"))),
        ("spec.simulation", spec.get("simulation"), params.get("simulation")),
    )  # fmt: skip
    out: list[str] = []
    for where, written, ran in pairs:
        if ran is None:
            continue
        if isinstance(written, Mapping) and not written and ran:
            out.append(f"{where} is empty (the recorded run had {len(ran)} entries)")
            continue
        if isinstance(written, Mapping) and isinstance(ran, Mapping):
            for key in written:
                if key in ran and not _same_value(written[key], ran[key]):
                    out.append(f"{where}.{key} is {_short(written[key])}, the recorded run "
                               f"ran with {_short(ran[key])}")  # fmt: skip
        elif not isinstance(written, Mapping) and not _same_value(written, ran):
            out.append(f"{where} is {_short(written)}, the recorded run ran {_short(ran)}")
    return out


def _at(table: Mapping[str, Any], *keys: str) -> Any:
    for key in keys:
        table = table.get(key) if isinstance(table, Mapping) else None  # type: ignore[assignment]
    return table


# -- after the rerun ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Reproduction:
    """Whether a rerun gave the recorded run.

    Attributes:
        same: The new ``run_digest`` equals the recorded one (or, without one recorded, the
            metrics are equal); ``None``: nothing recorded to compare with.
        digest: The rerun's ``run_digest``.
        recorded: The recorded ``run_digest`` (``None``: not recorded).
        differences: What in the run's description differs, one phrase each.
        batch_row: The recorded run is a batch-sweep row.
        metrics_gap: Largest relative difference between the recorded and the new scored
            metrics (timing and the round-off self-checks left out) and the metric where it
            is; ``None``: not compared.
        claims: Recorded numbers (status, metrics, ...) that differ from the rerun's (an
            edited file), one phrase each: exactly when the arrays are the same, beyond
            ``claims_tolerance`` where rounding may explain other arrays.
        claims_tolerance: The relative tolerance ``claims`` were found with (0: exact).
        interrupted: The recorded run was interrupted at this simulated time [s] (compared by
            its arrays up to there only); ``None``: it was not.
        round_off_differs: The round-off self-checks (RNEA, energy balance residuals) whose
            recorded value differs from the rerun's, named apart from ``metrics_gap``.
    """

    same: bool | None
    digest: str
    recorded: str | None
    differences: tuple[str, ...]
    batch_row: bool
    metrics_gap: tuple[float, str] | None = None
    claims: tuple[str, ...] = ()
    claims_tolerance: float = 0.0
    interrupted: float | None = None
    round_off_differs: tuple[str, ...] = ()

    @property
    def rounding(self) -> str | None:
        """Why another digest may be rounding only, or ``None`` (then it is a failure).

        A batch-sweep row (the batched kernel) or another engine mode (compiled or plain
        Python) may round differently from the recorded run; any other difference in the
        description (a setting, an input file, a version) is not rounding.
        """
        if self.same is not False or self.claims:
            return None
        other = [d for d in self.differences if not d.startswith("engine:")]
        if other:
            return None
        if self.batch_row:
            return "a batch kernel may round differently from a single run"
        if self.differences:
            return "the compiled and the plain-Python engine may round differently"
        return None

    def line(self) -> str:
        """The one line the CLI prints."""
        if self.interrupted is not None:
            return self._interrupted_line(self.interrupted)
        if self.same:
            return f"--rerun reproduced the recorded run (run_digest {self.digest})"
        differs = _shown(self.differences) or (
            "nothing in its description (settings, input files, versions, engine) differs"
        )
        if self.claims:
            if self.claims_tolerance == 0:
                why = (f"its arrays are the same (run_digest {self.digest}) but the file's "
                       "recorded numbers are not the rerun's")  # fmt: skip
            else:
                why = ("the file's recorded numbers differ from the rerun's by more than "
                       f"rounding ({self.claims_tolerance:g} relative)")  # fmt: skip
            return f"--rerun did not reproduce the recorded run: {why}: {_shown(self.claims)}"
        if self.same is None:
            return (
                "--rerun cannot say whether it reproduced the recorded run (the file "
                f"records neither a run_digest nor metrics); differs: {differs}"
            )
        if self.recorded is not None:
            what = f"run_digest {self.digest}, recorded {self.recorded}"
        else:
            what = "its metrics differ from the recorded ones; no run_digest was recorded"
        what += self._gap_words()
        if self.rounding is not None:
            row = "batch-sweep row" if self.batch_row else "run"
            return (
                f"--rerun gave other digits than the recorded {row} ({what}); "
                f"{self.rounding}, so the digests of one run may differ; differs: {differs}"
            )
        return f"--rerun did not reproduce the recorded run ({what}); differs: {differs}"

    def _gap_words(self) -> str:
        """``; the scored metrics differ by at most ...``: the size of the difference."""
        if self.metrics_gap is None:
            return ""
        gap, where = self.metrics_gap
        words = (f"; the scored metrics differ by at most {gap:.2g} relative, in {where}"
                 if where else "; the scored metrics are the same")  # fmt: skip
        if self.round_off_differs:
            words += (f"; the round-off self-checks {', '.join(self.round_off_differs)} differ "
                      "too, rounding-sized by design")  # fmt: skip
        return words

    def _interrupted_line(self, at: float) -> str:
        """The line for a recorded run that was interrupted at ``at`` [s]."""
        head = f"the recorded run was interrupted at t = {at:g} s"
        if self.same:
            return (f"--rerun reproduced the recorded run up to its interruption at t = {at:g} s "
                    f"(run_digest {self.digest}; its status and metrics, of a stopped run, "
                    "are not compared)")  # fmt: skip
        if self.claims:
            return f"--rerun did not reproduce the recorded run ({head}): {_shown(self.claims)}"
        if self.same is None:
            return (
                f"--rerun cannot say whether it reproduced the recorded run ({head}; it "
                "records no run_digest)"
            )
        differs = _shown(self.differences) or "nothing in its description differs"
        return (
            f"--rerun did not reproduce the recorded run ({head}; its arrays up to there: "
            f"run_digest {self.digest}, recorded {self.recorded}); differs: {differs}"
        )


def _shown(items: tuple[str, ...], most: int = 4) -> str:
    more = len(items) - most
    return "; ".join(items[:most]) + (f"; and {more} more" if more > 0 else "")


def interrupted_at(recorded: Mapping[str, Any], spec: RunSpec) -> float | None:
    """The simulated time [s] an interrupted recorded run stopped at; ``None`` for another run.

    Only a whole, positive number of control periods short of the spec's duration counts (a
    junk value is no stop time: the rerun then runs the whole duration).
    """
    if recorded.get("status") != "interrupted":
        return None
    at, dt = _stop_time(recorded), spec.simulation.dt
    if at is None or not 0 < at < spec.simulation.duration:
        return None
    steps = round(at / dt)
    return steps * dt if steps > 0 and math.isclose(steps * dt, at, rel_tol=1e-9) else None


def reproduction(recorded: Mapping[str, Any], result: SimulationResult) -> Reproduction:
    """Compare a rerun's ``result`` with the ``recorded`` summary it was run from.

    An interrupted recorded run is compared by its arrays up to its stop time (the rerun runs
    the whole duration: a run depends on it), not by its status and metrics (a stopped run's).
    """
    recorded = as_this_version_records(recorded, result.summary)
    if recorded.get("status") == "interrupted":
        return _interrupted_reproduction(recorded, result)
    digest = run_digest_of(result.arrays)
    old = recorded.get("run_digest")
    old_digest = old if isinstance(old, str) else None
    if old_digest is not None:
        same: bool | None = digest == old_digest
    elif isinstance(recorded.get("metrics"), Mapping):
        same = _run_metrics(recorded["metrics"]) == _run_metrics(result.summary.get("metrics"))
    else:
        same = None
    differences: tuple[str, ...] = ()
    gap = None
    checks: tuple[str, ...] = ()
    claims: tuple[str, ...] = ()
    if same:
        claims = tuple(recorded_number_differences(recorded, result.summary))
        same = not claims
    else:
        differences = tuple(_differences(recorded, result.summary))
        gap = metrics_gap(recorded.get("metrics"), result.summary.get("metrics"))
        checks = round_off_differences(recorded.get("metrics"), result.summary.get("metrics"))
    outcome = Reproduction(same, digest, old_digest, differences, "batch" in recorded, gap, claims,
                           round_off_differs=checks)  # fmt: skip
    if outcome.rounding is None:
        return outcome
    # Excused as rounding only if every recorded number is the rerun's to rounding.
    claims = tuple(recorded_number_differences(recorded, result.summary, ROUNDING_TOLERANCE))
    return Reproduction(same, digest, old_digest, differences, "batch" in recorded, gap, claims,
                        ROUNDING_TOLERANCE, round_off_differs=checks)  # fmt: skip


def as_this_version_records(recorded: Mapping[str, Any], now: Mapping[str, Any]) -> dict[str, Any]:
    """A ``recorded`` summary with what earlier versions recorded in another form in this one's.

    The scenario parameters (``parameters.scenario``) in their own kinds, those of the
    effects the scenario includes (:func:`_acting_record`: earlier versions wrote
    ``sensor_delay`` 3.0, ``measure_side`` 0.0, and every effect's values), and a profile
    block marked as versions before the ``lengthened`` mark marked the rerun's (``now``'s)
    own block (:func:`~tdefx_pin.spec.resolve.marks_before_lengthened`) taken as that
    block. What the file says otherwise is compared as it is.
    """
    from .spec.resolve import marks_before_lengthened

    out = dict(recorded)
    parameters = out.get("parameters")
    if isinstance(parameters, Mapping) and isinstance(parameters.get("scenario"), Mapping):
        scenario = _acting_record(out.get("scenario"), parameters["scenario"])
        out["parameters"] = {**parameters, "scenario": scenario}
    fresh = _plain_json({"spec": now.get("spec"), "dt": now.get("dt")})
    old, new = _at(out, "spec", "profile"), _at(fresh, "spec", "profile")
    dt = fresh["dt"]
    earlier = isinstance(new, Mapping) and isinstance(dt, (int, float)) and old != new
    if earlier and _plain_json(marks_before_lengthened(new, dt)) == old:
        out["spec"] = {**out["spec"], "profile": new}
    return out


def _acting_record(name: Any, params: Mapping[str, Any]) -> dict[str, Any]:
    """A recorded ``parameters.scenario`` as this version records it.

    :func:`~tdefx_pin.scenarios.acting_params`, then
    :func:`~tdefx_pin.scenarios.recorded_params`. Earlier versions also recorded the
    parameters of effects the scenario ``name`` does not include (they never acted). Under a
    name that is not a scenario's: the kinds only.
    """
    from .scenarios import acting_params, recorded_params

    try:
        return recorded_params(acting_params(name, params) if isinstance(name, str) else params)
    except ConfigError:
        return recorded_params(params)


def _interrupted_reproduction(
    recorded: Mapping[str, Any], result: SimulationResult
) -> Reproduction:
    """An interrupted recorded run against its rerun: the arrays up to its stop time.

    Also the description the rerun recomputes and the profile block; not the recorded status
    or metrics (those of a stopped run).
    """
    at = _stop_time(recorded)
    t = result.arrays.get("t")
    arrays = result.arrays
    if at is not None and t is not None:  # the rows the stopped run logged: t < its stop time
        half = 0.5 * float(result.summary.get("dt") or 0.0)  # rows are at whole periods k dt
        rows = int(np.count_nonzero(t < at - half))
        arrays = {k: v[:rows] for k, v in arrays.items()}
    digest = run_digest_of(arrays)
    old = recorded.get("run_digest")
    old_digest = old if isinstance(old, str) else None
    fresh = _plain_json(dict(result.summary))
    claims = [d for key in RECOMPUTED_KEYS if key in recorded
              for d in _leaf_differences(key, recorded[key], fresh.get(key))]  # fmt: skip
    claims += list(_profile_differences(recorded, fresh))
    same = None if old_digest is None else digest == old_digest and not claims
    differences = () if same else tuple(_differences(recorded, result.summary))
    stop = math.nan if at is None else at
    return Reproduction(same, digest, old_digest, differences, "batch" in recorded,
                        claims=tuple(claims), interrupted=stop)  # fmt: skip


def recorded_number_differences(
    recorded: Mapping[str, Any], now: Mapping[str, Any], rel_tol: float = 0.0
) -> Iterator[str]:
    """``key: recorded X, this run Y`` for every recorded number the rerun measured otherwise.

    Every top-level key but :data:`UNMEASURED_KEYS`, and inside ``metrics`` every metric but
    the timing ones (they measure the machine). A key the rerun does not write is a claim the
    file adds (named); a key or metric the file lacks (an older version's) is not compared.
    Numbers are compared exactly (``rel_tol`` 0: the same arrays, the same run) or, where
    rounding may differ, to ``|a - b| <= rel_tol · max(|a|, |b|)`` (a residual metric to
    :data:`RESIDUAL_TOLERANCE`).
    """
    timing = set(timing_metrics())
    round_off = set(round_off_metrics())
    fresh = _plain_json(dict(now))
    for key in RECOMPUTED_KEYS:
        # where rounding may differ, the other engine mode is the reason, not a claim
        if key in recorded and not (rel_tol and key == "engine"):
            yield from _leaf_differences(key, recorded[key], fresh.get(key))
    yield from _profile_differences(recorded, fresh)
    for key in recorded:
        if key in UNMEASURED_KEYS:
            continue
        old, new = recorded[key], fresh.get(key)
        if key == "metrics" and isinstance(old, Mapping) and isinstance(new, Mapping):
            old = {k: v for k, v in old.items() if k not in timing}
            for name in old:
                # a residual measures rounding itself: where rounding differs, its size only
                tol = RESIDUAL_TOLERANCE if rel_tol and name in round_off else rel_tol
                yield from _leaf_differences(f"metrics.{name}", old[name], new.get(name), tol,
                                             new_keys=False)  # fmt: skip
            continue
        yield from _leaf_differences(key, old, new, rel_tol, new_keys=False)


def _profile_differences(recorded: Mapping[str, Any], now: Mapping[str, Any]) -> Iterator[str]:
    """``spec.profile...: recorded X, this run Y``: the profile block, rebuilt by the rerun.

    The rerun records the profile's values and sources as its file gives them and marks what
    ran otherwise (:func:`tdefx_pin.spec.profile_record`); a block edited in the file differs.
    """
    old, new = _at(recorded, "spec", "profile"), _at(now, "spec", "profile")
    if old is not None or new is not None:
        yield from _leaf_differences("spec.profile", old, new)


def _run_metrics(metrics: Any, leave_out: tuple[str, ...] = ()) -> Any:
    """The metrics without the timing ones (and ``leave_out``), as plain JSON (NaN-free)."""
    if not isinstance(metrics, Mapping):
        return None
    dropped = {*timing_metrics(), *leave_out}  # timing: the machine's, not the run's
    return _plain_json({k: v for k, v in metrics.items() if k not in dropped})


def metrics_gap(recorded: Any, now: Any) -> tuple[float, str] | None:
    """The largest relative difference of two metrics dicts' scored metrics, and where.

    ``|a - b| / max(|a|, |b|)`` over their numbers side by side, with the metric's name;
    the timing metrics and the round-off self-checks (:func:`round_off_metrics`, whose
    relative difference is rounding's) left out; ``None`` if they do not hold numbers in the
    same places.
    """
    a, b = _run_metrics(recorded, round_off_metrics()), _run_metrics(now, round_off_metrics())
    if a is None or b is None:
        return None
    pairs = list(_number_pairs("", a, b))
    numbers = [p for p in pairs if p is not None]
    if len(numbers) < len(pairs):
        return None
    gaps = [(abs(x - y) / max(abs(x), abs(y)), where) for where, x, y in numbers if x != y]
    return max(gaps, default=(0.0, ""))


def round_off_differences(recorded: Any, now: Any) -> tuple[str, ...]:
    """The round-off self-checks (:func:`round_off_metrics`) whose two values differ."""
    if not (isinstance(recorded, Mapping) and isinstance(now, Mapping)):
        return ()
    fresh = _plain_json({k: now.get(k) for k in recorded})
    return tuple(name for name in round_off_metrics()
                 if name in recorded and not _same_value(recorded[name], fresh[name]))  # fmt: skip


def _number_pairs(where: str, a: Any, b: Any) -> Iterator[tuple[str, float, float] | None]:
    """The numbers of ``a`` and ``b`` side by side (``None`` where their shapes differ)."""
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        if set(a) != set(b):
            yield None
            return
        for key in a:
            yield from _number_pairs(f"{where}.{key}" if where else key, a[key], b[key])
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            yield None
            return
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            yield from _number_pairs(f"{where}[{i}]", x, y)
    elif _is_number(a) and _is_number(b):
        yield where, float(a), float(b)
    elif a != b:
        yield None


def _stop_time(recorded: Mapping[str, Any]) -> float | None:
    """The recorded ``simulated_time`` [s] if it is a number, else ``None``."""
    value = recorded.get("simulated_time")
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _plain_json(value: Any) -> Any:
    return json.loads(json.dumps(value, default=str))


def _differences(recorded: Mapping[str, Any], now: Mapping[str, Any]) -> Iterator[str]:
    """``key: recorded X, this run Y`` for every leaf of the description that differs."""
    fresh = _plain_json({k: now.get(k) for k in (*DESCRIPTION_KEYS, "spec")})
    for key in DESCRIPTION_KEYS:
        yield from _leaf_differences(key, recorded.get(key), fresh.get(key))
    yield from _profile_differences(recorded, fresh)


def _leaf_differences(where: str, a: Any, b: Any, rel_tol: float = 0.0,
                      new_keys: bool = True) -> Iterator[str]:  # fmt: skip
    """The leaves of ``a`` (recorded) and ``b`` (this run) that differ, as ``where.key: ...``.

    ``new_keys``: also the keys only ``b`` has (the description: a setting the file lacks is a
    difference); False for the recorded numbers, where a key only this run writes is a newer
    version's (an older file lacks it) and not a claim of the file.
    """
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        if not a and b and new_keys:
            yield f"{where}: recorded empty, this run {_short(b)}"
            return
        keys = list(a) + ([k for k in b if k not in a] if new_keys else [])
        for key in keys:
            yield from _leaf_differences(f"{where}.{key}", a.get(key), b.get(key), rel_tol,
                                         new_keys)  # fmt: skip
    elif not (_same_value(a, b) or (rel_tol > 0 and _close(a, b, rel_tol))):
        yield f"{where}: recorded {_short(a)}, this run {_short(b)}"


def _close(a: Any, b: Any, rel_tol: float) -> bool:
    """Numbers (or equal-length lists of them, nested) equal to ``rel_tol`` relative."""
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y, rel_tol) for x, y in zip(a, b, strict=True))
    if _is_number(a) and _is_number(b):
        return abs(float(a) - float(b)) <= rel_tol * max(abs(float(a)), abs(float(b)))
    return _same_value(a, b)


def _same_value(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


def _short(value: Any, most: int = 60) -> str:
    text = "(none)" if value is None else json.dumps(value)
    return text if len(text) <= most else text[: most - 3] + "..."
