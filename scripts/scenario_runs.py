"""Run the TDEFxFSMC on the paper's arm once per scenario and print how it copes.

Usage: ``python scripts/scenario_runs.py [--duration 3]`` (about 4 s of wall time per run).
Prints a Markdown table, per joint: settling time (|ε| ≤ 0.01 rad), RMS and max |ε| from
t = 1 s, the largest deviation of the true error from the plain ``uncertain`` run (the
scenario's own effect on tracking), max |u| applied, torque total variation, TDE RMS error from
t = 1 s, max ρ(I − M⁻¹Bᾱ) and the control steps in which the torque limit acted; then the wall
time of all runs. The numbers in docs/guide/scenarios.md come from this script.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import tdefx_pin as tp

ROBOT = Path(__file__).resolve().parents[1] / "robots" / "two_link.urdf"

#: (label, scenario, scenario parameters)
RUNS: tuple[tuple[str, str, dict[str, object]], ...] = (
    ("uncertain (paper)", "uncertain", {}),
    ("+ payload 0.5 kg at 1 s", "uncertain,payload", {}),
    ("+ payload 2 kg at 1 s", "uncertain,payload", {"payload_mass": 2.0}),
    ("+ fault joint 1, 50 % at 1 s", "uncertain,fault", {}),
    ("+ fault joint 1, 90 % at 1 s", "uncertain,fault", {"fault_loss": 0.9}),
    ("+ noise 1e-5 rad, 1e-3 rad/s", "uncertain,noise", {}),
    ("+ noise, q̈ low-pass 200 Hz", "uncertain,noise", {"accel_filter_hz": 200.0}),
    ("+ saturation at URDF effort 5000 N m", "uncertain,saturation", {}),
    ("+ saturation at 100 N m", "uncertain,saturation", {"torque_limit": 100.0}),
    ("+ saturation at 20 N m", "uncertain,saturation", {"torque_limit": 20.0}),
    (
        "+ all four (2 kg, 50 %, noise, 200 Hz, 100 N m)",
        "uncertain,payload,fault,noise,saturation",
        {"payload_mass": 2.0, "accel_filter_hz": 200.0, "torque_limit": 100.0},
    ),
)


def _fmt(v: object) -> str:
    if v is None:
        return "—"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    x = float(v)  # type: ignore[arg-type]
    return f"{x:.3g}" if 1e-2 <= abs(x) < 1e4 or x == 0 else f"{x:.2e}"


def _pair(values: object) -> str:
    return " / ".join(_fmt(v) for v in values)  # type: ignore[attr-defined]


def main() -> None:
    """Run every scenario and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time [s]")
    args = parser.parse_args()
    robot = tp.load_robot(ROBOT)
    print(f"TDEFxFSMC (paper gains) on two_link, {args.duration:g} s, dt = 1e-4 s, seed 0")
    print("per joint: joint1 / joint2; windows from t = 1 s (all events start at 1 s)\n")
    cols = (
        "scenario", "status", "settling [s]", "RMS ε ≥1 s [rad]", r"max \|ε\| ≥1 s [rad]",
        r"max \|ε − ε_uncertain\| [rad]", r"max \|u\| [N m]", "torque TV [N m]",
        "TDE RMS ≥1 s [rad/s²]", "max ρ(I−M⁻¹Bᾱ)", "saturated steps",
    )  # fmt: skip
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    base_err: np.ndarray | None = None
    start = time.perf_counter()
    for label, scenario, params in RUNS:
        res = tp.simulate(
            robot, tp.TDEFxFSMC(), scenario, duration=args.duration, scenario_params=params
        )
        m, err = res.metrics, res.arrays["error"]
        if base_err is None:
            base_err = err
        rows = min(len(err), len(base_err))
        deviation = np.max(np.abs(err[:rows] - base_err[:rows]), axis=0)
        cells = (
            label, res.status, _pair(m["settling_time"]), _pair(m["rms_error_after_transient"]),
            _pair(m["max_abs_error_after_transient"]), _pair(deviation),
            _pair(m["max_abs_torque"]), _pair(m["torque_total_variation"]),
            _pair(m["tde_rms_error_after_transient"]), _fmt(m["tde_condition_max"]),
            _pair(m["saturated_steps"]),
        )  # fmt: skip
        print("| " + " | ".join(cells) + " |", flush=True)
    print(f"\n{len(RUNS)} runs in {time.perf_counter() - start:.0f} s of wall time")


if __name__ == "__main__":
    main()
