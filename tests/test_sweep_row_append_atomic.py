"""A row append that fails part-way leaves summary.csv as it was before it (no torn line).

With a file-size limit (``ulimit -f``) the kernel let the first bytes of a row in, then
refused the rest (EFBIG): the sweep exited 3 as it should, but summary.csv ended in the
middle of a row with no newline, and the failing run's files sat in ``runs/<id>`` without a
row. The sweeps guide promises "a run's files and its row are written as one step".
"""

from __future__ import annotations

import csv
import re
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import TWO_LINK

SWEEP_MODULE = [sys.executable, "-m", "tdefx_pin.sweep"]
N_RUNS = 20


def _args(out: Path) -> list[str]:
    return [str(TWO_LINK), "--vary", f"kappa1=linspace:1:30:{N_RUNS}", "--duration", "0.01",
            "--backend", "serial", "--out", str(out), "--quiet"]  # fmt: skip


def _limited(size_bytes: int):
    """A ``preexec_fn`` setting the child's file-size limit to ``size_bytes`` [bytes]."""

    def limit() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (size_bytes, size_bytes))

    return limit


def _check_whole_lines(path: Path) -> list[list[str]]:
    """The rows of ``path`` (header first), asserting each is a whole line of the header's width."""
    text = path.read_text()
    assert text.endswith("\n"), repr(text[-80:])
    rows = list(csv.reader(text.splitlines()))
    assert rows and all(len(r) == len(rows[0]) for r in rows), [len(r) for r in rows]
    return rows


# A run's summary.json is ~8.5 kB (it must fit), the header ~1.3 kB, a row ~580 bytes: each
# limit lands inside row 13, 15 or 17 (one falls on a line end by about 1 chance in 580).
@pytest.mark.parametrize("limit_bytes", [9001, 10240, 11500])
def test_a_row_cut_by_the_file_size_limit_is_removed_and_resume_writes_it_once(
    finished, tmp_path, limit_bytes
):
    """The torn row stayed in summary.csv (no newline), beside the run's files."""
    out = tmp_path / "o"
    proc = subprocess.run([*SWEEP_MODULE, *_args(out)], capture_output=True, text=True,
                          timeout=600, preexec_fn=_limited(limit_bytes), check=False)  # fmt: skip
    assert proc.returncode == 3, proc.stderr
    failed = re.search(r"cannot write the files of run (r\d{4}) \(File too large\)", proc.stderr)
    assert failed, proc.stderr
    csv_path = out / "summary.csv"
    assert csv_path.stat().st_size < limit_bytes  # the part that went in was cut off again
    rows = _check_whole_lines(csv_path)
    ids = [r[0] for r in rows[1:]]
    assert ids == [f"r{i:04d}" for i in range(len(ids))]
    assert f"the {len(ids)} rows written before are kept" in proc.stderr
    assert failed.group(1) == f"r{len(ids):04d}"
    assert not (out / "runs" / failed.group(1)).exists()  # no files without their row
    assert all((out / "runs" / i / "summary.json").is_file() for i in ids)

    again = subprocess.run([*SWEEP_MODULE, *_args(out), "--resume"], capture_output=True,
                           text=True, timeout=600, check=False)  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert again.stderr == ""  # no torn line to warn about
    rows = _check_whole_lines(csv_path)
    assert sorted(r[0] for r in rows[1:]) == [f"r{i:04d}" for i in range(N_RUNS)]
    assert {r[1] for r in rows[1:]} == {"ok"}
