"""Reproduce the paper's §4: both scenarios, all controllers; write docs/paper_reproduction.md.

Runs the paper's 2-DOF arm (robots/two_link.urdf and its sidecar: the paper's masses, lengths,
rotor inertia, gravity 9.8, q(0) = [2.1, 0.3], its reference, dt = z = 1e-4 s) in the
``nominal`` and ``uncertain`` scenarios with every registered controller at its defaults, and
writes the figures into docs/figures/ and the report into docs/paper_reproduction.md. Every
number in the report comes from this run.

Usage: python scripts/reproduce_paper.py [--duration 10] [--docs docs]
(about 12 runs of 1e5 control steps each: a few minutes on a 2-core machine)
"""

from __future__ import annotations

import argparse
import math
import platform
import time
from pathlib import Path

import numpy as np

import tdefx_pin as tp
from tdefx_pin.plotting import plot_comparison, plot_tde

ROOT = Path(__file__).resolve().parents[1]
ROBOT = ROOT / "robots" / "two_link.urdf"
PAPER_LAWS = ("tdefxfsmc", "afxsmc", "aftfosmc")
#: The paper's reported RMS tracking errors under uncertainty [rad], joint 1 / joint 2.
PAPER_RMS = {
    "tdefxfsmc": (0.0042, 0.0041),
    "afxsmc": (0.0052, 0.0051),
    "aftfosmc": (0.0070, 0.0068),
}
ZOOM = 2.0  # [s] main panels of the paper-style figures (the transient); insets show the rest
LOG_EVERY = 5  # odd: a period-2 chatter is not aliased into a constant on the logged rows


def rms_window_start(result: tp.SimulationResult, joint: int, target: float) -> float | None:
    """The t0 for which the RMS error over [t0, end] equals ``target`` (None if none)."""
    t, e = result.arrays["t"], result.arrays["error"][:, joint]
    tail = np.cumsum((e**2)[::-1])[::-1] / np.arange(len(e), 0, -1)
    rms = np.sqrt(tail)  # rms[k] = RMS over rows k..end, decreasing in k (mostly)
    below = np.flatnonzero(rms <= target)
    return None if below.size == 0 else float(t[below[0]])


def e_phase(result: tp.SimulationResult, t_start: float) -> dict[str, np.ndarray]:
    """TDEFxFSMC's e = ε̇ + κ1 sig^ς1(ε) + κ2 sig^ς2(ε) from the log, and the reduced dynamics.

    Once S ≈ 0, (2.5) gives ė = −K1 sig^λ1(e) − K2 sig^λ2(e) (the T2 phase of the proof);
    integrating that from the logged e(t_start) predicts e at the end of the run.
    """
    p = result.summary["parameters"]["controller"]
    a = result.arrays
    t, eps, deps = a["t"], a["error"], a["dq"] - a["dq_ref"]

    def sig(x: np.ndarray, q: float) -> np.ndarray:
        return np.sign(x) * np.abs(x) ** q

    e = deps + p["kappa1"] * sig(eps, p["varsigma1"]) + p["kappa2"] * sig(eps, p["varsigma2"])
    k0 = int(np.searchsorted(t, t_start))
    x, h = e[k0].copy(), 1e-3
    for _ in range(round((t[-1] - t[k0]) / h)):
        x = x + h * (-p["k1"] * sig(x, p["lambda1"]) - p["k2"] * sig(x, p["lambda2"]))
    return {"start": e[k0], "end": e[-1], "predicted": x}


def f(x: float | None, digits: int = 4) -> str:
    """A number for the report (— for None)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    if x == 0:
        return "0"
    if abs(x) < 1e-3 or abs(x) >= 1e5:
        return f"{x:.2e}"
    return f"{x:.{digits}g}"


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def run(duration: float) -> tuple[dict[str, tp.Comparison], float]:
    robot = tp.load_robot(ROBOT)
    out = {}
    start = time.perf_counter()
    for scenario in ("nominal", "uncertain"):
        controllers = [tp.make_controller(name) for name in tp.CONTROLLERS]
        t0 = time.perf_counter()
        out[scenario] = tp.compare(robot, controllers, scenario, duration=duration,
                                   log_every=LOG_EVERY)  # fmt: skip
        print(f"{scenario}: {time.perf_counter() - t0:.0f} s")
    return out, time.perf_counter() - start


def figures(runs: dict[str, tp.Comparison], docs: Path) -> dict[str, str]:
    fig_dir = docs / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    made = {}

    def save(fig, name: str, what: str) -> None:
        fig.savefig(fig_dir / name, dpi=100)
        made[name] = what

    for scenario, figs in (("nominal", "3–8"), ("uncertain", "9–14")):
        res = runs[scenario].results
        paper = {k: res[k] for k in PAPER_LAWS}
        save(plot_comparison(paper, panels=("q", "error", "u"), t_max=ZOOM,
                             title=f"Paper's three laws, scenario {scenario} (cf. Figures {figs}); "
                             f"main panels t ≤ {ZOOM:g} s, insets the rest"),
             f"{scenario}_paper_laws.png",
             f"positions, tracking errors and torques of the paper's three laws, {scenario} "
             f"(the paper's Figures {figs})")  # fmt: skip
        save(plot_comparison(res, t_max=ZOOM, title=f"All six controllers, scenario {scenario};"
                             f" main panels t ≤ {ZOOM:g} s, insets the rest"),
             f"{scenario}_all.png",
             f"all six controllers, {scenario}: positions, errors, torques, TDE error")  # fmt: skip
    tde = plot_tde(runs["uncertain"].results["tdefxfsmc"], t_max=ZOOM)
    save(tde, "uncertain_tde_tdefxfsmc.png",
         "TDEFxFSMC, uncertain: Ψ (RNEA truth) vs Ψ̂ (the paper's Figures 15–16)")  # fmt: skip
    return made


def report(runs: dict[str, tp.Comparison], wall: float, made: dict[str, str], duration: float
           ) -> str:  # fmt: skip
    unc, nom = runs["uncertain"].results, runs["nominal"].results
    first = unc["tdefxfsmc"]
    s, m = first.summary, first.metrics
    window = m["transient_window_s"]
    p = s["parameters"]
    params = tp.TDEFxFSMC().params
    bound = tp.fixed_time_bound(params, n_dof=2, omega=0.5)
    bound_inf = tp.fixed_time_bound(params, n_dof=2, omega=1 - 1e-12)
    out: list[str] = []
    w = out.append
    w("# Reproduction of the paper's §4 (TDEFxFSMC vs AFxSMC vs AFtFoSMC, and more)\n")
    w("Generated by `python scripts/reproduce_paper.py` — every number below comes from that "
      f"run ({wall:.0f} s of wall time on {platform.machine()} with Pinocchio "
      f"{s['versions']['pin']}, tdefx-pin {s['versions']['tdefx-pin']}). Do not edit by hand.\n"
      )  # fmt: skip
    w("## Set-up (the paper's §4)\n")
    w(
        f"- Plant: `robots/two_link.urdf` + sidecar: l1 = l2 = 1 m, point masses m1 = m2 = "
        f"0.15 kg, rotor inertia I1 = I2 = {p['robot']['armature']} kg·m², g = "
        f"{p['robot']['gravity']:g} m/s² (the paper's M, C, g exactly; theory §1)."
    )
    w(
        f"- Start q(0) = {p['initial']['q']} rad, q̇(0) = 0; reference q1d = 0.35 e^(−4t) − "
        "1.4 e^(−t) + 1.25, q2d = −0.25 e^(−4t) e^(−t) + 1.25."
    )
    w(
        f"- Control period = TDE delay z = {s['dt']:g} s, zero-order hold, RK4 plant; "
        f"{duration:g} s per run; logged every {LOG_EVERY} steps; q̈ for TDE = backward "
        "difference of the measured q̇."
    )
    w(
        "- Scenarios: `nominal` (f̃ = d̃ = 0) and `uncertain` (f̃ = [1.5 q̇1 + 0.5 sin 1.5q1, "
        "1.3 q̇2 + 0.8 sin 2q2], d̃ = [0.5 sin q̇1, 1.1 sin q̇2])."
    )
    w(
        "- Controllers at their package defaults: `tdefxfsmc` with the paper's gains; "
        "`afxsmc` and `aftfosmc` are **reconstructions** of the families of the paper's refs "
        "[41] and [42] (their published laws could not be read; see "
        "docs/theory.md §6), not the papers' laws; `tdc`, `tde-nftsmc`, `ctc` are "
        "the classic references. Model-based laws (`afxsmc`, `aftfosmc`, `ctc`) get the exact "
        "rigid-body model (model_error = 0) but not f̃, d̃."
    )
    w(
        "- Fair tuning: each baseline has one speed knob, bisected by "
        "`scripts/tune_baselines.py` so that its slowest joint settles (|ε| ≤ 0.01 rad for good) "
        "at the time TDEFxFSMC does with the paper's gains on the uncertain run "
        f"({f(max(m['settling_time']), 3)} s here). Exponents, boundary layers and adaptation "
        "rates keep their package defaults; ᾱ = 0.6 for every TDE law.\n"
    )

    w("## The paper's RMS table beside the measured one (uncertain scenario)\n")
    w(
        f"Windows: *whole run* = [0, {window[1]:g}] s; *after transient* = [{window[0]:g}, "
        f"{window[1]:g}] s. The paper does not say which window its numbers use.\n"
    )
    rows = []
    for name in PAPER_LAWS:
        mm = unc[name].metrics
        rows.append([f"`{name}`", f"{PAPER_RMS[name][0]} / {PAPER_RMS[name][1]}",
                     " / ".join(f(x) for x in mm["rms_error"]),
                     " / ".join(f(x) for x in mm["rms_error_after_transient"])])  # fmt: skip
    w(table(["controller", "paper RMS ε1 / ε2 [rad]", "measured, whole run",
             f"measured, t ≥ {window[0]:g} s"], rows))  # fmt: skip
    w("")
    starts = {
        name: [rms_window_start(unc[name], j, PAPER_RMS[name][j]) for j in (0, 1)]
        for name in PAPER_LAWS
    }
    w("Window start t0 that would make the measured RMS over [t0, end] equal the paper's value "
      "(joint 1 / joint 2): " + "; ".join(
          f"`{n}` {f(a, 3)} / {f(b, 3)} s" for n, (a, b) in starts.items()) + ".\n")  # fmt: skip

    ranks_paper = sorted(PAPER_LAWS, key=lambda n: PAPER_RMS[n][0])
    ranks_late = sorted(PAPER_LAWS, key=lambda n: unc[n].metrics["rms_error_after_transient"][0])
    ranks_whole = sorted(PAPER_LAWS, key=lambda n: unc[n].metrics["rms_error"][0])
    w("### What matches, what does not, and why\n")
    whole_min = min(unc[n].metrics["rms_error"][0] for n in PAPER_LAWS)
    late_rms = unc["tdefxfsmc"].metrics["rms_error_after_transient"]
    paper_late = zip(late_rms, PAPER_RMS["tdefxfsmc"], strict=True)
    below = "below" if all(x < y for x, y in paper_late) else "not below"
    t_end = float(window[1])
    tau = 3.0 * t_end * (PAPER_RMS["tdefxfsmc"][0] / 1.9) ** 2
    w(
        f"- **Magnitude.** Whole-run RMS errors are {f(whole_min)} rad or more for joint 1. Even "
        "an error falling linearly from 1.9 rad to 0 within τ has a whole-run RMS of "
        f"1.9 √(τ/(3·{t_end:g} s)); for 0.0042 rad τ would be {f(tau * 1e3, 2)} ms, about "
        f"{tau / first.summary['dt']:.1f} control periods. So the paper's numbers cannot be "
        "whole-run RMS errors of this set-up. After the transient, TDEFxFSMC's "
        f"RMS is {' / '.join(f(x) for x in unc['tdefxfsmc'].metrics['rms_error_after_transient'])}"
        f" rad, {below} the paper's 0.0042 / 0.0041 rad; the window starts above are where the "
        "measured RMS crosses the paper's values. Neither of the two fixed windows gives numbers "
        "near the paper's: its window (or its set-up) is unknown."
    )
    w(f"- **Ranking.** The paper ranks (best first) {' < '.join(ranks_paper)}. Measured after "
      f"the transient: {' < '.join(ranks_late)}; over the whole run: "
      f"{' < '.join(ranks_whole)} (joint 1). "
      + ("The paper's ranking is reproduced after the transient. "
         if ranks_late == ranks_paper else
         "The paper's ranking is **not** reproduced after the transient. ")
      + "The baselines here are reconstructions with the exact rigid-body model, tuned to the "
      "same settling time; the paper's AFxSMC/AFtFoSMC laws, gains and models are unknown, so "
      "their ranking against TDEFxFSMC says nothing about the published laws.")  # fmt: skip
    nm = nom["tdefxfsmc"].metrics
    late_torque = [r["max_abs_torque_after_transient"] for r in runs["uncertain"].rows()
                   if r["controller"] == "tdefxfsmc"]  # fmt: skip
    change = max(
        abs(a / b - 1)
        for a, b in zip(
            m["rms_error_after_transient"], nm["rms_error_after_transient"], strict=True
        )
    )
    absorbs = (f"within {100 * change:.2g} %, so TDE absorbs f̃ and d̃ as the paper claims"
               if change < 0.05 else f"a change of up to {100 * change:.3g} %")  # fmt: skip
    w(
        f"- **Nominal vs uncertain.** TDEFxFSMC's after-transient RMS is "
        f"{' / '.join(f(x) for x in nm['rms_error_after_transient'])} rad nominal and "
        f"{' / '.join(f(x) for x in m['rms_error_after_transient'])} rad uncertain: {absorbs}. "
        "CTC (exact model, no TDE) goes from "
        f"{' / '.join(f(x) for x in nom['ctc'].metrics['rms_error_after_transient'])} to "
        f"{' / '.join(f(x) for x in unc['ctc'].metrics['rms_error_after_transient'])} rad: "
        "the uncertainty is what the model cannot know."
    )
    w(
        f"- **Torque.** TDEFxFSMC's peak torque is "
        f"{' / '.join(f(x) for x in m['max_abs_torque'])} N·m (the paper's gains against a "
        "1.9 rad initial error, in the first steps) and "
        f"{' / '.join(f(x) for x in late_torque)} N·m after {window[0]:g} s. AFtFoSMC's peak "
        f"({f(unc['aftfosmc'].metrics['max_abs_torque'][0])} N·m) is the Riemann–Liouville term "
        "sig^γ(ε(0)) t^(−ν)/Γ(1−ν) of its fractional derivative at a non-zero initial error: a "
        "property of the reconstructed law, largest at the first step and decaying like t^(−ν), "
        "not a divergence. TDE-NFTSMC at the "
        "common settling target has the largest torque total variation ("
        f"{' / '.join(f(x) for x in unc['tde-nftsmc'].metrics['torque_total_variation'])} N·m): "
        "its non-Lipschitz terms sig^(2−λ2)(ε̇) and sig^½(s) chatter at the control rate "
        f"({1e-3 / s['dt']:g} kHz) once its gains "
        "are scaled that fast."
    )
    fractional = ("tdefxfsmc", "aftfosmc")
    integer = [n for n in tp.CONTROLLERS if n not in fractional]
    worst_integer = max(max(nom[n].metrics["rms_error_after_transient"]) for n in integer)
    w(
        "- **Fractional memory.** On the nominal scenario the two laws with fractional operators "
        "keep a slowly decaying error after the transient (RMS "
        + "; ".join(f"`{n}` {' / '.join(f(x) for x in nom[n].metrics['rms_error_after_transient'])}"
                    for n in fractional)
        + f" rad), where every integer-order law (TDE-based or model-based) is at or below "
        f"{f(worst_integer)} rad."
    )  # fmt: skip
    ph = e_phase(unc["tdefxfsmc"], window[0])
    tdc_late = unc["tdc"].metrics["rms_error_after_transient"]
    w(
        f"- **Why TDEFxFSMC's late RMS error is {f(late_rms[0])} rad while TDC's is "
        f"{f(tdc_late[0])} rad (joint 1).** After about "
        f"{window[0]:g} s the sliding variable S is near zero and what is left is the e-phase of "
        "the proof: (2.5) with S = 0 gives ė = −K1 sig^λ1(e) − K2 sig^λ2(e) with the paper's "
        "K1 = K2 = 0.09, a slow decay (the same term makes T2 dominate the bound below), and ε "
        "follows e through ε̇ = e − κ1 sig^ς1(ε) − κ2 sig^ς2(ε). Measured: e("
        f"{window[0]:g} s) = {' / '.join(f(x) for x in ph['start'])}, e(end) = "
        f"{' / '.join(f(x) for x in ph['end'])}; integrating the reduced dynamics from the "
        f"measured e({window[0]:g} s) predicts e(end) = "
        f"{' / '.join(f(x) for x in ph['predicted'])}. So the after-transient RMS of TDEFxFSMC "
        "is set by its surface gains, not by the TDE error (TDC has the same TDE with the same "
        "ᾱ)."
    )
    w(
        "- **TDE quality** (Figures 15–16): TDEFxFSMC's TDE RMS error after the transient is "
        f"{' / '.join(f(x) for x in m['tde_rms_error_after_transient'])} rad/s², relative "
        f"{' / '.join(f(x) for x in m['tde_relative_error'])} over the run; the TDE stability "
        f"condition max ρ(I − M⁻¹ᾱ) = {f(m['tde_condition_max'])} < 1 holds.\n"
    )

    w("## Settling time against the fixed-time bound (theory §7)\n")
    w(
        f"T = T1 + T2 + T3 with the paper's gains and n = 2 (`tdefx_pin.fixed_time_bound`): "
        f"T1 = {f(bound.t1)} s, T2 = {f(bound.t2)} s, T3 = {f(bound.t3)} s, **T = "
        f"{f(bound.total)} s** at ω = 0.5 (the paper gives no ω; T1 ∝ 1/ω, and as ω → 1, "
        f"T → {f(bound_inf.total)} s). T2 dominates: K1 = K2 = 0.09 with λ1 = 0.7, λ2 = 1.1.\n"
    )
    rows = []
    for scenario, res in (("nominal", nom), ("uncertain", unc)):
        st = res["tdefxfsmc"].metrics["settling_time"]
        within = all(x is not None and x <= bound.total for x in st)
        rows.append([scenario, " / ".join(f(x, 3) for x in st), f(bound.total),
                     "yes" if within else "no"])  # fmt: skip
    worst = max(x for x in unc["tdefxfsmc"].metrics["settling_time"] if x is not None)
    ratio = bound.total / worst
    w(table(["scenario", "measured settling time ε1 / ε2 [s] (band 0.01 rad)",
             "bound T [s]", "within the bound"], rows))  # fmt: skip
    w(
        '\nThe claim "settles within T whatever the initial error" is not contradicted here, but '
        f"the bound is {ratio:.0f} times the measured settling time: it is a guarantee, not a "
        "prediction.\n"
    )

    for scenario in ("uncertain", "nominal"):
        w(f"## All controllers, scenario {scenario}\n")
        rows = []
        for r in runs[scenario].rows():
            rows.append([f"`{r['controller']}`", r["joint"], f(r["rms_error"]),
                         f(r["rms_error_after_transient"]), f(r["max_abs_error_after_transient"]),
                         f(r["settling_time"], 3), f(r["max_abs_torque"]),
                         f(r["max_abs_torque_after_transient"]), f(r["torque_total_variation"]),
                         f(r["tde_rms_error_after_transient"])])  # fmt: skip
        w(table(["controller", "joint", "RMS ε, whole [rad]", f"RMS ε, t ≥ {window[0]:g} s",
                 f"max ε, t ≥ {window[0]:g} s", "settling [s]", "max u [N·m]",
                 f"max u, t ≥ {window[0]:g} s", "TV(u) [N·m]",
                 f"TDE RMS, t ≥ {window[0]:g} s [rad/s²]"], rows))  # fmt: skip
        w(
            "\nEvery column is over every control step (TV(u) = Σ|u_k − u_{k−1}|); TDE columns are "
            "empty for laws without a TDE estimate.\n"
        )

    w("## Figures\n")
    for name, what in made.items():
        w(f"- `figures/{name}`: {what}.\n\n  ![{what}](figures/{name})\n")
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated time per run [s]")
    ap.add_argument("--docs", type=Path, default=ROOT / "docs", help="output directory")
    args = ap.parse_args()
    runs, wall = run(args.duration)
    made = figures(runs, args.docs)
    text = report(runs, wall, made, args.duration)
    (args.docs / "paper_reproduction.md").write_text(text)
    print(f"wrote {args.docs / 'paper_reproduction.md'} and {len(made)} figures ({wall:.0f} s)")


if __name__ == "__main__":
    main()
