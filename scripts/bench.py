"""Performance of tdefx_pin: closed loop vs the Pinocchio floor, fractional operators, memory.

Usage: ``python scripts/bench.py [--json FILE] [--repeats 7] [--quick] [--skip-memory]
[--skip-compile]``

What it measures (medians over ``--repeats``; every ratio from numbers taken in this process,
interleaved, so that the load of a shared machine affects both sides alike):

- **Floor**: the Pinocchio calls of one control step alone, 4 × ``pin.aba`` + 1 ×
  ``pin.integrate`` on fixed arrays, timed in a Python loop just before and just after each run.
- **Whole step**: a normal ``tdefx-sim`` run (``make_controller(robot)`` + ``simulate`` with the
  robot's defaults: uncertain scenario, fast fractional operators at full accuracy, RNEA truth and
  TDE condition on every logged row, metrics bookkeeping), from its ``wall_time_s`` (the control
  loop only) / steps. Also as CPU time (``time.process_time`` between progress callbacks), which
  a busy machine disturbs less. Both engines: compiled (numba) and numpy.
- **Fractional operators**: µs per ``FractionalOperator.step`` on a 7-vector for the orders
  the laws use, 0.01, −0.01, −0.99 (TDEFxFSMC), 0.8, −0.2 (AFtFoSMC), and 0.9 (compiled and
  numpy), and their deviation from the exact full-memory GL sum (``grunwald_letnikov``, offline
  FFT) as max |err| / max |exact| over 1e6 steps (1e5 with
  ``--quick``) on seven test signals.
- **Controller alone**: µs per TDEFxFSMC step for n = 2 and 7: ``compute()`` (the readable numpy
  law) and the compiled law called from Python.
- **Memory**: peak RSS of ``tdefx-sim ROBOT --duration 10 --out DIR`` and ``--duration 100`` in
  subprocesses (default logging decimation).
- **Compile**: the one-off numba compile (empty cache) vs a cached start, in subprocesses.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import tdefx_pin as tp
from tdefx_pin import engine as _fast
from tdefx_pin.fractional import FractionalOperator, grunwald_letnikov
from tdefx_pin.measurement import Measurement, ReferenceSample

ROOT = Path(__file__).resolve().parents[1]
ARMS = {"two_link": str(ROOT / "robots" / "two_link.urdf"), "panda": "panda"}
# Orders of the fractional operators the laws use: TDEFxFSMC (γ = 0.01: γ, γ − 1, −γ) and
# AFtFoSMC (ν = 0.8: ν, ν − 1), plus 0.9, a derivative order close to 1.
ORDERS = (0.01, -0.01, -0.99, 0.8, -0.2, 0.9)
H = 1e-4


@contextlib.contextmanager
def engine(name: str) -> Iterator[None]:
    """Run the block on the compiled ("numba") or the numpy engine."""
    old = os.environ.get(_fast.ENV_VAR)
    os.environ[_fast.ENV_VAR] = "1" if name == "numba" else "0"
    try:
        yield
    finally:
        if old is None:
            del os.environ[_fast.ENV_VAR]
        else:
            os.environ[_fast.ENV_VAR] = old


def med(xs: list[float]) -> float:
    return float(np.median(xs))


# ---------------------------------------------------------------------------- closed loop


def floor_us(model: pin.Model, q: np.ndarray, iters: int) -> tuple[float, float]:
    """(wall, cpu) µs of 4 × pin.aba + 1 × pin.integrate, the Pinocchio part of one step."""
    data = model.createData()
    v, tau = np.full(model.nv, 0.1), np.zeros(model.nv)
    aba, integrate = pin.aba, pin.integrate
    w0, c0 = time.perf_counter(), time.process_time()
    for _ in range(iters):
        aba(model, data, q, v, tau)
        aba(model, data, q, v, tau)
        aba(model, data, q, v, tau)
        aba(model, data, q, v, tau)
        integrate(model, q, v)
    return (time.perf_counter() - w0) / iters * 1e6, (time.process_time() - c0) / iters * 1e6


class StepClock:
    """Progress callback that records CPU time, for a per-step CPU cost of the loop alone."""

    def __init__(self) -> None:
        self.marks: list[tuple[int, float]] = []

    def __call__(self, done: int, total: int) -> None:
        self.marks.append((done, time.process_time()))

    def cpu_us(self) -> float:
        (d0, c0), (d1, c1) = self.marks[0], self.marks[-1]
        return (c1 - c0) / (d1 - d0) * 1e6 if d1 > d0 else float("nan")


def closed_loop(arm: str, repeats: int, duration: float, eng: str) -> dict[str, Any]:
    """Interleaved floor / whole-step measurements of normal runs of ``arm``."""
    with engine(eng):
        robot = tp.load_robot(ARMS[arm])
        ctrl = tp.make_controller("tdefxfsmc", robot=robot)
        q = robot.q_home if robot.q_home is not None else pin.neutral(robot.model)
        iters = 4000 if eng == "numpy" else 20000
        rows = []
        for _ in range(repeats):
            f1 = floor_us(robot.model, q, iters)
            clock = StepClock()
            res = tp.simulate(robot, ctrl, "uncertain", duration=duration, progress=clock)
            f2 = floor_us(robot.model, q, iters)
            assert res.status == "ok" and res.summary["engine"] == eng, res.summary["engine"]
            whole = res.metrics["wall_time_s"] / res.summary["steps"] * 1e6
            fw, fc = (f1[0] + f2[0]) / 2, (f1[1] + f2[1]) / 2
            rows.append((fw, whole, whole / fw, fc, clock.cpu_us(), clock.cpu_us() / fc))
    cols = list(zip(*rows, strict=True))
    return {
        "engine": eng,
        "n_dof": robot.nv,
        "steps_per_run": res.summary["steps"],
        "log_every": res.summary["parameters"]["simulation"]["log_every"],
        "floor_us": med(cols[0]),
        "whole_step_us": med(cols[1]),
        "ratio": med(cols[2]),
        "ratio_range": [min(cols[2]), max(cols[2])],
        "cpu_floor_us": med(cols[3]),
        "cpu_whole_step_us": med(cols[4]),
        "cpu_ratio": med(cols[5]),
        "cpu_ratio_range": [min(cols[5]), max(cols[5])],
        "repeats": repeats,
    }


# ---------------------------------------------------------------------- fractional operators


def test_signals(n: int) -> np.ndarray:
    """Seven columns: t² + 0.1, a sine with a decaying chirp, t³/100, a step at 1 s, filtered
    noise, a decaying cosine, a square wave."""
    t = np.arange(n) * H
    rng = np.random.default_rng(0)
    noise = np.cumsum(rng.normal(size=n)) * np.sqrt(H)
    return np.stack([t**2 + 0.1, np.sin(3 * t) + np.exp(-t) * np.cos(40 * t), t**3 / 100,
                     (t >= 1.0).astype(float), noise, np.cos(0.5 * t) * np.exp(-0.1 * t),
                     np.sign(np.sin(7 * t))], axis=1)  # fmt: skip


def step_us(op: FractionalOperator, x: np.ndarray, steps: int) -> float:
    c0 = time.perf_counter()
    for k in range(steps):
        op.step(x[k])
    return (time.perf_counter() - c0) / steps * 1e6


def fractional(repeats: int, n_accuracy: int) -> dict[str, Any]:
    x = test_signals(n_accuracy)
    out: dict[str, Any] = {"accuracy_steps": n_accuracy, "orders": {}}
    for order in ORDERS:
        exact = np.stack([grunwald_letnikov(x[:, j], order, H) for j in range(x.shape[1])], axis=1)
        peak = np.max(np.abs(exact), axis=0)
        row: dict[str, Any] = {}
        for eng in ("numba", "numpy"):
            with engine(eng):
                op = FractionalOperator(order, H, 7, horizon=n_accuracy)
                assert (op._kernel is not None) == (eng == "numba")
                timing = []
                for _ in range(repeats):
                    op.reset()
                    timing.append(step_us(op, x, 20000))
                op.reset()
                y = np.array([op.step(xi) for xi in x])
            dev = np.max(np.abs(y - exact), axis=0) / peak
            row[eng] = {"us_per_step": med(timing), "max_rel_deviation": float(np.max(dev)),
                        "per_signal": dev.tolist()}  # fmt: skip
        row["n_exponentials"] = op.n_exponentials
        row["state_bytes"] = op.n_exponentials * 7 * 8
        row["n_exponentials_at_1e5_1e6_1e7_steps"] = [
            FractionalOperator(order, H, 7, horizon=h).n_exponentials for h in (10**5, 10**6, 10**7)
        ]
        out["orders"][str(order)] = row
    return out


# ------------------------------------------------------------------------ controller alone


def controller_alone(repeats: int) -> dict[str, Any]:
    out = {}
    for n in (2, 7):
        rng = np.random.default_rng(n)
        steps = 5000
        meas = [Measurement(k * H, z, z, rng.normal(size=n), rng.normal(size=n) * 0.1,
                            rng.normal(size=n), rng.normal(size=n) * 10)
                for k, z in enumerate(rng.normal(size=(steps, n)))]  # fmt: skip
        ref = ReferenceSample(np.zeros(n), np.zeros(n), np.ones(n))
        row: dict[str, float] = {}
        with engine("numpy"):
            ctrl = tp.TDEFxFSMC()
            t = []
            for _ in range(repeats):
                ctrl.reset(n, H, steps)
                c0 = time.perf_counter()
                for m in meas:
                    ctrl.compute(m, ref)
                t.append((time.perf_counter() - c0) / steps * 1e6)
            row["compute_numpy_us"] = med(t)
        with engine("numba"):
            from tdefx_pin.laws.tdefxfsmc import law

            ctrl = tp.TDEFxFSMC()
            ctrl.reset(n, H, steps)
            blocks = [np.concatenate([m.error, m.derror, m.ddq, m.u_prev, ref.ddq]) for m in meas]
            u = np.empty(3 * n)
            t = []
            for _ in range(repeats):
                state = ctrl.compiled_law()
                law(state, blocks[0], u)
                c0 = time.perf_counter()
                for b in blocks:
                    law(state, b, u)
                t.append((time.perf_counter() - c0) / steps * 1e6)
            row["compiled_law_us"] = med(t)
        out[f"n={n}"] = row
    return out


# ----------------------------------------------------------------------------- subprocesses


# ``tdefx-sim ARGS`` (cli.main) in a fresh interpreter that reports its own peak RSS. VmHWM is
# the high-water mark of the process's memory since exec; ru_maxrss would also count the
# memory of this (large) parent process, which a child inherits at fork.
_CLI_WITH_PEAK = (
    "import sys\n"
    "from tdefx_pin.cli import main\n"
    "rc = main(sys.argv[1:])\n"
    "hwm = open('/proc/self/status').read().split('VmHWM:')[1].split()[0]\n"
    "print('VmHWM_kB', hwm, file=sys.stderr)\n"
    "sys.exit(rc)\n"
)


def peak_rss_mb(args: list[str]) -> tuple[float, float]:
    """(peak RSS [MB], wall [s]) of ``tdefx-sim *args`` in a child process."""
    start = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", _CLI_WITH_PEAK, *args], capture_output=True,
                         text=True)  # fmt: skip
    if res.returncode != 0 or "VmHWM_kB" not in res.stderr:
        raise RuntimeError(f"tdefx-sim {' '.join(args)} failed: {res.stderr[-500:]}")
    kb = float(res.stderr.split("VmHWM_kB")[1].split()[0])
    return kb / 1024, time.perf_counter() - start


def memory(durations: tuple[float, float]) -> dict[str, Any]:
    out = {}
    for arm, spec in ARMS.items():
        row: dict[str, Any] = {}
        for dur in durations:
            with tempfile.TemporaryDirectory() as d:
                rss, wall = peak_rss_mb([spec, "--duration", str(dur), "--quiet", "--out", d])
            row[f"{dur:g}s"] = {"peak_rss_mb": rss, "process_wall_s": wall}
        row["ratio"] = (
            row[f"{durations[1]:g}s"]["peak_rss_mb"] / row[f"{durations[0]:g}s"]["peak_rss_mb"]
        )
        out[arm] = row
    return out


def compile_cost() -> dict[str, float]:
    """Seconds of a 1 ms two_link run + one FractionalOperator step, cold vs warm numba cache."""
    code = (
        "import time; t = time.perf_counter()\n"
        "import tdefx_pin as tp\n"
        f"r = tp.load_robot({ARMS['two_link']!r})\n"
        "res = tp.simulate(r, tp.make_controller('tdefxfsmc', robot=r), duration=1e-3)\n"
        "tp.FractionalOperator(-0.5, 1e-4, 2).step([1.0, 2.0])\n"
        "assert res.summary['engine'] == 'numba'\n"
        "print(time.perf_counter() - t)\n"
    )
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, _fast.ENV_VAR: "1"}
        for label in ("cold_cache_s", "warm_cache_s"):
            res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                 text=True, check=True)  # fmt: skip
            out[label] = float(res.stdout.split()[-1])
    with engine("numpy"):
        env = {**os.environ, _fast.ENV_VAR: "0"}
        res = subprocess.run([sys.executable, "-c", code.replace("'numba'", "'numpy'")], env=env,
                             capture_output=True, text=True, check=True)  # fmt: skip
        out["numpy_engine_s"] = float(res.stdout.split()[-1])
    out["one_off_compile_s"] = out["cold_cache_s"] - out["warm_cache_s"]
    return out


# ------------------------------------------------------------------------------------ report


def machine() -> dict[str, Any]:
    cpu = platform.processor()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    versions = {}
    for dist in ("tdefx-pin", "pin", "numpy", "numba", "example-robot-data"):
        try:
            versions[dist] = version(dist)
        except PackageNotFoundError:
            versions[dist] = None
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip()  # fmt: skip
    return {"cpu": cpu, "logical_cpus": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform(), "versions": versions, "git_commit": commit or None,
            "load_average_start": list(os.getloadavg())}  # fmt: skip


def timed(label: str, fn: Callable[[], Any]) -> Any:
    start = time.perf_counter()
    print(f"  {label} ...", end="", flush=True)
    out = fn()
    print(f" {time.perf_counter() - start:.0f} s", flush=True)
    return out


def targets(r: dict[str, Any]) -> list[tuple[str, float, str, bool]]:
    """The performance targets as (what, measured, target, met)."""
    out = []
    for arm in ARMS:
        ratio = r["closed_loop"][f"{arm}/numba"]["ratio"]
        out.append((f"{arm}: whole step / floor", ratio, "<= 2.0", ratio <= 2.0))
    for order, row in r["fractional"]["orders"].items():
        for eng, limit in (("numba", 1.5), ("numpy", 6.0)):
            us = row[eng]["us_per_step"]
            out.append((f"D^{order} {eng} us/step (7-vector)", us, f"<= {limit}", us <= limit))
        dev = max(row["numba"]["max_rel_deviation"], row["numpy"]["max_rel_deviation"])
        steps = f"{r['fractional']['accuracy_steps']:.0e}"
        out.append((f"D^{order} deviation from exact GL, {steps} steps", dev, "<= 1e-8",
                    dev <= 1e-8))  # fmt: skip
    for arm, row in r.get("memory", {}).items():
        out.append(
            (f"{arm}: peak RSS long / short run", row["ratio"], "<= 1.3", row["ratio"] <= 1.3)
        )
    return out


def print_report(r: dict[str, Any]) -> None:
    m = r["machine"]
    load = f"{m['load_average_start'][0]:.1f} -> {m['load_average_end'][0]:.1f}"
    print(f"\nmachine: {m['cpu']}, {m['logical_cpus']} logical CPUs, Python {m['python']}, "
          f"load average {load}")  # fmt: skip
    print("versions: " + ", ".join(f"{k} {v}" for k, v in m["versions"].items()))
    print(
        "\nclosed loop, one control step (median of repeats; floor = 4 x pin.aba + pin.integrate)"
    )
    print(f"{'arm':9s} {'engine':6s} {'floor us':>9s} {'step us':>9s} {'ratio':>6s} "
          f"{'[min-max]':>12s} {'cpu ratio':>9s} {'[min-max]':>12s}")  # fmt: skip
    for key, row in r["closed_loop"].items():
        arm = key.split("/")[0]
        lo, hi = row["ratio_range"]
        clo, chi = row["cpu_ratio_range"]
        print(f"{arm:9s} {row['engine']:6s} {row['floor_us']:9.2f} {row['whole_step_us']:9.2f} "
              f"{row['ratio']:6.2f} {f'[{lo:.2f}-{hi:.2f}]':>12s} {row['cpu_ratio']:9.2f} "
              f"{f'[{clo:.2f}-{chi:.2f}]':>12s}")  # fmt: skip
    fr = r["fractional"]
    steps = f"{fr['accuracy_steps']:.0e}"
    print(f"\nfractional operators, 7-vector; deviation from exact GL over {steps} steps "
          "(max |err| / max |exact|, worst of 7 signals)")  # fmt: skip
    print(f"{'order':>6s} {'P':>3s} {'state B':>7s} {'numba us':>9s} {'numpy us':>9s} "
          f"{'dev numba':>10s} {'dev numpy':>10s}")  # fmt: skip
    for order, row in fr["orders"].items():
        nb, npy = row["numba"], row["numpy"]
        print(f"{order:>6s} {row['n_exponentials']:3d} {row['state_bytes']:7d} "
              f"{nb['us_per_step']:9.2f} {npy['us_per_step']:9.2f} "
              f"{nb['max_rel_deviation']:10.2e} {npy['max_rel_deviation']:10.2e}")  # fmt: skip
    print("\ncontroller alone (TDEFxFSMC, one step)")
    for n, row in r["controller"].items():
        print(f"  {n}: compute() numpy {row['compute_numpy_us']:.2f} us, "
              f"compiled law {row['compiled_law_us']:.2f} us")  # fmt: skip
    if "memory" in r:
        print("\npeak RSS of tdefx-sim ROBOT --duration D --out DIR (subprocess)")
        for arm, row in r["memory"].items():
            d = [k for k in row if k.endswith("s")]
            print(f"  {arm:9s} " + ", ".join(f"{k}: {row[k]['peak_rss_mb']:.1f} MB" for k in d)
                  + f", ratio {row['ratio']:.3f}")  # fmt: skip
    print("\nperformance targets")
    for what, value, target, met in r["targets"]:
        print(f"  {'met ' if met else 'MISS'}  {what}: {value:.3g} (target {target})")
    if "compile" in r:
        c = r["compile"]
        print(f"\nstart-up (1 ms run in a fresh process): numba cold cache "
              f"{c['cold_cache_s']:.1f} s, warm cache {c['warm_cache_s']:.1f} s, numpy engine "
              f"{c['numpy_engine_s']:.1f} s; one-off compile "
              f"{c['one_off_compile_s']:.1f} s")  # fmt: skip


def markdown(r: dict[str, Any]) -> str:
    """docs/guide/performance.md's tables, from the same numbers as :func:`print_report`."""
    m, cl = r["machine"], r["closed_loop"]
    v = m["versions"]
    load = f"{m['load_average_start'][0]:.1f} → {m['load_average_end'][0]:.1f}"
    out = [
        f"Measured on {m['cpu']}, {m['logical_cpus']} logical CPUs shared with other jobs "
        f"(1-min load average {load} during the run), Python {m['python']}, pin {v['pin']}, "
        f"numpy {v['numpy']}, numba {v['numba']}:",
        "",
        "| one control step | two_link (2 DOF) | panda (7 DOF) |",
        "|---|---|---|",
    ]

    def both(fmt: Callable[[dict[str, Any]], str], eng: str = "numba") -> str:
        return " | ".join(fmt(cl[f"{arm}/{eng}"]) for arm in ARMS)

    def us(key: str) -> Callable[[dict[str, Any]], str]:
        return lambda c: f"{c[key]:.2f} µs"

    def ratio(c: dict[str, Any]) -> str:
        lo, hi = c["ratio_range"]
        return f"**{c['ratio']:.2f}** [{lo:.2f}–{hi:.2f}]"

    def cpu_ratio(c: dict[str, Any]) -> str:
        return f"{c['cpu_ratio']:.2f}"

    def numpy_step(c: dict[str, Any]) -> str:
        return f"{c['whole_step_us']:.0f} µs ({c['ratio']:.0f}×)"

    ctrl = r["controller"]
    law = " | ".join(
        f"{ctrl[k]['compiled_law_us']:.2f} µs / {ctrl[k]['compute_numpy_us']:.0f} µs"
        for k in ("n=2", "n=7")
    )
    out += [
        f"| floor: 4 × `pin.aba` + 1 × `pin.integrate` | {both(us('floor_us'))} |",
        f"| whole step, compiled engine (numba) | {both(us('whole_step_us'))} |",
        f"| **ratio** whole step / floor, wall time [min–max] | {both(ratio)} |",
        f"| same ratio in CPU time | {both(cpu_ratio)} |",
        f"| whole step, numpy engine (ratio) | {both(numpy_step, 'numpy')} |",
        f"| controller alone (one TDEFxFSMC step): compiled law / numpy `compute()` | {law} |",
    ]
    if "memory" in r:
        cells = []
        for arm in ARMS:
            row = r["memory"][arm]
            d = [k for k in row if k.endswith("s")]
            cells.append(f"{row[d[0]]['peak_rss_mb']:.0f} → {row[d[1]]['peak_rss_mb']:.0f} MB "
                         f"(**{row['ratio']:.2f}×**)")  # fmt: skip
        out.append(f"| peak RSS, `tdefx-sim --duration {d[0][:-1]}` → `{d[1][:-1]}` "
                   f"(`--out`) | {' | '.join(cells)} |")  # fmt: skip
    fr = r["fractional"]
    out += [
        "",
        f"Fractional operators on a 7-vector (deviation = max |SOE − exact GL| / max |exact GL| "
        f"over {fr['accuracy_steps']:.0e} steps, worst of 7 test signals):",
        "",
        "| order | exponentials (state) | compiled µs/step | numpy µs/step | deviation |",
        "|---|---|---|---|---|",
    ]
    for order, row in fr["orders"].items():
        out.append(
            f"| {order} | {row['n_exponentials']} ({row['state_bytes'] / 1024:.1f} KiB) | "
            f"{row['numba']['us_per_step']:.2f} | {row['numpy']['us_per_step']:.2f} | "
            f"{row['numba']['max_rel_deviation']:.1e} |"
        )
    if "compile" in r:
        c = r["compile"]
        out += [
            "",
            f"Start-up of a 1 ms run in a fresh process: {c['cold_cache_s']:.1f} s with an empty "
            f"numba cache (one-off compile ≈ {c['one_off_compile_s']:.1f} s), "
            f"{c['warm_cache_s']:.1f} s cached, {c['numpy_engine_s']:.1f} s on the numpy engine.",
        ]
    return "\n".join(out) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--json", type=Path, help="also write the results here")
    p.add_argument("--markdown", type=Path, help="also write the README's tables here")
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--quick", action="store_true", help="short runs, for a smoke test")
    p.add_argument("--skip-memory", action="store_true")
    p.add_argument("--skip-compile", action="store_true")
    args = p.parse_args()
    logging.basicConfig(level=logging.ERROR)
    if _fast.kernels("loop") is None:
        sys.exit("bench.py compares both engines: install numba (pip install -e '.[fast]')")
    r: dict[str, Any] = {"machine": machine()}
    print("measuring (the machine's load is sampled at start and end):")
    duration = 0.2 if args.quick else 1.0
    r["closed_loop"] = {}
    for arm in ARMS:
        r["closed_loop"][f"{arm}/numba"] = timed(
            f"{arm} closed loop, numba",
            lambda a=arm: closed_loop(a, args.repeats, duration, "numba"),
        )
        r["closed_loop"][f"{arm}/numpy"] = timed(
            f"{arm} closed loop, numpy", lambda a=arm: closed_loop(a, 3, 0.1, "numpy")
        )
    r["fractional"] = timed(
        "fractional operators", lambda: fractional(args.repeats, 10**5 if args.quick else 10**6)
    )
    r["controller"] = timed("controller alone", lambda: controller_alone(args.repeats))
    if not args.skip_memory:
        durations = (1.0, 10.0) if args.quick else (10.0, 100.0)
        r["memory"] = timed("peak RSS (subprocesses)", lambda: memory(durations))
    if not args.skip_compile:
        r["compile"] = timed("compile cost (subprocesses)", compile_cost)
    r["machine"]["load_average_end"] = list(os.getloadavg())
    r["targets"] = targets(r)
    print_report(r)
    if args.json:
        args.json.write_text(json.dumps(r, indent=2) + "\n")
        print(f"\nwritten {args.json}")
    if args.markdown:
        args.markdown.write_text(markdown(r))
        print(f"written {args.markdown}")


if __name__ == "__main__":
    main()
