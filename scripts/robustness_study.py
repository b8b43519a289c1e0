"""Robustness atlas: the non-ideality level at which each law stops tracking, per arm.

For each arm × law × non-ideality ("knob") the script finds the *breaking point*: the mildest
tested level at which a run leaves the tracking band (see :func:`classify`), bracketed by the
most severe level still inside it. Every level is evaluated by a real sweep
(:func:`tdefx_pin.sweep.run_sweep`, the engine of ``tdefx-sweep``): one sweep over the knob's
coarse grid, then a bisection (one single-run sweep per step) inside the first failing
interval. Writes ``docs/robustness.md`` and ``docs/figures/robustness_*.png``::

    python scripts/robustness_study.py [--workers 2] [--quick]

``--quick`` is a smoke run (the paper's arm, two laws, two knobs, short runs) that writes
into ``--data`` instead of ``docs/``. A knob whose setting this build does not accept is
reported as "not measured: <knob> not available", never guessed. ``--real-only`` runs only
the real-profile rows (a few CPU minutes: 120 s wall on 2 workers) and replaces that
section of the existing page.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import io
import logging
import math
import multiprocessing
import os
import platform
import re
import shlex
import shutil
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PAPER_ARM = "robots/two_link.urdf"
ARMS = (PAPER_ARM, "ur5", "panda")
LAWS = ("tdefxfsmc", "tdc", "tde-nftsmc", "ctc")
MODEL_BASED = ("ctc",)
TDE_LAWS = ("tdefxfsmc", "tdc", "tde-nftsmc")
BAND = 1e-2  # [rad] max |ε| over t >= transient, worst joint (the package's settling tolerance)
BASE_SCENARIO = "uncertain"

log = logging.getLogger("robustness_study")


# --------------------------------------------------------------------------- pure helpers


def classify(row: Mapping[str, str], band: float = BAND) -> tuple[bool, str]:
    """Whether one ``summary.csv`` row tracks within the band, and why not.

    A run tracks when its status is ``ok`` and ``max_abs_error_after_transient`` (the true
    error |ε| of the worst joint over t >= transient, every control step) is <= ``band``.

    Args:
        row: A row of a sweep's ``summary.csv`` (text values).
        band: Tracking band [rad].

    Returns:
        ``(tracks, reason)``; ``reason`` is ``"ok"``, the status (``diverged``, ``failed``,
        ``crashed``), ``"nan"`` for a missing error, or ``"> band"``.
    """
    status = row.get("status", "")
    if status != "ok":
        return False, status or "no status"
    text = row.get("max_abs_error_after_transient", "")
    try:
        err = float(text)
    except ValueError:
        return False, "nan"
    if not math.isfinite(err):
        return False, "nan"
    return (True, "ok") if err <= band else (False, "> band")


def midpoint(a: float, b: float, space: str, snap: Callable[[float], float] | None = None
             ) -> float | None:  # fmt: skip
    """The bisection point between two knob levels, or ``None`` when none lies between.

    Args:
        a: Level that tracks.
        b: Level that fails.
        space: ``"log"`` (geometric mean of the magnitudes, sign kept; arithmetic when an end
            is 0) or ``"factor"`` (geometric mean of 1 + v, for a relative model error).
        snap: Maps a level to the nearest valid one (integers, dt dividing the duration).

    Returns:
        A level strictly between ``a`` and ``b`` after snapping, or ``None``.
    """
    if space == "factor":
        m = math.sqrt((1.0 + a) * (1.0 + b)) - 1.0
    elif space == "log":
        if a == 0.0 or b == 0.0 or (a < 0) != (b < 0):
            m = 0.5 * (a + b)
        else:
            m = math.copysign(math.sqrt(abs(a) * abs(b)), a)
    else:
        raise ValueError(f"unknown bisection space {space!r}; use 'log' or 'factor'")
    if snap is not None:
        m = snap(m)
    lo, hi = min(a, b), max(a, b)
    return m if lo < m < hi else None


@dataclass
class Breaking:
    """Result of a breaking-point search over one knob.

    Attributes:
        good: The most severe level that tracked below the first failure (``None``: even the
            mildest level failed).
        bad: The mildest level that failed (``None``: every level tracked).
        evaluations: Every level evaluated, in order, with whether it tracked.
        non_monotone: A grid level more severe than ``bad`` tracked again.
    """

    good: float | None
    bad: float | None
    evaluations: list[tuple[float, bool]] = field(default_factory=list)
    non_monotone: bool = False


def find_breaking_point(
    grid: Sequence[float],
    tracks: Callable[[list[float]], list[bool]],
    steps: int,
    space: str = "log",
    snap: Callable[[float], float] | None = None,
) -> Breaking:
    """Bracket and bisect the level at which a (monotone) predicate stops holding.

    ``tracks`` is called once on the whole grid (one sweep), then once per bisection step
    on a single level. The threshold lies in ``(good, bad]``.

    Args:
        grid: Knob levels ordered from mild to severe (for encoder counts: descending).
        tracks: Evaluates levels; returns one bool per level (True = inside the band).
        steps: Bisection steps after the grid.
        space: Bisection space (:func:`midpoint`).
        snap: Valid-level snapping (:func:`midpoint`).

    Returns:
        The bracket and every evaluation.
    """
    levels = list(grid)
    if not levels:
        raise ValueError("a breaking-point search needs at least one level")
    oks = tracks(levels)
    result = Breaking(None, None, list(zip(levels, oks, strict=True)))
    first_bad = next((i for i, ok in enumerate(oks) if not ok), None)
    if first_bad is None:
        result.good = levels[-1]
        return result
    result.bad = levels[first_bad]
    result.non_monotone = any(oks[first_bad + 1 :])
    if first_bad == 0:
        return result
    result.good = levels[first_bad - 1]
    for _ in range(steps):
        m = midpoint(result.good, result.bad, space, snap)
        if m is None:
            break
        ok = tracks([m])[0]
        result.evaluations.append((m, ok))
        if ok:
            result.good = m
        else:
            result.bad = m
    return result


def severity_ratio(value: float, typical: float, descending: bool = False, space: str = "log"
                   ) -> float:  # fmt: skip
    """How many times more severe than a typical real-arm level a level is (> 1: beyond it).

    Args:
        value: A knob level (e.g. the breaking level).
        typical: Typical level on a real arm.
        descending: Severity grows as the level falls (encoder counts).
        space: ``"factor"`` compares log(1 + v) (a relative model error), else the levels.
    """
    if space == "factor":
        return math.log1p(value) / math.log1p(typical)
    if descending:
        return typical / value
    return value / typical


# --------------------------------------------------------------------------- knobs


@dataclass(frozen=True)
class Knob:
    """One non-ideality: one ``--vary`` key, its grid and how to read it.

    Attributes:
        name: Short id (file names, commands).
        label: What it is, with its unit.
        key: The ``tdefx-sweep --vary`` key.
        grid: Levels from mild to severe.
        scenario: Scenario component it needs, added to the base scenario (or ``""``).
        sets: Settings held fixed for it (``--set``).
        laws: Laws it applies to (``None``: all); the others are "n/a".
        space: Bisection space (:func:`midpoint`).
        integer: Levels are integers.
        descending: Severity grows as the level falls.
        typical: A typical level on a real arm (per arm where it depends on the arm).
        typical_note: Where the typical level comes from.
        na_reason: Why it does not apply to the laws outside ``laws``.
        reference: ``tdefx-sweep --reference`` for this knob (``None``: each arm's default).
    """

    name: str
    label: str
    key: str
    grid: tuple[float, ...]
    scenario: str = ""
    sets: Mapping[str, Any] = field(default_factory=dict)
    laws: tuple[str, ...] | None = None
    space: str = "log"
    integer: bool = False
    descending: bool = False
    typical: Mapping[str, float] = field(default_factory=dict)
    typical_note: str = ""
    na_reason: str = ""
    reference: str | None = None
    #: The knob's level with its effect absent, run first when ``sets`` change the default run
    #: (e.g. backlash 0 on the elastic arm): a base that breaks is no breaking point (None: none).
    base_level: float | None = None

    def typical_for(self, arm: str) -> float | None:
        """The typical level for ``arm`` (``"*"`` is every arm)."""
        return self.typical.get(arm, self.typical.get("*"))


#: Where the typical joint stiffness comes from (no arm publishes its gears' stiffness).
_STIFFNESS_NOTE = (
    "Harmonic Drive CHA series documentation (1018854 12/2015 V01, §4.2 'Calculation of the "
    "torsion angle', worked example): K1 = 6.7e4 N·m/rad up to T1 = 29 N·m, K2 = 1.1e5, "
    "K3 = 1.2e5; K1, the low-torque stiffness, of one catalogue gear (an order of magnitude, "
    "not an arm's identified value)"
)
#: Where the typical backlash comes from.
_BACKLASH_NOTE = (
    "assumed: harmonic drives are sold as zero-backlash (Harmonic Drive RH series spec sheet, "
    "'ZERO BACKLASH'); 1 arcmin = 2.9e-4 rad of lost motion, the size of the catalogue's "
    "hysteresis loss, for a worn or preloaded-off drive"
)


#: What the backlash row's numbers are (its runs carry ``convergence_caveat``).
_BACKLASH_CAVEAT = (
    "The backlash row's runs (2 RK4 substeps) are not converged over the dead band's kinks: "
    "RK4 is about first order there and the energy balance, which closes, does not check it "
    "(docs/guide/outputs.md; each run's summary.json carries `convergence_caveat`). Checked "
    "on two_link/tdefxfsmc at 32 substeps, the verdicts of its cell hold (max error after the "
    "transient within 5.2 %), but the torque total variation after the transient moves by "
    "3.5–5 %."
)


def _panda_current_bandwidth() -> float:
    """The panda real profile's current-loop bandwidth [Hz] (its source: the profile's file)."""
    from tdefx_pin.profiles import load_profile

    return float(load_profile("real", "panda").sections["scenario"]["current_bandwidth"])


def knobs() -> list[Knob]:
    """The non-idealities of the atlas (one entry each)."""
    return [
        Knob("noise_q", "sensor noise on q, σ_q [rad] (σ_q̇ = 0)", "noise_q",
             (1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1), "noise", {"noise_dq": 0.0},
             typical={"*": 1e-5}, typical_note="σ of a 17-bit encoder's quantisation (4.8e-5/√12)"),
        Knob("noise_dq", "sensor noise on q̇, σ_q̇ [rad/s] (σ_q = 0)", "noise_dq",
             (1e-4, 1e-3, 1e-2, 1e-1, 1.0, 10.0), "noise", {"noise_q": 0.0},
             typical={"*": 1e-2}, typical_note="1e-5 rad differentiated over 1 ms"),
        Knob("sensor_delay", "sensor delay [control periods of 1e-4 s]", "sensor_delay",
             (0, 1, 3, 10, 30, 100, 300, 1000), integer=True,
             typical={"*": 10}, typical_note="1 ms: one control period of a 1 kHz loop (the "
             "panda real profile's sensor_delay = 1 at dt = 1e-3 s, 'assumed: libfranka reads "
             "the state and sends the command once per 1 ms cycle')"),
        Knob("sensor_delay_naive", "sensor delay [control periods of 1e-4 s], naive TDE pair "
             "(tde_aligned = false: q̈ of k − d with u of k − 1)", "sensor_delay",
             (0, 1, 3, 10, 30, 100, 300, 1000), sets={"tde_aligned": "false"}, laws=TDE_LAWS,
             integer=True, typical={"*": 10}, typical_note="as sensor delay",
             na_reason="ctc has no TDE pair"),
        Knob("current_bandwidth", "current-loop bandwidth f_c [Hz] (applied torque = first-order "
             "lag of the setpoint)", "current_bandwidth", (3000, 1000, 300, 100, 30, 10),
             descending=True, typical={"*": _panda_current_bandwidth()},
             typical_note="libfranka's 100 Hz command low-pass at its 1 kHz loop as the lag of "
             "equal per-period gain, ln(1 + 2π·100 Hz·1 ms)/(2π·1 ms): the panda real "
             "profile's current_bandwidth"),
        Knob("torque_rate_limit", "torque-rate limit R [N·m/s]", "torque_rate_limit",
             (1e6, 1e5, 1e4, 1e3, 1e2, 10.0), descending=True, typical={"*": 1000.0},
             typical_note="libfranka's kMaxTorqueRate, 1000 N·m/s"),
        Knob("tde_delay", "TDE delay z [control periods of 1e-4 s]", "tde_delay",
             (1, 3, 10, 30, 100, 300, 1000), laws=TDE_LAWS, integer=True,
             typical={"*": 10}, typical_note="q̈ and u 1 ms old",
             na_reason="ctc has no TDE"),
        Knob("encoder_counts", "encoder counts per revolution", "encoder_counts",
             (2**22, 2**18, 2**14, 2**12, 2**10, 2**8), integer=True, descending=True,
             typical={"*": 2**17}, typical_note="17-bit absolute encoder"),
        Knob("coulomb", "Coulomb friction per joint [N·m] (scenario friction, Stribeck and "
             "viscous 0)", "coulomb", (0.01, 0.1, 1.0, 10.0, 100.0, 1000.0), "friction",
             {"stribeck": 0.0, "viscous_friction": 0.0},
             typical={PAPER_ARM: 1.0, "ur5": 5.0, "panda": 2.0},
             typical_note="order of identified joint friction (an assumption)"),
        Knob("coulomb_sine", "Coulomb friction per joint [N·m], sinusoidal reference "
             "(velocity reversals; Stribeck and viscous 0)", "coulomb",
             (0.01, 0.1, 1.0, 10.0, 100.0, 1000.0), "friction",
             {"stribeck": 0.0, "viscous_friction": 0.0}, reference="sinusoid",
             typical={PAPER_ARM: 1.0, "ur5": 5.0, "panda": 2.0},
             typical_note="as above"),
        Knob("dt", "control period dt [s] (= TDE delay for tde_delay = 1)", "dt",
             (2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2),
             typical={"*": 1e-3}, typical_note="1 kHz, the Panda's FCI rate"),
        Knob("payload", "payload mass [kg] attached at t = 1 s (scenario payload)",
             "payload_mass", (0.1, 1.0, 10.0, 100.0, 1000.0), "payload",
             typical={PAPER_ARM: 1.0, "ur5": 5.0, "panda": 3.0},
             typical_note="rated payload (UR5 5 kg, Panda 3 kg; 1 kg for the paper's arm)"),
        Knob("armature", "armature (reflected rotor inertia) per joint [kg·m²], on the "
             "diagonal of M", "armature", (1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0),
             typical=_profile_typical("armature"), typical_note=_profile_note("armature")),
        Knob("joint_stiffness", "joint stiffness K per joint [N·m/rad] (elastic joints, motor "
             "inertia B = 0.1 kg·m², link-side sensors; 4 RK4 substeps resolve the spring)",
             "joint_stiffness", (1e6, 3e5, 1e5, 3e4, 1e4, 3e3),
             sets={"motor_inertia": 0.1, "substeps": 4}, descending=True,
             typical={"*": 6.7e4}, typical_note=_STIFFNESS_NOTE),
        Knob("backlash", "backlash b per joint [rad] (elastic joints at the typical K, "
             "B = 0.5 kg·m², motor-side sensors, 2 RK4 substeps)", "backlash",
             (1e-5, 1e-4, 1e-3, 1e-2, 1e-1),
             sets={"joint_stiffness": 6.7e4, "motor_inertia": 0.5, "measure_side": "motor",
                   "substeps": 2}, base_level=0.0,
             typical={"*": 2.9e-4}, typical_note=_BACKLASH_NOTE),
        Knob("model_error_up", "model error, nominal inertia × (1 + e), e > 0", "model_error",
             (0.1, 0.3, 1.0, 3.0, 10.0), laws=MODEL_BASED, space="factor",
             typical={"*": 0.2}, typical_note="20 % inertia error",
             na_reason="model-free"),
        Knob("model_error_down", "model error, nominal inertia × (1 + e), e < 0", "model_error",
             (-0.1, -0.3, -0.6, -0.9, -0.99), laws=MODEL_BASED, space="factor",
             typical={"*": -0.2}, typical_note="20 % inertia error",
             na_reason="model-free"),
    ]  # fmt: skip


def _profile_typical(key: str) -> dict[str, float]:
    """Per arm of the atlas, the largest value its ``real`` profile gives ``key`` (if any)."""
    out = {}
    for arm, prof in real_profiles().items():
        for table in prof.sections.values():
            if key in table:
                v = table[key]
                out[arm] = float(max(v) if isinstance(v, list) else v)
    return out


def _profile_note(key: str) -> str:
    """The sources of ``key`` in the ``real`` profiles (largest value per arm), by arm."""
    notes = []
    for arm, prof in real_profiles().items():
        for section, table in prof.sections.items():
            if key in table:
                notes.append(f"{arm} (tdefx_pin/profiles/{arm}_{prof.name}.toml, largest "
                             f"joint): {prof.sources[f'{section}.{key}']}")  # fmt: skip
    return "; ".join(notes) + "; none sourced for the paper's arm"


def snapper(knob: Knob, duration: float) -> Callable[[float], float] | None:
    """Valid-level snapping for a knob: integers, or a dt that divides the run."""
    if knob.integer:
        return lambda v: float(round(v))
    if knob.key == "dt":
        return lambda v: duration / max(1, round(duration / v))
    return None


def fmt_level(v: float | None, knob: Knob, pow2: bool = False) -> str:
    """A knob level as the page prints it (``pow2``: encoder counts as 2^n where exact)."""
    if v is None:
        return "—"
    if knob.integer:
        n = round(v)
        exact = pow2 and knob.descending and n > 0 and n & (n - 1) == 0
        return f"2^{n.bit_length() - 1}" if exact else str(n)
    return f"{v:.3g}"


# --------------------------------------------------------------------------- running cells


@dataclass
class Cell:
    """One arm × law × knob search (knob ``None``: the baseline run without a knob)."""

    arm: str
    law: str
    knob: str | None


@dataclass
class CellResult:
    """What one cell measured (plain data, returned by a worker process)."""

    arm: str
    law: str
    knob: str | None
    good: float | None = None
    bad: float | None = None
    non_monotone: bool = False
    runs: list[dict[str, Any]] = field(default_factory=list)
    commands: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    error: str = ""
    base_breaks: str = ""  # why the knob's own base (its effect absent) broke, if it did


def _scenario(knob: Knob | None) -> str:
    return BASE_SCENARIO + (f",{knob.scenario}" if knob is not None and knob.scenario else "")


def _text(value: Any) -> str:
    """A ``--set`` value as the command line gives it (numbers in ``%g``, text as is)."""
    return f"{value:g}" if isinstance(value, int | float) else str(value)


def sweep_command(cell: Cell, knob: Knob | None, levels: Sequence[float], opts: Mapping[str, Any],
                  out: str) -> str:  # fmt: skip
    """The ``tdefx-sweep`` command line that re-runs one sweep of a cell exactly."""
    words = ["tdefx-sweep", cell.arm, "--controller", cell.law, "--scenario", _scenario(knob),
             "--duration", f"{opts['duration']:g}", "--seed", "0"]  # fmt: skip
    words += ["--set", f"transient={opts['transient']:g}"]
    if knob is not None:
        words += [w for k, v in knob.sets.items() for w in ("--set", f"{k}={_text(v)}")]
        words += ["--reference", knob.reference] if knob.reference else []
        values = ",".join(f"{int(v)}" if knob.integer else repr(float(v)) for v in levels)
        words += ["--vary", f"{knob.key}={values}"]
    return shlex.join([*words, "--out", out])


def _sweep(cell: Cell, knob: Knob | None, levels: list[float], opts: Mapping[str, Any],
           res: CellResult) -> list[bool]:  # fmt: skip
    """One real sweep over ``levels``; appends its rows and command to ``res``."""
    from tdefx_pin.sweep import SweepSpec, parse_axis, read_rows, run_sweep

    k = len(res.commands)
    out = Path(opts["data"]) / f"{Path(cell.arm).stem}-{cell.law}-{cell.knob or 'base'}-{k}"
    shutil.rmtree(out, ignore_errors=True)
    sets: dict[str, Any] = {"transient": opts["transient"]}
    axes = []
    if knob is not None:
        sets.update(knob.sets)
        values = ",".join(f"{int(v)}" if knob.integer else repr(float(v)) for v in levels)
        axes = [parse_axis(f"{knob.key}={values}")]
    spec = SweepSpec(str(ROOT / cell.arm) if cell.arm.endswith(".urdf") else cell.arm, axes,
                     controller=cell.law, scenario=_scenario(knob), sets=sets,
                     simulation={"duration": opts["duration"]},
                     reference=knob.reference if knob is not None else None)  # fmt: skip
    start = time.perf_counter()
    run_sweep(spec, out, backend="serial")
    res.wall_s += time.perf_counter() - start
    res.commands.append(sweep_command(cell, knob, levels, opts, f"/tmp/rb/{out.name}"))
    rows = sorted(read_rows(out), key=lambda r: r["run_id"])
    oks = []
    for level, row in zip(levels, rows, strict=True):
        ok, why = classify(row, opts["band"])
        oks.append(ok)
        res.runs.append(
            {
                "level": level,
                "tracks": ok,
                "reason": why,
                "status": row["status"],
                "max_err": _f(row.get("max_abs_error_after_transient", "")),
                "rms_err": _f(row.get("rms_error_after_transient", "")),
                "max_u": _f(row.get("max_abs_torque", "")),
                "wall_s": _f(row.get("wall_time_s", "")),
                "error": row.get("error", ""),
            }
        )
    return oks  # fmt: skip


def _f(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def warm_up(laws: Sequence[str]) -> None:
    """Worker initializer: load the compiled kernels once, so cell wall times exclude it."""
    logging.getLogger("tdefx_pin").setLevel(logging.ERROR)
    import tdefx_pin as tp

    robot = tp.load_robot(ROOT / PAPER_ARM)
    for law in laws:
        tp.simulate(robot, tp.make_controller(law, robot=robot), BASE_SCENARIO, duration=0.01)


def run_cell(cell: Cell, opts: Mapping[str, Any]) -> CellResult:
    """Search one cell (runs in a worker process; sweeps run serially inside it)."""
    logging.getLogger("tdefx_pin").setLevel(logging.ERROR)
    res = CellResult(cell.arm, cell.law, cell.knob)
    by_name = {k.name: k for k in knobs()}
    knob = by_name.get(cell.knob) if cell.knob else None
    try:
        if cell.knob == REAL_PROFILE:
            run_real_cell(cell, opts, res)
            return res
        if knob is None:
            _sweep(cell, None, [0.0], opts, res)
            return res
        if knob.base_level is not None and not _sweep(cell, knob, [knob.base_level], opts, res)[0]:
            res.base_breaks = res.runs.pop()["reason"]  # (its command stays listed)
            return res
        found = find_breaking_point(
            knob.grid, lambda lv: _sweep(cell, knob, lv, opts, res), opts["steps"],
            knob.space, snapper(knob, opts["duration"]),
        )  # fmt: skip
        res.good, res.bad, res.non_monotone = found.good, found.bad, found.non_monotone
    except Exception as exc:  # a cell that cannot run is reported, not fatal to the atlas
        res.error = f"{type(exc).__name__}: {exc}"
    return res


REAL_PROFILE = "real"
DEFAULT_DT = 1e-4  # [s] the package's default control period (the atlas's dt)


def real_profiles() -> dict[str, Any]:
    """Every arm that ships a ``real`` profile, with that profile (read from its file)."""
    from tdefx_pin.profiles import list_profiles

    return {p.robot: p for p in list_profiles() if p.name == REAL_PROFILE}


def off_value(key: str) -> float:
    """The level at which a profile entry's effect is absent.

    Every profile key is a non-negative effect size whose lower bound 0 means "none"
    (armature, friction levels, delay, encoder counts: 0 = exact, rate limit and current
    bandwidth: 0 = ideal), except the control period, whose "off" is the atlas's dt.
    """
    return DEFAULT_DT if key == "dt" else 0.0


#: Profile entries that are integration settings, not effects of the arm: never removed (the
#: xarm7 profile's substeps resolve its damping at its 4 ms period; "off" would be no step).
NUMERICAL_KEYS = ("substeps",)


def removals(profile: Any) -> list[tuple[str, float, Any]]:
    """``(key, off value, profile value)`` for every effect entry of the profile, in file order
    (the :data:`NUMERICAL_KEYS` are left out)."""
    return [(key, off_value(key), value) for table in profile.sections.values()
            for key, value in table.items() if key not in NUMERICAL_KEYS]  # fmt: skip


def _is_off(value: Any, off: float) -> bool:
    values = value if isinstance(value, list) else [value]
    return all(float(v) == off for v in values)


def ran(r: CellResult) -> int:
    """How many of a cell's runs ran (a removal refused before running is no run)."""
    return sum(1 for x in r.runs if x.get("status") != "refused")


def refused(r: CellResult) -> int:
    """How many of a cell's removals the package refused before they ran (:func:`refused_run`)."""
    return sum(1 for x in r.runs if x.get("status") == "refused")


def run_counts(results: Sequence[CellResult]) -> str:
    """``"88 runs in 88 sweeps, 4 removals refused before running"``: what ``results`` ran.

    A refused removal's command is listed (to re-run it and see the refusal) but no sweep ran.
    """
    runs, no = sum(ran(r) for r in results), sum(refused(r) for r in results)
    sweeps = sum(len(r.commands) for r in results) - no
    text = f"{runs} run{'s' * (runs != 1)} in {sweeps} sweep{'s' * (sweeps != 1)}"
    return text + (f", {no} removal{'s' * (no != 1)} refused before running" if no else "")


def _real_sweep(cell: Cell, key: str | None, off: float, opts: Mapping[str, Any],
                res: CellResult) -> bool:  # fmt: skip
    """One single-run sweep with the arm's real profile, ``key`` set to ``off`` (None: all on)."""
    from tdefx_pin.sweep import SweepSpec, parse_axis, read_rows, run_sweep

    tag = f"without-{key}" if key else "all"
    out = Path(opts["data"]) / f"{cell.arm}-{cell.law}-real-{tag}"
    shutil.rmtree(out, ignore_errors=True)
    text = f"{key}={int(off)}" if key and off == int(off) and key != "dt" else f"{key}={off!r}"
    axes = [parse_axis(text)] if key else []
    spec = SweepSpec(cell.arm, axes, controller=cell.law, scenario=BASE_SCENARIO,
                     sets={"transient": opts["transient"]},
                     simulation={"duration": opts["duration"]},
                     profile=REAL_PROFILE)  # fmt: skip
    words = ["tdefx-sweep", cell.arm, "--profile", REAL_PROFILE, "--controller", cell.law,
             "--scenario", BASE_SCENARIO, "--duration", f"{opts['duration']:g}", "--seed", "0",
             "--set", f"transient={opts['transient']:g}"]  # fmt: skip
    words += ["--vary", text] if key else []
    res.commands.append(shlex.join([*words, "--out", f"/tmp/rb/{out.name}"]))  # also if refused
    start = time.perf_counter()
    try:
        run_sweep(spec, out, backend="serial")
    finally:
        res.wall_s += time.perf_counter() - start
    row = read_rows(out)[0]
    ok, why = classify(row, opts["band"])
    res.runs.append({"level": math.nan, "variant": key or "", "tracks": ok, "reason": why,
                     "status": row["status"],
                     "max_err": _f(row.get("max_abs_error_after_transient", "")),
                     "rms_err": _f(row.get("rms_error_after_transient", "")),
                     "max_u": _f(row.get("max_abs_torque", "")),
                     "wall_s": _f(row.get("wall_time_s", "")),
                     "error": row.get("error", "")})  # fmt: skip
    return ok


def run_real_cell(cell: Cell, opts: Mapping[str, Any], res: CellResult) -> None:
    """The real-profile row: every effect on, then each effect of the profile removed alone.

    A removal the package refuses to run (e.g. the arm's damping without its armature needs
    more RK4 substeps than the profile's) is an entry of its own (:func:`refused_run`) and the
    other removals still run; a refused all-on run is the cell's error.
    """
    from tdefx_pin.exceptions import TdefxError

    profile = real_profiles()[cell.arm]
    _real_sweep(cell, None, 0.0, opts, res)
    for key, off, value in removals(profile):
        if _is_off(value, off):
            continue
        try:
            _real_sweep(cell, key, off, opts, res)
        except TdefxError as exc:
            res.runs.append(refused_run(key, str(exc)))


def refused_run(key: str, message: str) -> dict[str, Any]:
    """The run entry of a removal refused before it ran: status ``refused``, why in ``reason``
    (``needs substeps = 212`` when the refusal names a setting to change, as ``use
    substeps=212`` or the CLI's ``use --substeps 212``; else its first line)."""
    advice = re.search(r"\buse (?:--([a-z_-]+) |([a-z_]+)=)([^\s;,)]+)", message)
    if advice:
        why = f"needs {advice.group(1) or advice.group(2)} = {advice.group(3)}"
    else:
        why = message.splitlines()[0][:80]
    return {"level": math.nan, "variant": key, "tracks": False, "reason": why,
            "status": "refused", "max_err": math.nan, "rms_err": math.nan, "max_u": math.nan,
            "wall_s": math.nan, "error": message}  # fmt: skip


def knob_available(knob: Knob, arm: str, law: str, duration: float) -> str:
    """``""`` if this build accepts the knob's settings, else the reason it does not."""
    from tdefx_pin.exceptions import TdefxError
    from tdefx_pin.sweep import SweepSpec, parse_axis, plan_sweep

    level = knob.grid[0]
    text = f"{knob.key}={int(level)}" if knob.integer else f"{knob.key}={float(level)!r}"
    try:
        plan_sweep(SweepSpec(str(ROOT / arm) if arm.endswith(".urdf") else arm,
                             [parse_axis(text)], controller=law, scenario=_scenario(knob),
                             sets=dict(knob.sets), simulation={"duration": duration},
                             reference=knob.reference))  # fmt: skip
    except TdefxError as exc:
        return str(exc)
    return ""


# --------------------------------------------------------------------------- the page


def _versions() -> dict[str, str]:
    from tdefx_pin.simulator import package_versions as versions

    return versions()


def _cell_text(r: CellResult, knob: Knob, grid_last: float) -> str:
    if r.error:
        return f"error: {r.error.splitlines()[0][:80]}"
    if r.base_breaks:
        base = fmt_level(knob.base_level, knob)
        return f"— (its base, {knob.key} = {base}, breaks: {r.base_breaks})"
    why = ""
    if r.bad is not None:
        at = [x for x in r.runs if x["level"] == r.bad]
        why = f" ({at[-1]['reason'] if at[-1]['reason'] != '> band' else 'band'})" if at else ""
    mark = " †" if r.non_monotone else ""
    if r.bad is None:
        return f"holds to {fmt_level(grid_last, knob)}"
    if r.good is None:
        return f"fails at {fmt_level(r.bad, knob)}{why}{mark}"
    return f"{fmt_level(r.good, knob)} … {fmt_level(r.bad, knob)}{why}{mark}"


def _ratio(r: CellResult, knob: Knob) -> tuple[float, str] | None:
    """Severity of the breaking level over the typical level, as (sort key, text)."""
    typical = knob.typical_for(r.arm)
    if r.error or r.base_breaks or typical is None:
        return None
    if r.bad is None:
        x = severity_ratio(knob.grid[-1], typical, knob.descending, knob.space)
        return math.inf, f"> {x:.2g}"
    x = severity_ratio(r.bad, typical, knob.descending, knob.space)
    return x, (f"≤ {x:.2g}" if r.good is None else f"{x:.2g}")


def page(results: list[CellResult], missing: dict[str, str], opts: Mapping[str, Any],
         meta: Mapping[str, Any]) -> str:  # fmt: skip
    """The Markdown page (every number from ``results``)."""
    ks = {k.name: k for k in knobs() if k.name in opts["knobs"]}
    cells = {(r.arm, r.law, r.knob): r for r in results}
    v = meta["versions"]
    lines = [
        "# Robustness atlas: which non-ideality breaks which law first",
        "",
        f"Generated by `python scripts/robustness_study.py{' --quick' if opts['quick'] else ''}`"
        f" on {meta['date']} in {meta['wall']:.0f} s wall ({run_counts(results)}, "
        f"{opts['workers']} worker processes; load average before {meta['load'][0]:.1f}). "
        f"Machine: {meta['machine']}. Versions: tdefx-pin {v['tdefx-pin']}, Pinocchio "
        f"{v['pin']}, NumPy {v['numpy']}, numba {v['numba']}, example-robot-data "
        f"{v['example-robot-data']}, Python {platform.python_version()}.",
        "",
        *_headline(cells, ks, opts),
        "## Set-up",
        "",
        f"- Arms: {', '.join(f'`{a}`' for a in opts['arms'])}; laws: "
        f"{', '.join(f'`{x}`' for x in opts['laws'])} with their default gains (the paper's "
        "for tdefxfsmc; the paper's arm's sidecar sets ᾱ = 0.6 for every TDE law).",
        f"- Every run: scenario `{BASE_SCENARIO}` (the paper's f̃ and d̃, scaled per arm) plus "
        f"the knob's scenario, {opts['duration']:g} s at dt = 1e-4 s (unless dt is the knob), "
        f"seed 0 (`--seed 0`), metrics after the transient t ≥ {opts['transient']:g} s.",
        f"- **Band**: a run *tracks* when its status is `ok` and the true tracking error of "
        f"its worst joint stays within |ε| ≤ {opts['band']:g} rad over every control step "
        f"with t ≥ {opts['transient']:g} s (`max_abs_error_after_transient`); otherwise it "
        "*breaks* (`diverged` marks a run the engine stopped).",
        f"- **Breaking point**: a `tdefx-sweep` over the knob's grid (below), then "
        f"{opts['steps']} bisection steps (one single-run sweep each; geometric midpoints, "
        "snapped to integers or to a dt that divides the run) inside the first interval "
        "where the run stops tracking. A cell `a … b` means: tracks at a, breaks at b (the "
        "threshold is in (a, b]), with why it broke at b in brackets (`band` = error above "
        "the band). `holds to x`: tracks at every level tried; `fails at x`: breaks already "
        "at the mildest level. † = a more severe grid level tracked again (not monotone).",
        "- Each knob is changed alone from the default run (noise, friction etc. off).",
        f"- Cost: {opts['duration']:g} s runs, grids of 5–8 levels and {opts['steps']} "
        "bisection steps were chosen to keep the whole atlas (knob cells and real-profile "
        "rows) within 20 min on a shared 2-core machine; each cell's sweeps run with the "
        "`serial` backend inside its worker process (cells run in parallel; the `batch` "
        "backend was not used), and each worker loads the compiled kernels once before its "
        "first cell (not counted in the cells' wall times).",
        "",
        "| knob | grid (mild → severe) | typical real-arm level | source of the typical level |",
        "|---|---|---|---|",
    ]
    for k in ks.values():
        typ = ", ".join(f"{fmt_level(x, k, pow2=True)} ({Path(a).stem if a != '*' else 'all'})"
                        for a, x in k.typical.items())  # fmt: skip
        grid = ", ".join(fmt_level(x, k, pow2=True) for x in k.grid)
        lines.append(f"| {k.label} | {grid} | {typ} | {k.typical_note} |")
    if "backlash" in ks:
        lines += ["", _BACKLASH_CAVEAT]
    lines += _baseline(cells, opts)
    lines += _atlas_tables(cells, ks, missing, opts)
    lines += _first_to_break(cells, ks, opts)
    lines += _at_typical(cells, ks, opts)
    lines += _real_rows(cells, opts)
    lines += ["## Figures", ""]
    for name, caption in meta["figures"]:
        lines += [f"![{caption}](figures/{name})", "", f"*{caption}*", ""]
    lines += _commands(cells, ks, opts)
    return "\n".join(lines) + "\n"


def _headline(cells, ks: Mapping[str, Knob], opts) -> list[str]:
    """The page's headline: sensor delay under the aligned (default) and the naive TDE pair."""
    if "sensor_delay" not in ks:
        return []
    lines = ["**Headline, sensor delay** (TDE pairing `tde_aligned = true`, the default: q̈ "
             "and u of the same delayed instant; naive: q̈ of k − d with u of k − 1). "
             "Breaking bracket [control periods of 1e-4 s], aligned / naive:", ""]  # fmt: skip
    k_al, k_nv = ks["sensor_delay"], ks.get("sensor_delay_naive")
    for arm in opts["arms"]:
        for law in opts["laws"]:
            r = cells.get((arm, law, "sensor_delay"))
            if r is None:
                continue
            text = f"aligned {_cell_text(r, k_al, k_al.grid[-1])}"
            n = cells.get((arm, law, "sensor_delay_naive")) if k_nv else None
            if n is not None:
                text += f" / naive {_cell_text(n, k_nv, k_nv.grid[-1])}"
            lines.append(f"- {Path(arm).stem}, {law}: {text}")
    return [*lines, ""]


def _real_rows(cells, opts) -> list[str]:
    """The real-profile rows: all effects of each arm's profile on, then each one removed."""
    if not opts.get("real_arms"):
        return []
    lines = ["## Real profiles: all effects together, then each one removed", "",
             f"Each arm's `{REAL_PROFILE}` profile (`tdefx-sim ARM --profile {REAL_PROFILE}`, "
             "tdefx_pin/profiles/ARM_real.toml; every value with its source there) is applied "
             f"whole on top of scenario `{BASE_SCENARIO}` (its own dt, its friction component), "
             f"{opts['duration']:g} s, seed 0, same band. Then, for every entry of the profile "
             "file (iterated from the file, not a hand list) whose value is not already off, "
             "the same run with that one entry set to its off value (0 = none/ideal; dt: the "
             f"atlas's {DEFAULT_DT:g} s, so a delay of d periods becomes d × {DEFAULT_DT:g} s; "
             f"{', '.join(NUMERICAL_KEYS)}, an integration setting, is not removed). A removal "
             "the package refuses to run (e.g. the plant's damping without its armature needs "
             "more RK4 substeps) is listed as *refused* with the change it needs, and the other "
             "removals still run. *all on* says whether the law tracks the real arm; *removal "
             "that lets it track* lists the single removals after which it tracks (*none alone* "
             "only when every removal ran).", "",
             "| arm | law | all on: max abs ε [rad] (status) | tracks | removal that lets it "
             "track | every removal: max abs ε [rad] |", "|---|---|---|---|---|---|"]  # fmt: skip
    for arm in opts["real_arms"]:
        for law in opts["laws"]:
            lines.append(real_row(arm, law, cells.get((arm, law, REAL_PROFILE))))
    return [*lines, ""]


def real_row(arm: str, law: str, r: CellResult | None) -> str:
    """One real-profile table row; "none alone" only when every removal ran and none tracks."""
    if r is None or not r.runs:
        return f"| {arm} | {law} | {r.error if r else 'not run'} | | | |"
    full, rest = r.runs[0], r.runs[1:]
    refused = [x["variant"] for x in rest if x["status"] == "refused"]
    fixes = [x["variant"] for x in rest if x["tracks"]]
    if full["tracks"]:
        fix = "— (tracks with every effect)"
    elif fixes:
        fix = ", ".join(f"`{f}`" for f in fixes)
    elif refused:
        fix = (f"none of those that ran ({', '.join(f'−{v}' for v in refused)} refused, "
               "not tried)")  # fmt: skip
    else:
        fix = "none alone"
    each = "; ".join(_removal_text(x) for x in rest)
    status = "" if full["status"] == "ok" else f" ({full['status']})"
    return (f"| {arm} | {law} | {full['max_err']:.3g}{status} | "
            f"{'yes' if full['tracks'] else 'no'} | {fix} | {each} |")  # fmt: skip


def _removal_text(x: Mapping[str, Any]) -> str:
    """One removal's entry: its error and status, or why it was refused."""
    if x["status"] == "refused":
        return f"−{x['variant']}: refused ({x['reason']})"
    status = "" if x["status"] == "ok" else f" ({x['status']})"
    return f"−{x['variant']}: {x['max_err']:.3g}{status}"


def _baseline(cells, opts) -> list[str]:
    lines = ["", "## Baseline (no non-ideality)", "",
             "| arm | law | status | max abs ε, t ≥ transient [rad] | in band | max abs u [N·m] "
             "| wall [s] |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    broken = []
    for arm in opts["arms"]:
        for law in opts["laws"]:
            r = cells.get((arm, law, None))
            if r is None or not r.runs:
                lines.append(f"| {arm} | {law} | {r.error if r else 'not run'} | | | | |")
                continue
            x = r.runs[0]
            lines.append(f"| {arm} | {law} | {x['status']} | {x['max_err']:.3g} | "
                         f"{'yes' if x['tracks'] else 'no'} | {x['max_u']:.3g} | "
                         f"{r.wall_s:.1f} |")  # fmt: skip
            if not x["tracks"]:
                broken.append(f"{law} on {Path(arm).stem} ({x['max_err']:.3g} rad)")
    if broken:
        lines += ["", f"Already out of the band without any non-ideality, with the law's "
                  f"default gains: {', '.join(broken)}. Those pairs get no knob cells "
                  "(*baseline breaks*): a breaking point needs a run that tracks "
                  "first."]  # fmt: skip
    return lines


def _atlas_tables(cells, ks: Mapping[str, Knob], missing: Mapping[str, str], opts) -> list[str]:
    lines: list[str] = []
    for arm in opts["arms"]:
        lines += ["", f"## {arm}", "", "| knob | " + " | ".join(opts["laws"]) + " |",
                  "|---|" + "---|" * len(opts["laws"])]  # fmt: skip
        for k in ks.values():
            row = []
            for law in opts["laws"]:
                if k.name in missing:
                    row.append(f"not measured: {k.key} not available")
                elif k.laws is not None and law not in k.laws:
                    row.append(f"n/a ({k.na_reason})")
                elif not _tracks(cells, arm, law):
                    row.append("— (baseline breaks)")
                else:
                    r = cells.get((arm, law, k.name))
                    row.append("not run" if r is None else _cell_text(r, k, k.grid[-1]))
            lines.append(f"| {k.label} | " + " | ".join(row) + " |")
    if missing:
        lines += ["", "Not measured:"]
        lines += [f"- **{name}**: not measured: {ks[name].key} not available in this build "
                  f"({why})" for name, why in missing.items()]  # fmt: skip
    return [*lines, ""]


def _tracks(cells, arm: str, law: str) -> bool:
    r = cells.get((arm, law, None))
    return r is not None and bool(r.runs) and r.runs[0]["tracks"]


def _first_to_break(cells, ks: Mapping[str, Knob], opts) -> list[str]:
    lines = [
        "## Which non-ideality breaks each law first",
        "",
        "Severity of the breaking level relative to the typical real-arm level above "
        "(breaking level / typical; encoder counts: typical / breaking; model error: "
        "log(1 + e) ratio). Below 1 the law already breaks at a level a real arm has; the "
        "first-to-break knob is the one with the smallest ratio. The typical levels are "
        "assumptions stated in the table above, not measurements.",
        "",
        "| arm | law | first to break (ratio) | " + " | ".join(ks) + " |",
        "|---|---|---|" + "---|" * len(ks),
    ]
    for arm in opts["arms"]:
        for law in opts["laws"]:
            ratios = {}
            for name, k in ks.items():
                r = cells.get((arm, law, name))
                ratios[name] = None if r is None else _ratio(r, k)
            broken = [(v[0], n) for n, v in ratios.items() if v is not None and v[0] < math.inf]
            first = min(broken)[1] if broken else "none within the grids"
            first_text = f"{first} ({ratios[first][1]})" if broken else first
            if not _tracks(cells, arm, law):
                first_text = "baseline breaks"
            row = " | ".join("—" if v is None else v[1] for v in ratios.values())
            lines.append(f"| {Path(arm).stem} | {law} | {first_text} | {row} |")
    return [*lines, ""]


def _at_typical(cells, ks: Mapping[str, Knob], opts) -> list[str]:
    """The cells that break at or below the typical real-arm level (ratio <= 1)."""
    hits = []
    for arm in opts["arms"]:
        for law in opts["laws"]:
            for name, k in ks.items():
                r = cells.get((arm, law, name))
                ratio = None if r is None else _ratio(r, k)
                if ratio is not None and ratio[0] <= 1.0:
                    typ = fmt_level(k.typical_for(arm), k)
                    hits.append(f"- {Path(arm).stem}, {law}: {k.label} breaks at "
                                f"{fmt_level(r.bad, k)} (typical {typ})")  # fmt: skip
    head = ["**Breaks at a typical real-arm level or below (ratio ≤ 1):**", ""]
    return [*head, *(hits or ["- none of the measured cells."]), ""]


def _commands(cells, ks: Mapping[str, Knob], opts) -> list[str]:
    lines = [
        "## Re-running a cell",
        "",
        "Each cell's sweeps, in the order the script ran them (the grid, then each bisection "
        "step), and the wall time the cell took (sum of its sweeps, planning included). The "
        "same commands give the same rows (run seeds derive from `--seed 0` and the run "
        "index).",
        "",
        "| arm | law | knob | wall [s] | runs | commands |",
        "|---|---|---|---|---|---|",
    ]
    for arm in dict.fromkeys([*opts["arms"], *opts.get("real_arms", [])]):
        for law in opts["laws"]:
            for name in [None, *ks, REAL_PROFILE]:
                r = cells.get((arm, law, name))
                if r is None:
                    continue
                lines.append(command_row(r))
    return [*lines, ""]


def command_row(r: CellResult) -> str:
    """One row of the re-run table: the cell, its wall time, its runs and its sweeps."""
    cmd = "<br>".join(f"`{c}`" for c in r.commands)
    return (f"| {Path(r.arm).stem} | {r.law} | {r.knob or 'baseline'} | {r.wall_s:.1f} | "
            f"{ran(r)} | {cmd} |")  # fmt: skip


REAL_HEADING = "## Real profiles"
REAL_RERUN = re.compile(r" The real-profile section was re-run alone on [^.]*\.")


def splice_real(old: str, results: Sequence[CellResult], opts: Mapping[str, Any],
                meta: Mapping[str, Any]) -> str:  # fmt: skip
    """``old`` (a page this script wrote) with its real-profile section and those cells' rows
    of the re-run table replaced by ``results`` (``--real-only``); the rest is kept as it was.

    The header paragraph gets one sentence saying when the section was re-run (replacing the
    sentence of an earlier re-run), and the section says what the re-run cost.
    """
    lines = old.split("\n")
    heads = [i for i, x in enumerate(lines) if x.startswith("## ")]
    start = next((i for i in heads if lines[i].startswith(REAL_HEADING)), None)
    gen = next((i for i, x in enumerate(lines) if x.startswith("Generated by ")), None)
    if start is None or gen is None:
        raise SystemExit(f"the page has no '{REAL_HEADING}' section or 'Generated by' line to "
                         "replace; run the whole atlas (without --real-only)")  # fmt: skip
    end = next((i for i in heads if i > start), len(lines))
    cells = {(r.arm, r.law, r.knob): r for r in results}
    section = _real_rows(cells, opts)
    section[3:3] = [f"These rows were re-run alone by `python scripts/robustness_study.py "
                    f"--real-only` on {meta['date']} in {meta['wall']:.0f} s wall "
                    f"({run_counts(results)}, {opts['workers']} worker processes; load average "
                    f"before {meta['load'][0]:.1f}; machine and versions as above, tdefx-pin "
                    f"{meta['versions']['tdefx-pin']}); the rest of the page is from the run "
                    "above.", ""]  # fmt: skip
    rows = {(r.arm, r.law): command_row(r) for r in results}
    body = [*lines[:start], *section, *lines[end:]]
    for i, x in enumerate(body):
        for arm, law in list(rows):
            if x.startswith(f"| {Path(arm).stem} | {law} | {REAL_PROFILE} | "):
                body[i] = rows.pop((arm, law))
    table = next(i for i, x in enumerate(body) if x.startswith("| arm | law | knob | wall"))
    end = next((i for i in range(table, len(body)) if not body[i].startswith("|")), len(body))
    body[end:end] = list(rows.values())  # cells the old page had no row for
    g = next(i for i, x in enumerate(body) if x.startswith("Generated by "))
    body[g] = (REAL_RERUN.sub("", body[g]) + " The real-profile section was re-run alone on "
               f"{meta['date']} (`--real-only`).")  # fmt: skip
    return "\n".join(body)


# --------------------------------------------------------------------------- figures


def _axis_value(v: float, k: Knob) -> float:
    return 1.0 + v if k.space == "factor" else v


def _save(fig: Any, path: Path) -> None:
    from tdefx_pin.result import atomic_write

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    atomic_write(path, lambda f: f.write(buf.getvalue()))


def figures(results: list[CellResult], missing: Mapping[str, str], opts: Mapping[str, Any],
            folder: Path) -> list[tuple[str, str]]:  # fmt: skip
    """The atlas figure and one error-vs-level figure per arm; returns (file, caption)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    ks = [k for k in knobs() if k.name in opts["knobs"] and k.name not in missing]
    cells = {(r.arm, r.law, r.knob): r for r in results}
    colours = dict(zip(opts["laws"], plt.rcParams["axes.prop_cycle"].by_key()["color"],
                       strict=False))  # fmt: skip
    out = []
    if ks:
        fig, axes = _grid(plt, len(ks))
        for ax, k in zip(axes, ks, strict=False):
            _atlas_panel(ax, k, cells, opts, colours)
        axes[0].legend(fontsize=6, loc="best")
        fig.suptitle(f"Breaking points (bar: tracks at its low end, breaks at its high end; "
                     f"band |ε| ≤ {opts['band']:g} rad)", fontsize=9)  # fmt: skip
        fig.tight_layout()
        _save(fig, folder / "robustness_atlas.png")
        plt.close(fig)
        out.append(("robustness_atlas.png", "Breaking point per knob, arm and law; ▲ = holds "
                    "at the most severe level tried, ▼ = breaks at the mildest; grey ticks = "
                    "the typical real-arm level"))  # fmt: skip
        for arm in opts["arms"]:
            name = f"robustness_error_{Path(arm).stem}.png"
            fig, axes = _grid(plt, len(ks))
            for ax, k in zip(axes, ks, strict=False):
                _error_panel(ax, k, arm, cells, opts, colours)
            axes[0].legend(fontsize=6, loc="best")
            fig.suptitle(f"{arm}: max |ε| for t ≥ {opts['transient']:g} s vs knob level "
                         "(× = diverged or failed, drawn at the top)", fontsize=9)  # fmt: skip
            fig.tight_layout()
            _save(fig, folder / name)
            plt.close(fig)
            out.append((name, f"{arm}: every run of the search, error after the transient "
                        "against the knob level; dashed line = the band"))  # fmt: skip
    return out


def _grid(plt: Any, n: int) -> tuple[Any, list[Any]]:
    cols = min(3, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.1 * rows), squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def _atlas_panel(ax: Any, k: Knob, cells, opts, colours) -> None:
    arms, laws = opts["arms"], opts["laws"]
    width = 0.8 / len(laws)
    lo, hi = _axis_value(k.grid[0], k), _axis_value(k.grid[-1], k)
    for i, arm in enumerate(arms):
        typ = k.typical_for(arm)
        if typ is not None:
            ax.hlines(_axis_value(typ, k), i - 0.45, i + 0.45, colors="grey", lw=1.5)
        for j, law in enumerate(laws):
            r = cells.get((arm, law, k.name))
            x = i - 0.4 + (j + 0.5) * width
            label = law if i == 0 else None
            if r is None or r.error or r.base_breaks:
                continue
            c = colours[law]
            if r.bad is None:
                ax.plot(x, hi, marker="^", color=c, ls="none", label=label)
            elif r.good is None:
                ax.plot(x, _axis_value(r.bad, k), marker="v", color=c, ls="none", label=label)
            else:
                a, b = _axis_value(r.good, k), _axis_value(r.bad, k)
                ax.plot([x, x], [a, b], color=c, lw=4, solid_capstyle="butt", label=label)
    ax.set_yscale("log")
    ax.set_ylim(min(lo, hi) / 2, max(lo, hi) * 2)
    if k.descending or (k.space == "factor" and k.grid[-1] < 0):
        ax.invert_yaxis()  # severe at the top
    ax.set_xticks(range(len(arms)), [Path(a).stem for a in arms], fontsize=7)
    ax.set_title(k.label if len(k.label) < 60 else k.label[:57] + "…", fontsize=7)
    if k.space == "factor":
        ax.set_ylabel("nominal factor 1 + e", fontsize=7)
    ax.tick_params(labelsize=7)
    ax.grid(True, axis="y", which="both", alpha=0.3)


def _error_panel(ax: Any, k: Knob, arm: str, cells, opts, colours) -> None:
    top = 10.0
    for law in opts["laws"]:
        r = cells.get((arm, law, k.name))
        if r is None or not r.runs:
            continue
        pts = sorted((_axis_value(x["level"], k), x) for x in r.runs)
        xs = [p for p, x in pts if x["status"] == "ok"]
        ys = [x["max_err"] for p, x in pts if x["status"] == "ok"]
        ax.plot(xs, ys, marker="o", ms=3, color=colours[law], label=law)
        bad = [p for p, x in pts if x["status"] != "ok"]
        ax.plot(bad, [top] * len(bad), marker="x", ls="none", color=colours[law])
    ax.axhline(opts["band"], color="k", ls="--", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(1e-7, 3 * top)
    if k.descending or (k.space == "factor" and k.grid[-1] < 0):
        ax.invert_xaxis()  # severe to the right
    ax.set_title(k.label if len(k.label) < 60 else k.label[:57] + "…", fontsize=7)
    ax.set_ylabel("max |ε|, t ≥ transient [rad]", fontsize=7)
    ax.tick_params(labelsize=7)
    ax.grid(True, which="both", alpha=0.3)


# --------------------------------------------------------------------------- main


def plan(opts: Mapping[str, Any], missing: Mapping[str, str],
         tracking: Callable[[str, str], bool]) -> list[Cell]:  # fmt: skip
    """The knob cells to run (arm × law pairs whose baseline tracks), the slowest first."""
    ks = [k for k in knobs() if k.name in opts["knobs"] and k.name not in missing]
    cells = [Cell(a, law, k.name) for a in opts["arms"] for law in opts["laws"] for k in ks
             if (k.laws is None or law in k.laws) and tracking(a, law)]  # fmt: skip
    cost = {PAPER_ARM: 1.0}
    return sorted(cells, key=lambda c: -(cost.get(c.arm, 3.0) * (0.3 if c.knob == "dt" else 1)))


def run_cells(pool: cf.Executor, cells: list[Cell], opts: Mapping[str, Any]) -> list[CellResult]:
    """Run cells on the pool, printing each as it finishes."""
    futures = [pool.submit(run_cell, c, opts) for c in cells]
    results = []
    for n, fut in enumerate(cf.as_completed(futures), 1):
        r = fut.result()
        results.append(r)
        print(f"[{n}/{len(cells)}] {Path(r.arm).stem} {r.law} {r.knob or 'baseline'}: "
              f"good={r.good} bad={r.bad} {r.error} ({r.wall_s:.1f} s, {ran(r)} runs)",
              flush=True)  # fmt: skip
    return results


def baseline_tracks(results: Sequence[CellResult]) -> dict[tuple[str, str], bool]:
    """Whether each arm × law baseline run tracks within the band."""
    return {(r.arm, r.law): bool(r.runs) and r.runs[0]["tracks"] for r in results
            if r.knob is None}  # fmt: skip


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Command-line options (``--quick`` changes the defaults to a smoke run)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=2, help="worker processes (cells run in "
                   "parallel, each cell's sweeps serially inside its worker)")  # fmt: skip
    p.add_argument("--quick", action="store_true", help="smoke run: the paper's arm, "
                   "tdefxfsmc and ctc, noise_q and dt, 1 s runs; writes into --data")  # fmt: skip
    p.add_argument("--data", type=Path, default=Path(tempfile.gettempdir()) / "robustness_study",
                   help="folder for the sweeps' output (emptied first)")  # fmt: skip
    p.add_argument("--out", type=Path, default=None, help="the page (default "
                   "docs/robustness.md; with --quick DATA/robustness_quick.md)")  # fmt: skip
    p.add_argument("--duration", type=float, default=None, help="run length [s] (3; quick 1)")
    p.add_argument("--steps", type=int, default=None, help="bisection steps (3; quick 1)")
    p.add_argument("--arms", default=None, help="comma-separated arms (default all three)")
    p.add_argument("--laws", default=None, help="comma-separated laws (default all four)")
    p.add_argument("--real-arms", default=None, help="comma-separated arms whose real "
                   "profile gets a row (default: every arm with one; quick: none)")  # fmt: skip
    p.add_argument("--knobs", default=None, help="comma-separated knob names (default all)")
    p.add_argument("--real-only", action="store_true", help="run only the real-profile rows "
                   "and replace that section (and those cells' re-run rows) of the existing "
                   "page; the rest of the page is kept")  # fmt: skip
    return p.parse_args(argv)


def options(args: argparse.Namespace) -> dict[str, Any]:
    """Plain options for the workers, with --quick defaults."""
    quick = args.quick
    opts = {
        "quick": quick,
        "workers": args.workers,
        "duration": args.duration or (1.0 if quick else 3.0),
        "transient": 0.5 if quick else 1.0,
        "steps": args.steps if args.steps is not None else (1 if quick else 3),
        "band": BAND,
        "arms": (args.arms.split(",") if args.arms else [PAPER_ARM] if quick else list(ARMS)),
        "laws": (args.laws.split(",") if args.laws else ["tdefxfsmc", "ctc"] if quick
                 else list(LAWS)),
        "knobs": (args.knobs.split(",") if args.knobs else ["noise_q", "dt"] if quick
                  else [k.name for k in knobs()]),
        "data": str(args.data),
        "real_arms": (args.real_arms.split(",") if args.real_arms else [] if quick
                      or args.real_arms == "" else sorted(real_profiles())),
    }  # fmt: skip
    no_profile = [a for a in opts["real_arms"] if a not in real_profiles()]
    if no_profile:
        raise SystemExit(f"arm {no_profile[0]!r} has no {REAL_PROFILE!r} profile; the arms "
                         f"with one are {', '.join(sorted(real_profiles()))}")  # fmt: skip
    unknown = [k for k in opts["knobs"] if k not in {x.name for x in knobs()}]
    if unknown:
        raise SystemExit(f"unknown knob {unknown[0]!r}; the knobs are "
                         f"{', '.join(k.name for k in knobs())}")  # fmt: skip
    return opts


def main(argv: Sequence[str] | None = None) -> None:
    """Run the atlas and write the page and its figures (``--real-only``: that section)."""
    args = parse_args(argv)
    opts = options(args)
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    logging.getLogger("tdefx_pin").setLevel(logging.ERROR)
    data = Path(opts["data"])
    shutil.rmtree(data, ignore_errors=True)
    data.mkdir(parents=True)
    out = args.out or (data / "robustness_quick.md" if opts["quick"] else ROOT / "docs" /
                       "robustness.md")  # fmt: skip
    figs = data / "figures" if opts["quick"] and args.out is None else out.parent / "figures"
    old = out.read_text(encoding="utf-8") if args.real_only else ""
    load = os.getloadavg()
    start = time.perf_counter()
    missing = {} if args.real_only else _missing_knobs(opts)
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(
        opts["workers"], mp_context=ctx, initializer=warm_up, initargs=(opts["laws"],)
    ) as pool:
        results = [] if args.real_only else _knob_cells(pool, opts, missing)
        real = [Cell(a, law, REAL_PROFILE) for a in opts["real_arms"] for law in opts["laws"]]
        print(f"{len(real)} real-profile rows on {opts['workers']} workers")
        results += run_cells(pool, real, opts)
    wall = time.perf_counter() - start
    meta = {
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "wall": wall,
        "load": load,
        "machine": f"{platform.machine()}, {os.cpu_count()} logical CPUs, "
                   f"{platform.system()} {platform.release()}",
        "versions": _versions(),
    }  # fmt: skip
    if args.real_only:
        text = splice_real(old, results, opts, meta)
    else:
        meta["figures"] = figures(results, missing, opts, figs)
        text = page(results, missing, opts, meta)
    from tdefx_pin.result import atomic_write

    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(out, lambda f: f.write(text.encode()))
    print(f"wrote {out} ({wall:.0f} s)")


def _missing_knobs(opts: Mapping[str, Any]) -> dict[str, str]:
    """The knobs this build does not accept, with why (each printed as "not measured")."""
    missing = {}
    for k in knobs():
        if k.name in opts["knobs"]:
            law = (k.laws or LAWS)[0]
            why = knob_available(k, PAPER_ARM, law, opts["duration"]).split(". Valid")[0]
            if why:
                missing[k.name] = why
                print(f"not measured: {k.key} not available ({why})")
    return missing


def _knob_cells(pool: cf.Executor, opts: Mapping[str, Any], missing: Mapping[str, str]
                ) -> list[CellResult]:  # fmt: skip
    """The baselines, then the knob cells of the arm × law pairs whose baseline tracks."""
    base = [Cell(a, law, None) for a in opts["arms"] for law in opts["laws"]]
    print(f"{len(base)} baseline runs on {opts['workers']} workers")
    results = run_cells(pool, base, opts)
    ok = baseline_tracks(results)
    cells = plan(opts, missing, lambda arm, law: ok.get((arm, law), False))
    print(f"{len(cells)} cells on {opts['workers']} workers")
    return results + run_cells(pool, cells, opts)


if __name__ == "__main__":
    main()
