"""``TqdmProgress`` draws one bar per run, closed once, and no widget warning in a notebook."""

from __future__ import annotations

import io
import types
from typing import Any, ClassVar

import pytest
from tqdm.std import tqdm as text_tqdm

import tdefx_pin as tp
from tdefx_pin import progress as progress_module


class _Counted(text_tqdm):  # type: ignore[misc]
    made: ClassVar[list[Any]] = []

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        _Counted.made.append(self)


@pytest.fixture
def counted(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    _Counted.made = []
    monkeypatch.setattr(progress_module, "tqdm_class", lambda: _Counted)
    return _Counted.made


def test_a_run_draws_one_bar_that_ends_at_its_total(counted: list[Any]) -> None:
    robot = tp.load_robot("two_link")
    out = io.StringIO()
    bar = tp.TqdmProgress(delay=0, leave=True, file=out)
    tp.simulate(robot, tp.TDC(), "nominal", duration=0.05, progress=bar)
    assert len(counted) == 1 and counted[0].n == counted[0].total == 500
    assert "0/500" not in out.getvalue().rsplit("500/500", 1)[-1]  # no bar after the last
    tp.simulate(robot, tp.TDC(), "nominal", duration=0.02, progress=bar)  # the same object again
    assert len(counted) == 2 and counted[1].n == counted[1].total == 200


def test_a_stop_report_after_the_total_draws_nothing(counted: list[Any]) -> None:
    bar = tp.TqdmProgress(delay=0, file=io.StringIO())
    bar(tp.Progress("law", 10, 10, "step"))
    bar(tp.Progress("law", 10, 10, "step", stage="done"))
    assert len(counted) == 1
    bar(tp.Progress("law", 0, 10, "step", stage="preparing"))  # a new run of that task
    assert len(counted) == 2


def test_without_ipywidgets_the_bar_is_text(monkeypatch: pytest.MonkeyPatch) -> None:
    """tqdm.auto would warn "IProgress not found" into a notebook cell without ipywidgets."""
    monkeypatch.setattr(progress_module.importlib_util, "find_spec", lambda name: None)
    assert progress_module.tqdm_class() is text_tqdm
    fake = types.ModuleType("ipywidgets")
    fake.__spec__ = types.SimpleNamespace(name="ipywidgets")  # type: ignore[assignment]
    monkeypatch.setattr(progress_module.importlib_util, "find_spec", lambda name: fake.__spec__)
    from tqdm.auto import tqdm as auto_tqdm

    assert progress_module.tqdm_class() is auto_tqdm
