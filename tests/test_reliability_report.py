"""scripts/reliability_report.py and the docs/reliability.md it wrote: every catalogue case."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

from .catalogue import Case, Outcome, all_cases

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "docs" / "reliability.md"


@pytest.fixture(scope="module")
def script():
    path = ROOT / "scripts" / "reliability_report.py"
    spec = importlib.util.spec_from_file_location("reliability_report", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_report_has_one_row_per_catalogue_case():
    """docs/reliability.md is regenerated whenever a case is added, renamed or removed
    (python scripts/reliability_report.py)."""
    rows = re.findall(r"^\| `([^`]+)` \|", REPORT.read_text(), flags=re.MULTILINE)
    ids = [c.id for c in all_cases()]
    assert sorted(rows) == sorted(ids), (
        f"missing: {sorted(set(ids) - set(rows))}; stale: {sorted(set(rows) - set(ids))}"
    )
    counts = re.search(r"^(\d+) cases: (\d+) as promised, (\d+) not", REPORT.read_text(),
                       flags=re.MULTILINE)  # fmt: skip
    assert counts is not None and int(counts[1]) == len(ids)
    assert int(counts[3]) == 0  # the report that is committed is one where every promise held


def test_a_row_says_what_ran_and_names_a_known_issue(script, tmp_path):
    case = Case(id="c", what="w", kept="k", known_issue="not fixed yet")
    err = f"tdefx-sim: error: {ROOT}/robots/two_link.urdf and {tmp_path}/out | bad\nmore\n"
    row = script.report_row(case, Outcome(2, "", err, 0.1), [], tmp_path)
    assert row == ("| `c` | w | 2 | tdefx-sim: error: robots/two_link.urdf and {tmp}/out \\| bad "
                   "| k | known issue (not fixed yet); this run: as promised |")  # fmt: skip
    plain = Case(id="d", what="w", kept="k")
    assert script.report_row(plain, Outcome(0, "", "", 0.1), ["exit 0, expected 2"], tmp_path)\
        .endswith("| (nothing) | k | **NOT as promised**: exit 0, expected 2 |")  # fmt: skip
    assert "not run: a case of the compiled engine" in script.report_row(plain, None, [], None)


def test_the_report_is_written_as_a_unit(script, tmp_path, monkeypatch):
    out = tmp_path / "r.md"
    out.write_text("old\n")

    def broken(fd, *args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(script.os, "fdopen", broken)
    with pytest.raises(OSError):
        script.write_atomic(out, "new\n")
    assert out.read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["r.md"]
    monkeypatch.undo()
    script.write_atomic(out, "new\n")
    assert out.read_text() == "new\n"
