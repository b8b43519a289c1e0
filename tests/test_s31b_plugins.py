"""Python-plugin controllers: their names, their folders, their imports, and the run's honesty.

* A plugin bearing a built-in's name (``name = "tdc"``) defined in the user's script
  (``__main__``) is known as ``myscript.py:Class`` (``Class`` without a file), as documented,
  everywhere a comparison names it (repr, DataFrame index, xarray coordinate, summary).
* Any controller name has a safe folder (``.``, ``..``, 300 characters, ``compare.csv``):
  ``Comparison.save`` writes it and ``Comparison.load`` finds it again.
* A controller file importing a module beside it names the folder to put on PYTHONPATH.
* A Python law that changes the plant's scenario rows and restores them before the end makes
  the run untrusted (the rows are compared after each of its calls, not only at the end).
"""

from __future__ import annotations

import inspect
import logging
import re
import types
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import tdefx_pin as tp
from tdefx_pin.compare import FOLDER_NAME_MAX, folder_names
from tdefx_pin.controllers.registry import controller_name
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.laws import TORQUE, EngineLaw


def _script_module(monkeypatch: pytest.MonkeyPatch, file: str | None) -> None:
    """Make ``__main__`` a user's script ``file`` (None: a notebook's, without a file)."""
    main = types.ModuleType("__main__")
    if file is not None:
        main.__file__ = file
    monkeypatch.setitem(__import__("sys").modules, "__main__", main)


def _script_class(name: str, cls_name: str = "MyTDC") -> type[tp.Controller]:
    """A subclass of TDC with ``name``, as if defined in the user's script."""
    return type(cls_name, (tp.TDC,), {"name": name, "__module__": "__main__",
                                      "__qualname__": cls_name})  # fmt: skip


@pytest.mark.parametrize(
    ("file", "label"),
    [("/home/me/work/myscript.py", "myscript.py:MyTDC"), (None, "MyTDC")],
)
def test_a_script_plugin_with_a_builtin_name_is_known_as_documented(
    monkeypatch: pytest.MonkeyPatch, file: str | None, label: str
) -> None:
    _script_module(monkeypatch, file)
    assert controller_name(_script_class("tdc")) == label


def test_a_notebook_class_named_like_a_builtin_keeps_its_module(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    _script_module(monkeypatch, None)  # class tdc(TDC): name = "tdc" -- never taken for tdc
    assert controller_name(_script_class("tdc", "tdc")) == "__main__:tdc"


def test_a_comparison_names_a_script_plugin_as_its_runs_do(
    monkeypatch: pytest.MonkeyPatch, two_link: tp.Robot, tmp_path
) -> None:
    _script_module(monkeypatch, "/home/me/myscript.py")
    cmp = tp.compare(two_link, [_script_class("tdc")(), tp.TDC()], "nominal", duration=0.01)
    names = ["myscript.py:MyTDC", "tdc"]
    assert list(cmp.results) == names
    assert cmp.results[names[0]].summary["controller"] == names[0]
    assert re.search(r"^  myscript\.py:MyTDC: status ok", repr(cmp), re.M)
    assert list(cmp.to_dataframe().index.get_level_values("controller").unique()) == names
    assert list(cmp.to_xarray().controller.values) == names
    out = cmp.save(tmp_path / "c")
    assert sorted(p.name for p in out.iterdir()) == ["compare.csv", "myscript.py_MyTDC", "tdc"]
    assert list(tp.Comparison.load(out).results) == names


def test_a_comparison_of_a_dot_and_a_300_character_name_saves_and_loads(
    two_link: tp.Robot, tmp_path
) -> None:
    long = "x" * 300
    laws = [type(f"Law{i}", (tp.TDC,), {"name": n})() for i, n in enumerate((".", long))]
    cmp = tp.compare(two_link, laws, "nominal", duration=0.01)
    assert list(cmp.results) == [".", long]
    out = cmp.save(tmp_path / "c")  # was: File exists (EEXIST) / File name too long
    folders = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert folders[0] == "_" and re.fullmatch(r"x{51}-[0-9a-f]{12}", folders[1])
    loaded = tp.Comparison.load(out)
    assert list(loaded.results) == [".", long]
    assert loaded.results[long].summary["controller"] == long


_PLAIN = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]*")


@given(st.lists(st.text(max_size=120), max_size=8))
def test_every_name_has_its_own_plain_bounded_folder(names: list[str]) -> None:
    folders = folder_names(names)
    assert list(folders) == list(dict.fromkeys(names))
    shown = list(folders.values())
    assert len({f.casefold() for f in shown}) == len(shown)  # also on a case-insensitive disk
    for f in shown:
        assert _PLAIN.fullmatch(f) and f not in {".", ".."}, f
        assert len(f) <= FOLDER_NAME_MAX + 4  # + a "-k" of a clash
        assert f.casefold() not in {"summary.json", "timeseries.npz", "compare.csv"}


@given(st.from_regex(r"[A-Za-z0-9_-][A-Za-z0-9_.-]{0,40}", fullmatch=True))
def test_a_plain_name_is_its_own_folder(name: str) -> None:
    if name.casefold() not in {"summary.json", "timeseries.npz", "compare.csv"}:
        assert folder_names([name]) == {name: name}  # folders of earlier versions still load


def test_names_that_meet_as_folders_stay_apart() -> None:
    long = "y" * 200
    assert folder_names(["a:b", "a_b", "TDC", "tdc", long, long + "z", "compare.csv"]) == {
        "a:b": "a_b", "a_b": "a_b-2", "TDC": "TDC", "tdc": "tdc-2",
        long: "y" * 51 + "-" + __import__("hashlib").sha256(long.encode()).hexdigest()[:12],
        long + "z": "y" * 51 + "-"
        + __import__("hashlib").sha256((long + "z").encode()).hexdigest()[:12],
        "compare.csv": "compare.csv-2",
    }  # fmt: skip


_NEEDS_SIBLING = """import numpy as np
import tdefx_pin as tp
import {module}


class NoAlpha(tp.Controller):
    name = "noalpha"

    def reset(self, n_dof, dt, horizon):
        self.n = n_dof

    def compute(self, meas, ref):
        return tp.ControlOutput(u=np.zeros(self.n))
"""


def test_a_controller_file_importing_its_neighbour_names_the_folder_and_imports_nothing(
    tmp_path,
) -> None:
    plug = tmp_path / "my plug"
    plug.mkdir()
    (plug / "noalpha.py").write_text(_NEEDS_SIBLING.format(module="s31b_sibling"))
    (plug / "s31b_sibling.py").write_text("raise SystemExit('the neighbour was imported')\n")
    path_before = list(__import__("sys").path)
    with pytest.raises(ConfigError) as err:
        tp.make_controller(f"{plug}/noalpha.py:NoAlpha")
    line = str(err.value)
    assert "\n" not in line
    assert line.endswith(
        f"No module named 's31b_sibling'; 's31b_sibling' is beside it in {str(plug)!r}, but a "
        f"controller file's folder is not searched: sys.path.insert(0, {str(plug)!r}) first "
        f"(or PYTHONPATH='{plug}')"
    )
    assert __import__("sys").path == path_before and "s31b_sibling" not in __import__("sys").modules


def test_a_controller_file_missing_a_module_elsewhere_says_install_or_path(tmp_path) -> None:
    (tmp_path / "noalpha.py").write_text(_NEEDS_SIBLING.format(module="s31b_nowhere.sub"))
    with pytest.raises(ConfigError, match=r"No module named 's31b_nowhere'; if 's31b_nowhere' is "
                       r"a module of yours, sys\.path\.insert\(0, FOLDER\) first \(FOLDER: the "
                       r"one holding it\), else install it$"):  # fmt: skip
        tp.make_controller(f"{tmp_path}/noalpha.py:NoAlpha")


def _edit_truth_rows(saved: dict[int, np.ndarray]) -> None:
    """Find the engine up the stack (as a plugin that reaches into it could) and zero its
    plant's scenario rows f̃, d̃ (kept in ``saved``), or put ``saved`` back if it holds them."""
    from tdefx_pin.engine import workspace as ws
    from tdefx_pin.engine.runner import Engine

    for info in inspect.stack():
        eng = info.frame.f_locals.get("self")
        if isinstance(eng, Engine):
            for row in (ws.VISC, ws.AMP, ws.DIST):
                if row in saved:
                    eng._views[row][:] = saved[row]
                else:
                    saved[row] = eng._views[row].copy()
                    eng._views[row][:] = 0.0
            return
    raise AssertionError("no engine up the stack")  # the test would test nothing


class _ZeroThenRestore(tp.Controller):
    """Runs the nominal plant for a few steps of an uncertain run: zeroes f̃ and d̃ in its call
    ``edits[0]`` (0: the first) and puts them back in its call ``edits[1]``, so at the end they
    are what they were."""

    name = "s31b-zero-then-restore"

    def __init__(self, edits: tuple[int, int] = (0, 3)) -> None:
        super().__init__()
        self.edits = edits

    def reset(self, n_dof, dt, horizon):
        self.n_dof, self.calls, self.saved = n_dof, 0, {}

    def _call(self) -> None:
        if self.calls in self.edits:
            _edit_truth_rows(self.saved)
        self.calls += 1

    def compute(self, meas, ref):
        self._call()
        return tp.ControlOutput(u=np.zeros(self.n_dof))


class _KernelZeroThenRestore(_ZeroThenRestore):
    """The same in a plugin's engine kernel (plain Python); its call 0 is the engine's warm-up
    call, before the first step."""

    name = "s31b-kernel-zero-then-restore"

    def engine_law(self):
        return EngineLaw(self._kernel, np.array([float(self.n_dof)]), TORQUE, False, False,
                         lambda b: {})  # fmt: skip

    def _kernel(self, buf, meas, out):
        self._call()
        out[:] = 0.0


_CAUSE = "the plant's scenario rows changed during the run: something outside the engine wrote them"


@pytest.mark.parametrize(
    ("law", "edits", "first"),
    [
        (_ZeroThenRestore, (0, 3), 0.0),
        (_ZeroThenRestore, (2, 5), 2e-4),
        (_KernelZeroThenRestore, (0, 1), 0.0),  # in the warm-up call, restored at step 0
        (_KernelZeroThenRestore, (3, 6), 2e-4),
    ],
)
def test_scenario_rows_changed_and_restored_within_the_run_make_it_untrusted(
    two_link: tp.Robot,
    law: type[_ZeroThenRestore],
    edits: tuple[int, int],
    first: float,
    caplog: pytest.LogCaptureFixture,
) -> None:
    with caplog.at_level(logging.WARNING, logger="tdefx_pin"):
        run = tp.simulate(two_link, law(edits), "uncertain", duration=0.01, seed=1)
    assert run.status == "untrusted" and run.summary["untrusted_cause"] == _CAUSE  # was: ok
    said = [r.getMessage() for r in caplog.records]
    assert (
        f"the plant's scenario rows were first changed by the controller's call at t = {first:g} s"
        in said
    )


class _Honest(_ZeroThenRestore):
    name = "s31b-honest"

    def compute(self, meas, ref):
        return tp.ControlOutput(u=np.zeros(self.n_dof))


def test_an_honest_python_law_stays_ok(two_link: tp.Robot) -> None:
    run = tp.simulate(two_link, _Honest(), "uncertain", duration=0.01, seed=1)
    assert run.status == "ok" and "untrusted_cause" not in run.summary


def _drawn_last(axis: Any, first: Any, second: Any) -> bool:
    """Whether matplotlib draws ``second`` after (on top of) ``first`` in ``axis``: it draws
    an Axes' children sorted by zorder, stably (Axes.draw)."""
    order = sorted(axis.get_children(), key=lambda artist: artist.get_zorder())
    return order.index(second) > order.index(first)


def test_the_truth_psi_is_drawn_thin_on_top_of_a_noisy_estimate(two_link: tp.Robot) -> None:
    pytest.importorskip("matplotlib")
    run = tp.simulate(two_link, tp.TDEFxFSMC(), "uncertain,noise", duration=1.2, seed=1)
    handle = run.plot(panels=("tde",))
    for col in range(2):
        axis, inset = handle.axes[0, col], handle.insets[0, col]
        assert inset is not None
        for where in (axis, inset):
            truth, estimate = where.lines[:2]  # drawn in this order: the legend's order
            np.testing.assert_array_equal(truth.get_ydata(), run.arrays["psi"][:, col])
            np.testing.assert_array_equal(estimate.get_ydata(), run.arrays["psi_hat"][:, col])
            assert truth.get_linestyle() == "-" and estimate.get_linestyle() == "--"
            assert _drawn_last(where, estimate, truth)  # was: under the estimate
            assert truth.get_linewidth() < estimate.get_linewidth()
        labels = [t.get_text() for t in axis.get_legend().get_texts()]
        assert labels == [r"$\Psi$ (truth, RNEA)", r"$\hat{\Psi}$ (tdefxfsmc)"]
