"""Session 32 (fixer s32e): a run that ends before its transient says so in one line and
writes a window without an end; an ``[initial]`` list of the wrong length names the list of one
it also accepts."""

from __future__ import annotations

import json
from pathlib import Path

from . import TWO_LINK, Case


def _window_without_end(tmp: Path) -> None:
    summary = json.loads((tmp / "out" / "summary.json").read_text())
    window = summary["metrics"]["transient_window_s"]
    assert window == [1.0, None], window


def _no_output(tmp: Path) -> None:
    assert not (tmp / "out").exists(), "--out was created for a run that cannot start"


CASES = [
    Case(id="s32e-duration-below-transient",
         what="--duration 0.5 with the default transient 1 s (no step after the transient)",
         args=(str(TWO_LINK), "--duration", "0.5", "--out", "{tmp}/out"), exit=0,
         message="no step is scored after the transient, so every *_after_transient metric is "
                 "null (the report's '—'); give a transient below the duration, e.g. --set "
                 "transient=0.25",
         check=_window_without_end,
         kept="the run's files; transient_window_s = [1.0, null], the late metrics null"),
    Case(id="s32e-initial-q-length",
         what="--config with '[initial]\\nq = [1.0, 2.0, 3.0]' on a 2-joint arm",
         files={"c.toml": b"[initial]\nq = [1.0, 2.0, 3.0]\n"},
         args=(str(TWO_LINK), "--config", "{tmp}/c.toml", "--duration", "0.01", "--out",
               "{tmp}/out"),
         message="[initial] q must be one number or a list of 2 finite numbers (rad or m), got "
                 "[1.0, 2.0, 3.0] (a list of one number is that number for every joint",
         check=_no_output, before_engine=True),
]  # fmt: skip
