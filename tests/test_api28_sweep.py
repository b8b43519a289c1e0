"""The sweep's Python API speaks Python: keyword arguments, never tdefx-sweep's flags (F6).

``parse_axis``, ``SweepSpec``, ``run_sweep`` and ``load_sweep`` said ``--vary``, ``--workers``,
``--out``, ``--resume`` and ``flags=``/``vary=`` keys from a notebook, raised raw
``AttributeError``/``TypeError`` for arguments of the wrong type, and refused a misspelt axis or
simulation key only per run once the sweep was planned. Now the spec is checked when it is
built and ``run_sweep``'s arguments before any folder is made.
"""

from __future__ import annotations

import re

import pytest

import tdefx_pin as tp
from tdefx_pin.settings import SimulationSettings
from tdefx_pin.sweep import SweepSpec, load_sweep, parse_axis, run_sweep
from tdefx_pin.sweep.cli import main as sweep_main
from tdefx_pin.wording import command_line_wording

from .conftest import TWO_LINK

FLAG = re.compile(r"(^|[\s(])--[a-z]")


def _refusal(call) -> str:
    with pytest.raises(tp.ConfigError) as err:
        call()
    text = str(err.value)
    assert not FLAG.search(text), text
    assert "\n" not in text
    return text


def _spec(**kw) -> SweepSpec:
    kw.setdefault("simulation", {"duration": 0.02})
    return SweepSpec(TWO_LINK, [parse_axis("initial_error_scale=0.5,1")], **kw)


def test_parse_axis_names_its_own_form_and_refuses_what_is_not_text():
    assert "parse_axis expects KEY=VALUES (e.g." in _refusal(lambda: parse_axis("alpha"))
    assert "axis 'alpha': need finite lo < hi" in _refusal(
        lambda: parse_axis("alpha=linspace:2:1:3"))  # fmt: skip
    assert "parse_axis takes text" in _refusal(lambda: parse_axis(5))
    with command_line_wording(), pytest.raises(tp.ConfigError, match="--vary expects KEY=VALUES"):
        parse_axis("alpha")


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        ({"axes": "alpha=1,2"}, "SweepSpec takes axes as a list of parse_axis(...) axes"),
        ({"axes": [parse_axis("alpha=1")], "sets": ["alpha=1"]}, "SweepSpec takes sets as a dict"),
        ({"axes": [parse_axis("alpha=1")], "lock": "joint1"}, "takes lock as a list of joint"),
        ({"axes": [parse_axis("alpha=1")], "samples": 0}, "samples= must be an integer >= 1"),
        ({"axes": [parse_axis("alpha=1")], "seed": -1}, "seed= must be an integer >= 0"),
    ],
)
def test_a_sweep_spec_of_the_wrong_type_is_one_line_at_construction(kw, words):
    assert words in _refusal(lambda: SweepSpec(TWO_LINK, **kw))


def test_a_misspelt_simulation_key_is_refused_at_construction_among_simulation_keys_only():
    text = _refusal(lambda: _spec(simulation={"durtion": 0.05}))
    assert text.startswith("unknown simulation= key 'durtion'. Did you mean 'duration'?")
    listed = text.split("Valid choices: ")[1].split(", ")
    assert listed == sorted(set(SimulationSettings.__dataclass_fields__) - {"seed"})
    assert "seed= sets every run's seed" in _refusal(lambda: _spec(simulation={"seed": 3}))


def test_a_misspelt_axis_or_sets_key_is_refused_when_the_spec_is_built(tmp_path):
    axis = parse_axis("alpah=1,2")  # the key is checked where the controller is known
    text = _refusal(lambda: SweepSpec(TWO_LINK, [axis]))
    assert text.startswith("unknown axis key 'alpah'. Did you mean 'alpha'")
    assert "run r0000" not in text
    text = _refusal(lambda: _spec(sets={"kapa1": 4.0}))
    assert text.startswith("unknown sets= key 'kapa1'. Did you mean 'kappa1'")
    text = _refusal(lambda: SweepSpec(TWO_LINK, [parse_axis("alpha=1,2")], sets={"alpha": 3}))
    assert "'alpha' is both varied (an axis) and given by sets=" in text


def test_the_command_line_refuses_a_misspelt_axis_before_its_folder(tmp_path, capsys):
    out = tmp_path / "o"
    assert sweep_main([str(TWO_LINK), "--vary", "alpah=1,2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "unknown --vary key 'alpah'. Did you mean 'alpha'" in err and "run r0000" not in err
    assert not out.exists()


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        ({"workers": 0, "backend": "process"}, "workers= must be an integer >= 1"),
        ({"workers": "x", "backend": "process"}, "workers= must be an integer >= 1"),
        ({"workers": True, "backend": "process"}, "workers= must be an integer >= 1"),
        ({"scheduler": "tcp://x:1"}, "scheduler= is for backend='dask'"),
        ({"resume": "yes"}, "run_sweep takes resume as True or False"),
        ({"progress": 5}, "run_sweep takes progress as a callable"),
    ],
)
def test_run_sweep_arguments_are_checked_before_any_folder(tmp_path, kw, words):
    kw.setdefault("backend", "serial")
    out = tmp_path / "o"
    assert words in _refusal(lambda: run_sweep(_spec(), out, **kw))
    assert not out.exists()


def test_run_sweep_refuses_a_dict_and_a_path_that_is_no_path(tmp_path):
    text = _refusal(lambda: run_sweep({"robot": "two_link"}, tmp_path / "o", backend="serial"))
    assert "run_sweep takes a SweepSpec" in text and "SweepSpec(robot, axes" in text
    assert "run_sweep takes out as a folder path" in _refusal(
        lambda: run_sweep(_spec(), 5, backend="serial"))  # fmt: skip
    assert not (tmp_path / "o").exists()


def test_an_existing_sweep_folder_is_worded_for_python(tmp_path):
    out = tmp_path / "sw"
    run_sweep(_spec(), out, backend="serial")
    again = _refusal(lambda: run_sweep(_spec(), out, backend="serial"))
    assert "pass resume=True to continue it or choose another folder" in again
    other = _spec(seed=5)
    text = _refusal(lambda: run_sweep(other, out, backend="serial", resume=True))
    assert text.startswith(f"resume=True: {out} holds a sweep with a different 'seed'")
    with command_line_wording():  # the same checks under tdefx-sweep
        with pytest.raises(tp.ConfigError, match="pass --resume to continue it or choose "
                           "another --out"):  # fmt: skip
            run_sweep(_spec(), out, backend="serial")
    not_a_sweep = tmp_path / "csv"
    not_a_sweep.mkdir()
    (not_a_sweep / "summary.csv").write_text("a,b\n")
    assert "move it away or choose another folder" in _refusal(lambda: load_sweep(not_a_sweep))
