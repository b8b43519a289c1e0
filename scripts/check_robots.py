"""Load every example-robot-data name ``tdefx-sim --list`` offers and record what each needs.

Usage: ``python scripts/check_robots.py [--duration 0.05] [--out tdefx_pin/_robot_status.py]
[--kinds-only] [NAME ...]``

For each name: load it as ``tdefx-sim NAME`` does and run the default controller for
``--duration`` seconds. When loading fails for a reason a flag fixes (mimic joints to lock, a
massless joint to lock), the flag is added and the name tried again, so the record says which
command runs; and whether the model that runs is an arm (one serial chain) or a branching
tree (hands, two arms, a mobile base), with its degrees of freedom. A name that loads but
whose default run is refused before it starts (a URDF damping beyond RK4 at the default step)
is recorded as ``fails`` with the refusal in tdefx-sim's words; one whose default run is
``untrusted`` for a damped mode RK4 does not resolve at one substep is tried again with the
substeps it advises and recorded as needing them (``--substeps N``). The result is written as a
small Python module that ``tdefx-sim --list`` reads
(``--list`` stays instant; rerun this script after upgrading example-robot-data). Given
NAMEs, only their records change; the others are kept.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import tdefx_pin as tp  # noqa: E402
from tdefx_pin.robot import DEFAULT_LOCKS, _listed_names, joint_tree_kind  # noqa: E402
from tdefx_pin.wording import command_line_wording  # noqa: E402

#: What a load error asks to lock: mimic joints ("lock it with --lock a,b") or a massless joint.
_MIMIC = re.compile(r"--lock ([\w,]+)")
_MASSLESS = re.compile(r"mass matrix is singular at the home pose \(joint '([^']+)'")


def _mimic_reason(text: str) -> str:
    """The note of a mimic joint the loader asked to lock (its message's first clause)."""
    if "not a joint of the file" in text:
        return "mimic joints whose leader the URDF lacks"
    return "mimic joints Pinocchio cannot model: " + text.split(";")[0].split(" of ")[0]


def check(name: str, duration: float, tries: int = 6) -> tuple[str, str, str]:
    """``(status, flags, note)``: ``("runs", "", "")``, ``("needs", "--lock a,b", why)`` or
    ``("fails", "", why)`` for ``name``."""
    lock: list[str] = list(DEFAULT_LOCKS.get(name, ()))
    reasons: list[str] = []
    massless: list[str] = []
    for _ in range(tries):
        try:
            with command_line_wording():  # the record is of --list's flags: the CLI's words
                robot = tp.load_robot(name, lock=lock)
        except tp.RobotLoadError as exc:
            text = str(exc)
            mimic, no_mass = _MIMIC.search(text), _MASSLESS.search(text)
            if no_mass and no_mass.group(1) not in lock:  # its message offers --lock too
                lock.append(no_mass.group(1))
                massless.append(no_mass.group(1))
            elif mimic:
                lock += mimic.group(1).split(",")
                reasons.append(_mimic_reason(text))
            else:
                return "fails", "", text.split(": ", 1)[-1] if text.startswith("/") else text
            continue
        try:
            result, substeps = _default_run(robot, duration)
        except tp.TdefxError as exc:  # refused before it runs (e.g. PlantStabilityError)
            return "fails", "", f"loads, but the default run is refused: {exc}"
        if result.status != "ok":
            return "fails", "", f"loads, but a {duration:g} s default run ended {result.status}"
        if massless:
            reasons.append(f"{', '.join(massless)} move(s) no mass: singular mass matrix")
        flags = [f"--lock {','.join(lock)}"] if reasons else []
        if substeps > 1:
            flags.append(f"--substeps {substeps}")
            reasons.append(f"damped joints RK4 resolves only at {substeps} substeps (else the "
                           "run is untrusted)")  # fmt: skip
        if not reasons:
            return "runs", "", ""
        return "needs", " ".join(flags), "; ".join(dict.fromkeys(reasons))
    return "fails", "", f"still not loadable after locking {', '.join(lock)}"


def _default_run(robot: tp.Robot, duration: float) -> tuple[tp.SimulationResult, int]:
    """The default run of ``robot`` and its substeps: 1, or those an untrusted run advises.

    A run marked untrusted for a damped mode RK4 does not resolve names the substeps that
    would (``unresolved_mode.fitting_substeps``); the run is tried again with them.
    """
    substeps = 1
    for _ in range(2):
        with command_line_wording():  # a refusal is recorded as tdefx-sim NAME says it
            ctrl = tp.make_controller("tdefxfsmc", robot=robot)
            result = tp.simulate(robot, ctrl, "uncertain", duration=duration, substeps=substeps)
        advice = (result.summary.get("unresolved_mode") or {}).get("fitting_substeps")
        if result.status != "untrusted" or not isinstance(advice, int) or advice <= substeps:
            return result, substeps
        substeps = advice
    return result, substeps


def kind(name: str, status: tuple[str, str, str]) -> tuple[str, int]:
    """``(joint_tree_kind, nv)`` of ``name`` loaded with the flags it needs; ``("", 0)`` if it
    does not load (a name that loads but whose run is refused or fails keeps its kind)."""
    if status[0] == "fails" and not status[2].startswith("loads"):
        return "", 0
    named = re.search(r"--lock (\S+)", status[1])
    lock = named.group(1).split(",") if named else None
    with command_line_wording():
        robot = tp.load_robot(name, lock=lock)
    return joint_tree_kind(robot.model), robot.nv


def render(
    status: dict[str, tuple[str, str, str]], kinds: dict[str, tuple[str, int]], version: str
) -> str:
    """The module text (ruff-formatted by construction)."""
    lines = [
        "# ruff: noqa: E501",
        '"""Which names of tdefx-sim --list run: written by scripts/check_robots.py (do not edit).',
        "",
        "Rerun ``python scripts/check_robots.py`` after upgrading example-robot-data.",
        '"""',
        "",
        "#: The example-robot-data version the names were checked with.",
        f"CHECKED_VERSION = {json.dumps(version)}",
        "",
        "#: name -> (status, flags, note): status is runs, needs (these flags, because of the",
        "#: note) or fails (the note says why).",
        "# fmt: off",
        "STATUS: dict[str, tuple[str, str, str]] = {",
    ]
    for name, record in sorted(status.items()):
        lines.append(f"    {json.dumps(name)}: ({', '.join(json.dumps(v) for v in record)}),")
    lines += [
        "}",
        "",
        "#: name -> (kind, degrees of freedom) of the model that runs: kind is arm (one serial",
        "#: chain from a fixed base) or tree (its joints branch: hands, two arms, a mobile base).",
        "KIND: dict[str, tuple[str, int]] = {",
    ]
    for name, (what, dof) in sorted(kinds.items()):
        lines.append(f"    {json.dumps(name)}: ({json.dumps(what)}, {dof}),")
    lines += ["}", "# fmt: on"]
    return "\n".join(lines) + "\n"


def main() -> None:
    """Check every name and write the module."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=0.05, help="run per robot [s]")
    p.add_argument("--out", type=Path, default=ROOT / "tdefx_pin" / "_robot_status.py")
    p.add_argument(
        "--kinds-only",
        action="store_true",
        help="keep the recorded statuses; only load each name again for its kind",
    )
    p.add_argument("names", nargs="*", help="only these names (default: every listed one)")
    args = p.parse_args()
    from tdefx_pin._robot_status import KIND, STATUS

    # with names: those are checked again, the package's record of the others is kept
    status: dict[str, tuple[str, str, str]] = dict(STATUS) if args.names else {}
    kinds: dict[str, tuple[str, int]] = dict(KIND) if args.names else {}

    for name in args.names or _listed_names():
        start = time.perf_counter()
        recorded = STATUS.get(name) if args.kinds_only else None
        status[name] = recorded if recorded is not None else check(name, args.duration)
        kinds[name] = kind(name, status[name])
        print(f"{name:28s} {time.perf_counter() - start:5.1f} s  {status[name]} {kinds[name]}",
              flush=True)  # fmt: skip
    version = importlib.metadata.version("example-robot-data")
    fd, tmp = tempfile.mkstemp(dir=args.out.parent, prefix=f".{args.out.name}.")
    with os.fdopen(fd, "w") as f:
        f.write(render(status, kinds, version))
    os.chmod(tmp, 0o644)
    os.replace(tmp, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
