"""Run the bad-input and fault catalogue (tests/catalogue) and write docs/reliability.md.

Every row is what the tool did in this run: exit code, the first line it printed on stderr,
what it kept, and whether that is what the catalogue promises (the test suite asserts the same
promises in tests/test_catalogue.py).

    python scripts/reliability_report.py [--out docs/reliability.md] [-k SUBSTRING]
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.catalogue import all_cases, area_of, problems, run_case  # noqa: E402


def first_line(text: str) -> str:
    """The first non-empty line of ``text``, shortened for a table cell."""
    for line in text.splitlines():
        if line.strip():
            line = line.strip().replace("|", "\\|")
            return line if len(line) <= 160 else line[:157] + "..."
    return ""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "reliability.md")
    parser.add_argument("-k", default="", help="only cases whose id contains this")
    args = parser.parse_args()
    cases = [c for c in all_cases() if args.k in c.id]
    sections: dict[str, list[str]] = {}
    failed = 0
    start = time.perf_counter()
    for case in cases:
        with tempfile.TemporaryDirectory() as tmp:
            outcome = run_case(case, Path(tmp))
            found = problems(case, outcome, Path(tmp))
        failed += bool(found)
        verdict = "as promised" if not found else "**NOT as promised**: " + "; ".join(found)
        row = (
            f"| `{case.id}` | {case.what} | {outcome.returncode} | "
            f"{first_line(outcome.stderr) or '(nothing)'} | {case.kept} | {verdict} |"
        )
        sections.setdefault(area_of(case), []).append(row)
        print(f"{case.id}: exit {outcome.returncode} ({outcome.seconds:.1f} s) {verdict}")
    lines = [
        "# Reliability: every bad input and fault tried, and what the tool does",
        "",
        "Written by `python scripts/reliability_report.py` from the catalogue in",
        "`tests/catalogue/` (the same cases `tests/test_catalogue.py` asserts). Exit codes:",
        "0 success, 2 bad input (one line, no traceback), 3 the run diverged or was interrupted",
        "(what was computed is kept).",
        "",
        f"{len(cases)} cases, {len(cases) - failed} as promised; run on Python "
        f"{platform.python_version()} in {time.perf_counter() - start:.0f} s.",
    ]
    for title, rows in sections.items():
        lines += ["", f"## {title}", "", "| case | input or fault | exit | stderr (first line) "
                  "| kept | verdict |", "|---|---|---|---|---|---|", *rows]  # fmt: skip
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}: {len(cases)} cases, {failed} not as promised")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
