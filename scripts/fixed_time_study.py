"""Fixed-time study: settling time against initial error, and TDE/tracking error against z.

Study 1 sweeps ``initial_error_scale`` (the paper's ε(0) = [1.9, −0.7] rad times 1e-2 … 1e2)
on the paper's 2-DOF arm (uncertain scenario) for each controller of ``--controllers`` that is
registered (the others are skipped with a note) and compares the settling times with the
paper's fixed-time bound T = T1 + T2 + T3 (theory §7). Study 2 sweeps the sampling period
z = dt from 1e-5 to 1e-2 s and records the TDE error Ψ − Ψ̂ and the tracking error after the
transient. Both run through :func:`tdefx_pin.sweep.run_sweep`; the sweep directories are kept
in ``--data`` (re-running the script resumes them). Writes ``docs/fixed_time.md``,
``docs/fixed_time.png`` and ``docs/sampling_period.png``::

    python scripts/fixed_time_study.py [--controllers tdefxfsmc,tdc,tde-nftsmc] [--workers 2]
"""

from __future__ import annotations

import argparse
import itertools
import logging
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from tdefx_pin import __version__
from tdefx_pin.bounds import fixed_time_bound
from tdefx_pin.controllers import CONTROLLERS, TDEFxFSMC
from tdefx_pin.exceptions import TdefxError
from tdefx_pin.laws._math import sig as _sig
from tdefx_pin.metrics import settling_time
from tdefx_pin.sweep import Axis, SweepSpec, parse_axis, read_rows, run_sweep

ROOT = Path(__file__).resolve().parents[1]
ROBOT = ROOT / "robots" / "two_link.urdf"
TOLERANCES = (1e-2, 2e-3)  # [rad]: the package default, and a tighter band
LATE_TIMES = (1.0, 2.0, 5.0, 10.0, 15.0)  # [s]: max |ε| from these times on
PAPER = dict(TDEFxFSMC().params)


def paper_bound(p: dict[str, Any], n: int) -> dict[str, float]:
    """T1, T2, T3 and T of theory §7 (:func:`tdefx_pin.bounds.fixed_time_bound`) at ω → 1.

    T1 ∝ 1/ω and T2, T3 do not depend on ω, so ω → 1 gives the smallest bound the theorem
    allows; the paper does not fix ω.
    """
    b = fixed_time_bound(p, n, omega=1.0 - 1e-12)
    return {"T1": b.t1, "T2": b.t2, "T3": b.t3, "T": b.total}


def run(spec: SweepSpec, out: Path, args: argparse.Namespace) -> list[dict[str, str]]:
    start = time.perf_counter()
    report = run_sweep(spec, out, backend=args.backend, workers=args.workers, resume=True)
    print(
        f"  {out.name}: {report.counts or 'all done before'} in {time.perf_counter() - start:.0f} s"
    )
    rows = sorted(read_rows(out), key=lambda r: r["run_id"])
    args.busy += sum(_f(r["task_time_s"]) for r in rows)
    args.ran += sum(report.counts.values())
    return rows


def _f(text: str) -> float:
    return float(text) if text else math.nan


#: The laws' sig^p (a scalar kernel), element-wise over logged arrays.
sig = np.vectorize(_sig, otypes=[float])


def surface_e(a: dict[str, np.ndarray]) -> np.ndarray:
    """e = ε̇ + κ1 sig^ς1(ε) + κ2 sig^ς2(ε) from the logged series (paper's gains; nq = nv)."""
    eps, deps = a["error"], a["dq"] - a["dq_ref"]
    return (deps + PAPER["kappa1"] * sig(eps, PAPER["varsigma1"])
            + PAPER["kappa2"] * sig(eps, PAPER["varsigma2"]))  # fmt: skip


def study_initial_error(args: argparse.Namespace) -> dict[str, Any]:
    results: dict[str, Any] = {}
    for name in args.controllers:
        if name not in CONTROLLERS:
            results[name] = {"skipped": f"not registered in this build (have: "
                             f"{', '.join(CONTROLLERS)})"}  # fmt: skip
            print(f"skipping {name}: {results[name]['skipped']}")
            continue
        spec = SweepSpec(
            robot=str(ROBOT),
            axes=[parse_axis(f"initial_error_scale={args.scales}")],
            controller=name,
            simulation={"duration": args.duration, "log_every": 20},
            keep_series=True,
        )
        out = args.data / f"initial_error_{name}"
        try:
            rows = run(spec, out, args)
        except TdefxError as exc:
            results[name] = {"skipped": f"cannot run on two_link: {exc}"}
            print(f"skipping {name}: {results[name]['skipped']}")
            continue
        points = []
        for r in rows:
            point = {"scale": float(r["initial_error_scale"]), "e0": _f(r["initial_error"]),
                     "status": r["status"], "late": {},
                     "torque": _f(r["max_abs_torque"])}  # fmt: skip
            npz = out / "runs" / r["run_id"] / "timeseries.npz"
            if r["status"] == "ok" and npz.exists():
                with np.load(npz) as f:
                    a = {k: f[k] for k in ("t", "error", "dq", "dq_ref", "s")}
                t, err = a["t"], a["error"]
                for tol in TOLERANCES:
                    per = settling_time(t, err, tol)
                    point[tol] = None if None in per else max(per)
                for t_at in LATE_TIMES:
                    if t_at < t[-1]:
                        k = int(np.searchsorted(t, t_at - 1e-9))
                        point["late"][t_at] = float(np.max(np.abs(err[k:])))
                if name == "tdefxfsmc":
                    k = int(np.searchsorted(t, 1.0 - 1e-9))
                    point["e_1s"], point["s_1s"] = float(surface_e(a)[k, 0]), float(a["s"][k, 0])
            points.append(point)
        results[name] = {"points": points}
    return results


def cross_check(scale: float = 10.0, duration: float = 1.0) -> list[dict[str, Any]]:
    """ε and S at t ≈ duration for variants that would expose an artefact of the set-up."""
    import tdefx_pin as tp

    robot = tp.load_robot(ROBOT)
    variants = [
        ("default: SOE operators, fd acceleration, uncertain", {}, "uncertain", {}),
        ("exact full-memory GL operators", {"fractional_method": "exact"}, "uncertain", {}),
        ("exact acceleration (no finite difference)", {}, "uncertain", {"acceleration": "exact"}),
        ("nominal scenario (f̃ = d̃ = 0)", {}, "nominal", {}),
    ]
    out = []
    for label, ctrl_kw, scenario, sim_kw in variants:
        res = tp.simulate(robot, tp.TDEFxFSMC(**ctrl_kw), scenario, duration=duration,
                          initial_error_scale=scale, log_every=100, **sim_kw)  # fmt: skip
        a = res.arrays
        out.append({"label": label, "eps": a["error"][-1].tolist(), "s": a["s"][-1].tolist(),
                    "t": float(a["t"][-1]), "scale": scale})  # fmt: skip
    return out


def study_sampling_period(args: argparse.Namespace) -> list[dict[str, Any]]:
    # A 1-2-5 series: every z divides the run length into a whole number of periods.
    zs = [m * 10.0**k for k in range(-5, -2) for m in (1, 2, 5)] + [1e-2]
    # Log about every 1 ms whatever z is, so the metrics see comparable samples.
    axis = Axis.linked(("dt", "log_every"), [(float(z), max(1, round(1e-3 / z))) for z in zs])
    spec = SweepSpec(
        robot=str(ROBOT),
        axes=[parse_axis(f"initial_error_scale={args.z_scales}"), axis],
        simulation={"duration": args.z_duration},
    )
    rows = run(spec, args.data / "sampling_period", args)
    out = []
    for r in rows:
        out.append({
            "z": float(r["dt"]),
            "scale": float(r["initial_error_scale"]),
            "status": r["status"],
            "tde": [_f(r["tde_rms_error_after_transient_j1"]),
                    _f(r["tde_rms_error_after_transient_j2"])],
            "tde_rel": _f(r["tde_relative_error_after_transient"]),
            "rms": [_f(r["rms_error_after_transient_j1"]), _f(r["rms_error_after_transient_j2"])],
            "max_late": _f(r["max_abs_error_after_transient"]),
            "settle": _f(r["settling_time"]),
            "torque": _f(r["max_abs_torque"]),
            "error": r["error"],
        })  # fmt: skip
    return out


def plot(ft: dict[str, Any], zs: list[dict[str, Any]], bound: dict[str, float], args) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    markers = {TOLERANCES[0]: "o", TOLERANCES[1]: "s"}
    for name, res in ft.items():
        if "points" not in res:
            continue
        for tol in TOLERANCES:
            e0 = [p["e0"] for p in res["points"] if p.get(tol) is not None]
            ts = [p[tol] for p in res["points"] if p.get(tol) is not None]
            (line,) = ax.loglog(e0, ts, marker=markers[tol], label=f"{name}, |ε| ≤ {tol:g} rad")
            open_e0 = [p["e0"] for p in res["points"] if p.get(tol) is None]
            if open_e0:
                label = f"{name}, |ε| ≤ {tol:g}: not settled in {args.duration:g} s"
                ax.loglog(open_e0, [args.duration] * len(open_e0), marker="^", ls="none",
                          mfc="none", color=line.get_color(), label=label)  # fmt: skip
    ax.axhline(bound["T"], color="k", ls="--",
               label=f"paper's bound T = T1+T2+T3 = {bound['T']:.0f} s (ω → 1)")  # fmt: skip
    ax.axvline(1.9, color="grey", lw=0.8, ls=":")
    ax.text(1.9, ax.get_ylim()[0] * 1.3, " paper's ε(0)", color="grey", fontsize=8)
    ax.set_xlabel("initial error max|ε_i(0)| [rad]")
    ax.set_ylabel("settling time [s]")
    ax.set_title("Settling time vs initial error, 2-DOF arm, uncertain scenario")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(args.docs / "fixed_time.png", dpi=120)

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for scale in sorted({p["scale"] for p in zs}):
        ok = [p for p in zs if p["status"] == "ok" and p["scale"] == scale]
        z = [p["z"] for p in ok]
        for j in range(2):
            lab = f"joint {j + 1}, ε(0) × {scale:g}"
            axes[0].loglog(z, [p["tde"][j] for p in ok], marker="o", label=lab)
            axes[1].loglog(z, [p["rms"][j] for p in ok], marker="o", label=lab)
    axes[0].set_ylabel("TDE error RMS(Ψ − Ψ̂), t ≥ 1 s [rad/s²]")
    axes[1].set_ylabel("tracking error RMS(ε), t ≥ 1 s [rad]")
    for a in axes:
        a.set_xlabel("sampling period z = dt [s]")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle("TDEFxFSMC on the 2-DOF arm vs sampling period (runs that stayed stable)")
    fig.tight_layout()
    fig.savefig(args.docs / "sampling_period.png", dpi=120)


def _g(v: float | None, fmt: str = ".3g") -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def write_doc(ft, zs, checks, bound, args, wall: float, load: tuple[float, ...]) -> None:
    lines = [
        "# Fixed-time convergence: what the simulations show",
        "",
        f"Generated by `python scripts/fixed_time_study.py` (tdefx-pin {__version__}): "
        f"{args.busy:.0f} s of simulation in {args.workers} {args.backend} workers (sum of "
        f"the runs' wall times; this invocation ran {args.ran} runs, resumed the rest from "
        f"its --data directory, and took "
        f"{wall:.0f} s wall, load average before {load[0]:.1f}). Robot: the paper's 2-DOF "
        "arm (robots/two_link.urdf), scenario "
        "`uncertain` (the paper's f̃ and d̃), the paper's gains (tdefxfsmc defaults), "
        "dt = z = 1e-4 s unless varied. The sweeps ran through `tdefx_pin.sweep.run_sweep`.",
        "",
        "## 1. Settling time against initial error",
        "",
        f"`initial_error_scale` = `{args.scales}` multiplies the paper's initial error "
        "ε(0) = q(0) ⊖ q_d(0) = [1.9, −0.7] rad (the reference and q̇(0) = 0 are kept, so the "
        "initial velocity error [0, −1.25] rad/s is not scaled). Each run lasts "
        f"{args.duration:g} s. Settling time = the first time after which |ε_i| ≤ tol for "
        "good, on every joint (the later joint), from the series logged every 2 ms.",
        "",
    ]
    skipped = {k: v["skipped"] for k, v in ft.items() if "skipped" in v}
    for name, why in skipped.items():
        lines.append(f"- **{name} skipped**: {why}.")
    if skipped:
        lines += ["", "Re-run the script once those controllers are registered to add them "
                  "(finite-time or asymptotic laws, whose settling time should grow without "
                  "bound with the initial error).", ""]  # fmt: skip
    b = bound
    lines += [
        f"The paper's bound with its gains, n = 2 (theory §7): T1 = {b['T1']:.3g} s/ω, "
        f"T2 = {b['T2']:.4g} s, T3 = {b['T3']:.3g} s, so T ≥ {b['T']:.4g} s (ω → 1; any "
        "ω < 1 makes it larger). T2, the time for e to reach 0 once S = 0, dominates: it "
        "is set by K1 = K2 = 0.09.",
        "",
    ]
    for name, res in ft.items():
        if "points" not in res:
            continue
        late_t = [t for t in LATE_TIMES if t < args.duration]
        head = " | ".join(f"settling, tol {tol:g} [s]" for tol in TOLERANCES)
        late_head = " | ".join(f"max abs ε, t ≥ {t:g} s" for t in late_t)
        diag = name == "tdefxfsmc"
        diag_head = " | e_1(1 s) | S_1(1 s)" if diag else ""
        diag_head += " | max abs u [N m]"
        lines += [
            f"### {name}",
            "",
            f"| scale | max abs ε(0) [rad] | status | {head} | {late_head}{diag_head} |",
            "|---" * (4 + len(TOLERANCES) + len(late_t) + 2 * diag) + "|",
        ]
        for p in res["points"]:
            st = " | ".join(
                _g(p.get(tol)) if p.get(tol) is not None else f"> {args.duration:g}"
                for tol in TOLERANCES
            )
            late = " | ".join(_g(p["late"].get(t), ".2e") for t in late_t)
            extra = f" | {_g(p.get('e_1s'), '.2e')} | {_g(p.get('s_1s'), '.2e')}" if diag else ""
            extra += f" | {_g(p['torque'], '.3g')}"
            lines.append(
                f"| {p['scale']:.3g} | {p['e0']:.3g} | {p['status']} | {st} | {late}{extra} |"
            )
        lines.append("")
    lines += ["![settling time vs initial error](fixed_time.png)", ""]
    lines += _verdict(ft, checks, bound, args)
    lines += [
        "## 2. TDE error and tracking error against the sampling period z",
        "",
        f"z = dt from 1e-5 to 1e-2 s ({len({p['z'] for p in zs})} values, 1-2-5 series; z is "
        "both the control "
        "period and the TDE delay), initial error × "
        f"{', '.join(f'{v:g}' for v in sorted({p['scale'] for p in zs}))}, "
        f"{args.z_duration:g} s runs, logged about every 1 ms; errors are RMS over t ≥ 1 s.",
        "",
        "| ε(0) × | z [s] | status | TDE RMS j1 [rad/s²] | TDE RMS j2 | TDE relative "
        "| RMS ε j1 [rad] | RMS ε j2 | max abs ε, t ≥ 1 s | settling (0.01 rad) [s] "
        "| max abs u [N m] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in sorted(zs, key=lambda p: (p["scale"], p["z"])):
        lines.append(
            f"| {p['scale']:g} | {p['z']:.3g} | {p['status']} | {_g(p['tde'][0])} | "
            f"{_g(p['tde'][1])} | {_g(p['tde_rel'])} | {_g(p['rms'][0])} | {_g(p['rms'][1])} | "
            f"{_g(p['max_late'])} | {_g(p['settle'])} | {_g(p['torque'])} |"
        )
    for p in zs:
        if p["status"] != "ok":
            lines.append(f"\nz = {p['z']:.3g} s, ε(0) × {p['scale']:g}: {p['error']}")
    lines += ["", "![TDE and tracking error vs z](sampling_period.png)", ""]
    lines += _z_verdict(zs)
    (args.docs / "fixed_time.md").write_text("\n".join(lines) + "\n")


def _slope(x: list[float], y: list[float]) -> float:
    return float(np.polyfit(np.log10(x), np.log10(y), 1)[0])


def _verdict(ft: dict[str, Any], checks, bound: dict[str, float], args) -> list[str]:
    res = ft.get("tdefxfsmc", {})
    if "points" not in res:
        return []
    pts = [p for p in res["points"] if p["status"] == "ok"]
    tol = TOLERANCES[0]
    times = [p.get(tol) if p.get(tol) is not None else args.duration for p in pts]
    censored = [p for p in pts if p.get(tol) is None]
    lines = ["**What the data show (tdefxfsmc).**", ""]
    back = min(range(len(pts)), key=lambda i: abs(math.log10(pts[i]["e0"] * 10 / pts[-1]["e0"])))
    decade_back = times[back]
    growing = all(b >= a for a, b in itertools.pairwise(times))
    lines.append(
        f"- Settling time to {tol:g} rad against max|ε(0)| from {pts[0]['e0']:.3g} to "
        f"{pts[-1]['e0']:.3g} rad: {_g(times[0])} s → {_g(times[-1])} s"
        + (f" (≥, not settled in {args.duration:g} s)" if censored and pts[-1] in censored
           else "")
        + f". The last decade alone multiplies it by {times[-1] / decade_back:.2g}."
    )  # fmt: skip
    worst = max(times)
    lines.append(
        f"- Every run settles (to {tol:g} rad) well inside the paper's bound: the largest is "
        f"{_g(worst)} s, {bound['T'] / worst:.2g}× below T = {bound['T']:.0f} s."
        if worst < bound["T"] and not censored
        else f"- Largest settling time {_g(worst)} s (bound T = {bound['T']:.0f} s)"
        + (f"; {len(censored)} run(s) did not settle within {args.duration:g} s." if censored
           else ".")
    )  # fmt: skip
    mid = min(pts, key=lambda p: abs(p["scale"] - 1.0))
    es = [p["e_1s"] for p in pts if "e_1s" in p]
    ss = [p["s_1s"] for p in pts if "s_1s" in p]
    if len(es) == len(pts) and len(es) >= 3:
        ratio = max(abs(s) / abs(e) for s, e in zip(ss, es, strict=True) if e != 0)
        slope = _slope([p["e0"] for p in pts], [abs(e) for e in es])
        lines.append(
            "- Why it grows: the reaching phase is fast (at t = 1 s, |S| is at most "
            f"{ratio:.2g} of |e| on joint 1 in every run), but S ≈ 0 is reached with an e "
            f"that grows with the initial error: e_1(1 s) = {es[0]:.2g}, "
            f"{mid['e_1s']:.2g} and {es[-1]:.3g} at max|ε(0)| = {pts[0]['e0']:.3g}, "
            f"{mid['e0']:.3g} and {pts[-1]['e0']:.3g} rad (log-log slope {slope:.2f}). "
            "The large transient of e is stored in the (order 1 − γ = 0.99, nearly plain) "
            "integrals K1 D^(γ−1)[sig^λ1(e)] + K2 D^(γ−1)[sig^λ2(e)] of S, so on S = 0 the "
            "error e is held near minus that memory and then decays under "
            "ė = −K1 sig^λ1(e) − K2 sig^λ2(e) with K1 = K2 = 0.09: the phase whose "
            "fixed-time bound is T2. Here that phase takes seconds to tens of seconds."
        )
    import tdefx_pin as tp

    model = tp.load_robot(ROBOT).model
    upper, effort = float(np.min(model.upperPositionLimit)), float(np.min(model.effortLimit))
    q0_max = [abs(p["scale"] * 1.9 + 0.2) for p in pts]  # q1(0) = q1d(0) + scale·1.9 rad
    outside = [p for p, q in zip(pts, q0_max, strict=True) if q > upper]
    over = [p for p in pts if p["torque"] > effort]
    lines.append(
        f"- The torque grows with the initial error too: max|u| = {pts[0]['torque']:.3g} N m "
        f"at the smallest, {mid['torque']:.3g} at the paper's, {pts[-1]['torque']:.3g} at the "
        f"largest; {len(over)} of {len(pts)} runs exceed the URDF effort limit "
        f"({effort:g} N m, not enforced without the saturation scenario), and "
        f"{len(outside)} start with joint 1 outside the URDF joint range (±{upper:.4g} rad, not "
        "enforced by "
        "the plant): those points test the control law, not a realisable arm."
    )
    ratios = [bound["T"] / t for t in times if t > 0]
    shape = (
        "They do not show the settling time levelling off either: over four decades of "
        "initial error it keeps growing, "
        if growing
        else "The settling time does not grow monotonically with the initial error; "
    )
    for name, other in ft.items():
        if name == "tdefxfsmc" or "points" not in other:
            continue
        opts = [p for p in other["points"] if p["status"] == "ok"]
        otimes = [p.get(tol) if p.get(tol) is not None else args.duration for p in opts]
        if len(opts) >= 2:
            lines.append(
                f"- For comparison, {name} (no fixed-time claim) settles to {tol:g} rad in "
                f"{_g(otimes[0])} s → {_g(otimes[-1])} s over the same range of initial error "
                f"(× {otimes[-1] / otimes[0]:.2g}, against × {times[-1] / times[0]:.2g} for "
                "tdefxfsmc)."
            )
    lines += [
        "- Reading against the claim: the settling time stays below the paper's T in every "
        "run, so these simulations do not refute the bound. "
        + shape
        + "and with these gains the plateau that fixed-time theory promises lies far out "
        "(from e(T1) the T2 phase lasts at most T2 = "
        f"{bound['T2']:.0f} s, and it approaches that limit only as e(T1)^(λ2 − 1) = "
        f"e(T1)^0.1 grows). T exceeds the measured settling times by {min(ratios):.2g}× "
        f"(largest error) to {max(ratios):.2g}× (smallest): the bound holds but says little, "
        "and the measured behaviour is a fast reaching phase followed by a slow tail whose "
        "length depends on the initial error.",
        "",
        f"Cross-check that the tail is the control law's, not an artefact (initial error × "
        f"{checks[0]['scale']:g}, t = {checks[0]['t']:.2f} s):",
        "",
        "| variant | ε_1 [rad] | ε_2 [rad] | S_1 | S_2 |",
        "|---|---|---|---|---|",
    ]
    for c in checks:
        lines.append(f"| {c['label']} | {c['eps'][0]:.6g} | {c['eps'][1]:.6g} | "
                     f"{c['s'][0]:.6g} | {c['s'][1]:.6g} |")  # fmt: skip
    lines.append("")
    return lines


def _z_verdict(zs: list[dict[str, Any]]) -> list[str]:
    lines = ["**What the data show.**"]
    for scale in sorted({p["scale"] for p in zs}):
        ok = [p for p in zs if p["status"] == "ok" and p["scale"] == scale
              and not math.isnan(p["tde"][0])]  # fmt: skip
        if len(ok) < 3:
            lines.append(f"With ε(0) × {scale:g}: too few stable runs to read a trend.")
            continue
        z = [p["z"] for p in ok]
        tde = [p["tde"][0] for p in ok]
        s_tde = _slope(z[:-1], tde[:-1])
        linear = tde[-2] * z[-1] / z[-2]
        rms = [p["rms"][0] for p in ok]
        flat = [abs(r / rms[0] - 1) <= 0.1 for r in rms]
        z_flat = z[flat.index(False) - 1] if False in flat else z[-1]
        lines.append(
            f"With ε(0) × {scale:g}: the TDE error (joint 1) grows like z^{s_tde:.2f} for "
            f"z ≤ {z[-2]:.3g} s (least-squares slope in log-log; TDE uses Ψ one period late, "
            "so its error is about z·dΨ/dt, slope 1); at z = "
            f"{z[-1]:.3g} s it is {tde[-1] / linear:.2g}× the linear extrapolation. The RMS "
            f"tracking error after 1 s is {rms[0]:.3g} rad at z = {z[0]:g} s and stays within "
            f"10 % of that up to z = {z_flat:.3g} s; at z = {z[-1]:g} s it is "
            f"{rms[-1] / rms[0]:.2g}× that."
        )
    bad = [p for p in zs if p["status"] != "ok"]
    if bad:
        lines.append(
            "Runs that did not finish ok: "
            + ", ".join(f"z = {p['z']:.3g} s (ε(0) × {p['scale']:g})" for p in bad)
            + "."
        )
    else:
        lines.append("Every run stayed stable, up to z = 1e-2 s.")
    lines.append(
        "So in the range that keeps the TDE error linear in z, the sampling period sets the "
        "TDE error but hardly the tracking error over 1–2 s: there the error is the slow "
        "tail of section 1, which depends on the initial error, not on z."
    )
    lines.append("")
    return lines


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--controllers", default="tdefxfsmc,tdc,tde-nftsmc",
                   help="comma list; unregistered ones are skipped with a note")  # fmt: skip
    p.add_argument("--scales", default="logspace:0.01:100:9", help="initial_error_scale axis")
    p.add_argument("--duration", type=float, default=20.0, help="study 1 run length [s]")
    p.add_argument("--z-duration", type=float, default=2.0, help="study 2 run length [s]")
    p.add_argument("--z-scales", default="0.01,1", help="initial_error_scale values of study 2")
    p.add_argument("--backend", default="process")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--data", type=Path, default=ROOT / "build" / "fixed_time_study")
    p.add_argument("--docs", type=Path, default=ROOT / "docs")
    args = p.parse_args()
    args.controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    # Runs that fail, diverge or exceed the URDF effort limits are in the tables; no warnings.
    logging.getLogger("tdefx_pin").setLevel(logging.ERROR)
    args.docs.mkdir(parents=True, exist_ok=True)
    args.busy, args.ran = 0.0, 0
    load = os.getloadavg()
    start = time.perf_counter()
    print("study 1: settling time vs initial error")
    ft = study_initial_error(args)
    print("study 2: TDE and tracking error vs sampling period")
    zs = study_sampling_period(args)
    print("cross-check of the tail (4 short serial runs)")
    checks = cross_check()
    wall = time.perf_counter() - start
    bound = paper_bound(PAPER, n=2)
    plot(ft, zs, bound, args)
    write_doc(ft, zs, checks, bound, args, wall, load)
    print(f"wrote {args.docs / 'fixed_time.md'} and figures in {wall:.0f} s")


if __name__ == "__main__":
    main()
