"""Tune every baseline to the same settling time as the paper's TDEFxFSMC (the fairness rule).

Rule: on the paper's arm and uncertain scenario (robots/two_link.urdf, dt = 1e-4 s), each
baseline's slowest joint must settle (|ε| <= 0.01 rad for good) at the time TDEFxFSMC with the
paper's gains does. Each law has one speed knob, a time-scale factor c applied to base gains
(the values below at c = 1; the laws are in docs/theory.md §6) with the exponents that make c
an exact time scaling of the law's nominal closed loop (ε(t) -> ε(c t)):

    tdc, ctc     K_P = c², K_D = 2c                    (critically damped PD target)
    tde-nftsmc   K2 = 0.1 c^(-λ2), K3 = 8 c², K4 = 20 c³
    afxsmc       K1 = 2c, K2 = 2c, K3 = 5 c^(2-b1), K4 = 5 c^(2-b2)
    aftfosmc     K1 = 5c, K2 = 5 c^(2-ν), K3 = 5c, K4 = c²

Exponents, boundary layers, adaptation rates, ᾱ = 0.6 (every TDE law: the paper's TDE gain)
and model_error = 0 (model-based laws get the exact rigid-body model) are not tuned. c is
found by bisection in log c. Prints the gains; they are the defaults in tdefx_pin/controllers.

Usage: python scripts/tune_baselines.py [--duration 1.5]
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from pathlib import Path

import tdefx_pin as tp

ROBOT = Path(__file__).resolve().parents[1] / "robots" / "two_link.urdf"


def _pd(c: float) -> dict[str, float]:
    return {"kp": c * c, "kd": 2.0 * c}


SCALINGS: dict[str, Callable[[float], dict[str, float]]] = {
    "tdc": _pd,
    "ctc": _pd,
    "tde-nftsmc": lambda c: {"k2": 0.1 * c**-1.5, "k3": 8.0 * c**2, "k4": 20.0 * c**3},
    "afxsmc": lambda c: {"k1": 2 * c, "k2": 2 * c, "k3": 5 * c**0.5, "k4": 5 * c**1.4},
    "aftfosmc": lambda c: {"k1": 5 * c, "k2": 5 * c**1.2, "k3": 5 * c, "k4": c**2},
}
BRACKETS = {"tdc": (5, 100), "ctc": (5, 100), "tde-nftsmc": (2, 40), "afxsmc": (0.5, 30),
            "aftfosmc": (0.5, 30)}  # fmt: skip


def settling(robot: tp.Robot, name: str, params: dict[str, float], duration: float) -> float:
    """Slowest joint's settling time [s] on the uncertain scenario (inf if never)."""
    result = tp.simulate(robot, tp.make_controller(name, **params), "uncertain",
                         duration=duration)  # fmt: skip
    times = result.metrics["settling_time"]
    if result.status != "ok" or any(t is None for t in times):
        return math.inf
    return max(times)


def tune(robot: tp.Robot, name: str, target: float, duration: float) -> tuple[float, float]:
    """Bisection in log c for settling time = target; returns (c, settling time)."""
    lo, hi = BRACKETS[name]
    t_lo = settling(robot, name, SCALINGS[name](lo), duration)
    t_hi = settling(robot, name, SCALINGS[name](hi), duration)
    if not (t_lo > target > t_hi):
        raise SystemExit(f"{name}: bracket c in [{lo}, {hi}] gives {t_lo} .. {t_hi} s")
    for _ in range(30):
        mid = math.sqrt(lo * hi)
        t_mid = settling(robot, name, SCALINGS[name](mid), duration)
        if t_mid > target:
            lo = mid
        else:
            hi, t_hi = mid, t_mid
        if hi / lo < 1.002:
            break
    return hi, t_hi


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1.5, help="simulated time per trial [s]")
    ap.add_argument("--only", nargs="*", default=list(SCALINGS), help="controllers to tune")
    args = ap.parse_args()
    robot = tp.load_robot(ROBOT)
    start = time.perf_counter()
    target = settling(robot, "tdefxfsmc", {}, args.duration)
    print(f"target: tdefxfsmc (paper gains) slowest-joint settling time {target:.3f} s")
    for name in args.only:
        c, t = tune(robot, name, target, args.duration)
        gains = ", ".join(f"{k} = {v:.4g}" for k, v in SCALINGS[name](c).items())
        print(f"{name:11s} c = {c:.4g}  settling {t:.3f} s  ->  {gains}")
    print(f"({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
