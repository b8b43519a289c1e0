"""A result's arrays as labelled tables: names, units, pandas DataFrames and xarray Datasets.

Every logged array of ``timeseries.npz`` has one row per logged time and, per column, a joint
(nv-sized arrays: velocities, accelerations, torques, Ψ) or a configuration coordinate (nq-sized
arrays: q; a continuous joint has two coordinates, cos and sin of its angle). Units follow the
joint type: a revolute or continuous joint is measured in rad and driven in N m, a prismatic joint
in m and N. In an xarray Dataset every per-joint variable is on the ``joint`` dimension, q
included (:func:`to_xarray`); :func:`comparison_to_xarray` stacks runs on a ``controller``
dimension.

pandas and xarray are optional (``pip install 'tdefx-pin[data]'``) and imported only here, when a
table is asked for.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .exceptions import ConfigError

__all__ = [
    "array_units",
    "comparison_to_xarray",
    "coordinate_names",
    "effort_units",
    "joint_units",
    "require_module",
    "to_dataframe",
    "to_xarray",
    "without_absent_outputs",
]

#: Arrays indexed by configuration coordinate (nq columns); every other 2-D array is per joint.
CONFIGURATION_ARRAYS = frozenset({"q", "q_ref", "q_meas"})

#: Unit of each per-joint array as a template: ``{x}`` joint unit (rad, m), ``{f}`` effort unit
#: (N m, N). Scalar arrays have fixed units.
_JOINT_UNIT = {
    "error": "{x}",
    "dq": "{x}/s", "dq_ref": "{x}/s", "dq_meas": "{x}/s",
    "ddq": "{x}/s^2", "ddq_meas": "{x}/s^2", "psi": "{x}/s^2", "psi_hat": "{x}/s^2",
    "u": "{f}", "u_cmd": "{f}", "u_reported": "{f}", "tau_friction": "{f}",
    "q_motor": "{x}", "dq_motor": "{x}/s", "tau_spring": "{f}",
    "s": "law-defined",
}  # fmt: skip
_SCALAR_UNIT = {"t": "s", "tde_condition": "1", "rnea_residual": "N m"}


def joint_units(model: Any) -> list[str]:
    """``"m"`` for each prismatic joint of a Pinocchio model, ``"rad"`` for the others."""
    from .mimic import controlled_joints

    return ["m" if _is_prismatic(j.shortname()) else "rad" for _, j in controlled_joints(model)]


def effort_units(model: Any) -> list[str]:
    """``"N"`` for each prismatic joint (a force), ``"N m"`` for the others (a torque)."""
    return ["N" if u == "m" else "N m" for u in joint_units(model)]


def coordinate_names(model: Any) -> list[str]:
    """Names of the nq configuration coordinates: the joint's name, or ``name.cos``/``name.sin``."""
    from .mimic import controlled_joints

    out: list[str] = []
    for i, joint in controlled_joints(model):
        name = str(model.names[i])
        out.extend([name] if joint.nq == 1 else [f"{name}.cos", f"{name}.sin"][: joint.nq])
    return out


def _is_prismatic(shortname: str) -> bool:
    """Pinocchio's prismatic joint models are ``JointModelP*`` (PX, PY, PZ, PrismaticUnaligned)."""
    return shortname.startswith("JointModelP")


def array_units(
    name: str, joint_unit: Sequence[str], effort_unit: Sequence[str]
) -> list[str] | str:
    """Units of array ``name``: one string for a scalar array, else one per column.

    Args:
        name: An array of ``timeseries.npz`` (``"dq"``, ``"u"``, ``"t"``, ...).
        joint_unit: ``"rad"`` or ``"m"`` per joint.
        effort_unit: ``"N m"`` or ``"N"`` per joint.
    """
    if name in _SCALAR_UNIT:
        return _SCALAR_UNIT[name]
    if name in CONFIGURATION_ARRAYS:
        raise ValueError("configuration arrays have per-coordinate units: use coordinate_units")
    template = _JOINT_UNIT.get(name, "unknown")
    return [template.format(x=x, f=f) for x, f in zip(joint_unit, effort_unit, strict=True)]


def coordinate_units(coordinates: Sequence[str], joint_names: Sequence[str],
                     joint_unit: Sequence[str]) -> list[str]:  # fmt: skip
    """Unit of each configuration coordinate: the joint's unit, or ``"1"`` for cos/sin pairs."""
    unit = dict(zip(joint_names, joint_unit, strict=True))
    return [unit.get(c, "1") for c in coordinates]


class _Layout:
    """Column names and units of a result, read from its summary (old results: all revolute)."""

    def __init__(self, summary: Mapping[str, Any], arrays: Mapping[str, NDArray[np.float64]]):
        self.joints = list(summary.get("joint_names") or _default_names(arrays))
        n = len(self.joints)
        self.joint_unit = list(summary.get("joint_units") or ["rad"] * n)
        self.effort_unit = list(summary.get("effort_units") or ["N m"] * n)
        nq = int(summary.get("nq", n))
        default = self.joints if nq == n else [f"q{i}" for i in range(nq)]
        self.coordinates = list(summary.get("q_coordinates") or default)

    def columns(self, name: str, width: int) -> tuple[list[str], list[str] | str]:
        """Column labels and units of a 2-D array ``name`` with ``width`` columns."""
        if name in CONFIGURATION_ARRAYS:
            labels = self.coordinates
            units: list[str] | str = coordinate_units(labels, self.joints, self.joint_unit)
        else:
            labels = self.joints
            units = array_units(name, self.joint_unit, self.effort_unit)
        if len(labels) != width:
            raise ConfigError(
                f"array {name!r} has {width} columns but the result names {len(labels)}; "
                "the result files do not belong together"
            )
        return labels, units


def _default_names(arrays: Mapping[str, NDArray[np.float64]]) -> list[str]:
    width = next((a.shape[1] for k, a in arrays.items() if a.ndim == 2 and k == "u"), 0)
    return [f"joint{i + 1}" for i in range(width)]


def require_module(module: str) -> Any:
    """Import the optional library ``module`` (pandas, xarray), or say how to install it.

    Raises:
        ConfigError: The library is not installed.
    """
    try:
        return __import__(module)
    except ImportError:
        raise ConfigError(
            f"{module} is not installed; install it with: pip install 'tdefx-pin[data]'"
        ) from None


def without_absent_outputs(
    arrays: Mapping[str, NDArray[np.float64]], summary: Mapping[str, Any]
) -> dict[str, NDArray[np.float64]]:
    """``arrays`` with NaN for the outputs the controller does not give (Ψ̂, S).

    A law without an estimate or a sliding variable logs zeros there (a result file holds no
    NaN), and ``summary["controller_provides"]`` says which are real; in a table, a zero
    would read as an estimate Ψ̂ = 0 (for CTC, AFxSMC, AFTFOSMC) or S = 0 (for TDC).
    """
    provides = summary.get("controller_provides")
    out = dict(arrays)
    if isinstance(provides, Mapping):
        for name, given in provides.items():
            if given is False and name in out:
                out[name] = np.full(np.shape(out[name]), np.nan)
    return out


def to_dataframe(arrays: Mapping[str, NDArray[np.float64]], summary: Mapping[str, Any]) -> Any:
    """The logged arrays as one pandas DataFrame indexed by ``t`` [s].

    Columns are ``<array>.<joint>`` (``q.joint1``, ``psi_hat.joint2``; a continuous joint's
    configuration gives ``q.<joint>.cos`` and ``q.<joint>.sin``) and scalar arrays by name. The
    units of every column are in ``df.attrs["units"]``. An output the controller does not
    give (``psi_hat`` of a law without TDE, ``s`` of one without a sliding variable) is NaN
    (:func:`without_absent_outputs`).
    """
    pd = require_module("pandas")
    arrays = without_absent_outputs(arrays, summary)
    layout, columns, units = _Layout(summary, arrays), {}, {}
    for name in sorted(k for k in arrays if k != "t"):
        values = np.asarray(arrays[name])
        if values.ndim == 1:
            columns[name] = values
            units[name] = _SCALAR_UNIT.get(name, "unknown")
            continue
        labels, unit = layout.columns(name, values.shape[1])
        for i, label in enumerate(labels):
            columns[f"{name}.{label}"] = values[:, i]
            units[f"{name}.{label}"] = unit[i] if isinstance(unit, list) else unit
    index = pd.Index(np.asarray(arrays.get("t", np.arange(0))), name="t")
    frame = pd.DataFrame(columns, index=index)
    frame.attrs["units"] = {"t": "s", **units}
    return frame


def to_xarray(arrays: Mapping[str, NDArray[np.float64]], summary: Mapping[str, Any]) -> Any:
    """The logged arrays as an xarray Dataset on dims ``t`` and ``joint``.

    Every per-joint variable is on ``joint`` (``ds.q.sel(joint="joint2")``), the positions
    ``q``, ``q_ref`` and ``q_meas`` included: a continuous joint's position there is its angle
    ``atan2(sin, cos)`` [rad], and its two configuration coordinates, exactly as logged, are in
    ``q_circle`` (``q_ref_circle``, ``q_meas_circle``) on dims ``continuous_joint`` and
    ``circle`` (``"cos"``, ``"sin"``), present only on an arm with continuous joints.

    Units: each variable's ``units`` attribute is one unit string (``"rad/s"``, ``"N m"``).
    On an arm whose joints differ (revolute and prismatic) the per-joint units are the
    ``joint_units`` (``rad``/``m``) and ``effort_units`` (``N m``/``N``) coordinates; a variable
    whose unit then differs between joints has no ``units`` but ``units_per_joint``, its unit in
    terms of them (``"joint_units/s"``). The run's description (robot, controller, scenario,
    status, dt, seed) is in ``ds.attrs``. An output the controller does not give (``psi_hat``
    of a law without TDE, ``s`` of one without a sliding variable) is NaN
    (:func:`without_absent_outputs`).
    """
    xr = require_module("xarray")
    arrays = without_absent_outputs(arrays, summary)
    layout = _Layout(summary, arrays)
    continuous = _continuous_joints(layout)
    data: dict[str, Any] = {}
    for name in sorted(k for k in arrays if k != "t"):
        values = np.asarray(arrays[name])
        if values.ndim == 1:
            data[name] = (("t",), values, {"units": _SCALAR_UNIT.get(name, "unknown")})
        elif name in CONFIGURATION_ARRAYS:
            layout.columns(name, values.shape[1])  # the widths belong together
            data[name] = (("t", "joint"), _joint_positions(values, layout),
                          _units_attrs(layout.joint_unit, "joint_units"))  # fmt: skip
            if continuous:
                circle = _circle(values, layout, continuous)
                data[f"{name}_circle"] = (
                    ("t", "continuous_joint", "circle"),
                    circle,
                    {"units": "1"},
                )
        else:
            _, unit = layout.columns(name, values.shape[1])
            data[name] = (("t", "joint"), values, _variable_units(name, layout, unit))
    coords: dict[str, Any] = {
        "t": ("t", np.asarray(arrays.get("t", np.arange(0))), {"units": "s"}),
        "joint": ("joint", layout.joints),
        "joint_units": ("joint", layout.joint_unit),
        "effort_units": ("joint", layout.effort_unit),
    }
    if continuous:
        coords["continuous_joint"] = ("continuous_joint", continuous)
        coords["circle"] = ("circle", ["cos", "sin"])
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(_metadata(summary))
    return ds


def comparison_to_xarray(results: Mapping[str, Any]) -> Any:
    """Runs of one set-up (``Comparison.results``) as one Dataset with a ``controller`` dim.

    Each run's Dataset (:func:`to_xarray`) is stacked along ``controller`` (the comparison's
    names, in its order), aligned on ``t``: a run that stopped early (diverged, interrupted)
    is NaN after its last row, and a variable a controller does not log (``tde_condition``
    of a law without TDE) or does not give (``psi_hat``, ``s``) is NaN for it. Each run's
    ``status`` is a coordinate on ``controller``; ``attrs`` keeps what every run shares
    (robot, scenario, dt, ...).
    """
    xr = require_module("xarray")
    if not results:
        raise ConfigError("nothing to stack: the comparison has no runs")
    names = list(results)
    sets = [r.to_xarray() for r in results.values()]
    controller = xr.DataArray(np.array(names, dtype=object), dims="controller", name="controller")
    ds = xr.concat(sets, dim=controller, join="outer", combine_attrs="drop_conflicts")
    status = [str(r.summary.get("status", "")) for r in results.values()]
    return ds.assign_coords(status=("controller", np.array(status, dtype=object)))


def _continuous_joints(layout: _Layout) -> list[str]:
    """The joints whose configuration is a (cos, sin) pair."""
    return [j for j in layout.joints if f"{j}.cos" in layout.coordinates]


def _joint_positions(values: NDArray[np.float64], layout: _Layout) -> NDArray[np.float64]:
    """[rows, nq] configuration -> [rows, nv] joint positions (a cos/sin pair -> its angle)."""
    columns = []
    for joint in layout.joints:
        if joint in layout.coordinates:
            columns.append(values[:, layout.coordinates.index(joint)])
        else:
            cos = values[:, layout.coordinates.index(f"{joint}.cos")]
            sin = values[:, layout.coordinates.index(f"{joint}.sin")]
            columns.append(np.arctan2(sin, cos))
    return np.stack(columns, axis=1) if columns else values[:, :0]


def joint_position(
    arrays: Mapping[str, NDArray[np.float64]], summary: Mapping[str, Any], name: str, j: int
) -> NDArray[np.float64]:
    """Joint ``j``'s position [rad or m] over time from configuration array ``name`` (``q``).

    A continuous joint's (cos, sin) pair gives its angle ``atan2(sin, cos)`` in (-π, π], as
    :func:`to_xarray` reports it; every other joint gives its logged coordinate.
    """
    values = np.asarray(arrays[name])
    return _joint_positions(values, _Layout(summary, arrays))[:, j]


def _circle(
    values: NDArray[np.float64], layout: _Layout, continuous: Sequence[str]
) -> NDArray[np.float64]:
    """[rows, continuous joints, 2]: the logged cos and sin of each continuous joint."""
    index = [[layout.coordinates.index(f"{j}.{c}") for c in ("cos", "sin")] for j in continuous]
    return values[:, np.asarray(index)]


def _variable_units(name: str, layout: _Layout, unit: list[str] | str) -> dict[str, str]:
    """The units attributes of per-joint variable ``name`` (see :func:`to_xarray`)."""
    if isinstance(unit, str) or len(set(unit)) == 1:
        return {"units": unit if isinstance(unit, str) else unit[0]}
    template = _JOINT_UNIT.get(name, "unknown")
    return {"units_per_joint": template.format(x="joint_units", f="effort_units")}


def _units_attrs(per_joint: Sequence[str], coordinate: str) -> dict[str, str]:
    """``units`` if every joint has one unit, else ``units_per_joint`` naming the coordinate."""
    if len(set(per_joint)) <= 1:
        return {"units": per_joint[0] if per_joint else "1"}
    return {"units_per_joint": coordinate}


def _metadata(summary: Mapping[str, Any]) -> dict[str, Any]:
    """Plain scalar attributes of a run (netCDF-safe: str, int, float)."""
    keys = ("robot", "controller", "scenario", "status", "dt", "duration", "simulated_time",
            "seed", "engine", "n_dof")  # fmt: skip
    return {k: summary[k] for k in keys if isinstance(summary.get(k), (str, int, float))}
