"""Every case of the bad-input and fault catalogue (tests/catalogue), through the real CLI."""

from __future__ import annotations

import pytest

from tdefx_pin.engine.jit import compiled

from .catalogue import all_cases, problems, run_case

CASES = all_cases()


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_catalogue_case(case, tmp_path):
    if case.known_issue:
        pytest.skip(f"known issue, not fixed yet: {case.known_issue}")
    if case.compiled_only and not compiled():
        pytest.skip("a case of the compiled engine (TDEFX_PIN_FAST=0 or no numba here)")
    outcome = run_case(case, tmp_path)
    found = problems(case, outcome, tmp_path)
    assert not found, f"{case.what}: {'; '.join(found)}\nstderr:\n{outcome.stderr[-2000:]}"
