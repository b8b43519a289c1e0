"""Every case of the bad-input and fault catalogue (tests/catalogue), through the real CLI."""

from __future__ import annotations

import pytest

from tdefx_pin.engine.jit import compiled

from .catalogue import all_cases, ends_before_the_engine, problems, run_case

CASES = all_cases()


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_catalogue_case(case, tmp_path, tmp_path_factory):
    if case.known_issue:
        pytest.skip(f"known issue, not fixed yet: {case.known_issue}")
    if case.compiled_only and not compiled():
        pytest.skip("a case of the compiled engine (TDEFX_PIN_FAST=0 or no numba here)")
    if case.before_engine and not compiled():
        pytest.skip(
            "ends before any kernel loads, so the same in both modes: the compiled run has it"
        )
    probe = tmp_path_factory.mktemp("probe") / "engine.txt" if case.before_engine else None
    outcome = run_case(case, tmp_path, probe)
    found = problems(case, outcome, tmp_path)
    assert not found, f"{case.what}: {'; '.join(found)}\nstderr:\n{outcome.stderr[-2000:]}"
    if probe is not None:
        assert probe.read_text() == "none", (
            f"{case.id} loaded the engine's kernels, so TDEFX_PIN_FAST may change what it does: "
            "add its id to but= of ends_before_the_engine() in its area module"
        )


def test_most_cases_are_marked_as_ending_before_the_engine():
    # the plain-Python suite skips these; the compiled one probes each of them (above)
    marked = [c for c in CASES if c.before_engine]
    assert all(c.driver is None for c in marked)
    assert len(marked) > len(CASES) // 2, len(marked)


def test_the_probe_sees_a_case_that_loads_the_engine(tmp_path):
    # arg-per-joint-count is refused once the controller's kernels are loaded
    (case,) = [c for c in CASES if c.id == "arg-per-joint-count"]
    assert not case.before_engine
    probe = tmp_path / "engine.txt"
    (tmp_path / "run").mkdir()
    outcome = run_case(case, tmp_path / "run", probe)
    assert not problems(case, outcome, tmp_path / "run"), outcome.stderr
    assert probe.read_text() == "engine"


def test_ends_before_the_engine_keeps_the_listed_cases_and_the_drivers():
    cases = [
        c for c in CASES if c.id in ("arg-per-joint-count", "path-fifo", "param-range-open-end")
    ]
    assert len(cases) == 3
    marked = {
        c.id: c.before_engine for c in ends_before_the_engine(cases, but=("arg-per-joint-count",))
    }
    assert marked == {
        "arg-per-joint-count": False,
        "path-fifo": False,
        "param-range-open-end": True,
    }
    with pytest.raises(ValueError, match="no case \\['nope'\\] here"):
        ends_before_the_engine(cases, but=("nope",))
