"""Session 30 (outside tester's F4, F5): deeply nested TOML files, outputs on a full disk."""

from __future__ import annotations

import os
import resource
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

from . import PROGRAMS, TWO_LINK, Case, Outcome, ends_before_the_engine

_URDF = TWO_LINK.read_bytes()
#: 822 bytes: an array nested 400 deep (tomllib recursed into a RecursionError traceback).
_DEEP = ("[controller]\nalpha = " + "[" * 400 + "]" * 400 + "\n").encode()
_TOO_DEEP = "nests tables/arrays more than 16 deep (a settings file needs at most 5)"

_BEFORE = [
    Case(id="s30_fd-config-deep-array", what="--config whose [controller] alpha nests 400 deep",
         args=("two_link", "--config", "{tmp}/deep.toml", "--duration", "0.01"),
         files={"deep.toml": _DEEP}, message=f"deep.toml' {_TOO_DEEP}"),
    Case(id="s30_fd-config-deep-array-sweep", what="tdefx-sweep --config nesting 400 deep",
         program="tdefx-sweep",
         args=("two_link", "--config", "{tmp}/deep.toml", "--vary", "alpha=0.5", "--out",
               "{tmp}/sw", "--dry-run"),
         files={"deep.toml": _DEEP}, message=_TOO_DEEP),
    Case(id="s30_fd-sidecar-deep-array", what="arm.toml beside arm.urdf nesting 400 deep",
         args=("{tmp}/arm.urdf", "--duration", "0.01"),
         files={"arm.urdf": _URDF, "arm.toml": _DEEP},
         message=f"arm.toml' {_TOO_DEEP}"),
    Case(id="s30_fd-config-deep-dotted-key", what="--config with a key of 3000 dotted parts",
         args=("two_link", "--config", "{tmp}/dot.toml", "--duration", "0.01"),
         files={"dot.toml": ("[controller]\n" + ".".join(["a"] * 3000) + " = 1\n").encode()},
         message=_TOO_DEEP),
]  # fmt: skip
CASES = ends_before_the_engine(_BEFORE)


#: A file-size limit [bytes] above a 0.05 s run's results (summary.json 8 kB, timeseries.npz
#: 17 kB) and below its --plot (150 kB) and --html (300 kB) files: a full disk for those.
_LIMIT = 64 * 1024


def _limit_file_size() -> None:
    resource.setrlimit(
        resource.RLIMIT_FSIZE, (_LIMIT, resource.getrlimit(resource.RLIMIT_FSIZE)[1])
    )


def _under_file_size_limit(case: Case, tmp: Path) -> Outcome:
    """Run the case with ``ulimit -f 64`` (Python ignores SIGXFSZ: a write gets EFBIG, as
    ENOSPC on a full disk), after one unlimited run that leaves the kernel cache warm (a cold
    cache's files could hit the limit first)."""
    env = {**os.environ, "COLUMNS": "200"}
    warm = [*PROGRAMS[case.program], "two_link", "--duration", "0.05", "--quiet"]
    subprocess.run(warm, cwd=tmp, capture_output=True, timeout=case.timeout, check=False, env=env)
    start = time.perf_counter()
    proc = subprocess.run(
        case.argv(tmp), cwd=tmp, capture_output=True, text=True, timeout=case.timeout,
        check=False, env=env, preexec_fn=_limit_file_size,
    )  # fmt: skip
    return Outcome(proc.returncode, proc.stdout, proc.stderr, time.perf_counter() - start)


def _results_kept_output_not(name: str) -> Callable[[Path], None]:
    def check(tmp: Path) -> None:
        assert (tmp / "res" / "summary.json").is_file(), "the results in --out are gone"
        assert (tmp / "res" / "timeseries.npz").is_file(), "the results in --out are gone"
        left = sorted(p.name for p in tmp.iterdir() if p.name.startswith(f".{name}"))
        assert not (tmp / name).exists() and not left, f"{name} half-written: {left}"

    return check


def _full_disk(flag: str, name: str) -> Case:
    return Case(
        id=f"s30_fd-full-disk-{flag.strip('-')}",
        what=f"a full disk (file-size limit 64 kB) while writing {flag}",
        args=("two_link", "--duration", "0.05", "--out", "{tmp}/res", flag, f"{{tmp}}/{name}",
              "--quiet"),
        exit=3,
        message=(f"{name}': File too large; raise the file-size limit (ulimit -f) or choose a "
                 f"writable {flag} file (nothing was written); the results in "),
        kept=f"the results in --out are complete; no {flag} file, no temporary",
        check=_results_kept_output_not(name),
        driver=_under_file_size_limit,
    )  # fmt: skip


CASES += [_full_disk("--plot", "run.png"), _full_disk("--html", "run.html")]
