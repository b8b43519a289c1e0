"""Layout of the fast loop's workspace: one flat float64 array shared by its kernels.

A numba call from Python costs ~0.2 µs plus ~0.1 µs per array argument, and array views
passed between compiled functions cost more than the arithmetic on 2–7 joints; so the fast
loop keeps everything its kernels read and write in one array ``w``, indexed directly::

    w[0:HEADER]                          scalars (slots below)
    w[at(w, r) + i]                      joint i of vector row r (rows below, each n = nv long)
    w[ref_at(w, k, c) + i]               reference entry c (REF_Q, REF_DQ, REF_DDQ) at step k

The rows ERR..DDQ_REF form the controller's measurement block and U..S its output block
(contiguous, so the law gets two views). Pinocchio reads the same memory: the rows handed to
``pin.aba`` are views of ``w`` made once per run.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .jit import kernel

# Scalar slots.
N, H, MAX_TORQUE, MAX_VELOCITY, FD, ACTIVE, CHUNK_START = 0, 1, 2, 3, 4, 5, 6
COND = 7  # ρ(I − M⁻¹ᾱ) of the current step (written by _score.score, read by log_row)
EVERY = 8  # log_every
HEADER = 10

# Vector rows (each n long).
(
    Q, V, TAU, QS, VS, ACCQ, ACCV, DQ, A1, DQPREV,  # plant state, RK4 stages, sensor memory
    ERR, DERR, MDDQ, UPREV, DDQ_REF,  # measurement block: what the controller sees
    U, PSIH, S,  # controller output block
    PEAK, TV,  # torque bookkeeping
    VISC, AMP, FREQ, DIST,  # scenario: f~ = b dq + a sin(w q), d~ = c sin(dq)
    ALPHA,  # ᾱ of the Ψ truth
) = range(25)  # fmt: skip
ROWS = 25
MEAS_ROWS, OUT_ROWS = 5, 3

# Reference chunk entries per step.
REF_Q, REF_DQ, REF_DDQ = 0, 1, 2


def ref_base(n: int) -> int:
    """Offset of the reference chunk in ``w``."""
    return HEADER + ROWS * n


def size(n: int, chunk: int) -> int:
    """Length of ``w`` for ``n`` joints and a reference chunk of ``chunk`` steps."""
    return ref_base(n) + 3 * chunk * n


def rows_slice(n: int, r: int, count: int = 1) -> slice:
    """Python-side slice of ``count`` vector rows from row ``r``."""
    return slice(HEADER + r * n, HEADER + (r + count) * n)


@kernel(inline=True)
def at(w: NDArray[np.float64], r: int) -> int:
    """Offset of vector row ``r``."""
    return HEADER + r * int(w[N])


@kernel(inline=True)
def ref_at(w: NDArray[np.float64], k: int, c: int) -> int:
    """Offset of reference entry ``c`` (REF_Q, REF_DQ, REF_DDQ) at control step ``k``."""
    n = int(w[N])
    return HEADER + ROWS * n + (3 * (k - int(w[CHUNK_START])) + c) * n
