"""Sweep axes and their expansion into numbered, seeded runs (no simulation here)."""

from __future__ import annotations

import numpy as np
import pytest

from tdefx_pin.exceptions import ConfigError
from tdefx_pin.sweep import Axis, expand, parse_axis
from tdefx_pin.sweep.spec import run_seed


def test_grid_is_the_cartesian_product_first_axis_slowest():
    axes = [parse_axis("kappa1=2,5"), parse_axis("alpha=0.3,0.4,0.5")]
    runs = expand(axes)
    assert [r.run_id for r in runs] == [f"r{i:04d}" for i in range(6)]
    got = [(r.values["kappa1"], r.values["alpha"]) for r in runs]
    assert got == [(a, b) for a in (2.0, 5.0) for b in (0.3, 0.4, 0.5)]
    assert len({r.seed for r in runs}) == 6


def test_value_forms():
    assert parse_axis("alpha=[0.5,0.6],0.4").values == ((0.5, 0.6), 0.4)
    assert parse_axis("acceleration=fd,exact").values == ("fd", "exact")
    np.testing.assert_allclose(
        parse_axis("dt=logspace:1e-5:1e-2:4").values, [1e-5, 1e-4, 1e-3, 1e-2]
    )
    np.testing.assert_allclose(parse_axis("k1=linspace:0:1:5").values, [0, 0.25, 0.5, 0.75, 1])
    ax = parse_axis("alpha=loguniform:0.1:1")
    assert ax.is_random and (ax.low, ax.high) == (0.1, 1.0) and ax.values == ()


@pytest.mark.parametrize(
    "text,needle",
    [
        ("alpha", "expects KEY=VALUES"),
        ("alpha=", "expects KEY=VALUES"),
        ("alpha=uniform:1", "expected uniform:lo:hi"),
        ("alpha=uniform:2:1", "lo < hi"),
        ("alpha=loguniform:0:1", "lo > 0"),
        ("alpha=logspace:0.1:1:1", "integer >= 2"),
        ("alpha=[0.1,0.2", "unbalanced"),
        ("alpha=[0.1,x]", "not a number"),
        ("alpha=0.1,,0.2", "empty value"),
    ],
)
def test_malformed_axes(text, needle):
    with pytest.raises(ConfigError, match=needle.replace("[", r"\[")):
        parse_axis(text)


def test_a_key_varied_twice_is_an_error():
    with pytest.raises(ConfigError, match="given twice"):
        expand([parse_axis("alpha=1,2"), parse_axis("alpha=uniform:0:1")])


def test_random_draws_depend_only_on_seed_and_run_index():
    axes = [parse_axis("k1=1,2"), parse_axis("alpha=loguniform:0.1:1")]
    small, big = expand(axes, samples=3, seed=7), expand(axes, samples=5, seed=7)
    # Run i is a function of (seed, i): a longer sweep starts with the same runs.
    assert [r.values["alpha"] for r in small[:3]] == [r.values["alpha"] for r in big[:3]]
    assert [r.seed for r in small[:3]] == [r.seed for r in big[:3]]
    assert small == expand(axes, samples=3, seed=7)
    other = expand(axes, samples=3, seed=8)
    assert all(a.values["alpha"] != b.values["alpha"] for a, b in zip(small, other, strict=True))
    # samples repeat each grid point; every run draws its own value
    assert [r.values["k1"] for r in small] == [1.0] * 3 + [2.0] * 3
    assert len({r.values["alpha"] for r in small}) == 6


def test_seeds_are_spawned_from_seedsequence():
    ss = np.random.SeedSequence(3, spawn_key=(4, 1))
    assert run_seed(3, 4) == int(ss.generate_state(1, dtype=np.uint32)[0])
    runs = expand([parse_axis("k1=1,2,3,4,5")], seed=3)
    assert runs[4].seed == run_seed(3, 4)


def test_loguniform_is_uniform_in_log_and_uniform_in_value():
    runs = expand([parse_axis("a=loguniform:0.01:100")], samples=4000, seed=1)
    logs = np.log10([r.values["a"] for r in runs])
    assert logs.min() >= -2 and logs.max() <= 2
    assert abs(np.mean(logs)) < 0.1  # uniform on [-2, 2]: mean 0, sd of the mean 0.018
    assert abs(np.mean(logs < -1) - 0.25) < 0.03
    runs = expand([parse_axis("a=uniform:-1:3")], samples=4000, seed=1)
    vals = np.array([r.values["a"] for r in runs])
    assert vals.min() >= -1 and vals.max() <= 3 and abs(vals.mean() - 1.0) < 0.06


def test_linked_axis_varies_settings_together():
    ax = Axis.linked(("dt", "log_every"), [(1e-4, 10), (1e-3, 1)])
    runs = expand([ax, parse_axis("k1=1,2")])
    assert [(r.values["dt"], r.values["log_every"], r.values["k1"]) for r in runs] == [
        (1e-4, 10, 1.0), (1e-4, 10, 2.0), (1e-3, 1, 1.0), (1e-3, 1, 2.0),
    ]  # fmt: skip
    with pytest.raises(ConfigError, match="points of 2 values"):
        Axis.linked(("dt", "log_every"), [(1e-4,)])


def test_no_axis_means_samples_repetitions():
    runs = expand([], samples=3, seed=0)
    assert [r.values for r in runs] == [{}, {}, {}]
    assert len({r.seed for r in runs}) == 3
    with pytest.raises(ConfigError, match="samples= must be an integer >= 1"):
        expand([], samples=0)
