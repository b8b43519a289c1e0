"""Joint friction's Stribeck curve sharper than the plant's RK4 step: ``untrusted``, not ``ok``."""

from __future__ import annotations

import json
from pathlib import Path

from . import Case

_SHARP = ("--scenario", "friction", "--set", "stribeck=3", "--set", "stribeck_velocity=1e-4")


def _status(status: str, fitting: int | None):
    def check(tmp: Path) -> None:
        summary = json.loads((tmp / "out" / "summary.json").read_text())
        assert summary["status"] == status, summary["status"]
        mode = summary.get("unresolved_mode")
        if fitting is None:
            assert mode is None, mode
        else:
            assert mode is not None and mode["fitting_substeps"] == fitting, mode
            assert "Stribeck term on joint 1" in mode["cause"], mode["cause"]

    return check


def _run(id: str, what: str, args: tuple[str, ...], exit: int, message: str, check,
         kept: str) -> Case:  # fmt: skip
    command = ("{two_link}", "--duration", "0.01", "--out", "{tmp}/out", *_SHARP, *args)
    return Case(id=f"s32d-{id}", what=what, exit=exit, message=message, check=check, kept=kept,
                args=command)  # fmt: skip


CASES = [
    _run("stribeck-sharp", "--scenario friction --set stribeck=3 --set stribeck_velocity=1e-4 "
         "(slope 0.858 F_s/v_s = 2.57e4 N m s/rad: h_rk·|μ| = 4.9 at 1 substep)", (), 3,
         "Stribeck term on joint 1 is too sharp for the plant's step",
         _status("untrusted", 18),
         "the run, status untrusted; summary.json's unresolved_mode names the Stribeck term "
         "and --substeps 18"),
    _run("stribeck-sharp-resolved", "the same sharp Stribeck curve with --substeps 18",
         ("--substeps", "18"), 0, "", _status("ok", None), "the run, status ok"),
]  # fmt: skip
