"""scripts/startup_time.py: the section it writes (the measuring itself runs minutes: not here)."""

from __future__ import annotations

import sys

from .conftest import ROOT

sys.path.insert(0, str(ROOT / "scripts"))

import startup_time


def _samples(pin: float, load: float, cold: float, warm: float, drift: tuple[float, ...] = (1.0,)
             ) -> dict[str, list[tuple[float, float]]]:  # fmt: skip
    """Repeats of these CPU times, each repeat's machine ``drift`` times slower."""
    return {k: [(c * d, wall) for d in drift]
            for k, c, wall in (("pin", pin, 1.0), ("load", load, 1.0), ("cold", cold, 9.0),
                               ("warm", warm, 2.0))}  # fmt: skip


def _report(samples: dict[str, list[tuple[float, float]]]) -> str:
    ratios = {"load": startup_time.pair_ratios(samples, "load", "pin"),
              "cold": startup_time.pair_ratios(samples, "cold", "warm")}  # fmt: skip
    m = startup_time.medians(samples)
    return str(startup_time.report(m, len(samples["pin"]), ratios))


def test_the_section_states_the_ratios_against_the_targets():
    text = _report(_samples(0.2, 0.4, 30.0, 2.5))
    assert "**2.00×**, per repeat 2.00–2.00 (target ≤\n  2.5×: meets it)" in text
    assert "**12.00×**, per repeat 12.00–12.00 (target ≤ 4.0×:\n  misses it)" in text
    assert "| main job, kernels cached | 2.50 | 2.00 |" in text
    text = _report(_samples(0.2, 0.6, 8.0, 2.5))
    assert "**3.00×**" in text and "misses it" in text and "**3.20×**" in text


def test_a_median_that_meets_the_target_says_how_many_repeats_did_not():
    samples = _samples(0.2, 0.4, 10.0, 2.5, drift=(1.0, 1.0, 1.0))
    samples["cold"] = [(9.0, 9.0), (9.5, 9.0), (11.0, 9.0)]
    text = _report(samples)  # per repeat 3.6, 3.8, 4.4: the median 3.8 meets 4.0
    assert "**3.80×**, per repeat 3.60–4.40" in text
    assert "meets it in the median, 1 of 3 repeats above it)" in text


def test_a_drift_of_the_machine_between_repeats_cancels_in_each_pair():
    """The ratio of medians moved with the machine (3.9× and 5.0× in one hour); pairs do not."""
    samples = _samples(0.2, 0.4, 10.0, 2.5, drift=(1.0, 1.3, 0.8))
    assert startup_time.pair_ratios(samples, "cold", "warm") == [4.0, 4.0, 4.0]
    samples["warm"] = [samples["warm"][i] for i in (1, 2, 0)]  # warm medians off the colds'
    m = startup_time.medians(samples)
    assert m["cold"][0] / m["warm"][0] == 4.0  # medians alone cannot see which runs were paired
    assert startup_time.pair_ratios(samples, "cold", "warm") == [10 / 3.25, 13 / 2.0, 8 / 2.5]


def test_the_section_is_appended_once_then_replaced_in_place(tmp_path):
    page = tmp_path / "performance.md"
    page.write_text("# Performance\n\nbefore\n")
    startup_time.write_section(page, "## Start-up time\n\nfirst\n")
    startup_time.write_section(page, "## Start-up time\n\nsecond\n")
    text = page.read_text()
    assert text.count(startup_time.BEGIN) == 1 and text.count(startup_time.END) == 1
    assert "second" in text and "first" not in text and text.startswith("# Performance\n\nbefore")
    page.write_text(text + "\nafter\n")
    startup_time.write_section(page, "## Start-up time\n\nthird\n")
    assert page.read_text().endswith("third\n" + startup_time.END + "\n\nafter\n")


def test_the_performance_page_holds_one_section_written_by_the_script():
    text = (ROOT / "docs" / "guide" / "performance.md").read_text()
    assert text.count(startup_time.BEGIN) == 1 and text.count(startup_time.END) == 1
    section = text[text.index(startup_time.BEGIN) : text.index(startup_time.END)]
    assert "Written by `python scripts/startup_time.py` on " in section


def test_the_children_run_with_the_bytecode_cache_a_user_install_has(monkeypatch):
    monkeypatch.setenv("PYTHONDONTWRITEBYTECODE", "1")
    monkeypatch.setenv("TDEFX_PIN_PROBE", "kept")
    env = startup_time.user_env(NUMBA_CACHE_DIR="/tmp/c")
    assert "PYTHONDONTWRITEBYTECODE" not in env
    assert env["TDEFX_PIN_PROBE"] == "kept" and env["NUMBA_CACHE_DIR"] == "/tmp/c"
