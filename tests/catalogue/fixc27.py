"""Outside tester, session 27: a chain too big for memory, outputs naming one file, junk inputs."""

from __future__ import annotations

import os
import resource
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

from . import Case, Outcome, ends_before_the_engine
from .robot_trees import deep_chain


def _in_two_gigabytes(case: Case, tmp: Path) -> Outcome:
    """The command line with 2 GB of address space: an allocation bomb cannot hurt the host."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (2**31, 2**31))

    start = time.perf_counter()
    proc = subprocess.run(
        case.argv(tmp), cwd=tmp, capture_output=True, text=True, timeout=case.timeout,
        check=False, env={**os.environ, "COLUMNS": "200"}, preexec_fn=limit,
    )  # fmt: skip
    return Outcome(proc.returncode, proc.stdout, proc.stderr, time.perf_counter() - start)


def _nothing_written(name: str) -> Callable[[Path], None]:
    def check(tmp: Path) -> None:
        assert not (tmp / name).exists(), f"{name} was written"

    return check


CASES = ends_before_the_engine([
    Case(id="fixc27-chain-900-dof", what="a 900-link chain URDF (under the link limit; its "
         "Pinocchio data would need ~47 GB)", args=("{tmp}/deep900.urdf", "--duration", "0.01"),
         files={"deep900.urdf": deep_chain(900)}, driver=_in_two_gigabytes,
         message="has 900 joint degrees of freedom; at most 150 are supported", timeout=120),
    Case(id="fixc27-plot-html-one-file", what="`--plot F --html F`: two outputs, one file",
         args=("{two_link}", "--duration", "0.01", "--plot", "{tmp}/same.png", "--html",
               "{tmp}/same.png"), check=_nothing_written("same.png"),
         message="name one file, so the animation would replace the figure",
         kept="nothing (refused before the run)"),
    Case(id="fixc27-plot-over-config", what="`--plot` naming the `--config` file (an input)",
         args=("{two_link}", "--config", "{tmp}/c.toml", "--plot", "{tmp}/c.toml"),
         files={"c.toml": b"[simulation]\nduration = 0.01\n"},
         message="is the --config file, an input of this run",
         kept="the --config file unchanged"),
])  # fmt: skip
