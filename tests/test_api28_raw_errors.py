"""Documented calls with common wrong arguments: one TdefxError line, no raw exception (F4).

Each of these raised a raw ``TypeError`` / ``AttributeError`` / ``KeyError`` (or Pinocchio's
C++ ``ValueError`` naming a file of its build tree), failed only later inside the run
(``TqdmProgress(bogus=1)``), or said something misleading (``TDEFxFSMC(0.5)`` as an unknown
``fractional_method``; ``CTC(model_error=-2)``'s unit ``-`` read as a minus sign).
"""

from __future__ import annotations

import io

import pytest

import tdefx_pin as tp
from tdefx_pin.bounds import fixed_time_bound

from .conftest import TWO_LINK


def _line(call) -> str:
    with pytest.raises(tp.TdefxError) as err:
        call()
    text = str(err.value)
    assert "\n" not in text and "--" not in text
    return text


def test_compare_refuses_one_law_and_names_with_what_to_pass_instead(two_link):
    one = _line(lambda: tp.compare(two_link, tp.TDEFxFSMC(), duration=0.02))
    assert "compare() takes a list of controllers" in one and "got one TDEFxFSMC" in one
    assert "compare(robot, [controller])" in one
    names = _line(lambda: tp.compare(two_link, ["tdc", "tdefxfsmc"], duration=0.02))
    assert "build them first, [tdefx_pin.make_controller('tdc'), " \
        "tdefx_pin.make_controller('tdefxfsmc')]" in names  # fmt: skip
    mixed = _line(lambda: tp.compare(two_link, [tp.TDC(), 5], duration=0.02))
    assert "got int 5 at position 1" in mixed
    assert "takes a list of Controller instances, got str" in _line(
        lambda: tp.compare(two_link, "tdc", duration=0.02))  # fmt: skip
    assert "at least one controller" in _line(lambda: tp.compare(two_link, []))


def test_poses_of_the_wrong_width_name_nq_not_a_pinocchio_file(two_link):
    text = _line(lambda: tp.simulate(two_link, tp.TDC(), duration=0.02, poses=[[1, 2, 3]]))
    assert text == ("poses= [0] has shape (3,), but two_link needs 2 coordinates (robot.nq) "
                    "per pose")  # fmt: skip
    assert "not finite" in _line(
        lambda: tp.resolve_spec(TWO_LINK, poses=[[0.1, 0.2], [0.0, float("nan")]]))  # fmt: skip
    assert "takes a list of configurations" in _line(lambda: tp.resolve_spec(TWO_LINK, poses=5))
    # right-width poses are taken: the proposal over one pose differs from the sampled one
    one = tp.resolve_spec(TWO_LINK, poses=[[0.0, 0.0]])
    assert one.model_sample.poses is not None and len(one.model_sample.poses) == 1


def test_progress_must_be_callable_before_the_run(two_link):
    text = _line(lambda: tp.simulate(two_link, tp.TDC(), duration=0.02, progress=5))
    assert text.startswith("simulate() takes progress as a callable")


def test_tqdm_progress_checks_its_keywords_at_construction():
    text = _line(lambda: tp.TqdmProgress(bogus=1))
    assert text.startswith("unknown tqdm argument of TqdmProgress 'bogus'.")
    assert "TqdmProgress sets desc= itself" in _line(lambda: tp.TqdmProgress(desc="x"))
    tp.TqdmProgress(file=io.StringIO(), disable=True, ncols=60)  # tqdm's own keywords: taken


def test_make_controller_and_fixed_time_bound_refuse_the_wrong_types():
    assert "make_controller takes a controller's name" in _line(lambda: tp.make_controller(5))
    text = _line(lambda: fixed_time_bound({}, n_dof=2))
    assert "params lacks k1, k2, kbar1" in text and "TDEFxFSMC().params" in text
    assert "takes params as a dict" in _line(lambda: fixed_time_bound(5, n_dof=2))
    assert "n_dof must be an integer >= 1" in _line(
        lambda: fixed_time_bound(tp.TDEFxFSMC().params, n_dof="2"))  # fmt: skip
    gains = dict(tp.TDEFxFSMC().params, k1="x")
    assert "needs a number for 'k1'" in _line(lambda: fixed_time_bound(gains, n_dof=2))
    assert fixed_time_bound(tp.TDEFxFSMC().params, n_dof=2).total > 0


def test_sets_given_as_one_string_is_refused_not_split_into_characters():
    text = _line(lambda: tp.resolve_spec(TWO_LINK, sets="alpha=0.5"))
    assert text == ("sets= takes a list of 'KEY=VALUE' items or a dict, got the text "
                    "'alpha=0.5': write sets=['alpha=0.5']")  # fmt: skip
    assert "flags= takes a dict" in _line(lambda: tp.resolve_spec(TWO_LINK, flags="x"))
    spec = tp.resolve_spec(TWO_LINK, sets=["alpha=0.5"])
    assert spec.controller_params["alpha"] == 0.5


@pytest.mark.parametrize("cls", [tp.TDEFxFSMC, tp.TDC, tp.CTC])
def test_a_positional_controller_argument_is_refused_as_such(cls):
    text = _line(lambda: cls(0.5))
    assert text.startswith(f"{cls.__name__} takes its parameters by keyword")
    assert "got the positional argument 0.5" in text and "fractional_method" not in text


def test_a_dimensionless_range_shows_no_minus_sign_for_its_unit():
    text = _line(lambda: tp.CTC(model_error=-2))
    assert "outside its valid range > -1 (relative error" in text


def test_plot_label_must_be_text(two_link):
    pytest.importorskip("matplotlib")
    run = tp.simulate(two_link, tp.TDC(), duration=0.02)
    assert "plot() takes label as text" in _line(lambda: run.plot(label=5))
