"""Controller parameters: ranges, per-joint lists and declared rules between parameters."""

from __future__ import annotations

from pathlib import Path

from . import Case, ends_before_the_engine


def bad_param(id: str, args: tuple[str, ...], message: str, what: str = "") -> Case:
    """A 0.01 s run of the paper's arm with ``args``, expected to refuse them (exit 2)."""
    return Case(
        id=f"param-{id}", what=what or " ".join(args),
        args=("{two_link}", "--duration", "0.01", "--out", "{tmp}/out", *args), message=message,
        check=_nothing_written,
    )  # fmt: skip


def _nothing_written(tmp: Path) -> None:
    assert not (tmp / "out" / "summary.json").exists(), "a refused run wrote summary.json"


NFTSMC = ("--controller", "tde-nftsmc")
RULE = "tde-nftsmc needs lambda1 > lambda2"

CASES = [
    bad_param("nftsmc-equal-exponents", (*NFTSMC, "--set", "lambda1=1.5"),
              f"{RULE} (the condition of the nonsingular fast terminal surface), got lambda1 = "
              "1.5 and lambda2 = 1.5", "tde-nftsmc with lambda1 = lambda2 (the default 1.5)"),
    bad_param("nftsmc-exponents-swapped", (*NFTSMC, "--set", "lambda1=1.7", "--set", "lambda2=1.8"),
              f"{RULE}", "tde-nftsmc with lambda1 < lambda2, each inside its own range"),
    Case(id="param-sweep-breaks-rule", program="tdefx-sweep",
         what="tdefx-sweep --vary lambda1=1.4,1.6 for tde-nftsmc (1.4 < the default lambda2)",
         args=("{two_link}", *NFTSMC, "--vary", "lambda1=1.4,1.6", "--duration", "0.01",
               "--out", "{tmp}/sw"),
         message=f"run r0000 (lambda1=1.4): {RULE}",
         kept="nothing: the plan is checked before any run starts"),
    bad_param("range-open-end", (*NFTSMC, "--set", "lambda2=2"),
              "'lambda2' = 2 is outside its valid range (1, 2)"),
    bad_param("closed-end-below", ("--controller", "afxsmc", "--set", "sigma=-1"),
              "'sigma' = -1 is outside its valid range >= 0"),
    bad_param("list-for-scalar", ("--set", "gamma=0.1,0.2"),
              "'gamma' takes one number, got a list [0.1, 0.2]"),
    bad_param("empty-value", ("--set", "alpha="), "'' is not a number"),
    bad_param("infinite-gain", ("--set", "kbar1=inf"), "'kbar1' = inf is outside its valid range"),
    bad_param("nan-in-list", ("--set", "alpha=0.5,nan"),
              "'alpha' = nan is outside its valid range"),
]  # fmt: skip
# The cases found before any kernel loads (the plain suite skips them): all of them.
CASES = ends_before_the_engine(CASES)
