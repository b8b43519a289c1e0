"""``resolve_spec(config=...)``: a misspelt table is refused, as ``--config`` refuses it (F3).

Before, ``config={"simulaton": {"duration": 0.05}}`` was ignored without a word and the run used
the default 10 s; the CLI refused the same table in a TOML file.
"""

from __future__ import annotations

import pytest

import tdefx_pin as tp
from tdefx_pin.cli import main
from tdefx_pin.toml_files import SECTIONS

from .conftest import TWO_LINK


@pytest.mark.parametrize(
    ("table", "meant"),
    [("simulaton", "simulation"), ("controler", "controller"), ("scenaro", "scenario")],
)
def test_a_misspelt_config_table_is_refused_in_python_words(table, meant):
    with pytest.raises(tp.ConfigError) as err:
        tp.resolve_spec(TWO_LINK, config={table: {"duration": 0.05}})
    text = str(err.value)
    assert text.startswith(f"unknown config= table {table!r}. Did you mean {meant!r}?")
    assert "Valid choices: " + ", ".join(sorted(SECTIONS)) in text
    assert "--" not in text and "\n" not in text


def test_a_config_table_that_is_not_a_dict_and_a_config_that_is_not_tables_are_refused():
    with pytest.raises(tp.ConfigError, match=r"config= table 'simulation' must be a dict, got 5"):
        tp.resolve_spec(TWO_LINK, config={"simulation": 5})
    with pytest.raises(tp.ConfigError, match=r"config= takes a dict of tables .* got str 'x.toml'"):
        tp.resolve_spec(TWO_LINK, config="x.toml")


def test_a_misspelt_robot_key_names_config_not_the_flag():
    with pytest.raises(tp.ConfigError) as err:
        tp.resolve_spec(TWO_LINK, config={"robot": {"gravty": 9.81}})
    assert "config= [robot] key 'gravty'. Did you mean 'gravity'?" in str(err.value)
    assert "--config" not in str(err.value)


def test_the_right_tables_still_land():
    spec = tp.resolve_spec(TWO_LINK, config={"simulation": {"duration": 0.05},
                                             "controller": {"kappa1": 4.0}})  # fmt: skip
    assert spec.simulation.duration == 0.05
    assert dict(spec.controller_params)["kappa1"] == 4.0


def test_the_command_line_refuses_the_same_table_through_the_same_check(tmp_path, capsys):
    cfg = tmp_path / "typo.toml"
    cfg.write_text("[simulaton]\nduration = 0.05\n")
    assert main([str(TWO_LINK), "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "unknown section in typo.toml 'simulaton'. Did you mean 'simulation'?" in err
    assert not (tmp_path / "o").exists()
