"""Declared parameters and constraints: one rule for validation, messages and test strategies."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import find, given
from hypothesis import strategies as st
from hypothesis.errors import NoSuchExample

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError, ParameterError
from tdefx_pin.parameters import Constraint, ParamSpec, per_joint, resolve_params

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


# --- ranges, values and lists: exact behaviour of ParamSpec ----------------------------------


@pytest.mark.parametrize(
    ("spec", "text"),
    [
        (ParamSpec("x", 0.5, 0.0, 1.0), "(0, 1)"),
        (ParamSpec("x", 0.5, 0.0, 1.0, lower_open=False), "[0, 1)"),
        (ParamSpec("x", 0.5, 0.0, 1.0, upper_open=False), "(0, 1]"),
        (ParamSpec("x", 0.5, 0.0, 1.0, lower_open=False, upper_open=False), "[0, 1]"),
        (ParamSpec("x", 0.5, 0.25, None), "> 0.25"),
        (ParamSpec("x", 0.5, 0.25, None, lower_open=False), ">= 0.25"),
        (ParamSpec("x", 0.5, None, 2.0), "< 2"),
        (ParamSpec("x", 0.5, None, 2.0, upper_open=False), "<= 2"),
        (ParamSpec("x", 0.5), "any finite number"),
    ],
)
def test_range_text(spec, text):
    assert spec.range_text() == text


@pytest.mark.parametrize(
    ("lower_open", "upper_open", "accepted"),
    [(True, True, (0.5,)), (False, True, (0.0, 0.5)), (True, False, (0.5, 1.0)),
     (False, False, (0.0, 0.5, 1.0))],
)  # fmt: skip
def test_ends_of_a_range_are_in_or_out_as_declared(lower_open, upper_open, accepted):
    spec = ParamSpec("x", 0.5, 0.0, 1.0, lower_open=lower_open, upper_open=upper_open)
    for v in (0.0, 0.5, 1.0, -1e-12, 1 + 1e-12):
        if v in accepted:
            assert spec.validate(v, "law") == v
        else:
            with pytest.raises(ParameterError, match=f"'x' = {v:g} is outside its valid range"):
                spec.validate(v, "law")


def test_one_sided_ranges():
    assert ParamSpec("x", 1.0, None, 2.0).validate(-1e9, "o") == -1e9
    with pytest.raises(ParameterError):
        ParamSpec("x", 1.0, None, 2.0).validate(2.0, "o")
    assert ParamSpec("x", 1.0, None, 2.0, upper_open=False).validate(2.0, "o") == 2.0
    assert ParamSpec("x", 1.0).validate(-3.5, "o") == -3.5
    for bad in (math.inf, -math.inf, math.nan):
        with pytest.raises(ParameterError):
            ParamSpec("x", 1.0).validate(bad, "o")


def test_values_lists_and_text():
    scalar = ParamSpec("g", 0.5, 0.0, 1.0, unit="s", doc="the g")
    joint = ParamSpec("a", 0.5, 0.0, None, per_joint=True)
    assert scalar.validate("0.25", "o") == 0.25
    assert isinstance(joint.validate(2, "o"), float)
    assert scalar.validate(np.float32(0.5), "o") == 0.5
    assert joint.validate([0.5, 0.7], "o") == (0.5, 0.7)
    assert joint.validate(np.array([0.5, 0.7]), "o") == (0.5, 0.7)
    assert joint.validate([0.5], "o") == (0.5,)  # a list stays a list
    assert joint.validate("0.5,0.7", "o") == (0.5, 0.7)
    assert joint.validate("[0.5, 0.7]", "o") == (0.5, 0.7)
    with pytest.raises(ParameterError, match="'g' takes one number, got a list"):
        scalar.validate([0.5, 0.6], "o")
    with pytest.raises(ParameterError, match="'a': empty list"):
        joint.validate([], "o")
    with pytest.raises(ParameterError, match="must be a number, got True"):
        joint.validate(True, "o")
    with pytest.raises(ParameterError, match="must be a number, got 'x'"):
        joint.validate([0.5, "x"], "o")
    with pytest.raises(ParameterError, match=r"valid range \(0, 1\) s \(the g\)"):
        scalar.validate(2.0, "o")
    with pytest.raises(ParameterError, match="'a' = -1 is outside"):
        joint.validate([0.5, -1.0], "o")
    with pytest.raises(ConfigError, match="not a number or a comma-separated list"):
        scalar.validate("fast", "o")


def test_resolve_params_merges_defaults_and_lists_valid_keys():
    assert resolve_params(SPECS, {}, "law") == {"a": 1.0, "b": 0.5}
    assert resolve_params(SPECS, {"b": "0.25"}, "law") == {"a": 1.0, "b": 0.25}
    with pytest.raises(ConfigError, match=r"unknown law parameter 'bb'\. Did you mean 'b'"):
        resolve_params(SPECS, {"bb": 1.0}, "law")


def test_per_joint_broadcasts_or_checks_the_length():
    np.testing.assert_array_equal(per_joint(0.5, 3, "a", "o"), [0.5, 0.5, 0.5])
    np.testing.assert_array_equal(per_joint((0.5,), 2, "a", "o"), [0.5, 0.5])
    np.testing.assert_array_equal(per_joint((1.0, 2.0), 2, "a", "o"), [1.0, 2.0])
    source = np.array([1.0, 2.0])
    out = per_joint(source, 2, "a", "o")
    out[0] = 9.0
    assert source[0] == 1.0  # a copy
    with pytest.raises(ParameterError, match="'a' has 3 values but the robot has 2 joints"):
        per_joint((1.0, 2.0, 3.0), 2, "a", "o")


def test_controller_accessors_type_the_parameters():
    """scalar() reads one number as a float; per_joint() broadcasts through per_joint."""
    ctrl = tp.TDENFTSMC(alpha=(0.5, 0.7), lambda1=3)
    assert ctrl.scalar("lambda1") == 3.0 and type(ctrl.scalar("lambda1")) is float
    np.testing.assert_array_equal(ctrl.per_joint("alpha", 2), [0.5, 0.7])
    np.testing.assert_array_equal(ctrl.per_joint("k1", 2), [1.0, 1.0])
    with pytest.raises(TypeError, match="'alpha' is per joint"):
        ctrl.scalar("alpha")
    with pytest.raises(ParameterError, match="'alpha' has 2 values but the robot has 3 joints"):
        ctrl.per_joint("alpha", 3)


_RANGE_IN_DOC = re.compile(r"(-?\d+(?:\.\d+)?) < \S+ < (-?\d+(?:\.\d+)?)")
_BOUND_IN_DOC = re.compile(r"^[^,]*? (>=|>) (-?\d+(?:\.\d+)?)(?:,|$)")


def _doc_range(doc):
    """The range a parameter's doc states, as (lower, upper, lower_open), or None."""
    both = _RANGE_IN_DOC.search(doc)
    if both:
        return float(both.group(1)), float(both.group(2)), True
    one = _BOUND_IN_DOC.search(doc)
    if one:
        return float(one.group(2)), None, one.group(1) == ">"
    return None


def test_every_declared_range_is_the_one_its_doc_states():
    """The docs are the paper's/law's conditions (e.g. "0 < ς1 < 1", "K1 > 0"): the declared
    bounds must say the same, so a changed bound (K1 >= 0.01, λ2 < 2.02) is caught."""
    checked = 0
    for name, cls in sorted(tp.CONTROLLERS.items()):
        for spec in cls.PARAMS:
            stated = _doc_range(spec.doc)
            if stated is None:
                continue
            lower, upper, lower_open = stated
            assert (spec.lower, spec.lower_open) == (lower, lower_open), (name, spec.name)
            if upper is not None:
                assert (spec.upper, spec.upper_open) == (upper, True), (name, spec.name)
            checked += 1
    assert checked >= 45, checked  # most parameters state their range


def _readme_baseline_defaults():
    """``{controller: {key: default}}`` from the guide's list of baseline parameters."""
    from .conftest import ROOT

    text = (ROOT / "docs" / "guide" / "controllers.md").read_text()
    block = text.split("Parameters (`--set key=value`", 1)[1].split("\n### ", 1)[0]
    out, current = {}, None
    for line in block.splitlines():
        head = re.match(r"- `([a-z-]+)`:", line)
        if head:
            current = out.setdefault(head.group(1), {})
            line = line[head.end() :]
        if current is None:
            continue
        for key, value in re.findall(r"`([a-z_0-9]+)`\s+(?:[^\s`\d−-]+\s+)?(-?\d[\d.e+-]*)", line):
            current[key] = float(value.rstrip("."))
    return out


def test_baseline_defaults_are_the_ones_the_guide_lists():
    listed = _readme_baseline_defaults()
    assert set(listed) == set(tp.CONTROLLERS) - {"tdefxfsmc"}
    for name, values in listed.items():
        declared = {s.name: s.default for s in tp.CONTROLLERS[name].PARAMS}
        assert values == declared, name


@pytest.mark.parametrize("name", ["ctc", "afxsmc", "aftfosmc"])
def test_model_error_above_minus_one(name):
    """nominal = (1 + model_error) x true: -1 would be a massless model."""
    tp.make_controller(name, model_error=-0.99)
    with pytest.raises(ParameterError, match="'model_error' = -1 is outside its valid range > -1"):
        tp.make_controller(name, model_error=-1.0)


def test_ranges_that_no_doc_states():
    """λ1 of tde-nftsmc is bounded by λ2 (> 1) only; the |ε| floor is any positive length."""
    tp.make_controller("tde-nftsmc", lambda1=1.005, lambda2=1.001)
    tp.make_controller("tdefxfsmc", error_floor=1e-12)
    with pytest.raises(ParameterError, match="'error_floor' = 0 is outside its valid range > 0"):
        tp.make_controller("tdefxfsmc", error_floor=0.0)
