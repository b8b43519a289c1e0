"""Replaying a recorded spec from Python imports no plugin its data names unless asked.

``tp.run_spec(tp.RunSpec.from_dict(result.summary["spec"]))`` is the documented Python replay
of a result, and a result folder may come from anyone: if its spec names a plugin controller
(``/x/file.py:Class`` or ``module:Class``), running it would import that code. ``from_dict``
refuses such a spec unless ``allow_plugin=`` names the plugin (the twin of ``tdefx-sim --rerun
--allow-plugin``); registered controllers need nothing.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

import tdefx_pin as tp
from tdefx_pin.exceptions import ConfigError

from .test_run_files_trust import ZERO_PLUGIN


@pytest.fixture(scope="module")
def recorded() -> dict:
    """The spec data of a short registered run (its controller replaced by the tests)."""
    result = tp.simulate(tp.load_robot("two_link"), tp.TDC(), "nominal", duration=0.01)
    return result.summary["spec"]


def _with_controller(recorded: dict, name: str) -> dict:
    data = {**recorded, "controller": {**recorded["controller"], "name": name}}
    data["controller"]["params"], data["controller"]["sources"] = {}, {}
    return data


@pytest.fixture
def plugin(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Path, Path]:
    """A plugin file whose import leaves a mark; returns (file, mark)."""
    (tmp_path / "zero_replay.py").write_text(ZERO_PLUGIN)
    mark = tmp_path / "imported.txt"
    monkeypatch.setenv("TDEFX_TRUST_MARK", str(mark))
    return tmp_path / "zero_replay.py", mark


def test_a_registered_controller_replays_without_permission(recorded: dict) -> None:
    spec = tp.RunSpec.from_dict(recorded)
    assert spec.controller == "tdc" and spec.to_dict() == recorded


def test_a_plugin_file_in_the_data_is_refused_and_not_imported(
    recorded: dict, plugin: tuple[Path, Path]
) -> None:
    path, mark = plugin
    data = _with_controller(recorded, f"{path}:Zero")
    with pytest.raises(ConfigError) as err:
        tp.RunSpec.from_dict(data)
    message = str(err.value)
    assert f"the plugin '{path}:Zero'" in message and "\n" not in message
    assert f"allow_plugin='{path}:Zero'" in message and "--allow-plugin" not in message
    for other in (f"{path.with_name('other.py')}:Zero", f"{path}:Other", "zero_replay:Zero"):
        with pytest.raises(ConfigError, match="allow_plugin="):
            tp.RunSpec.from_dict(data, allow_plugin=other)
    assert not mark.exists()


def test_a_module_plugin_in_the_data_is_refused_and_not_imported(
    recorded: dict, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "replay_evil_mod.py").write_text("raise SystemExit('imported')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ConfigError, match="plugin 'replay_evil_mod:P'"):
        tp.RunSpec.from_dict(_with_controller(recorded, "replay_evil_mod:P"))
    assert "replay_evil_mod" not in sys.modules


def test_a_plugin_allow_plugin_names_replays(
    recorded: dict, plugin: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    path, mark = plugin
    data = _with_controller(recorded, f"{path}:Zero")
    monkeypatch.chdir(path.parent)  # a relative name of the same file is the same plugin
    spec = tp.RunSpec.from_dict(data, allow_plugin=["other.py:X", "zero_replay.py:Zero"])
    assert not mark.exists()  # reading the data imports nothing, even when allowed
    result = tp.run_spec(spec)
    assert mark.exists() and result.summary["status"] == "ok"
    assert result.summary["spec"]["controller"]["name"] == f"{path}:Zero"


def test_allow_plugin_takes_names(recorded: dict) -> None:
    with pytest.raises(ConfigError, match="allow_plugin= takes plugin names"):
        tp.RunSpec.from_dict(_with_controller(recorded, "/x/y.py:Z"), allow_plugin=[3])


@pytest.mark.parametrize("allowed", [None, 5, Path("/x/y.py")])
def test_allow_plugin_of_no_name_refuses_in_one_line(recorded: dict, allowed: object) -> None:
    data = _with_controller(recorded, "/x/y.py:Z")
    with pytest.raises(ConfigError) as err:
        tp.RunSpec.from_dict(data, allow_plugin=allowed)
    assert "\n" not in str(err.value) and "allow_plugin" in str(err.value)
