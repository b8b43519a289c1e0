"""Session 31e: a sidecar that is not a regular file, settings tables, delays and messages."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from . import TWO_LINK, Case, Outcome, run_command

_URDF = {"arm/two_link.urdf": TWO_LINK.read_bytes()}


def _sidecar_is(make: Callable[[Path], None]) -> Callable[[Case, Path], Outcome]:
    """A driver that puts ``make(path)`` at the arm's sidecar name, then runs the case."""

    def driver(case: Case, tmp: Path) -> Outcome:
        make(tmp / "arm" / "two_link.toml")
        return run_command(case, tmp)

    return driver


def _no_output(tmp: Path) -> None:
    assert not (tmp / "out").exists(), "--out was created for a run that cannot start"


def _sidecar(id_: str, what: str, make: Callable[[Path], None], message: str) -> Case:
    return Case(id=f"s31e-sidecar-{id_}", what=what, files=_URDF, driver=_sidecar_is(make),
                args=("{tmp}/arm/two_link.urdf", "--duration", "0.01", "--out", "{tmp}/out"),
                message=message, check=_no_output, timeout=60)  # fmt: skip


CASES = [
    _sidecar(
        "fifo",
        "the robot sidecar two_link.toml is a FIFO nobody writes (reading blocks)",
        os.mkfifo,
        "two_link.toml' is a FIFO (named pipe), not a regular file",
    ),
    _sidecar(
        "dev-zero",
        "the robot sidecar is a symbolic link to /dev/zero (never ends)",
        lambda p: p.symlink_to("/dev/zero"),
        "is a character device, not a regular file",
    ),
    _sidecar(
        "directory",
        "the robot sidecar two_link.toml is a directory",
        Path.mkdir,
        "two_link.toml' is a directory, not a regular file",
    ),
    _sidecar(
        "dangling-link",
        "the robot sidecar is a symbolic link to a missing file",
        lambda p: p.symlink_to(p.parent / "gone.toml"),
        "is a symbolic link to a file that does not exist",
    ),
]

CASES += [
    Case(
        id="s31e-config-other-law-table",
        what="--config [controller.tdc] kappa1 = 4 (tdc has no kappa1) while tdefxfsmc runs",
        files={"c.toml": b"[controller.tdc]\nkappa1 = 4\n"},
        args=("{two_link}", "--config", "{tmp}/c.toml", "--duration", "0.01"),
        message="unknown tdc parameter 'kappa1'. Valid choices: alpha, kd, kp",
        timeout=60,
        before_engine=True,
    ),
    Case(
        id="s31e-config-plain-key-not-running",
        what="--config [controller] kp = 4 while tdefxfsmc (no kp) runs: as --set kp=4",
        files={"c.toml": b"[controller]\nkp = 4\n"},
        args=("{two_link}", "--config", "{tmp}/c.toml", "--duration", "0.01"),
        message="unknown controller parameter 'kp'",
        timeout=60,
        before_engine=True,
    ),
]
