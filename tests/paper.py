"""The paper's numbers, transcribed once from its text (Model-free scheme using TDE with
fixed-time FSMC, §4), for tests to check the package's single sources against.

Nothing here is imported by the package: a changed coefficient in the code must disagree
with this file.
"""

from __future__ import annotations

import numpy as np

#: §4: f~(t) = [1.5 dq1 + 0.5 sin(1.5 q1), 1.3 dq2 + 0.8 sin(2 q2)],
#: d(t) = [0.5 sin dq1, 1.1 sin dq2]
UNCERTAINTY = {
    "viscous": (1.5, 1.3),  # b_i in b_i dq_i  [N m s/rad]
    "position_amp": (0.5, 0.8),  # a_i in a_i sin(w_i q_i)  [N m]
    "position_freq": (1.5, 2.0),  # w_i  [1/rad]
    "disturbance_amp": (0.5, 1.1),  # c_i in c_i sin(dq_i)  [N m]
}

#: §4: the parameters of the proposed TDEFxFSMC scheme (2.9).
GAINS = {
    "varsigma1": 0.7, "varsigma2": 1.1, "lambda1": 0.7, "lambda2": 1.1, "mu1": 0.9, "mu2": 1.1,
    "k1": 0.09, "k2": 0.09, "kbar1": 30.5, "kbar2": 30.5, "kappa1": 5.05, "kappa2": 10.3,
    "alpha": 0.6, "gamma": 0.01,
}  # fmt: skip

#: §4: q1(0) = 2.1, q2(0) = 0.3 [rad]; the constant time delay z = 0.0001 s.
Q0 = (2.1, 0.3)
DELAY = 1e-4

#: §4: l1 = l2 = 1 m, m1 = m2 = 0.15 kg, I1 = I2 = 0.5 kg m^2, g = 9.8 m/s^2.
ARM = {"l1": 1.0, "l2": 1.0, "m1": 0.15, "m2": 0.15, "I1": 0.5, "I2": 0.5, "g": 9.8}


def uncertainty(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """f~ + d~ [N m] of the paper's §4, written out term by term."""
    f = np.array([1.5 * dq[0] + 0.5 * np.sin(1.5 * q[0]), 1.3 * dq[1] + 0.8 * np.sin(2 * q[1])])
    d = np.array([0.5 * np.sin(dq[0]), 1.1 * np.sin(dq[1])])
    return f + d


def reference(t: float) -> np.ndarray:
    """q_d(t) of §4 [rad]."""
    return np.array(
        [
            0.35 * np.exp(-4 * t) - 1.4 * np.exp(-t) + 1.25,
            -0.25 * np.exp(-4 * t) * np.exp(-t) + 1.25,
        ]
    )
