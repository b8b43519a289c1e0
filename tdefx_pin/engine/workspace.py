"""Layout of the engine's workspace: one flat float64 array shared by the loop's kernels.

A kernel call from Python costs ~0.2 µs plus ~0.05 µs per array argument, and array views
passed between compiled functions cost more than the arithmetic on 2–7 joints; so the loop
keeps everything its kernels read and write in one array ``w``, indexed directly::

    w[0:HEADER]                       scalars (slots below)
    w[at(w, r) + i]                   joint i of vector row r (rows below, each n = nv long)
    w[qat(w, r) + j]                  configuration entry j of config row r (each nq long)
    w[ref_at(w, k, c) + i]            reference entry c (REF_THETA, REF_DQ, REF_DDQ) at step k
    w[noise_at(w, k) + i]             the measurement noise of step k: q draws, then q̇ draws
    w[energy_at(w) + WORK]            the plant's energy balance (WORK, WORK_GROSS)
    w[w[SENSOR]:], w[w[ACTUATORS]:]   the sensing and actuation blocks (their own layouts)
    w[w[FRICTION]:]                   the joint friction block, if any (engine/friction.py)
    w[w[ELASTIC]:]                    the elastic-joint block, if any (engine/drive/elastic.py)

Slot H is the control period; DT_RK the RK4 step (h / substeps). The two energy-balance
values after the noise chunk are the work of the non-conservative generalized force on the
plant so far, ∫ q̇·τ dt and ∫ |q̇·τ| dt [J] (:func:`tdefx_pin.engine.rk4.work`).

The rows ERR..DDQ_REF form the law's measurement block and U..S its output block (contiguous,
so a law gets two views). Pinocchio reads the same memory: the rows handed to ``pin.aba`` are
views of ``w`` made once per run.

Joint geometry: every joint is one of two kinds (row JKIND): a line (revolute with limits,
prismatic: one coordinate, q = θ) or a circle (continuous revolute: q = (cos θ, sin θ)); row
JQ holds each joint's first configuration index. Other joints (spherical, free...) are refused
by the engine before a run starts.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .jit import kernel

# Scalar slots.
N, NQ, H, MAX_TORQUE, MAX_VELOCITY, ACTIVE, CHUNK_START, COND, EVERY = range(9)
SENSOR, ACTUATORS, PSI_ON, CHUNK, COND_ON, DT_RK = 9, 10, 11, 12, 13, 14
FRICTION = 15  # offset of the joint friction block (engine/friction.py); 0 = no friction
ELASTIC = 16  # offset of the elastic-joint block (engine/drive/elastic.py); 0 = rigid joints
STAGE = 17  # the RK4 stage rk4.stage23 takes next: 2 after a stage 1, then 3
STEPS = 18  # the run's control steps (0: not a run's workspace); step STEPS only ends the last
HEADER = 19

# Vector rows (each n long).
(
    V, TAU, VS, ACCQ, ACCV, DQ, A1,  # plant state and RK4 stages
    ERR, DERR, MDDQ, UPREV, DDQ_REF,  # measurement block: what the law sees
    THETA_MEAS, DQ_MEAS,  # the rest of the sensor's output: measured joint coordinates, q̇
    U, PSIH, S,  # the law's output block: u (or an acceleration command), Ψ̂, S
    UREP, UAPP,  # reported (clipped) and applied (faulty) torque
    THETA, ETRUE,  # joint coordinates of Q; the true tracking error θ ⊖ θ_d (what is scored)
    PEAK, TV, ULAST,  # torque bookkeeping: peak |u|, Σ|u_k − u_{k−1}|, u_{k−1} (applied)
    VISC, AMP, FREQ, DIST,  # scenario: f~ = b dq + a sin(w q), d~ = c sin(dq) (kept in a row)
    ALPHA, ALPHA_B,  # ᾱ of the Ψ truth; ᾱ times the actuators' effectiveness (TDE condition)
    JKIND, JQ,  # joint geometry: 0 line, 1 circle; first configuration index
    UNC,  # scratch: f~ + d~ of the logged row (engine/truth.py)
) = range(33)  # fmt: skip
ROWS = 33
MEAS_ROWS, OUT_ROWS, SENSE_ROWS = 5, 3, 7  # sensor output = measurement block + THETA_MEAS, DQ_MEAS

# Configuration rows (each nq long).
Q, QS, QMEAS = range(3)
QROWS = 3

# Reference chunk entries per step (each n long: joint coordinates, not configurations).
REF_THETA, REF_DQ, REF_DDQ = 0, 1, 2

# The energy balance after the noise chunk: offsets from energy_at(w).
WORK, WORK_GROSS = 0, 1
ENERGY_VALUES = 2

LINE, CIRCLE = 0.0, 1.0


def qbase(n: int) -> int:
    """Offset of the configuration rows."""
    return HEADER + ROWS * n


def ref_base(n: int, nq: int) -> int:
    """Offset of the reference chunk."""
    return qbase(n) + QROWS * nq


def noise_base(n: int, nq: int, chunk: int) -> int:
    """Offset of the noise chunk (2 n values per step)."""
    return ref_base(n, nq) + 3 * chunk * n


def size(n: int, nq: int, chunk: int) -> int:
    """Length of ``w`` up to the end of the energy balance (the blocks follow)."""
    return noise_base(n, nq, chunk) + 2 * chunk * n + ENERGY_VALUES


def energy_slice(n: int, nq: int, chunk: int) -> slice:
    """Python-side slice of the energy balance (WORK, WORK_GROSS)."""
    start = noise_base(n, nq, chunk) + 2 * chunk * n
    return slice(start, start + ENERGY_VALUES)


def rows_slice(n: int, r: int, count: int = 1) -> slice:
    """Python-side slice of ``count`` vector rows from row ``r``."""
    return slice(HEADER + r * n, HEADER + (r + count) * n)


def qrow_slice(n: int, nq: int, r: int) -> slice:
    """Python-side slice of configuration row ``r``."""
    return slice(qbase(n) + r * nq, qbase(n) + (r + 1) * nq)


# The offsets below are plain kernels, not numba-inlined ones: numba's inlining re-translates
# and copies a callee at every call site (~100 of them), while a kernel is typed once per
# signature and LLVM inlines its few instructions into every caller all the same (a first
# run compiles ~2 CPU s less; the loop's arrays and speed are unchanged).


@kernel
def at(w: NDArray[np.float64], r: int) -> int:
    """Offset of vector row ``r``."""
    return HEADER + r * int(w[N])


@kernel
def qat(w: NDArray[np.float64], r: int) -> int:
    """Offset of configuration row ``r``."""
    return HEADER + ROWS * int(w[N]) + r * int(w[NQ])


@kernel
def ref_at(w: NDArray[np.float64], k: int, c: int) -> int:
    """Offset of reference entry ``c`` (REF_THETA, REF_DQ, REF_DDQ) at control step ``k``."""
    n = int(w[N])
    return HEADER + ROWS * n + QROWS * int(w[NQ]) + (3 * (k - int(w[CHUNK_START])) + c) * n


@kernel
def noise_at(w: NDArray[np.float64], k: int) -> int:
    """Offset of step ``k``'s noise draws (n for q, then n for q̇)."""
    n = int(w[N])
    base = HEADER + ROWS * n + QROWS * int(w[NQ]) + 3 * int(w[CHUNK]) * n
    return base + 2 * (k - int(w[CHUNK_START])) * n


@kernel
def energy_at(w: NDArray[np.float64]) -> int:
    """Offset of the energy balance (after the noise chunk of CHUNK steps)."""
    n, chunk = int(w[N]), int(w[CHUNK])
    return HEADER + ROWS * n + QROWS * int(w[NQ]) + 5 * chunk * n


@kernel
def run_ended(w: NDArray[np.float64], k: int) -> bool:
    """Whether control step ``k`` is the run's end (k = STEPS ≥ 1): it only ends step k − 1.

    The loop's last call is then its step kernel's own commit, not one more entry kernel for
    it (a first run compiles one entry less).
    """
    return k > 0 and k == w[STEPS]
