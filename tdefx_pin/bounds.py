"""The paper's fixed-time settling bound T = T1 + T2 + T3 (its §3; theory §7).

For n joints and 0 < ω < 1 (the paper's ϖ of Lemma 1, which it never gives a value)::

    T1 ≤ 2/(k1 ω (1−μ1)) + 2/(k2 ω (μ2−1)),
         k1 = K̄1 2^((μ1+1)/2),  k2 = K̄2 n^((1−μ2)/2) 2^((μ2+1)/2)          (3.15)
    T2 ≤ 1/(K̃1 (1−(λ1+1)/2)) + 1/(K̃2 ((λ2+1)/2−1)),
         K̃1 = K1 2^((λ1+1)/2),  K̃2 = K2 n^((1−λ2)/2) 2^((λ2+1)/2)           (3.25)
    T3 : as T2 with (κ1, κ2, ς1, ς2) in place of (K1, K2, λ1, λ2)              (3.34)

T1 bounds the reaching time of the sliding variable S (to a neighbourhood of 0), T2 the
convergence of e once S = 0, T3 that of ε once e = 0. The bound holds whatever the initial
error; it says nothing about how fast the error actually settles.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .exceptions import ParameterError

__all__ = ["FixedTimeBound", "fixed_time_bound"]


@dataclass(frozen=True)
class FixedTimeBound:
    """The three parts of the bound and their sum [s]."""

    t1: float
    t2: float
    t3: float
    omega: float
    n_dof: int

    @property
    def total(self) -> float:
        """T = T1 + T2 + T3 [s]."""
        return self.t1 + self.t2 + self.t3


def _pair(g1: float, g2: float, p1: float, p2: float, n: int) -> float:
    """1/(G1 (1 − (p1+1)/2)) + 1/(G2 ((p2+1)/2 − 1)) with the Lemma-3 gains G1, G2."""
    big1 = g1 * 2.0 ** ((p1 + 1.0) / 2.0)
    big2 = g2 * n ** ((1.0 - p2) / 2.0) * 2.0 ** ((p2 + 1.0) / 2.0)
    return 1.0 / (big1 * (1.0 - (p1 + 1.0) / 2.0)) + 1.0 / (big2 * ((p2 + 1.0) / 2.0 - 1.0))


#: The gains and exponents the bound is a function of.
_GAINS = ("k1", "k2", "kbar1", "kbar2", "kappa1", "kappa2", "lambda1", "lambda2", "mu1", "mu2",
          "varsigma1", "varsigma2")  # fmt: skip


def _real(value: Any) -> bool:
    """A real number (an ``int``, ``float`` or numpy scalar), never a boolean."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def fixed_time_bound(params: Mapping[str, Any], n_dof: int, omega: float = 0.5) -> FixedTimeBound:
    """The fixed-time bound of TDEFxFSMC for gains ``params`` on an ``n_dof``-joint arm.

    Args:
        params: TDEFxFSMC parameters by name (``k1``, ``k2``, ``kbar1``, ``kbar2``,
            ``kappa1``, ``kappa2``, ``lambda1``, ``lambda2``, ``mu1``, ``mu2``, ``varsigma1``,
            ``varsigma2``), e.g. ``TDEFxFSMC().params``. Per-joint values are not allowed.
        n_dof: Number of joints n.
        omega: ω of Lemma 1, 0 < ω < 1 (T1 grows as 1/ω; the paper gives no value).

    Raises:
        ParameterError: A gain or exponent outside the paper's valid ranges, or a bad ω or n.
    """
    if not _real(omega) or not 0.0 < omega < 1.0:
        raise ParameterError(f"omega must be a number in (0, 1), got {omega!r}")
    if isinstance(n_dof, bool) or not isinstance(n_dof, numbers.Integral) or n_dof < 1:
        raise ParameterError(f"n_dof must be an integer >= 1, got {n_dof!r}")
    if not isinstance(params, Mapping):
        raise ParameterError(f"fixed_time_bound takes params as a dict of gains, e.g. "
                             f"TDEFxFSMC().params, got {type(params).__name__}")  # fmt: skip
    missing = [k for k in _GAINS if k not in params]
    if missing:
        raise ParameterError(
            f"fixed_time_bound needs the TDEFxFSMC gains {', '.join(_GAINS)}; params lacks "
            f"{', '.join(missing)} (pass TDEFxFSMC().params)"
        )
    p = {}
    for key in _GAINS:
        value = params[key]
        if isinstance(value, (tuple, list)):
            raise ParameterError(f"fixed_time_bound needs scalar {key!r}, got {value!r}")
        if not _real(value):
            raise ParameterError(f"fixed_time_bound needs a number for {key!r}, got {value!r}")
        p[key] = float(value)
    for low, high in (("lambda1", "lambda2"), ("mu1", "mu2"), ("varsigma1", "varsigma2")):
        if not (0.0 < p[low] < 1.0 < p[high]):
            raise ParameterError(f"the bound needs 0 < {low} < 1 < {high}")
    for key in ("k1", "k2", "kbar1", "kbar2", "kappa1", "kappa2"):
        if not p[key] > 0:
            raise ParameterError(f"the bound needs {key} > 0, got {p[key]:g}")
    n = int(n_dof)
    # 2/(k1 ω (1−μ1)) = 1/(ω k1 (1 − (μ1+1)/2)): (3.15) is the same form divided by ω.
    t1 = _pair(p["kbar1"], p["kbar2"], p["mu1"], p["mu2"], n) / omega
    t2 = _pair(p["k1"], p["k2"], p["lambda1"], p["lambda2"], n)
    t3 = _pair(p["kappa1"], p["kappa2"], p["varsigma1"], p["varsigma2"], n)
    return FixedTimeBound(t1=t1, t2=t2, t3=t3, omega=float(omega), n_dof=n)
