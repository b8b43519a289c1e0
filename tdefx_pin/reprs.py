"""Short text and HTML summaries of results, for the console and notebooks.

A result holds megabytes of arrays; its ``repr`` shows what a reader checks first instead: the
robot, controller, scenario, status and the key metrics per joint (well under 2000 characters).
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

from .metric_table import (
    KINDS,
    Metric,
    brief_metrics,
    kind_dependent,
    metric,
    mixed_kinds,
    prismatic_joints,
    unit_in,
)

__all__ = ["comparison_text", "result_html", "result_text", "robot_text", "stop_cause"]

_MAX_JOINTS = 8  # wider arms show the first ones and say how many are left out


def _headline(summary: Mapping[str, Any]) -> str:
    return (
        f"{summary.get('controller', '?')} on {summary.get('robot', '?')} "
        f"({summary.get('n_dof', '?')} DOF), scenario {summary.get('scenario', '?')}, "
        f"status {summary.get('status', '?')}, "
        f"{_num(summary.get('simulated_time'))} of {_num(summary.get('duration'))} s"
    )


def _num(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:.4g}" if math.isfinite(value) else str(value)
    return str(value)


def _unit_columns(summary: Mapping[str, Any]) -> dict[str, tuple[str, str]]:
    """The unit column(s) of the metric table, title -> (joint unit, effort unit).

    As the printed report's: one ``unit`` column, or on an arm of revolute and prismatic
    joints one column per kind (:data:`~tdefx_pin.metric_table.KINDS`).
    """
    if mixed_kinds(summary.get("joint_units")):
        return {kind: (joint_unit, effort) for joint_unit, (kind, effort) in KINDS.items()}
    n = len(summary.get("joint_names") or [])
    xu = (summary.get("joint_units") or ["rad"] * n)[:1] or ["rad"]
    fu = (summary.get("effort_units") or ["N m"] * n)[:1] or ["N m"]
    return {"unit": (xu[0], fu[0])}


def _unit_text(summary: Mapping[str, Any], m: Metric) -> str:
    """Metric ``m``'s unit in one line: ``N m``, or ``N m; N on <prismatic joints>`` on a mixed arm.

    The prismatic joints are named: ``N m; N on slider``.
    """
    columns = _unit_columns(summary)
    if len(columns) == 1 or not kind_dependent(m):
        return unit_in(m.unit, *next(iter(columns.values())))
    revolute, prismatic = (unit_in(m.unit, *units) for units in columns.values())
    joints = prismatic_joints(summary["joint_names"], summary["joint_units"])
    return f"{revolute}; {prismatic} on {', '.join(joints)}"


def _rows(summary: Mapping[str, Any]) -> list[tuple[Metric, list[str]]]:
    """(metric, per-joint values) of the key metrics the result has."""
    metrics = summary.get("metrics", {}) or {}
    out = []
    for m in brief_metrics():  # the metrics of the table with a brief label
        values = metrics.get(m.name)
        if not isinstance(values, Sequence) or isinstance(values, str):
            continue
        out.append((m, [_num(v) for v in values[:_MAX_JOINTS]]))
    return out


def stop_cause(summary: Mapping[str, Any]) -> str | None:
    """Why a failed or diverged run stopped, or why one that ran to its end is untrusted.

    ``"failed at t = 0.0101 s: ..."``; ``"untrusted: ..."`` for a run a check after its loop
    marked (an unresolved mode, a forcing faster than its step); else None.
    """
    for key, verb in (("failure", "failed"), ("divergence", "diverged")):
        record = summary.get(key)
        if isinstance(record, Mapping) and record.get("cause"):
            joint = f" ({record['joint']})" if record.get("joint") else ""
            at = record.get("time")  # no time recorded: no "at t = — s"
            when = "" if at is None else f" at t = {_num(at)} s"
            return f"{verb}{when}{joint}: {record['cause']}"
    for key in ("unresolved_mode", "unresolved_forcing"):  # an untrusted run that ran to its end
        record = summary.get(key)
        if summary.get("status") == "untrusted" and isinstance(record, Mapping):
            if record.get("cause"):
                return f"untrusted: {record['cause']}"
    return None


def result_text(summary: Mapping[str, Any], n_rows: int) -> str:
    """``SimulationResult(...)``: the headline, why it stopped, the row count, key metrics."""
    joints = list(summary.get("joint_names") or [])
    lines = [f"SimulationResult({_headline(summary)}, {n_rows} logged rows"]
    cause = stop_cause(summary)
    if cause:
        lines.append(f"  {cause}")
    if joints:
        more = f" (+{len(joints) - _MAX_JOINTS} more)" if len(joints) > _MAX_JOINTS else ""
        lines.append(f"  joints: {', '.join(joints[:_MAX_JOINTS])}{more}")
    status = summary.get("status", "ok")
    for m, values in _rows(summary):
        # a run that is not ok has no settling time (null), whatever its error did: say so
        why = f" (not given for a run whose status is {status})" if (
            m.name == "settling_time" and status != "ok") else ""  # fmt: skip
        lines.append(f"  {m.brief} [{_unit_text(summary, m)}]: {', '.join(values)}{why}")
    return "\n".join(lines) + ")"


def result_html(summary: Mapping[str, Any], n_rows: int) -> str:
    """An HTML table of the same: one row per key metric, one column per joint.

    Its unit column(s) are the printed report's: ``unit``, or ``revolute`` and ``prismatic``
    on an arm of both kinds, with the note saying which joints read which.
    """
    joints = list(summary.get("joint_names") or [])[:_MAX_JOINTS]
    esc = html.escape
    columns = _unit_columns(summary)
    head = "".join(f"<th>{esc(t)}</th>" for t in (*columns, *joints))
    body = "".join(
        f"<tr><td>{esc(str(m.brief))}</td>"
        + "".join(f"<td>{esc(unit_in(m.unit, *u))}</td>" for u in columns.values())
        + "".join(f"<td>{esc(v)}</td>" for v in values)
        + "</tr>"
        for m, values in _rows(summary)
    )
    cause = stop_cause(summary)
    why = f"<p>{esc(cause)}</p>" if cause else ""
    note = ""
    if len(columns) > 1:
        prismatic = prismatic_joints(summary["joint_names"], summary["joint_units"])
        note = (f"<p>units: the prismatic column for the prismatic joints "
                f"{esc(', '.join(prismatic))}, the revolute column for the others</p>")  # fmt: skip
    return (
        f"<div><p><b>SimulationResult</b>: {esc(_headline(summary))}, {n_rows} logged rows</p>"
        f"{why}"
        f"<table><thead><tr><th>metric</th>{head}</tr></thead>"
        f"<tbody>{body}</tbody></table>{note}</div>"
    )


def _mimic_text(model: Any) -> list[str]:
    """``j3 = -1.7 j2 + 0.25`` per mimic joint (its leader: the joint at its velocity index)."""
    leader = {j.idx_v: model.names[i] for i, j in enumerate(model.joints) if i and j.nv}
    out = []
    for i in range(1, model.njoints):
        if model.joints[i].shortname() == "JointModelMimic":
            j = model.joints[i].extract()
            out.append(f"{model.names[i]} = {float(j.scaling):.4g} {leader[j.idx_v]} "
                       f"+ {float(j.offset):.4g}")  # fmt: skip
    return out


def robot_text(name: str, source: str, model: Any, locked: Mapping[str, float]) -> str:
    """``Robot(...)``: name, source, DOF, joints, gravity, locks, mimic joints.

    Each joint with its type and limits; each mimic joint as ``j3 = -1.7 j2 + 0.25``.
    """
    from .frames import joint_units
    from .mimic import controlled_joints

    units = joint_units(model)
    joints = []
    for i, ((jid, j), unit) in enumerate(zip(controlled_joints(model), units, strict=True)):
        if i == _MAX_JOINTS:
            joints.append(f"... (+{len(units) - _MAX_JOINTS} more)")
            break
        jname = model.names[jid]
        lo, hi = model.lowerPositionLimit[j.idx_q], model.upperPositionLimit[j.idx_q]
        span = "continuous" if j.nq == 2 else f"[{lo:.3g}, {hi:.3g}] {unit}"
        joints.append(f"{jname} {span}")
    gravity = float(math.sqrt(sum(float(g) ** 2 for g in model.gravity.linear)))
    lines = [
        f"Robot({name!r} from {source!r}: {model.nv} DOF (nq = {model.nq}), "
        f"gravity {gravity:.4g} m/s^2",
        f"  joints: {'; '.join(joints)}",
    ]
    if locked:
        lines.append(f"  locked: {', '.join(f'{k} = {v:.3g}' for k, v in locked.items())}")
    follows = _mimic_text(model)
    if follows:
        lines.append(f"  mimic: {'; '.join(follows)}")
    return "\n".join(lines) + ")"


def comparison_text(results: Mapping[str, Any]) -> str:
    """``Comparison(...)``: one line per controller with its status and key metrics."""
    lines = [f"Comparison({len(results)} controllers"]
    rms, umax = metric("rms_error_after_transient"), metric("max_abs_torque")
    for name, result in results.items():
        m = result.summary.get("metrics", {}) or {}
        shown = [
            f"{label} [{_unit_text(result.summary, key)}] "
            f"{', '.join(_num(v) for v in (m.get(key.name) or [])[:_MAX_JOINTS])}"
            for label, key in (("RMS error after transient", rms), ("max |u|", umax))
        ]
        lines.append(f"  {name}: status {result.status}, {', '.join(shown)}")
    return "\n".join(lines) + ")"
