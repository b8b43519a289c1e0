"""Plain-text rendering of a result's metrics (the CLI prints it; the library only formats).

The table's rows are the metrics of :mod:`tdefx_pin.metric_table` with a report label.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .integrity import ENERGY_TOLERANCE, SCENARIO_ROWS_CHANGED
from .metric_table import (
    KINDS,
    format_value,
    mixed_kinds,
    prismatic_joints,
    report_metrics,
    unit_in,
)
from .metrics import hf_cutoff
from .result import SimulationResult

__all__ = ["format_summary", "profile_line", "settling_note", "status_line"]


def _fmt(v: Any) -> str:
    return format_value(v, exp_digits=3)


def _fmt_unit(v: Any, unit: str) -> str:
    """``v`` and its unit (``4.547e-13 N m``), or ``—`` alone where there is no value.

    A unit after the dash (``— N m``) would read as if the dash had a unit.
    """
    return _fmt(v) if v is None else f"{_fmt(v)} {unit}"


def table_units(summary: dict) -> tuple[str, str]:
    """The table's joint and effort units: rad and N m, m and N, or both for a mixed arm."""
    xs = summary.get("joint_units") or ["rad"]
    fs = summary.get("effort_units") or ["N m"]
    x = xs[0] if len(set(xs)) == 1 else "rad|m"
    f = fs[0] if len(set(fs)) == 1 else "N m|N"
    return x, f


def _column_widths(names: list[str], values: list[Any]) -> list[int]:
    """Each joint column's width: its name or its widest value (e.g. 3.379e+103), plus a space."""
    widths = [max(10, len(n) + 1) for n in names]
    for row in values:
        for j, v in enumerate(row or []):
            if j < len(widths):
                widths[j] = max(widths[j], len(_fmt(v)) + 1)
    return widths


def format_summary(result: SimulationResult) -> str:
    """Return the per-joint metrics table and the run's scalars as text."""
    s, m = result.summary, result.metrics
    table, effort = _metric_table(s, m)
    note = settling_note(s)  # first below the table: why its settling row is empty
    return "\n".join([*table, "", *([note] if note else []), *_scalar_lines(s, m, effort)])


def _metric_table(s: dict, m: dict) -> tuple[list[str], str]:
    """The run's header line and per-joint metric table; the effort unit the text uses."""
    names = s.get("joint_names") or [f"j{i + 1}" for i in range(s["n_dof"])]
    x, f = table_units(s)
    mixed = mixed_kinds(s.get("joint_units"))
    if mixed:  # one unit column per kind; in the text (tolerance, residual) either
        x, f = "rad or m", "N m or N"
    fc = m.get("torque_hf_cutoff_hz")
    if fc is None:  # a run too short for the metric: the cut-off its dt would use
        fc = hf_cutoff(float(s["dt"]))
    fill = {"transient": m["transient_window_s"][0], "tol": m["settling_tolerance_rad"],
            "fc": f"{fc:g}"}  # fmt: skip
    rows = report_metrics()
    labels = [str(r.label).format(**fill).replace(" rad)", f" {x})") for r in rows]
    width = max(len(lb) for lb in labels) + 2
    cols = _column_widths(names, [m.get(r.name) for r in rows])
    kinds = {kind: (joint_unit, effort) for joint_unit, (kind, effort) in KINDS.items()}
    units = kinds if mixed else {"unit": (x, f)}  # unit column(s): title -> (rad, N m) ...
    unit_width = max(11 if mixed else 9, *(len(t) + 2 for t in units))
    lines = [
        f"{s['controller']} on {s['robot']} ({s['n_dof']} DOF), scenario {s['scenario']}, "
        f"dt = {s['dt']:g} s, {s['simulated_time']:g} of {s['duration']:g} s, "
        f"status: {s['status']}",
        "",
        "metric".ljust(width)
        + "".join(t.ljust(unit_width) for t in units)
        + "".join(n.rjust(c) for n, c in zip(names, cols, strict=True)),
    ]
    for metric, label in zip(rows, labels, strict=True):
        values = m.get(metric.name) or [None] * len(names)
        lines.append(
            label.ljust(width)
            + "".join(unit_in(metric.unit, *u).ljust(unit_width) for u in units.values())
            + "".join(_fmt(v).rjust(c) for v, c in zip(values, cols, strict=True))
        )
    if mixed:
        prismatic = prismatic_joints(names, s["joint_units"])
        lines.append(f"(units: the prismatic column for the prismatic joints "
                     f"{', '.join(prismatic)}, the revolute column for the others)")  # fmt: skip
    return lines, f


def _scalar_lines(s: dict, m: dict, f: str) -> list[str]:
    """The run's scalars below the table (TDE condition, residuals, wall time, ...); ``f``: N m."""
    lines: list[str] = []
    steps = m.get("control_steps_per_s")
    stab = s.get("tde_stability")
    rigid = bool(stab and stab.get("rigid_arm_only"))
    whose = "the rigid arm's " if rigid else ""
    if stab:
        alpha = ", ".join(f"{a:.4g}" for a in stab["alpha"])
        lines.append(
            f"TDE gain alpha = [{alpha}] ({stab['alpha_source']}); "
            f"{whose}max rho(I - M^-1 alpha) on {stab['poses']} sampled poses: "
            f"{_fmt(stab['sampled_condition_max'])} (margin {_fmt(stab['margin'])})"
        )
        if rigid:
            lines.append(_elastic_condition_line(stab.get("motor_side")))
        if rigid and stab.get("motor_side") is not None:
            lines.append(
                "TDE errors above: Psi-hat against the motors' Psi = theta'' - "
                "u_reported / alpha on the elastic joints (the quantity motor-side "
                "sensors let it estimate; the link's q'' would measure the spring)"
            )
    if s.get("locked_joints"):
        locked = ", ".join(f"{k} = {v:.4g}" for k, v in s["locked_joints"].items())
        lines.append(f"locked joints: {locked}")
    profile = profile_line(s)
    if profile:
        lines.append(profile)
    if m.get("tde_condition_max") is not None:
        lines.append(
            f"TDE stability max rho(I - M^-1 alpha) along the run: "
            f"{_fmt(m.get('tde_condition_max'))}  "
            + ("(the rigid arm's M(q): not this elastic run's condition)" if rigid
               else "(must stay < 1)")
        )  # fmt: skip
    lines.append(
        f"RNEA consistency residual: {_fmt_unit(m.get('rnea_residual'), f)}"
        f"  (relative {_fmt(m.get('rnea_residual_relative'))})"
    )
    if "energy_balance_residual" in m:
        lines.append(_energy_line(m, s.get("simulated_time") == 0))
    if "guard_activations" in m:
        lines.append(f"singular-term guard acted in {m['guard_activations']} steps")
    lines.append(
        f"wall time {m['wall_time_s']:.2f} s, {_fmt(steps)} control steps/s"
        + (f" ({s['engine']} engine)" if s.get("engine") else "")
    )
    if any(m.get("saturated_steps") or ()):
        per = {k: " / ".join(_fmt(v) for v in m[k]) for k in
               ("torque_limit", "saturated_steps", "max_abs_torque_commanded")}  # fmt: skip
        lines.append(
            f"torque limit {per['torque_limit']} N m acted in {per['saturated_steps']} control "
            f"steps (peak commanded |u| {per['max_abs_torque_commanded']} N m)"
        )
    if s.get("divergence"):
        d = s["divergence"]
        lines.append(f"diverged at t = {d['time']:.4g} s (joint {d['joint']}): {d['cause']}")
    return lines


def settling_note(summary: Mapping[str, Any]) -> str | None:
    """Why the settling-time row is empty for a run whose status is not ``ok`` (None: ok).

    Such a run has no settling time (``null``, whatever its error did): "in the band to the
    end" is unknown for a run that stopped early and not the plant's for an untrusted one.
    The report prints it first below the table.
    """
    status = summary.get("status")
    if status == "ok":
        return None
    if status == "untrusted":
        why = "its integration cannot be trusted, so neither can when its error stayed in the band"
    else:
        why = "it stopped before its end, so whether its error stays in the band is not known"
    return f"settling time: not given for a run whose status is {status}: {why}"


def status_line(result: SimulationResult) -> str | None:
    """One line on a run whose status is not ``ok`` (None for an ok run).

    ``diverged at t = 0.4213 s (<cause>)``: the status, when the run stopped (the divergence's
    or failure's time [s], an interrupted run's simulated time) and why. The CLI prints it
    even under ``--quiet`` (a non-ok status is no chatter); compare's table ends with one per
    law.
    """
    s = result.summary
    if s["status"] == "ok":
        return None
    d = s.get("divergence") or s.get("failure") or s.get("unresolved_mode")
    d = d or s.get("unresolved_forcing") or {}
    at = d.get("time", s.get("simulated_time") if s["status"] == "interrupted" else None)
    when = "" if at is None else f" at t = {at:.4g} s"  # an untrusted run ran to its end
    return f"{s['status']}{when} ({d.get('cause') or _untrusted_cause(s)})"


def profile_line(summary: Mapping[str, Any]) -> str | None:
    """``profile NAME (ARM): N values (...)`` of a run's summary (None: it ran no profile).

    The values a later layer overrode are named apart. One line for the single run's report
    and for the compare table's header.
    """
    profile = (summary.get("spec") or {}).get("profile")
    return _profile_line(profile) if profile else None


def _profile_line(profile: Mapping[str, Any]) -> str:
    """The line of :func:`profile_line` for a summary's ``spec.profile`` block."""
    values = profile["values"]
    over = [k for k, e in values.items() if isinstance(e, Mapping) and e.get("overridden")]
    converted = [k for k, e in values.items() if isinstance(e, Mapping) and e.get("converted")]
    longer = [k for k in converted if values[k].get("lengthened")]
    kept = [k for k in converted if k not in longer]
    used = [k for k in values if k not in over and k not in converted]
    line = (f"profile {profile['name']} ({profile['robot']}): {len(used)} values "
            f"({', '.join(used)}), each with its source in summary.json spec.profile")  # fmt: skip
    if kept:
        ran = [f"{k} (ran {_short_value(values[k]['used'])})" for k in kept]
        line += (f"; {len(kept)} in periods of this run's dt, their duration kept: "
                 f"{', '.join(ran)}")  # fmt: skip
    if longer:
        ran = [f"{k} (ran {_short_value(values[k]['used'])})" for k in longer]
        line += (f"; {len(longer)} shorter than this run's dt, run as one period of it (a "
                 f"longer latency than the source's): {', '.join(ran)}")  # fmt: skip
    if over:
        ran = [f"{k} (ran {_short_value(values[k]['used'])})" for k in over]
        line += f"; {len(over)} overridden by a later layer, not used: {', '.join(ran)}"
    return line


def _short_value(value: Any) -> str:
    if isinstance(value, list):
        shown = ", ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in value[:3])
        return f"[{shown}{', ...' if len(value) > 3 else ''}]"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _elastic_condition_line(motor: dict[str, Any] | None) -> str:
    """The TDE condition of an elastic run: the motor side's 0 < ᾱ_i < 2 B_i, or none."""
    if motor is None:
        return ("elastic joints, link-side sensors: TDE's premise fails whatever alpha (the "
                "torque reaches the link's acceleration only through the spring)")  # fmt: skip
    upper = ", ".join(_fmt(u) for u in motor["upper"])
    return (
        f"elastic joints, motor-side sensors: the condition is 0 < alpha_i < 2 B_i = [{upper}] "
        f"on joints {motor['joints']}: {'holds' if motor['holds'] else _violated(motor)}"
    )


def _violated(motor: dict[str, Any]) -> str:
    """``violated on joints [1]``: the elastic joints whose ᾱ_i breaks the condition.

    A summary written before ``failing`` was recorded says ``violated`` alone.
    """
    failing = motor.get("failing")
    return f"violated on joints {failing}" if failing else "violated"


def _untrusted_cause(summary: dict[str, Any]) -> str:
    """Why a run with no divergence or failure record is not ok.

    Its scenario rows changed while it ran, its energy balance did not close, or it stopped.
    """
    if summary.get("untrusted_cause") == SCENARIO_ROWS_CHANGED:
        return SCENARIO_ROWS_CHANGED
    rel = summary.get("metrics", {}).get("energy_balance_residual_relative")
    if summary["status"] == "untrusted" and rel is not None:
        return (
            f"the plant's energy balance does not close: relative residual {_fmt(rel)} > "
            f"{ENERGY_TOLERANCE:g}, its integration cannot be trusted"
        )
    return "stopped"


def _energy_line(m: dict[str, Any], no_step: bool = False) -> str:
    """The plant's energy balance: E(T) − E(0) − ∫ q̇·τ dt, with the tolerance it must meet.

    ``no_step``: the run did no step (it failed at step 0): there is no balance to check.
    """
    if m.get("energy_balance_residual") is None and no_step:
        return "plant energy balance residual: — (no step was done)"
    if m.get("energy_balance_residual") is None:
        return "plant energy balance residual: not checked (the run stopped mid-step)"
    return (
        f"plant energy balance residual: {_fmt(m['energy_balance_residual'])} J"
        f"  (relative {_fmt(m.get('energy_balance_residual_relative'))}, must stay <= "
        f"{ENERGY_TOLERANCE:g})"
    )
