"""The one declaration of every metric a run reports: name, unit, window, labels, where shown.

Every consumer reads :data:`METRICS` when it runs, never a copy: the scorer (which metrics
score Ψ̂, so are null for a law without an estimate), the printed report
(:func:`report_metrics`), the compare table and ``compare.csv`` (:func:`compare_metrics`),
the sweep's ``summary.csv`` (:func:`sweep_metrics`), the short ``repr`` of a result
(:func:`brief_metrics`), the units of :meth:`~tdefx_pin.compare.Comparison.to_dataframe`
(:func:`unit_in`), the machine-dependent metrics a rerun or a sweep comparison leaves out
(:func:`timing_metrics`) and the metric table of ``docs/guide/outputs.md``
(:func:`markdown_table`; ``tests/test_metric_table.py`` checks that the page holds it).

Units are written for a revolute joint, ``rad`` and ``N m``; on a prismatic joint they read
``m`` and ``N`` (:func:`unit_in`). The metrics themselves are computed by
:func:`tdefx_pin.metrics.accumulated_metrics` (over every control step) and by the
diagnostics of the drives, friction, the energy balance and the controller.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "KINDS",
    "METRICS",
    "WINDOWS",
    "Metric",
    "brief_metrics",
    "compare_metrics",
    "estimate_metrics",
    "format_value",
    "kind_columns",
    "kind_dependent",
    "kind_dependent_metrics",
    "kind_note",
    "markdown_table",
    "metric",
    "mixed_kinds",
    "prismatic_joints",
    "report_metrics",
    "round_off_metrics",
    "sweep_metrics",
    "timing_metrics",
    "unit_in",
]

#: What each window of a metric covers.
WINDOWS: dict[str, str] = {
    "run": "every control step",
    "late": "the control steps with t >= transient",
    "tde": "every control step after t = 0",
    "tde_late": "the control steps with t >= transient, after t = 0",
    "logged": "the logged rows",
    "setting": "a setting the run was scored with",
}


@dataclass(frozen=True)
class Metric:
    """One metric of ``summary.json`` ``metrics``.

    Attributes:
        name: Its key in ``summary.json`` (and the column of ``compare.csv``/``summary.csv``).
        unit: Its unit for a revolute joint (``rad``, ``N m``, ``rad/s^2``; ``m``, ``N`` on a
            prismatic joint), else a fixed unit (``s``, ``Hz``, ``J``), ``-`` (a ratio) or
            ``count`` (a whole number). Text tables print every value with
            :func:`format_value`.
        per_joint: A list with one value per joint (velocity order), else one value.
        window: The control steps it covers, a key of :data:`WINDOWS`.
        doc: What it measures (the docs table).
        label: Its row in the printed report (``{transient}``, ``{tol}``, ``{fc}`` are
            filled in), or None: not a row there.
        column: Its title in the compare table (and a column of ``compare.csv``), or None.
        brief: Its line in a result's short ``repr``, or None.
        sweep: A column of the sweep's ``summary.csv`` (per joint: the worst joint and one
            column per joint).
        timing: It measures the machine, not the run (left out when runs are compared).
        round_off: A self-check of the plant whose size is rounding by design (the RNEA and
            energy balance residuals): not a result of the run; a rerun compares its size
            only and leaves it out of the largest difference of the scored metrics.
    """

    name: str
    unit: str
    per_joint: bool
    window: str
    doc: str
    label: str | None = None
    column: str | None = None
    brief: str | None = None
    sweep: bool = False
    timing: bool = False
    round_off: bool = False

    def __post_init__(self) -> None:
        if self.window not in WINDOWS:
            raise ValueError(f"metric {self.name!r}: window {self.window!r} not in {WINDOWS}")
        if not self.per_joint and (self.label or self.column or self.brief):
            raise ValueError(
                f"metric {self.name!r}: the report, compare and repr tables are "
                "per joint; a scalar metric has no label, column or brief"
            )

    @property
    def scores_estimate(self) -> bool:
        """It compares Ψ̂ with Ψ (null for a law that makes no estimate)."""
        return self.window in ("tde", "tde_late")


_LATE = "t >= {transient:g} s"
_TDE = "Ψ − Ψ̂"

#: Every metric, in the order of the printed report, the compare table and ``summary.csv``
#: (which puts :data:`SWEEP_FIRST` before the others).
METRICS: tuple[Metric, ...] = (
    Metric("rms_error", "rad", True, "run", "RMS of the true error ε = q ⊖ q_d",
           label="RMS error, whole run", column="RMS e", sweep=True),
    Metric("rms_error_after_transient", "rad", True, "late", "RMS of ε",
           label=f"RMS error, {_LATE}", column="RMS e late", brief="RMS error after transient",
           sweep=True),
    Metric("transient_window_s", "s", False, "setting",
           "the after-transient window [start, last control step]; [start, null] when no step "
           "reaches the transient (every `*_after_transient` metric is then null)"),
    Metric("max_abs_error", "rad", True, "run", "max \\|ε\\|", label="max |error|",
           column="max|e|", brief="max |error|", sweep=True),
    Metric("max_abs_error_after_transient", "rad", True, "late", "max \\|ε\\|",
           label=f"max |error|, {_LATE}", column="max|e| late", sweep=True),
    Metric("settling_time", "s", True, "run",
           "first step time k h after which \\|ε\\| <= `settling_tolerance_rad` for good, "
           "written as the decimal h carries (0.1604, not the float product "
           "0.16040000000000001); null if never, or if the run's status is not ok (diverged, "
           "interrupted, failed, or untrusted by any check: the report says why)",
           label="settling time (|error| <= {tol:g} rad)", column="settle",
           brief="settling time", sweep=True),
    Metric("settling_tolerance_rad", "rad", False, "setting", "the band of the settling time"),
    Metric("max_abs_torque", "N m", True, "run", "max \\|u\\| of the applied torque",
           label="max |torque|", column="max|u|", brief="max |u|", sweep=True),
    Metric("max_abs_torque_after_transient", "N m", True, "late", "max \\|u\\|",
           column="max|u| late"),
    Metric("torque_to_effort_ratio", "-", True, "run",
           "max \\|u\\| / URDF effort limit (null without a limit)",
           label="max |torque| / URDF effort limit"),
    Metric("torque_total_variation", "N m", True, "run", "Σ\\|u_k − u_{k−1}\\|",
           label="torque total variation", column="TV(u)", sweep=True),
    Metric("torque_total_variation_after_transient", "N m", True, "late",
           "Σ\\|u_k − u_{k−1}\\|", label=f"torque total variation, {_LATE}",
           column="TV(u) late", sweep=True),
    Metric("torque_hf_power_fraction", "-", True, "late",
           "chattering: the share of Var(u) above the cut-off f_c (4th-order Butterworth "
           "high-pass, theory §9); null without variance",
           label=f"Var(u) share > {{fc}} Hz, {_LATE}", column="HF frac late", sweep=True),
    Metric("torque_hf_rms_after_transient", "N m", True, "late",
           "RMS of the high-passed torque"),
    Metric("torque_hf_cutoff_hz", "Hz", False, "setting",
           "the cut-off f_c = min(50 Hz, Nyquist / 4) of the chattering metric", sweep=True),
    Metric("tde_rms_error", "rad/s^2", True, "tde",
           f"RMS of {_TDE} (Ψ on the sensors' side: with `measure_side=motor` an elastic "
           "joint's θ̈ − ᾱ⁻¹u_reported, the quantity Ψ̂ estimates)", label="TDE RMS error",
           column="TDE RMS", brief="TDE RMS error", sweep=True),
    Metric("tde_max_abs_error", "rad/s^2", True, "tde", f"max \\|{_TDE}\\|",
           label="TDE max |error|", sweep=True),
    Metric("tde_relative_error", "-", True, "tde", "‖Ψ − Ψ̂‖ / ‖Ψ‖",
           label="TDE relative error", sweep=True),
    Metric("tde_rms_error_after_transient", "rad/s^2", True, "tde_late", f"RMS of {_TDE}",
           label=f"TDE RMS error, {_LATE}", column="TDE RMS late", sweep=True),
    Metric("tde_max_abs_error_after_transient", "rad/s^2", True, "tde_late",
           f"max \\|{_TDE}\\|"),
    Metric("tde_relative_error_after_transient", "-", True, "tde_late", "‖Ψ − Ψ̂‖ / ‖Ψ‖",
           sweep=True),
    Metric("tde_condition_max", "-", False, "run",
           "max of ρ(I − M(q)⁻¹ᾱ) (must stay < 1); null for a law without TDE", sweep=True),
    Metric("rnea_residual", "N m", False, "logged",
           "max \\|RNEA(q, q̇, q̈) + f̃ + d̃ + τ_f − u\\| (the independent check of Ψ; with "
           "elastic joints τ_s in place of u)",
           sweep=True, round_off=True),
    Metric("rnea_residual_relative", "-", False, "logged",
           "`rnea_residual` / max(max \\|u\\|, 1)", round_off=True),
    Metric("energy_balance_residual", "J", False, "run",
           "the plant's energy balance \\|E(T) − E(0) − W\\| (see below); null after a Ctrl-C",
           sweep=True, round_off=True),
    Metric("energy_balance_residual_relative", "-", False, "run",
           "`energy_balance_residual` over ∫\\|q̇·τ\\| dt + the kinetic energies at both ends + "
           "\\|ΔV\\| (above 1e-4 the run is `untrusted`)", sweep=True, round_off=True),
    Metric("guard_activations", "count", False, "run",
           "control steps in which the \\|ε\\| floor of the singular term acted (`tdefxfsmc`)",
           sweep=True),
    Metric("saturated_steps", "count", True, "run",
           "control steps in which the torque limit clipped the command"),
    Metric("max_abs_torque_commanded", "N m", True, "run", "max \\|u_cmd\\| of the controller"),
    Metric("torque_limit", "N m", True, "setting",
           "the torque limit in force (null without `saturation`)"),
    Metric("friction_stops", "count", False, "run",
           "with joint friction: joints stopped inside a step"),
    Metric("friction_breakaways", "count", False, "run",
           "with joint friction: joints that broke away from rest"),
    Metric("friction_stuck_joint_steps", "count", False, "run",
           "with joint friction: joint-control-steps spent stuck (a joint held at rest at a "
           "control step's start; independent of the substeps)"),
    Metric("wall_time_s", "s", False, "run", "wall time of the control loop", sweep=True,
           timing=True),
    Metric("control_steps_per_s", "1/s", False, "run", "speed of the control loop",
           sweep=True, timing=True),
    # a new metric: its Metric(...) here (docs/guide/extending.md)
)  # fmt: skip

#: The metrics ``summary.csv`` puts first, before the others in table order.
SWEEP_FIRST: tuple[str, ...] = ("settling_time",)


def metric(name: str) -> Metric:
    """The declaration of metric ``name``.

    Raises:
        KeyError: No metric of that name.
    """
    for m in METRICS:
        if m.name == name:
            return m
    raise KeyError(name)


def report_metrics() -> tuple[Metric, ...]:
    """The rows of the printed report, in order."""
    return tuple(m for m in METRICS if m.label is not None)


def compare_metrics() -> tuple[Metric, ...]:
    """The metric columns of the compare table and ``compare.csv``, in order."""
    return tuple(m for m in METRICS if m.column is not None)


def brief_metrics() -> tuple[Metric, ...]:
    """The metrics of a result's short ``repr``, in order."""
    return tuple(m for m in METRICS if m.brief is not None)


def sweep_metrics(per_joint: bool) -> tuple[str, ...]:
    """The names of the per-joint (or scalar) metrics that are columns of ``summary.csv``."""
    names = [m.name for m in METRICS if m.sweep and m.per_joint == per_joint]
    first = [n for n in SWEEP_FIRST if n in names]
    return (*first, *(n for n in names if n not in first))


def kind_dependent(m: Metric) -> bool:
    """Whether per-joint metric ``m``'s unit depends on the joint's kind (rad/m, N m/N)."""
    return m.per_joint and unit_in(m.unit, "m", "N") != m.unit


def kind_dependent_metrics() -> tuple[str, ...]:
    """The sweep's per-joint metrics whose unit depends on the joint's kind (rad/m, N m/N)."""
    return tuple(m.name for m in METRICS if m.sweep and kind_dependent(m))


#: The joint kinds whose units differ, by joint unit (a summary's ``joint_units``): revolute
#: and continuous joints in rad and N m, prismatic ones in m and N. On an arm with both, a
#: table gives each :func:`kind_dependent` metric one column per kind, named by
#: :func:`kind_columns` (``rms_error_revolute`` [rad], ``rms_error_prismatic`` [m]), and the
#: metric's own column is NaN with a note (:func:`kind_note`): one unit string per column.
KINDS: dict[str, tuple[str, str]] = {"rad": ("revolute", "N m"), "m": ("prismatic", "N")}


def mixed_kinds(joint_units: Any) -> bool:
    """Whether ``joint_units`` (a run summary's) holds both ``rad`` and ``m`` joints."""
    return isinstance(joint_units, list) and {"rad", "m"} <= set(joint_units)


def prismatic_joints(names: Sequence[str], joint_units: Sequence[str]) -> list[str]:
    """The names of the prismatic joints (joint unit ``m``) of a run's ``names``."""
    return [n for n, u in zip(names, joint_units, strict=True) if u == "m"]


def kind_columns(name: str, unit: str) -> tuple[tuple[str, str, str], ...]:
    """``(column, joint unit, unit)`` of each kind's column of metric ``name`` (see :data:`KINDS`).

    ``unit`` is the metric's, written for a revolute joint: ``rms_error`` gives
    ``("rms_error_revolute", "rad", "rad")`` and ``("rms_error_prismatic", "m", "m")``.
    """
    return tuple((f"{name}_{kind}", x, unit_in(unit, x, f)) for x, (kind, f) in KINDS.items())


def kind_note(name: str, why: str) -> str:
    """The note of metric ``name``'s own column, NaN on an arm of both kinds, saying ``why``."""
    revolute, prismatic = (column for column, _, _ in kind_columns(name, ""))
    return f"NaN: the arm has revolute and prismatic joints, {why}; see {revolute} and {prismatic}"


def estimate_metrics() -> tuple[str, ...]:
    """The metrics that score Ψ̂ (null for a law that makes no estimate)."""
    return tuple(m.name for m in METRICS if m.scores_estimate)


def timing_metrics() -> tuple[str, ...]:
    """The metrics that measure the machine, not the run."""
    return tuple(m.name for m in METRICS if m.timing)


def round_off_metrics() -> tuple[str, ...]:
    """The self-check residuals of the plant, rounding-sized by design (not scored results)."""
    return tuple(m.name for m in METRICS if m.round_off)


def unit_in(unit: str, joint_unit: str = "rad", effort_unit: str = "N m") -> str:
    """``unit`` (written for a revolute joint) for a joint measured in ``joint_unit``."""
    return unit.replace("rad", joint_unit).replace("N m", effort_unit)


def format_value(value: Any, exp_digits: int = 3) -> str:
    """A metric's value in a text table: ``—`` for null, ``0``, else 4 significant digits.

    Floats below 1e-2 or from 1e4 on take the exponent form with ``exp_digits`` decimals
    (the report 3, the compare table 2); anything else (a count) is printed as it is.
    """
    if value is None:
        return "—"
    if isinstance(value, float):
        if value == 0:
            return "0"
        if abs(value) < 1e-2 or abs(value) >= 1e4:
            return f"{value:.{exp_digits}e}"
        return f"{value:.4g}"
    return str(value)


def _shown_in(m: Metric) -> str:
    views = [("report", m.label), ("compare", m.column), ("sweep", m.sweep or None),
             ("repr", m.brief)]  # fmt: skip
    return ", ".join(name for name, on in views if on) or "-"


def markdown_table(metrics: Sequence[Metric] | None = None) -> str:
    """The metric table of ``docs/guide/outputs.md`` (one row per metric), as Markdown."""
    rows = [
        "| metric | unit | per joint | over | shown in | meaning |",
        "|---|---|---|---|---|---|",
    ]
    for m in METRICS if metrics is None else metrics:
        rows.append(
            f"| `{m.name}` | {m.unit} | {'yes' if m.per_joint else 'no'} | "
            f"{WINDOWS[m.window]} | {_shown_in(m)} | {m.doc} |"
        )
    return "\n".join(rows) + "\n"


def estimate_scored_in(summary: Mapping[str, Any]) -> bool:
    """Whether a run's summary says its Ψ̂ was scored (``tdefx_pin.simulator.estimate_scored``).

    A summary written before that record: whether the law gave Ψ̂ at all.
    """
    provides = bool(summary.get("controller_provides", {}).get("psi_hat", True))
    return bool(summary.get("estimate_scored", provides))
