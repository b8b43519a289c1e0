"""The control loop every run uses: kernels between the Pinocchio calls.

One control step k, t = k h::

    commit k−1 → sense → law → torque check → actuate → ABA stage 1 → score → log row
              → RK4 stages 2–4 (3 × pin.aba) → pin.integrate

:func:`control_step` (one kernel call) ends the previous step (velocity from the last stage's
ABA, configuration from ``pin.integrate``, divergence checks), senses, runs the law's kernel
on the measurement alone, checks and actuates the torque and sets up RK4 stage 1. The stages
(:mod:`.rk4`), scoring (:mod:`.score`, with M(q)⁻¹ from ``pin.computeMinverse`` for the TDE
condition) and the logged row (:mod:`.truth`, Ψ truth by RNEA) follow.

Laws that are not a torque kernel split the step at the law: :func:`sense_step`, then a
Python ``compute()`` (plugins without a kernel, :mod:`.boundary`) or the law's kernel plus
the nominal model's RNEA (:data:`tdefx_pin.laws.ACCELERATION`, model-based laws), then
:func:`act_step`. The law sees only the measurement block and its own buffer.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from functools import cache
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..laws import LAWS, aftfosmc, afxsmc, ctc, tdc, tde_nftsmc, tdefxfsmc
from . import workspace as ws
from .actuation import DRIVE_STAGES, actuate, effectiveness
from .drive import elastic
from .friction import begin_step
from .geometry import joint_coordinate, set_configuration
from .jit import WITH, compiled, kernel, path_of
from .rk4 import commit, plant_torque, restart, stage23, substage1
from .scalar import raise_to
from .score import stage1_and_score
from .sensing import SensorInput, sense
from .truth import log_row

__all__ = [
    "BUILTIN_LAWS",
    "TORQUE_DIVERGED",
    "RunPath",
    "act_step",
    "act_torque",
    "control_step",
    "law_by_number",
    "path_entries",
    "sense_and_law",
    "sense_step",
]

#: Results of the step kernels besides 0 (and rk4's VELOCITY/CONFIGURATION_DIVERGED).
TORQUE_DIVERGED = 1

#: The built-in laws :func:`run_law` switches over, by number.
BUILTIN_LAWS = tuple(f"tdefx_pin.laws.{name}" for name in LAWS)


@kernel
def sense_step(
    w: NDArray[np.float64],
    k: int,
    a4: NDArray[np.float64],
    q_next: NDArray[np.float64],
    with_friction: bool | None = WITH,
    with_elastic: bool | None = WITH,
) -> int:
    """Finish step k − 1 (if k > 0), then sense step k into the measurement block.

    Returns 0, or rk4's VELOCITY_DIVERGED / CONFIGURATION_DIVERGED for step k − 1. At the
    run's end (:func:`~.workspace.run_ended`, k = the run's steps) it only finishes step k − 1.
    """
    if k > 0:
        flag = commit(w, a4, q_next, with_friction, with_elastic)
        if flag != 0 or ws.run_ended(w, k):
            return flag
    _true_error(w, k)
    n = int(w[ws.N])
    th, v, a1, urep = ws.at(w, ws.THETA), ws.at(w, ws.V), ws.at(w, ws.A1), ws.at(w, ws.UREP)
    e0 = int(w[ws.ELASTIC])
    if with_elastic is not None and e0 != 0:
        elastic.sync(w, e0)
        if w[e0 + elastic.MOTOR_SIDE] != 0.0:  # the sensors read the motors' θ, θ̇, θ̈
            th, v = e0 + elastic.row(n, elastic.TH), e0 + elastic.row(n, elastic.DTH)
            a1 = e0 + elastic.row(n, elastic.MA1)
    r0 = ws.ref_at(w, k, ws.REF_THETA)  # θ_d, q̇_d, q̈_d follow each other in the chunk
    z, s0, e0 = ws.noise_at(w, k), int(w[ws.SENSOR]), ws.at(w, ws.ERR)
    seen = SensorInput(w[th : th + n], w[v : v + n], w[a1 : a1 + n], w[urep : urep + n],
                       w[r0 : r0 + 3 * n], w[z : z + 2 * n])  # fmt: skip
    sense(w[s0:], k, seen, w[e0 : e0 + ws.SENSE_ROWS * n])
    _measured_configuration(w)
    return 0


@kernel
def _true_error(w: NDArray[np.float64], k: int) -> None:
    """THETA = joint coordinates of Q; ETRUE = θ ⊖ θ_d (wrapped to (−π, π] on circles)."""
    n = int(w[ws.N])
    theta, etrue, kind = ws.at(w, ws.THETA), ws.at(w, ws.ETRUE), ws.at(w, ws.JKIND)
    q, ref, jq = ws.qat(w, ws.Q), ws.ref_at(w, k, ws.REF_THETA), ws.at(w, ws.JQ)
    for i in range(n):
        th = joint_coordinate(w, kind, jq, q, i)
        w[theta + i] = th
        e = th - w[ref + i]
        if w[kind + i] != ws.LINE:
            e = math.atan2(math.sin(e), math.cos(e))
        w[etrue + i] = e


@kernel
def _measured_configuration(w: NDArray[np.float64]) -> None:
    """QMEAS = the configuration of the measured joint coordinates (what the law's model gets)."""
    set_configuration(w, ws.at(w, ws.THETA_MEAS), ws.qat(w, ws.QMEAS))


@kernel
def act_step(
    w: NDArray[np.float64],
    k: int,
    with_friction: bool | None = WITH,
    with_elastic: bool | None = WITH,
    with_stages: bool | None = WITH,
) -> int:
    """Check the commanded torque, actuate it, book-keep it, set up RK4 stage 1.

    Returns TORQUE_DIVERGED for a non-finite torque or one above the bound, else 0.
    """
    n, t = int(w[ws.N]), k * w[ws.H]
    u, urep, uapp = ws.at(w, ws.U), ws.at(w, ws.UREP), ws.at(w, ws.UAPP)
    for i in range(n):
        if not abs(w[u + i]) <= w[ws.MAX_TORQUE]:
            return TORQUE_DIVERGED
    a0 = int(w[ws.ACTUATORS])
    actuate(w[a0:], t, w[u : u + n], w[urep : urep + n], w[uapp : uapp + n], with_stages)
    peak, tv, last = ws.at(w, ws.PEAK), ws.at(w, ws.TV), ws.at(w, ws.ULAST)
    alpha, alpha_b = ws.at(w, ws.ALPHA), ws.at(w, ws.ALPHA_B)
    for i in range(n):
        ui = w[uapp + i]
        if k > 0:
            w[tv + i] += abs(ui - w[last + i])
        raise_to(w, peak + i, abs(ui))
        w[last + i] = ui
        w[alpha_b + i] = w[alpha + i] * effectiveness(w[a0:], t, i)
    f0, v = int(w[ws.FRICTION]), ws.at(w, ws.V)
    if with_friction is not None and f0 != 0:
        begin_step(w[f0:], w[v : v + n])  # each joint's friction mode for this step
    plant_torque(w, ws.qat(w, ws.Q), v, with_friction, with_elastic)
    return 0


@kernel
def act_torque(
    w: NDArray[np.float64],
    k: int,
    u: NDArray[np.float64],
    with_friction: bool | None = WITH,
    with_elastic: bool | None = WITH,
    with_stages: bool | None = WITH,
) -> int:
    """:func:`act_step` with the commanded torque ``u`` (the nominal RNEA of a model-based law)."""
    n, row = int(w[ws.N]), ws.at(w, ws.U)
    for i in range(n):
        w[row + i] = u[i]
    return act_step(w, k, with_friction, with_elastic, with_stages)


@kernel
def run_law(law: int, buf: NDArray[np.float64], w: NDArray[np.float64]) -> None:
    """Built-in law number ``law`` (:data:`BUILTIN_LAWS`) on the measurement block.

    A number rather than the law's kernel as an argument: numba's disk cache cannot hold a
    function compiled for another function's type, and every process would recompile.
    Compiled for a literal number (a run's entry kernels, :func:`path_entries`), it calls that
    law's kernel alone (:func:`law_by_number`); else the switch :func:`switch_law`.

    Raises:
        ValueError: For a number without a branch (tests/test_law_registry.py checks that
            every law of :data:`tdefx_pin.laws.LAWS` has one).
    """
    n, e0, u0 = int(w[ws.N]), ws.at(w, ws.ERR), ws.at(w, ws.U)
    law_by_number(law, buf, w[e0 : e0 + ws.MEAS_ROWS * n], w[u0 : u0 + ws.OUT_ROWS * n])


@kernel
def switch_law(
    law: int, buf: NDArray[np.float64], meas: NDArray[np.float64], out: NDArray[np.float64]
) -> None:
    """Built-in law number ``law`` on the blocks ``meas`` and ``out``: a switch at run time.

    Raises:
        ValueError: For a number without a branch.
    """
    if law == 0:
        tdefxfsmc.law(buf, meas, out)
    elif law == 1:
        tdc.law(buf, meas, out)
    elif law == 2:
        tde_nftsmc.law(buf, meas, out)
    elif law == 3:
        ctc.law(buf, meas, out)
    elif law == 4:
        afxsmc.law(buf, meas, out)
    elif law == 5:
        aftfosmc.law(buf, meas, out)
    else:  # a law of LAWS without its branch here: never a step that runs nothing
        raise ValueError("run_law: no branch for this law number; add it for every law in LAWS")


def law_by_number(
    law: int, buf: NDArray[np.float64], meas: NDArray[np.float64], out: NDArray[np.float64]
) -> None:
    """Built-in law number ``law`` on the blocks ``meas`` and ``out``.

    Plain Python, and compiled for a number known only at run time: :func:`switch_law`.
    Compiled for a literal number (numba's ``IntegerLiteral``, which a run's entry kernels
    pass, :func:`path_entries`), numba calls that law's kernel alone
    (:func:`_law_by_number_typed`), so a run compiles one law rather than all of them.
    """
    switch_law(law, buf, meas, out)


def _law_by_number_typed(law: Any, buf: Any, meas: Any, out: Any) -> Callable[..., None]:
    """The implementation numba compiles of :func:`law_by_number` for these argument types."""
    from numba.core import types

    if isinstance(law, types.IntegerLiteral) and 0 <= law.literal_value < len(BUILTIN_LAWS):
        chosen = importlib.import_module(BUILTIN_LAWS[law.literal_value]).law

        def one(law: Any, buf: Any, meas: Any, out: Any) -> None:
            chosen(buf, meas, out)

        return one

    def switch(law: Any, buf: Any, meas: Any, out: Any) -> None:
        switch_law(law, buf, meas, out)

    return switch


if compiled():
    from numba.extending import overload

    from .inner import inner_options

    overload(law_by_number, prefer_literal=True, inline="always",
             jit_options=inner_options())(_law_by_number_typed)  # type: ignore[arg-type]  # fmt: skip


@kernel
def sense_and_law(
    w: NDArray[np.float64],
    buf: NDArray[np.float64],
    k: int,
    a4: NDArray[np.float64],
    q_next: NDArray[np.float64],
    law: int,
    with_friction: bool | None = WITH,
    with_elastic: bool | None = WITH,
) -> int:
    """:func:`control_step` up to the law (for laws whose output the loop completes).

    At the run's end (k = the run's steps) it only finishes step k − 1 (:func:`sense_step`).
    """
    flag = sense_step(w, k, a4, q_next, with_friction, with_elastic)
    if flag != 0 or ws.run_ended(w, k):
        return flag
    run_law(law, buf, w)
    return 0


@kernel
def control_step(
    w: NDArray[np.float64],
    buf: NDArray[np.float64],
    k: int,
    a4: NDArray[np.float64],
    q_next: NDArray[np.float64],
    law: int,
    with_friction: bool | None = WITH,
    with_elastic: bool | None = WITH,
    with_stages: bool | None = WITH,
) -> int:
    """Finish step k − 1, then sense, run built-in torque law ``law``, actuate.

    At the run's end (k = the run's steps) it only finishes step k − 1 (:func:`sense_step`).
    ``with_friction``, ``with_elastic``, ``with_stages``: the path arguments (:mod:`.jit`).
    """
    flag = sense_and_law(w, buf, k, a4, q_next, law, with_friction, with_elastic)
    if flag != 0 or ws.run_ended(w, k):
        return flag
    return act_step(w, k, with_friction, with_elastic, with_stages)


class RunPath(NamedTuple):
    """The parts of the engine a run uses: its entry kernels are compiled for these alone.

    Attributes:
        law: The built-in law's number in :data:`BUILTIN_LAWS`, or −1 (a Python law or a
            plugin's kernel, which the loop calls from Python).
        friction: Whether the workspace has a joint-friction block.
        elastic: Whether it has an elastic-joint block.
        stages: Whether its drives have a stage block (:data:`.actuation.DRIVE_STAGES`).
    """

    law: int
    friction: bool
    elastic: bool
    stages: bool

    @classmethod
    def of(cls, w: NDArray[np.float64], law: int) -> RunPath:
        """The path of the run whose workspace is ``w``, with built-in law number ``law``."""
        a0 = int(w[ws.ACTUATORS])
        stages = any(w[a0 + slot] != 0 for slot, _, _ in DRIVE_STAGES)
        return cls(law, bool(w[ws.FRICTION] != 0), bool(w[ws.ELASTIC] != 0), stages)


@cache
def path_entries(path: RunPath) -> dict[str, Callable[..., Any]]:
    """The loop's entry kernels for a run's ``path``, by name, with the arguments they had.

    Each is compiled (or loaded from numba's cache) on its first call, for the run's path
    alone: without friction, elastic joints or drive stages their kernels are never compiled
    (the path arguments of :mod:`.jit`), and the law's number reaches :func:`run_law` as a
    literal, so only that law is compiled. The law argument of ``control_step`` and
    ``sense_and_law`` is kept for the callers' sake but not read: ``path.law`` is used. numba
    caches each on disk per path (a closure's values are part of its cache key).
    """
    law, fr, el, st = path.law, path_of(path.friction), path_of(path.elastic), path_of(path.stages)

    @kernel(entry=True)
    def control_step_(w: Any, buf: Any, k: int, a4: Any, q_next: Any, _law: int) -> int:
        return control_step(w, buf, k, a4, q_next, law, fr, el, st)

    @kernel(entry=True)
    def sense_and_law_(w: Any, buf: Any, k: int, a4: Any, q_next: Any, _law: int) -> int:
        return sense_and_law(w, buf, k, a4, q_next, law, fr, el)

    @kernel(entry=True)
    def sense_step_(w: Any, k: int, a4: Any, q_next: Any) -> int:
        return sense_step(w, k, a4, q_next, fr, el)

    @kernel(entry=True)
    def act_step_(w: Any, k: int) -> int:
        return act_step(w, k, fr, el, st)

    @kernel(entry=True)
    def act_torque_(w: Any, k: int, u: Any) -> int:
        return act_torque(w, k, u, fr, el, st)

    @kernel(entry=True)
    def stage1_(w: Any, a: Any, acc: Any, k: int, minv: Any) -> None:
        stage1_and_score(w, a, acc, k, minv, fr, el)

    @kernel(entry=True)
    def substage1_(w: Any, a: Any) -> None:
        substage1(w, a, fr, el)

    @kernel(entry=True)
    def stage23_(w: Any, a: Any) -> None:  # "stage2" and "stage3": the stage after the last
        stage23(w, a, fr, el)

    @kernel(entry=True)
    def restart_(w: Any, a4: Any, q_next: Any) -> None:
        restart(w, a4, q_next, fr, el)

    @kernel(entry=True)
    def log_row_(w: Any, log: Any, r: int, k: int, tau: Any) -> None:
        log_row(w, log, r, k, tau, fr, el)

    return {
        "control_step": control_step_, "sense_and_law": sense_and_law_,
        "sense_step": sense_step_, "act_step": act_step_, "act_torque": act_torque_,
        "stage1": stage1_, "substage1": substage1_, "stage2": stage23_, "stage3": stage23_,
        "restart": restart_, "log_row": log_row_,
    }  # fmt: skip
