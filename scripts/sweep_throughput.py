"""Measure tdefx-sweep throughput with 1 and 2 workers (process pool and a local Dask cluster).

Runs the same sweep (the paper's 2-DOF arm, ``--vary initial_error_scale`` over N values,
D simulated seconds each at dt = 1e-4) on each backend/worker count and writes
docs/sweep_throughput.md with wall time, runs per second, speed-up over 1 worker, and the
control steps per second inside the runs (which shows how much the workers slow each other
down on a shared machine). Usage::

    python scripts/sweep_throughput.py [--runs 6] [--duration 1.0] [--repeats 3]

Each configuration is measured ``--repeats`` times, interleaved (1 worker, 2 workers, 1, 2,
...), so that load from other jobs on a shared machine hits both alike; the table gives
medians and ranges.
"""

from __future__ import annotations

import argparse
import logging
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from tdefx_pin import __version__
from tdefx_pin.sweep import SweepSpec, parse_axis, read_rows, run_sweep

ROOT = Path(__file__).resolve().parents[1]


def measure(backend: str, workers: int, runs: int, duration: float) -> dict[str, float]:
    spec = SweepSpec(
        robot=str(ROOT / "robots" / "two_link.urdf"),
        axes=[parse_axis(f"initial_error_scale=logspace:0.1:10:{runs}")],
        simulation={"duration": duration},
    )
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        report = run_sweep(spec, out, backend=backend, workers=workers)
        wall = time.perf_counter() - start
        rows = read_rows(out)
    assert report.counts.get("ok") == runs, report.counts
    steps = [float(r["control_steps_per_s"]) for r in rows]
    busy = sum(float(r["task_time_s"]) for r in rows)
    return {
        "wall": wall,
        "runs_per_s": runs / wall,
        "steps_per_s_median": statistics.median(steps),
        "busy": busy,
        "efficiency": busy / (workers * wall),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=6)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--duration", type=float, default=1.0)
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "sweep_throughput.md")
    args = p.parse_args()
    logging.getLogger("tdefx_pin").setLevel(logging.ERROR)  # runs' warnings are not the point
    load_before = os.getloadavg()
    samples: dict[tuple[str, int], list[dict[str, float]]] = {}
    for rep in range(args.repeats):
        for backend in ("process", "dask"):
            for workers in (1, 2):
                r = measure(backend, workers, args.runs, args.duration)
                samples.setdefault((backend, workers), []).append(r)
                print(f"{rep + 1}/{args.repeats} {backend} x{workers}: {r['wall']:.2f} s, "
                      f"{r['runs_per_s']:.3f} runs/s", flush=True)  # fmt: skip
    results = {
        key: {k: statistics.median(m[k] for m in ms) for k in ms[0]} | {
            "wall_min": min(m["wall"] for m in ms), "wall_max": max(m["wall"] for m in ms)}
        for key, ms in samples.items()
    }  # fmt: skip
    load_after = os.getloadavg()

    steps = round(args.duration / 1e-4)
    lines = [
        "# Sweep throughput: 1 vs 2 workers",
        "",
        "Measured by `python scripts/sweep_throughput.py"
        f" --runs {args.runs} --duration {args.duration:g} --repeats {args.repeats}` "
        f"(tdefx-pin {__version__}, "
        f"Python {platform.python_version()}, numpy {np.__version__}, {os.cpu_count()} cores "
        f"reported; {platform.processor() or platform.machine()}).",
        "",
        f"The sweep: the paper's 2-DOF arm, uncertain scenario, tdefxfsmc, {args.runs} runs "
        f"(`--vary initial_error_scale=logspace:0.1:10:{args.runs}`), each {args.duration:g} s "
        f"simulated at dt = 1e-4 s ({steps} control steps). Wall time is the whole "
        "`run_sweep` call: starting the workers (spawned processes that import Pinocchio "
        "and load the robot once) and writing the rows included. Each configuration ran "
        f"{args.repeats} times, interleaved with the others; the table gives medians (wall "
        "also min–max).",
        "",
        "| backend | workers | wall [s] (min–max) | runs/s | speed-up vs 1 worker | Σ run time "
        "in workers [s] | busy fraction | control steps/s in a run |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (backend, workers), r in results.items():
        speedup = results[backend, 1]["wall"] / r["wall"]
        lines.append(
            f"| {backend} | {workers} | {r['wall']:.2f} ({r['wall_min']:.2f}–{r['wall_max']:.2f}) "
            f"| {r['runs_per_s']:.3f} | "
            f"{speedup:.2f} | {r['busy']:.1f} | {r['efficiency']:.2f} | "
            f"{r['steps_per_s_median']:.0f} |"
        )
    one, two = results["process", 1], results["process", 2]
    lines += [
        "",
        "Σ run time is the sum over runs of the worker's wall time for the run (robot "
        "loading included); busy fraction = Σ run time / (workers × wall): the rest is "
        "starting the workers, shipping tasks and results, and idle workers at the end.",
        "",
        f"Load average (1, 5, 15 min) before: {', '.join(f'{v:.2f}' for v in load_before)}; "
        f"after: {', '.join(f'{v:.2f}' for v in load_after)}, on "
        f"{os.cpu_count()} cores shared with other engineers' jobs.",
        "",
        f"Reading: with 2 process workers the sweep went {one['wall'] / two['wall']:.2f}x as "
        f"fast as with 1, while the speed of each run fell from "
        f"{one['steps_per_s_median']:.0f} to {two['steps_per_s_median']:.0f} control "
        "steps/s: the two workers and the other jobs on the machine share its cores, so the "
        "gain is bounded by the free cores, not by the sweep. Each run is a Python control "
        "loop on one core; on a cluster, throughput should scale with the number of `dask worker` "
        "processes (one thread each) that have a core to themselves (not measured here).",
        "",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
