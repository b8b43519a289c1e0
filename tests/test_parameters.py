"""Declared parameters and constraints: one rule for validation, messages and test strategies."""

from __future__ import annotations

import pytest
from hypothesis import find, given
from hypothesis import strategies as st
from hypothesis.errors import NoSuchExample

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError, ParameterError
from tdefx_pin.parameters import Constraint, ParamSpec, resolve_params

from .strategies import params_for, valid_params

SPECS = (
    ParamSpec("a", 1.0, 0.0, None, per_joint=True),
    ParamSpec("b", 0.5, 0.0, 1.0, per_joint=True),
)


@pytest.mark.parametrize(
    ("rule", "a", "b", "ok"),
    [
        ("a > b", 1.0, 0.5, True),
        ("a > b", 0.5, 0.5, False),
        ("a >= b", 0.5, 0.5, True),
        ("a >= b", 0.4, 0.5, False),
        ("a < b", 0.4, 0.5, True),
        ("a < b", 0.5, 0.5, False),
        ("a <= b", 0.5, 0.5, True),
        ("a <= b", 0.6, 0.5, False),
    ],
)
def test_constraint_compares_as_written(rule, a, b, ok):
    assert Constraint(rule).holds({"a": a, "b": b}) is ok


def test_per_joint_constraint_holds_joint_by_joint():
    c = Constraint("a > b")
    assert c.holds({"a": (1.0, 2.0), "b": 0.5})
    assert not c.holds({"a": (1.0, 0.2), "b": 0.5})
    assert not c.holds({"a": (1.0, 2.0), "b": (0.5, 2.0)})
    with pytest.raises(ParameterError, match=r"a = \[1, 0.2\] and b = 0.5"):
        resolve_params(SPECS, {"a": (1.0, 0.2)}, "law", (c,))


@pytest.mark.parametrize(
    ("rule", "name", "expected"),
    [
        ("a > b", "a", ("lower", 0.5, True)),
        ("a > b", "b", ("upper", 0.5, True)),
        ("a >= b", "a", ("lower", 0.5, False)),
        ("a >= b", "b", ("upper", 0.5, False)),
        ("a < b", "a", ("upper", 0.5, True)),
        ("a < b", "b", ("lower", 0.5, True)),
        ("a <= b", "a", ("upper", 0.5, False)),
        ("a <= b", "b", ("lower", 0.5, False)),
    ],
)
def test_bound_on_is_the_rule_seen_from_either_side(rule, name, expected):
    assert Constraint(rule).bound_on(name, 0.5) == expected


def test_bound_on_an_unrelated_name_is_an_error():
    with pytest.raises(KeyError, match="does not involve 'c'"):
        Constraint("a > b").bound_on("c", 1.0)


@pytest.mark.parametrize("rule", ["a>b", "a = b", "a > b > c", "a", "a != b"])
def test_malformed_rule_is_refused_at_declaration(rule):
    with pytest.raises(ValueError, match="write 'NAME OP NAME'"):
        Constraint(rule)


def test_constraint_on_an_undeclared_name_says_so():
    with pytest.raises(ConfigError, match="'c', which is not a declared parameter"):
        resolve_params(SPECS, {}, "law", (Constraint("a > c"),))


def test_defaults_are_checked_against_constraints_too():
    with pytest.raises(ParameterError, match="law needs b > a"):
        resolve_params(SPECS, {}, "law", (Constraint("b > a"),))


def test_tde_nftsmc_refuses_equal_exponents_naming_the_rule_and_values():
    with pytest.raises(ParameterError) as info:
        tp.make_controller("tde-nftsmc", lambda1=1.5, lambda2=1.5)
    msg = str(info.value)
    assert msg.startswith("tde-nftsmc needs lambda1 > lambda2 (")
    assert "got lambda1 = 1.5 and lambda2 = 1.5: change one of them" in msg
    assert "\n" not in msg
    tp.make_controller("tde-nftsmc", lambda1=1.6, lambda2=1.5)  # just above: accepted


def test_every_declared_constraint_names_declared_parameters():
    for name, cls in tp.CONTROLLERS.items():
        declared = {s.name for s in cls.PARAMS}
        for c in cls.CONSTRAINTS:
            assert set(c.names) <= declared, (name, c.rule)
        cls(**{})  # the defaults satisfy every constraint


def test_tde_nftsmc_declares_lambda1_above_lambda2():
    rules = {c.rule for c in tp.CONTROLLERS["tde-nftsmc"].CONSTRAINTS}
    assert rules == {"lambda1 > lambda2"}


def test_strategy_never_draws_what_the_constraint_refuses():
    """Regression: without the declaration the strategy drew lambda1 <= lambda2 (1 run in 4)."""
    strategy = params_for(tp.CONTROLLERS["tde-nftsmc"])
    with pytest.raises(NoSuchExample):
        find(strategy, lambda p: p["lambda1"] <= p["lambda2"])
    # and it does reach the edge of the rule: close to equality is drawn
    near = find(strategy, lambda p: p["lambda1"] - p["lambda2"] < 1e-3)
    assert near["lambda1"] > near["lambda2"]


@given(st.data())
def test_strategies_draw_only_what_every_controller_accepts(data):
    name = data.draw(st.sampled_from(sorted(tp.CONTROLLERS)))
    cls = tp.CONTROLLERS[name]
    params = data.draw(params_for(cls))
    assert set(params) == {s.name for s in cls.PARAMS}
    ctrl = cls(**params)
    assert ctrl.params == params


@given(
    valid_params(
        (ParamSpec("x", 0.5, 0.0, 1.0), ParamSpec("y", 0.2, 0.0, 1.0, lower_open=False)),
        (Constraint("y >= x"),),
    )
)
def test_closed_constraints_are_drawn_with_their_ends(values):
    assert values["y"] >= values["x"]
    assert 0.0 < values["x"] < 1.0
