"""Command-line arguments and settings: values out of range, unknown keys, wrong types."""

from __future__ import annotations

from . import Case, ends_before_the_engine


def bad_args(id: str, args: tuple[str, ...], message: str, what: str = "") -> Case:
    """A case running the paper's arm with ``args``."""
    return Case(
        id=f"arg-{id}", what=what or " ".join(args), args=("{two_link}", *args), message=message,
    )  # fmt: skip


CASES = [
    bad_args("duration-zero", ("--duration", "0"), "'duration' must be > 0"),
    bad_args("duration-negative", ("--duration", "-2"), "'duration' must be > 0"),
    bad_args("duration-nan", ("--duration", "nan"), "finite number"),
    bad_args("dt-zero", ("--dt", "0"), "'dt' must be > 0"),
    bad_args("dt-above-duration", ("--dt", "0.5", "--duration", "0.1"), "dt <= duration"),
    bad_args("dt-not-dividing", ("--dt", "3e-4", "--duration", "1"),
             "not a whole number of control periods"),
    bad_args("log-every-zero", ("--log-every", "0"), "'log_every' must be an integer >= 1"),
    bad_args("gamma-range", ("--set", "gamma=1.5"),
             "'gamma' = 1.5 is outside its valid range (0, 1)"),
    bad_args("varsigma2-range", ("--set", "varsigma2=0.5"),
             "'varsigma2' = 0.5 is outside its valid range > 1"),
    bad_args("kappa1-negative", ("--set", "kappa1=-3"),
             "'kappa1' = -3 is outside its valid range > 0"),
    bad_args("not-a-number", ("--set", "kappa1=fast"), "not a number"),
    bad_args("per-joint-count", ("--set", "alpha=0.1,0.2,0.3"),
             "3 values but the robot has 2 joints"),
    bad_args("unknown-key", ("--set", "nosuchkey=1"), "Valid choices:"),
    bad_args("set-without-value", ("--set", "alpha"), "KEY=VALUE"),
    bad_args("unknown-controller", ("--controller", "pid"),
             "Valid choices: aftfosmc, afxsmc, ctc, tdc, tde-nftsmc, tdefxfsmc"),
    bad_args("unknown-scenario", ("--scenario", "windy"), "Valid choices:"),
    bad_args("unknown-lock", ("--lock", "elbow"), "Valid choices: joint1, joint2"),
    bad_args("missing-config", ("--config", "/nonexistent.toml"), "does not exist"),
]  # fmt: skip
# The cases found before any kernel loads (the plain suite skips them), but these, which load it:
CASES = ends_before_the_engine(
    CASES,
    but=("arg-per-joint-count",),
)
