"""Matplotlib figures of results, in the spirit of the paper's Figures 3–16 (public API).

matplotlib is an optional extra (``pip install 'tdefx-pin[plot]'``) and is imported lazily.
Without ``ax`` a function makes its figure through pyplot (``plt.figure``, as python-control
and pandas do), so the matplotlib habits work: ``result.plot(); plt.savefig("x.png")``,
``plt.show()`` in a script, and a notebook's inline backend shows the figure at the end of the
cell even when the handle is assigned (``p = result.plot()``). With ``ax`` (an Axes, or an
array of them; ``axes=`` is the same) it draws into the caller's Axes (e.g. from
``plt.subplots(len(panels), n_joints)``). Either way it returns a :class:`ResultPlot`: the
figure, the grid of Axes, the lines drawn per Axes, the zoom insets and the legend. It never
calls ``show()``; ``plot.savefig("file.png")`` saves it. Inside :func:`headless_figures`
(what ``tdefx-sim --plot`` uses) the figure is a bare :class:`matplotlib.figure.Figure`:
no pyplot, no GUI backend, nothing to close.

Overlays: plotting another result into the Axes of an earlier plot (``ax=plot.axes``) adds
its lines to the same zoom inset of each Axes (one inset per Axes, rescaled to every line it
holds) and its entry to the same legend; every handle's ``legend``, ``lines`` and ``insets``
are read live from the figure, so the earlier handle sees the overlay too, and the title of
a figure of ours stops naming one law once it holds several. ``label=`` names a result in
the legend (default: its controller); a label already on the Axes gets a number, so every
result has its own entry. The ``q`` panel draws one ``"reference"`` for the results that
track the same one (the same samples, to rounding); a result whose reference differs from
every one drawn on the Axes (another arm's, another trajectory) gets its own, dashed in its
colour and labelled ``"reference (<its label>)"``, and the title names every robot and
scenario of the figure (``two_link / double_pendulum: ...``), never one for runs of two.
An overlay draws the same panels of the same joints: Axes that an earlier plot drew with
another panel, joint name or unit are refused (:class:`~tdefx_pin.exceptions.ParameterError`),
since its curves would be relabelled; runs of two arms share Axes when their joints have the
same names and units.

Joints: ``joints=["joint2"]`` by name, ``joints=[1]`` by index (from 0), or one of either; an
unknown name raises :class:`~tdefx_pin.exceptions.ParameterError` with the close matches.
By default every joint up to :data:`MAX_DEFAULT_JOINTS`; a wider arm shows its first ones,
with a warning naming ``joints=`` (a 48-joint arm would be a figure 250 inches wide), and the
columns narrow so that the figure stays within :data:`MAX_WIDTH` inches.

Layout: one column per joint; one row per panel of :data:`PANELS`, in the order asked:

- ``"q"``: joint position q and the reference q_d [rad or m]; a continuous joint's is its angle
  ``atan2(sin, cos)`` in (-π, π] [rad], as ``to_xarray().q`` gives it;
- ``"error"``: tracking error ε = q ⊖ q_d;
- ``"u"``: the applied torque (force for a prismatic joint);
- ``"tde"``: Ψ (truth by RNEA; thin, solid, on top) and Ψ̂ (the controller's TDE; dashed) for
  one run, ``|Ψ − Ψ̂|`` (log scale) of every estimating controller in a comparison;
- ``"s"``: the controller's sliding variable S, where it has one.

The default is :data:`DEFAULT_PANELS` (``q``, ``error``, ``u``, ``tde``). The error, torque, Ψ
and S panels carry an inset zoomed on the "after transient" window, where the interesting part
lives once a large initial error has been removed.

Example::

    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, sharex=True)
    first = result.plot(panels=("error", "u"), ax=axes)
    other.plot(panels=("error", "u"), ax=first.axes, label="alpha = 0.5")  # overlaid
    first.lines[0, 1]  # the error lines of joint 2 (both results)
"""

from __future__ import annotations

import contextlib
import contextvars
import io
import logging
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .controllers.registry import CONTROLLERS
from .exceptions import MissingExtraError, ParameterError, unknown_choice
from .frames import joint_position
from .metric_table import estimate_scored_in
from .wording import command_line

if TYPE_CHECKING:
    from .result import SimulationResult

__all__ = [
    "DEFAULT_PANELS",
    "PANELS",
    "Joints",
    "ResultPlot",
    "headless_figures",
    "plot_comparison",
    "plot_result",
    "plot_tde",
]

#: Joints to plot: names (``"joint2"``) or indices from 0, one or a sequence of them.
Joints = str | int | Sequence[str | int] | None
_INSET_GID = "tdefx_pin.zoom"
_LEGEND_GID = "tdefx_pin.legend"
_TITLE_ATTR = "_tdefx_pin_title"  # (suptitle Text, (robot, scenario, dt) of each run) on ours
_SHOWS_ATTR = "_tdefx_pin_shows"  # (panel, joint name, unit) an Axes of ours shows
_HEADLESS: contextvars.ContextVar[bool] = contextvars.ContextVar(
    "tdefx_pin_headless", default=False
)

#: Every panel row a figure can have.
PANELS: tuple[str, ...] = ("q", "error", "u", "tde", "s")
#: The rows drawn when none are asked for.
DEFAULT_PANELS: tuple[str, ...] = ("q", "error", "u", "tde")

#: Colours of the registered controllers, in :data:`tdefx_pin.controllers.CONTROLLERS` order;
#: any other controller (a plugin, one registered beyond the palette) takes a spare.
#: zorder of the truth Ψ in the TDE panel: above the estimates (matplotlib's lines: 2), so
#: a noisy run's Ψ̂ (dashed, wider) cannot hide it.
TRUTH_ZORDER = 2.5
_PALETTE = ("tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange", "tab:gray")
_COLORS = dict(zip(CONTROLLERS, _PALETTE, strict=False))
_SPARE = ("tab:brown", "tab:pink", "tab:olive", "tab:cyan")


@dataclass(repr=False)
class ResultPlot:
    """What a plot drew (as python-control's ``ControlPlot``): figure, Axes, lines, legend.

    ``lines``, ``insets`` and ``legend`` are read from the figure when asked, so a handle
    stays true after another result is overlaid into its Axes. In a notebook the inline
    backend shows a pyplot figure at the end of the cell; a handle of a figure outside
    pyplot (one made inside :func:`headless_figures`, or drawn into such Axes) shows itself
    (``_repr_png_``). :meth:`savefig` saves it.

    Attributes:
        figure: The matplotlib ``Figure`` (the caller's when ``ax`` was given).
        axes: The main Axes, an array ``[panel row, joint column]``.
        panels: The panel of each row (see :data:`PANELS`).
        joints: The joint index (from 0) of each column.

    Its properties: ``lines`` (same shape as ``axes``: the list of ``Line2D`` on each main
    Axes, every result drawn into it so far, the references included; not the insets'
    copies), ``insets`` (the zoom inset of each Axes, or ``None``) and ``legend`` (the
    results' legend: a figure legend on a figure of our own, else one in the first Axes).
    """

    figure: Any
    axes: Any
    panels: tuple[str, ...]
    joints: tuple[int, ...]

    @property
    def lines(self) -> Any:
        """The ``Line2D`` list of each main Axes, as they are now."""
        lines = np.empty(self.axes.shape, dtype=object)
        for index, axis in np.ndenumerate(self.axes):
            lines[index] = list(axis.lines)
        return lines

    @property
    def insets(self) -> Any:
        """The zoom inset of each main Axes (``None`` where it has none)."""
        insets = np.empty(self.axes.shape, dtype=object)
        for index, axis in np.ndenumerate(self.axes):
            insets[index] = _existing_inset(axis)
        return insets

    @property
    def legend(self) -> Any:
        """The results' legend now on the figure (after an overlay: the rebuilt one), or None."""
        return _our_legend(self.figure, self.axes)

    def savefig(self, fname: Any, **kwargs: Any) -> None:
        """``figure.savefig(fname, **kwargs)``."""
        self.figure.savefig(fname, **kwargs)

    def __repr__(self) -> str:
        return (f"<ResultPlot: panels {', '.join(self.panels)}; joints "
                f"{', '.join(str(j) for j in self.joints)}>")  # fmt: skip

    def _repr_png_(self) -> bytes | None:
        if _shown_by_pyplot(self.figure):
            return None  # the inline backend shows it once at the end of the cell
        buffer = io.BytesIO()
        self.figure.savefig(buffer, format="png", dpi=90)
        return buffer.getvalue()


@contextlib.contextmanager
def headless_figures() -> Iterator[None]:
    """Within this block, plots without ``ax`` build a bare ``Figure``: no pyplot, no GUI.

    For saving figures in a program with no display (``tdefx-sim --plot`` uses it): the
    figure is never registered with pyplot, so nothing has to be closed and no backend is
    chosen.
    """
    token = _HEADLESS.set(True)
    try:
        yield
    finally:
        _HEADLESS.reset(token)


def _shown_by_pyplot(figure: Any) -> bool:
    """Whether a notebook's inline backend will show ``figure`` (a live pyplot figure there)."""
    import sys

    pyplot = sys.modules.get("matplotlib.pyplot")
    if pyplot is None or not pyplot.fignum_exists(getattr(figure, "number", -1)):
        return False
    return "inline" in str(pyplot.get_backend()).lower()


def _our_legend(fig: Any, grid: Any) -> Any:
    """The legend :func:`_legend` put on ``fig`` (or its first Axes), if there is one now."""
    for legend in (*fig.legends, grid[0, 0].get_legend()):
        if legend is not None and legend.get_gid() == _LEGEND_GID:
            return legend
    return None


def _grid_of(ax: Any, rows: int, cols: int) -> Any:
    """The caller's Axes (one, or an array of any shape) as a rows x cols array.

    Raises:
        ParameterError: Something that is not a matplotlib Axes, or another number of them.
    """
    grid = np.asarray(ax, dtype=object)
    wrong = [a for a in grid.flat if not _is_axes(a)]
    if wrong:
        what = f"{type(wrong[0]).__name__} {wrong[0]!r}"
        raise ParameterError(
            f"ax= (or axes=) takes matplotlib Axes, one or an array of them (e.g. "
            f"plt.subplots({rows}, {cols})[1] for {rows} panel rows x {cols} joint columns, or "
            f"an earlier plot's .axes), not {what[:80]}"
        )
    if grid.size != rows * cols:
        raise ParameterError(
            f"ax has {grid.size} Axes but the figure needs {rows} panel rows x {cols} "
            f"joint columns = {rows * cols}; pass that many (e.g. plt.subplots({rows}, {cols})) "
            "or choose panels= and joints= to fit"
        )
    return grid.reshape(rows, cols)


def _is_axes(obj: Any) -> bool:
    """Whether ``obj`` is a matplotlib Axes (False without matplotlib: nothing can be one)."""
    try:
        from matplotlib.axes import Axes
    except ImportError:
        return False
    return isinstance(obj, Axes)


def _figure(rows: int, cols: int, axes: Any = None) -> tuple[Any, Any, bool]:
    """(figure, 2-D array of Axes, whether the figure is ours) for a rows x cols grid."""
    if axes is not None:
        grid = _grid_of(axes, rows, cols)
        return grid[0, 0].figure, grid, False
    size = (min(5.2, (MAX_WIDTH - 0.6) / cols) * cols + 0.6, 2.6 * rows + 0.8)
    try:
        if _HEADLESS.get():
            from matplotlib.figure import Figure

            fig = Figure(figsize=size, layout="constrained")
        else:
            import matplotlib.pyplot as plt

            fig = plt.figure(figsize=size, layout="constrained")
    except ImportError as exc:
        raise MissingExtraError(
            "plotting needs matplotlib, which is not installed: pip install 'tdefx-pin[plot]'"
        ) from exc
    grid = np.atleast_2d(fig.subplots(rows, cols, sharex=True, squeeze=False))
    return fig, grid, True


def _colors(names: Sequence[str], taken: Sequence[str] = ()) -> dict[str, str]:
    """A colour per result: its controller's, unless an earlier plot on the Axes has it."""
    used = set(taken)
    spare = iter(c for c in (*_COLORS.values(), *_SPARE) * (2 + len(names)) if c not in used)
    colors = {}
    for n in names:
        base = _COLORS.get(n.split(" ")[0])
        colors[n] = base if base is not None and base not in used else next(spare)
        used.add(colors[n])
    return colors


def _window(result: SimulationResult) -> float:
    return float(result.metrics.get("transient_window_s", [1.0])[0])


def _existing_inset(ax: Any) -> Any:
    """The zoom inset an earlier plot put on ``ax``, if any."""
    return next((c for c in ax.child_axes if c.get_gid() == _INSET_GID), None)


def _inset(ax: Any, t0: float, t_end: float) -> Any:
    """The inset over the upper right of ``ax`` for t >= t0 (None if there is no such range).

    An earlier plot's inset on ``ax`` is reused (an overlay shares it), its window widened.
    """
    inset = _existing_inset(ax)
    if inset is not None:
        lo, hi = inset.get_xlim()
        inset.set_xlim(min(lo, t0), max(hi, t_end))
        return inset
    if not t_end > t0:
        return None
    inset = ax.inset_axes((0.42, 0.42, 0.55, 0.52))
    inset.set_gid(_INSET_GID)
    inset.set_xlim(t0, t_end)
    inset.tick_params(labelsize="x-small")
    inset.grid(True, alpha=0.3)
    # at the right: the y offset text ("1e-5") sits at the left of the same edge, and a centred
    # title that meets it is lifted into the host Axes' title
    inset.set_title(f"t ≥ {t0:g} s", fontsize="small", pad=2, loc="right")
    return inset


def _autoscale_late(inset: Any, t0: float) -> None:
    """The inset's y range: every line it holds (of every overlaid result) over t >= t0."""
    t0 = min(t0, inset.get_xlim()[0])
    series = [(np.asarray(ln.get_xdata()), np.asarray(ln.get_ydata())) for ln in inset.lines]
    late = [y[t >= t0] for t, y in series]
    values = [v[np.isfinite(v)] for v in late]  # a law's steps without Ψ̂ are NaN
    values = [v for v in values if v.size]
    if not values:
        return
    lo = min(float(np.min(v)) for v in values)
    hi = max(float(np.max(v)) for v in values)
    pad = 0.08 * (hi - lo) if hi > lo else max(abs(hi), 1e-12)
    inset.set_ylim(lo - pad, hi + pad)


def _clip_outlier(ax: Any, series: list[tuple[np.ndarray, np.ndarray]], names: list[str]) -> None:
    """If one run's peak is > 10x every other's, scale the axes to the others and say so."""
    peaks = [float(np.max(np.abs(y))) if len(y) else 0.0 for _, y in series]
    order = np.argsort(peaks)
    top, second = int(order[-1]), int(order[-2])
    if not peaks[top] > 10.0 * peaks[second] > 0:
        return
    rest = [y for i, (_, y) in enumerate(series) if i != top and len(y)]
    lo, hi = min(float(np.min(y)) for y in rest), max(float(np.max(y)) for y in rest)
    pad = 0.08 * (hi - lo)
    ax.set_ylim(lo - pad, hi + pad)
    t, y = series[top]
    k = int(np.argmax(np.abs(y)))
    ax.text(0.02, 0.04, f"{names[top]} off scale: peak {y[k]:.3g} N·m at t = {t[k]:.3g} s",
            transform=ax.transAxes, fontsize="x-small", color="0.3")  # fmt: skip


def _panel_names(panels: Any) -> tuple[str, ...]:
    """``panels=`` as a tuple of panel names: one name alone is one row (``panels="error"``)."""
    if isinstance(panels, str):
        panels = (panels,)
    try:
        asked = tuple(panels)
    except TypeError:
        raise ParameterError(
            f"panels={panels!r} is not a panel name or a list of them; give e.g. "
            f"panels=('q', 'error') (any of {', '.join(PANELS)})"
        ) from None
    if not asked:
        raise ParameterError(f"panels= is empty: give one or more of {', '.join(PANELS)}")
    for p in asked:
        if not isinstance(p, str) or p not in PANELS:
            raise ParameterError(unknown_choice("panel", str(p), PANELS))
    return asked


#: The most joints a plot shows when ``joints=`` is not given (one column each).
MAX_DEFAULT_JOINTS = 8
#: The widest figure of ours [in]; with many joints the columns narrow to fit.
MAX_WIDTH = 24.0
log = logging.getLogger(__name__)


def _joint_names(result: SimulationResult, joints: Joints) -> list[tuple[int, str]]:
    """(index, column title) of each joint asked for, by name or index.

    By default all of them, up to :data:`MAX_DEFAULT_JOINTS` (the first ones, with a warning).
    """
    names = result.summary.get("joint_names") or [
        f"joint{j + 1}" for j in range(result.arrays["u"].shape[1])
    ]
    if joints is None:
        chosen: list[int] = list(range(min(len(names), MAX_DEFAULT_JOINTS)))
        if len(names) > MAX_DEFAULT_JOINTS:
            upto = min(len(names), 2 * MAX_DEFAULT_JOINTS)
            others = f"joints=range({MAX_DEFAULT_JOINTS}, {upto})"
            how = (f"in Python, SimulationResult.load(DIR).plot({others}) draws others"
                   if command_line() else f"joints= chooses others (e.g. {others})")  # fmt: skip
            log.warning("plotting the first %d of the %d joints; %s", MAX_DEFAULT_JOINTS,
                        len(names), how)  # fmt: skip
    else:
        try:
            asked = [joints] if isinstance(joints, (str, int, np.integer)) else list(joints)
        except TypeError:
            raise ParameterError(
                f"joints={joints!r} is not a joint name, an index or a list of them; give "
                f"e.g. joints=[{names[0]!r}] or joints=[0], or None for all"
            ) from None
        if not asked:
            raise ParameterError(
                f"joints= is empty: give one or more joints (by name, e.g. {names[0]!r}, or "
                "index from 0), or None for all of them"
            )
        chosen = [_joint_index(j, names) for j in asked]
    return [(j, f"{names[j]} (j{j + 1})") for j in chosen]


def _joint_index(joint: Any, names: Sequence[str]) -> int:
    """Index of ``joint``, a name of ``names`` or an index from 0 (a negative one from the end)."""
    if isinstance(joint, str):
        if joint not in names:
            raise ParameterError(f"joints: {unknown_choice('joint', joint, names)}")
        return list(names).index(joint)
    if isinstance(joint, (int, np.integer)) and not isinstance(joint, bool):
        if -len(names) <= joint < len(names):
            return int(joint) % len(names)
        raise ParameterError(
            f"joints: index {joint} is out of range: the arm has {len(names)} joints, "
            f"0 to {len(names) - 1} ({', '.join(names)})"
        )
    raise ParameterError(
        f"joints: {joint!r} is neither a joint name nor an index; give names such as "
        f"{names[0]!r} or indices from 0"
    )


def plot_result(
    result: SimulationResult,
    joints: Joints = None,
    panels: Sequence[str] = DEFAULT_PANELS,
    t_max: float | None = None,
    *,
    ax: Any = None,
    axes: Any = None,
    label: str | None = None,
) -> ResultPlot:
    """One run, one column per joint, one row per panel (see the module docstring).

    Args:
        result: A finished run.
        joints: Joints to show, by name or index from 0 (default: all).
        panels: Which rows, any of :data:`PANELS`, in order (default :data:`DEFAULT_PANELS`).
        t_max: Right end of the main panels' time axis [s] (default: the whole run).
        ax: Draw into these Axes (one Axes, or ``len(panels) x len(joints)`` of them in any
            array shape, e.g. an earlier plot's ``axes`` to overlay) instead of a new figure.
        axes: The same as ``ax``.
        label: The run's name in the legend (default: its controller).

    Returns:
        The :class:`ResultPlot` (figure, Axes, lines, insets, legend).

    Raises:
        ParameterError: An unknown panel or joint, ``ax`` with the wrong number of Axes, or
            a ``label`` that is not text.
    """
    if label is not None and not isinstance(label, str):
        raise ParameterError(f"plot() takes label as text (the run's name in the legend), "
                             f"got {type(label).__name__} {label!r:.60}")  # fmt: skip
    name = label or str(result.summary.get("controller", "run"))
    return plot_comparison({name: result}, joints, panels, single=True, t_max=t_max, ax=ax,
                           axes=axes)  # fmt: skip


def plot_tde(
    result: SimulationResult,
    joints: Joints = None,
    t_max: float | None = None,
    *,
    ax: Any = None,
    axes: Any = None,
    label: str | None = None,
) -> ResultPlot:
    """Ψ (truth by RNEA) vs Ψ̂ (the controller's TDE) per joint (the paper's Figures 15–16).

    Arguments and result as :func:`plot_result` with ``panels=("tde",)``.
    """
    return plot_result(result, joints, panels=("tde",), t_max=t_max, ax=ax, axes=axes,
                       label=label)  # fmt: skip


def plot_comparison(
    results: Mapping[str, SimulationResult],
    joints: Joints = None,
    panels: Sequence[str] = DEFAULT_PANELS,
    *,
    single: bool = False,
    title: str | None = None,
    t_max: float | None = None,
    ax: Any = None,
    axes: Any = None,
) -> ResultPlot:
    """Several runs of the same set-up overlaid, one colour per controller.

    The ``tde`` row shows Ψ and Ψ̂ for a single run, and ``|Ψ − Ψ̂|`` (log scale) of every
    controller that makes an estimate when there are several.

    Args:
        results: Runs by legend label, e.g. ``Comparison.results`` (by controller).
        joints: Joints to show, by name or index from 0 (default: all).
        panels: Which rows, any of :data:`PANELS`, in order.
        single: Draw Ψ and Ψ̂ in the ``tde`` row (default when there is one result).
        title: Figure title (default: robot and scenario).
        t_max: Right end of the main panels' time axis [s] (default: the whole run); the
            insets always show the whole "after transient" window.
        ax: Draw into these Axes (one, or ``len(panels) x len(joints)`` of them) instead of a
            new figure; the figure's title is then left to the caller and the legend goes
            into the first Axes (or replaces the figure legend of the plot that made them).
        axes: The same as ``ax``.

    Returns:
        The :class:`ResultPlot` (figure, Axes, lines, insets, legend).

    Raises:
        ParameterError: No result or no logged row, an unknown panel or joint, ``t_max`` not a
            number of seconds > 0, ``ax`` with the wrong number of Axes, or both ``ax`` and
            ``axes``.
    """
    if not results:
        raise ParameterError("nothing to plot: no results")
    if not any(len(r.arrays["t"]) for r in results.values()):
        raise ParameterError("nothing to plot: the run logged no rows (it ended before its first)")
    if ax is not None and axes is not None:
        raise ParameterError("give ax= or axes= (the same thing), not both")
    panels = _panel_names(panels)
    _check_t_max(t_max)
    first = next(iter(results.values()))
    cols = _joint_names(first, joints)
    shows = _what_each_axes_shows(results, panels, cols)  # before a figure exists to leak
    fig, grid, own = _figure(len(panels), len(cols), ax if ax is not None else axes)
    _check_overlay(grid, shows)
    results = _unique_labels(results, grid)
    colors = _colors(list(results), _colors_on(grid))
    t0 = _window(first)
    t_end = float(max(r.arrays["t"][-1] for r in results.values() if len(r.arrays["t"])))
    single = single or len(results) == 1
    for c, (j, joint_label) in enumerate(cols):
        for r, panel in enumerate(panels):
            axis = grid[r, c]
            _draw(axis, panel, results, colors, j, t0, t_end, single)
            axis.grid(True, alpha=0.3)
            if r == 0 and getattr(axis, _SHOWS_ATTR, None) is None:
                axis.set_title(joint_label, fontsize="medium")
            setattr(axis, _SHOWS_ATTR, shows[r][c])
        grid[-1, c].set_xlabel("t [s]")
    if t_max is not None:
        for axis in grid.flat:
            axis.set_xlim(0.0, t_max)
    _legend(fig, grid, own, single and panels[0] in ("tde", "s"))
    _title(fig, own, title, list(results.values()), list(results))
    return ResultPlot(fig, grid, tuple(panels), tuple(j for j, _ in cols))


def _shown(result: SimulationResult, panel: str, j: int) -> tuple[str, str, str]:
    """(panel, joint name, unit of the panel's y axis) that ``panel`` of joint ``j`` shows."""
    names = result.summary.get("joint_names") or []
    name = str(names[j]) if j < len(names) else f"joint{j + 1}"
    return panel, name, _panel_unit(panel, *_units(result, j))


def _panel_unit(panel: str, x_unit: str, f_unit: str) -> str:
    """The unit of ``panel``'s y axis for a joint in ``x_unit`` driven in ``f_unit`` ("": none).

    The one source of it: the axis label (:func:`_panel_label`) and the overlay check
    (:func:`_shown`) both read it here.
    """
    return {"q": x_unit, "error": x_unit, "u": f_unit, "tde": f"{x_unit}/s²", "s": ""}[panel]


def _panel_label(panel: str, x_unit: str, f_unit: str, single: bool) -> str:
    """The y-axis label of ``panel``, e.g. ``"torque u [N·m]"`` (its unit: :func:`_panel_unit`).

    ``single``: the ``tde`` row shows Ψ and Ψ̂ of one run, else ``|Ψ − Ψ̂|`` of each.
    """
    what = {
        "q": "position q",
        "error": "tracking error ε",
        "u": f"{'force' if f_unit == 'N' else 'torque'} u",
        "tde": r"$\Psi$, $\hat{\Psi}$" if single else r"TDE error $|\Psi - \hat{\Psi}|$",
        "s": "sliding variable S",
    }[panel]
    unit = _panel_unit(panel, x_unit, f_unit)
    return f"{what} [{unit}]" if unit else what


def _describe(shows: tuple[str, str, str]) -> str:
    panel, name, unit = shows
    return f"panel {panel!r} of {name}" + (f" [{unit}]" if unit else "")


def _what_each_axes_shows(
    results: Mapping[str, SimulationResult],
    panels: Sequence[str],
    cols: Sequence[tuple[int, str]],
) -> list[list[tuple[str, str, str]]]:
    """What each Axes of the grid will show, ``[row][column]``; every result must agree.

    Raises:
        ParameterError: A result whose joint at a column has another name or unit than the
            first result's (runs of two arms whose joints differ cannot share one column).
    """
    labels, runs = list(results), list(results.values())
    shows = [[_shown(runs[0], panel, j) for j, _ in cols] for panel in panels]
    for label, run in zip(labels[1:], runs[1:], strict=True):
        width = run.arrays["u"].shape[1]
        for r, panel in enumerate(panels):
            for c, (j, _) in enumerate(cols):
                other = _shown(run, panel, j) if j < width else (panel, f"no joint {j}", "")
                if other != shows[r][c]:
                    raise ParameterError(
                        f"the results do not show the same joints: {labels[0]!r} draws "
                        f"{_describe(shows[r][c])}, {label!r} {_describe(other)}; plot runs "
                        "of arms whose joints differ into separate figures"
                    )
    return shows


def _check_overlay(grid: Any, shows: list[list[tuple[str, str, str]]]) -> None:
    """Refuse to draw into Axes of an earlier plot that show another panel, joint or unit.

    The earlier curves would be shown under this plot's joint name and unit (a rad error
    under "torque u [N·m]", one arm's joint1 titled as another arm's slide).

    Raises:
        ParameterError: Naming what the Axes hold, what this plot draws, and the fix.
    """
    for (r, c), axis in np.ndenumerate(grid):
        held = getattr(axis, _SHOWS_ATTR, None)
        if held is not None and tuple(held) != shows[r][c]:
            raise ParameterError(
                f"ax= holds {_describe(tuple(held))}; this plot draws "
                f"{_describe(shows[r][c])}: overlay with the same panels= and joints= as the "
                "plot that drew them (joints of the same names and units), or draw into new "
                "Axes (no ax=)"
            )


def _check_t_max(t_max: Any) -> None:
    """Refuse a ``t_max`` that is not a finite number of seconds > 0 (None: the whole run).

    A time beyond the run's end is allowed: the axes of runs of different lengths then match.

    Raises:
        ParameterError: Naming ``t_max`` and what it takes.
    """
    if t_max is None:
        return
    number = isinstance(t_max, (int, float, np.integer, np.floating)) and not isinstance(
        t_max, (bool, np.bool_)
    )
    if not number or not math.isfinite(float(t_max)) or float(t_max) <= 0.0:
        raise ParameterError(
            f"plot() takes t_max as a number of seconds > 0 (the right end of the time axis), "
            f"got {t_max!r}"
        )


def _title(
    fig: Any, own: bool, title: str | None, runs: list[SimulationResult], labels: list[str]
) -> None:
    """The figure's title: robot and scenario, and the law when it shows one result.

    On a figure of ours that an overlay adds results to, the law is dropped from the title
    (the legend names every result), and a robot, scenario or dt of an added result that the
    title lacks is added to it (``two_link / double_pendulum: ...``): it never names one arm
    for runs of two; a caller's figure and a given ``title`` are left alone.
    """
    setups = [_setup(run) for run in runs]
    if own:
        base = _title_base(setups)
        text = title or (base + (f", {labels[0]}" if len(labels) == 1 else ""))
        artist = fig.suptitle(text, fontsize="medium")
        setattr(fig, _TITLE_ATTR, (artist, None if title else setups))
        return
    ours = getattr(fig, _TITLE_ATTR, None)
    if ours is not None and ours[1] is not None:
        setups = [*ours[1], *setups]
        setattr(fig, _TITLE_ATTR, (ours[0], setups))
        ours[0].set_text(_title_base(setups))


def _setup(run: SimulationResult) -> tuple[str, str, str]:
    """(robot, scenario, dt) of ``run`` as its figure's title writes them."""
    s = run.summary
    return str(s.get("robot", "")), str(s.get("scenario", "")), f"{s.get('dt', 0):g}"


def _title_base(setups: Sequence[tuple[str, str, str]]) -> str:
    """``"robot: scenario S, dt = D s"``; values that differ between runs joined by ``" / "``."""
    robot, scenario, dt = (" / ".join(dict.fromkeys(part)) for part in zip(*setups, strict=True))
    return f"{robot}: scenario {scenario}, dt = {dt} s"


def _labels_on(grid: Any) -> set[str]:
    return {str(line.get_label()) for axis in grid.flat for line in axis.lines}


def _colors_on(grid: Any) -> list[str]:
    """Colours of the results an earlier plot drew on these Axes (not the reference's)."""
    return [
        str(line.get_color())
        for axis in grid.flat
        for line in axis.lines
        if line.get_gid() != REFERENCE_GID and not str(line.get_label()).startswith("_")
    ]


def _unique_labels(
    results: Mapping[str, SimulationResult], grid: Any
) -> dict[str, SimulationResult]:
    """``results`` with a label already on the Axes (an earlier plot's) numbered: ``ctc (2)``."""
    taken = _labels_on(grid)
    out: dict[str, SimulationResult] = {}
    for name, result in results.items():
        label, k = name, 1
        while label in taken or label in out:
            k += 1
            label = f"{name} ({k})"
        out[label] = result
    return out


def _legend_entries(grid: Any) -> tuple[list[Any], list[str]]:
    """(handles, labels) of the legend: the first Axes', and the references only others hold.

    A result's own reference (``"reference (<result>)"``) may be drawn on another column
    than the first (its joint 1 matched, its joint 2 did not) or on a ``q`` row below the
    first: it is added, with the plain ``"reference"`` it is told apart from.
    """
    handles, labels = grid[0, 0].get_legend_handles_labels()
    extra: dict[str, Any] = {}
    for axis in grid.flat:
        for line in _reference_lines(axis):
            label = str(line.get_label())
            if label not in labels and label not in extra:
                extra[label] = line
    if all(label == "reference" for label in extra):  # no result's own reference
        return handles, labels
    return [*handles, *extra.values()], [*labels, *extra]


def _legend(fig: Any, grid: Any, own: bool, skip: bool) -> Any:
    """One legend of every result on the Axes: rebuilt after an overlay, never doubled."""
    handles, labels = _legend_entries(grid)
    ours = [lg for lg in fig.legends if lg.get_gid() == _LEGEND_GID]
    for old in ours:
        old.remove()
    if not handles or skip:
        return None
    if own or ours:  # the figure legend of the plot that made the figure, with every result
        legend = fig.legend(handles, labels, loc="outside lower center",
                            ncols=min(len(labels), 6), fontsize="small", frameon=False)  # fmt: skip
    else:
        legend = grid[0, 0].legend(fontsize="x-small")
    legend.set_gid(_LEGEND_GID)
    return legend


def _draw(
    ax: Any,
    panel: str,
    results: Mapping[str, SimulationResult],
    colors: Mapping[str, str],
    j: int,
    t0: float,
    t_end: float,
    single: bool,
) -> None:
    inset = None if panel == "q" or (panel == "tde" and not single) else _inset(ax, t0, t_end)
    late: list[tuple[np.ndarray, np.ndarray]] = []
    first = next(iter(results.values()))
    label = _panel_label(panel, *_units(first, j), single)
    for name, result in results.items():
        a = result.arrays
        t, color = a["t"], colors[name]
        if panel == "q":
            _draw_reference(ax, t, joint_position(a, result.summary, "q_ref", j), name, color)
            ax.plot(t, joint_position(a, result.summary, "q", j), color=color, lw=1.2, label=name)
            ax.set_ylabel(label)
        elif panel in ("error", "u", "s"):
            if panel == "s" and not result.summary.get("controller_provides", {}).get("s", True):
                continue
            key = {"error": "error", "u": "u", "s": "s"}[panel]
            ax.plot(t, a[key][:, j], color=color, lw=1.2 if panel == "error" else 1.0, label=name)
            if inset is not None:
                inset.plot(t, a[key][:, j], color=color, lw=1.0 if panel == "error" else 0.8)
            late.append((t, a[key][:, j]))
            ax.set_ylabel(label)
        elif panel == "tde":
            if not estimate_scored_in(result.summary):  # no Ψ̂, or no ᾱ for its truth
                continue
            if single:  # the truth thin and on top: a noisy Ψ̂ would hide it (TRUTH_ZORDER)
                truth = r"$\Psi$ (truth, RNEA)" if not ax.lines else rf"$\Psi$ ({name})"
                ax.plot(t, a["psi"][:, j], color="k" if not ax.lines else color, lw=0.8,
                        label=truth, zorder=TRUTH_ZORDER)  # fmt: skip
                ax.plot(
                    t, a["psi_hat"][:, j], "--", color=color, lw=1.2,
                    label=rf"$\hat{{\Psi}}$ ({name})",
                )  # fmt: skip
                if inset:
                    inset.plot(t, a["psi"][:, j], color="k", lw=0.7, zorder=TRUTH_ZORDER)
                    inset.plot(t, a["psi_hat"][:, j], "--", color=color, lw=1.0)
                late += [(t, a["psi"][:, j]), (t, a["psi_hat"][:, j])]
                ax.set_ylabel(label)
            else:
                rows = t > 0
                err = np.abs(a["psi"][rows, j] - a["psi_hat"][rows, j])
                ax.semilogy(t[rows], np.maximum(err, 1e-12), color=color, lw=0.8, label=name)
                ax.set_ylabel(label)
    if inset is not None:
        _autoscale_late(inset, t0)
    if panel == "u" and len(late) > 1:
        _clip_outlier(ax, late, list(results))
    if panel in ("tde", "s") and not ax.lines:
        what = "no TDE estimate" if panel == "tde" else "no sliding variable"
        ax.text(0.5, 0.5, what, ha="center", va="center", transform=ax.transAxes)
    if panel == "tde" and single and ax.lines:
        ax.legend(loc="lower right", fontsize="x-small")


#: The ``gid`` of a reference line (a result's own label may start with "reference").
REFERENCE_GID = "tdefx_pin-reference"


def _reference_lines(ax: Any) -> list[Any]:
    """The reference lines on ``ax``: ``"reference"``, then ``"reference (<result>)"`` ones."""
    return [ln for ln in ax.lines if ln.get_gid() == REFERENCE_GID]


def _same_samples(t_old: np.ndarray, y_old: np.ndarray, t: np.ndarray, y: np.ndarray) -> bool:
    """Whether ``(t, y)`` and ``(t_old, y_old)`` agree (to rounding) at every time both hold.

    False when they share no sample time: nothing shows them to be the same reference.
    """
    if not len(t_old) or not len(t):
        return False
    right = np.clip(np.searchsorted(t_old, t), 0, len(t_old) - 1)
    left = np.clip(right - 1, 0, len(t_old) - 1)
    idx = np.where(np.abs(t_old[left] - t) < np.abs(t_old[right] - t), left, right)
    tol = 1e-9 * max(1.0, float(np.max(np.abs(t))))
    common = np.abs(t_old[idx] - t) <= tol
    if not common.any():
        return False
    return bool(np.allclose(y_old[idx[common]], y[common], rtol=1e-7, atol=1e-9, equal_nan=True))


def _draw_reference(ax: Any, t: np.ndarray, q_ref: np.ndarray, name: str, color: str) -> None:
    """Draw result ``name``'s reference on ``ax`` unless a reference already drawn is the same.

    The first reference on the Axes is ``"reference"`` (black, dashed); one that differs from
    every reference drawn (another arm's, another trajectory) is ``"reference (<name>)"``,
    dashed in its result's colour. A reference the same on every common sample as one drawn
    adds no line; if it runs on past that line's end, the line is lengthened to cover it.
    """
    t, q_ref = np.asarray(t, dtype=float), np.asarray(q_ref, dtype=float)
    drawn = _reference_lines(ax)
    for line in drawn:
        t_old = np.asarray(line.get_xdata(), dtype=float)
        y_old = np.asarray(line.get_ydata(), dtype=float)
        if not len(t_old):  # a run that logged no rows drew an empty one: this one fills it
            line.set_data(t, q_ref)
            return
        if _same_samples(t_old, y_old, t, q_ref):
            later = t > t_old[-1] + 1e-9 * max(1.0, abs(float(t_old[-1])))
            if later.any():
                line.set_data(np.concatenate([t_old, t[later]]),
                              np.concatenate([y_old, q_ref[later]]))  # fmt: skip
                ax.relim()
                ax.autoscale_view()
            return
    if not drawn:
        ax.plot(t, q_ref, "k--", lw=1.2, label="reference", gid=REFERENCE_GID)
    elif len(t):
        ax.plot(t, q_ref, "--", color=color, lw=1.0, label=f"reference ({name})",
                gid=REFERENCE_GID)  # fmt: skip


def _units(result: SimulationResult, j: int) -> tuple[str, str]:
    """Joint and effort unit of joint ``j`` (rad / N·m unless the result says prismatic)."""
    xs = result.summary.get("joint_units") or []
    fs = result.summary.get("effort_units") or []
    x = xs[j] if j < len(xs) else "rad"
    f = fs[j] if j < len(fs) else "N m"
    return x, f.replace("N m", "N·m")
