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

_EXTERNAL = (b'<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY e SYSTEM "file:///etc/passwd">]>\n'
             b'<robot name="&e;"><link name="a"/></robot>\n')  # fmt: skip

CASES += [
    Case(
        id="s31e-delay-sum-not-shorter",
        what="--set sensor_delay=300 --set tde_delay=300 in a "
        "500-step run: aligned TDE would never get a measured pair",
        args=(
            "{two_link}",
            "--duration",
            "0.05",
            "--set",
            "sensor_delay=300",
            "--set",
            "tde_delay=300",
            "--out",
            "{tmp}/out",
        ),
        message="sensor_delay + tde_delay = 600 control periods is not shorter than the run",
        check=_no_output,
        timeout=120,
    ),
    Case(
        id="s31e-tde-delay-one-step-run",
        what="--dt 0.05 --duration 0.05: a run of one step, shorter than the smallest tde_delay",
        args=("{two_link}", "--duration", "0.05", "--dt", "0.05"),
        message="give a longer --duration or a shorter --dt (more steps)",
        timeout=120,
    ),
    Case(
        id="s31e-urdf-external-entity",
        what="a URDF whose DOCTYPE declares an external entity (SYSTEM file:///etc/passwd)",
        files={"ext.urdf": _EXTERNAL},
        args=("{tmp}/ext.urdf",),
        message="declares an external XML entity (refused: a URDF may not read other files",
        timeout=60,
        before_engine=True,
    ),
    Case(
        id="s31e-fault-after-the-run",
        what="--scenario fault --set fault_time=0.2 in a 0.05 s run",
        args=(
            "{two_link}",
            "--scenario",
            "fault",
            "--set",
            "fault_time=0.2",
            "--duration",
            "0.05",
            "--out",
            "{tmp}/out",
        ),
        exit=0,
        message="fault_time = 0.2 s is after the run's last control step (t = 0.0499 s): the "
        "fault never acts",
        kept="the run, warned that the fault never acts",
        timeout=120,
    ),
]
