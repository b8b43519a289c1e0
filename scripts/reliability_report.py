"""Run the bad-input and fault catalogue (tests/catalogue) and write docs/reliability.md.

Every row is what the tool did in this run: exit code, the first line it printed on stderr,
what it kept, and whether that is what the catalogue promises (the test suite asserts the same
promises in tests/test_catalogue.py). Every case of :func:`tests.catalogue.all_cases` gets a
row: a case marked as a known issue is run too, and its row says so; a case of the compiled
engine only is not run where the engine runs as plain Python, and its row says that.

    python scripts/reliability_report.py [--out docs/reliability.md] [-k SUBSTRING]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.catalogue import Case, Outcome, all_cases, area_of, problems, run_case  # noqa: E402

HEADER = ("| case | input or fault | exit | stderr (first line) | kept | verdict |",
          "|---|---|---|---|---|---|")  # fmt: skip


def first_line(text: str, tmp: Path | None = None) -> str:
    """The first non-empty line of ``text``, shortened for a table cell.

    The repository's and the case folder's paths read ``robots/...`` and ``{tmp}/...``, so that
    the report does not depend on where it was run.
    """
    for line in text.splitlines():
        if line.strip():
            line = line.strip().replace(str(ROOT) + os.sep, "")
            if tmp is not None:
                line = line.replace(str(tmp), "{tmp}").replace(os.path.realpath(tmp), "{tmp}")
            line = line.replace("|", "\\|")
            return line if len(line) <= 160 else line[:157] + "..."
    return ""


def verdict(case: Case, found: list[str]) -> str:
    """The verdict cell: as promised or not, and a known issue named as such."""
    here = "as promised" if not found else "**NOT as promised**: " + "; ".join(found)
    return f"known issue ({case.known_issue}); this run: {here}" if case.known_issue else here


def report_row(case: Case, outcome: Outcome | None, found: list[str], tmp: Path | None) -> str:
    """The table row of ``case`` (``outcome`` None: not run here, a compiled-only case)."""
    if outcome is None:
        return (f"| `{case.id}` | {case.what} | - | (not run) | {case.kept} | not run: a case of "
                "the compiled engine, which this machine runs as plain Python |")  # fmt: skip
    return (
        f"| `{case.id}` | {case.what} | {outcome.returncode} | "
        f"{first_line(outcome.stderr, tmp) or '(nothing)'} | {case.kept} | {verdict(case, found)} |"
    )


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` as a unit: a temporary sibling renamed over it."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def main() -> int:
    from tdefx_pin.engine.jit import compiled

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "reliability.md")
    parser.add_argument("-k", default="", help="only cases whose id contains this")
    args = parser.parse_args()
    cases = [c for c in all_cases() if args.k in c.id]
    sections: dict[str, list[str]] = {}
    failed = known = skipped = 0
    load_before, start = os.getloadavg()[0], time.perf_counter()
    for case in cases:
        outcome, found = None, []
        with tempfile.TemporaryDirectory() as tmp:
            if case.compiled_only and not compiled():
                skipped += 1
            else:
                outcome = run_case(case, Path(tmp))
                found = problems(case, outcome, Path(tmp))
            row = report_row(case, outcome, found, Path(tmp))
        known += bool(case.known_issue)
        failed += bool(found) and not case.known_issue
        sections.setdefault(area_of(case), []).append(row)
        took = (
            "not run" if outcome is None else f"exit {outcome.returncode} ({outcome.seconds:.1f} s)"
        )
        print(f"{case.id}: {took} {verdict(case, found)}")
    seconds, load_after = time.perf_counter() - start, os.getloadavg()[0]
    promised = len(cases) - failed - known - skipped
    lines = [
        "# Reliability: every bad input and fault tried, and what the tool does",
        "",
        "Written by `python scripts/reliability_report.py` from the catalogue in",
        "`tests/catalogue/` (the same cases `tests/test_catalogue.py` asserts). Exit codes:",
        "0 success, 2 bad input (one line, no traceback), 3 the run diverged or was interrupted",
        "(what was computed is kept).",
        "",
        f"{len(cases)} cases: {promised} as promised, {failed} not, {known} known "
        f"issue{'' if known == 1 else 's'} (run, not counted), {skipped} not run; on Python "
        f"{platform.python_version()}, "
        f"{'compiled' if compiled() else 'plain Python'} engine, in {seconds:.0f} s "
        f"(1-minute load average {load_before:.1f} before, {load_after:.1f} after, "
        f"{os.cpu_count()} CPUs).",
    ]
    for title, rows in sections.items():
        lines += ["", f"## {title}", "", *HEADER, *rows]
    write_atomic(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}: {len(cases)} cases, {failed} not as promised")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
