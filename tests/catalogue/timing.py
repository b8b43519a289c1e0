"""Sensor timing and resolution: sensor_delay, tde_delay, encoder_counts (whole numbers)."""

from __future__ import annotations

from pathlib import Path

from . import Case, ends_before_the_engine


def _nothing_written(tmp: Path) -> None:
    assert not (tmp / "out" / "summary.json").exists(), "a refused run wrote summary.json"


def _no_sweep_folder(tmp: Path) -> None:
    assert not (tmp / "sw").exists(), "a refused sweep created its output folder"


def bad(id: str, setting: str, message: str, what: str = "") -> Case:
    """A 0.01 s run of the paper's arm with ``--set setting``, expected to refuse it (exit 2)."""
    return Case(
        id=f"timing-{id}", what=what or f"--set {setting}",
        args=("{two_link}", "--duration", "0.01", "--out", "{tmp}/out", "--set", setting),
        message=message, check=_nothing_written,
    )  # fmt: skip


WHOLE = "is not a whole number: give an integer in"

CASES = [
    bad("delay-fraction", "sensor_delay=2.5",
        f"'sensor_delay' = 2.5 {WHOLE} [0, 1e+06] control periods",
        "a latency that is not a whole number of control periods"),
    bad("delay-negative", "sensor_delay=-1",
        "'sensor_delay' = -1 is outside its valid range [0, 1e+06] control periods"),
    bad("delay-huge", "sensor_delay=1e7",
        "'sensor_delay' = 1e+07 is outside its valid range [0, 1e+06]",
        "a latency of 1e7 control periods (the sensor would keep that many readings)"),
    bad("delay-text", "sensor_delay=three", "'three' is not a number"),
    bad("tde-delay-zero", "tde_delay=0",
        "'tde_delay' = 0 is outside its valid range [1, 1e+06] control periods",
        "TDE delay 0 (TDE needs a past sample: z >= 1)"),
    bad("tde-delay-fraction", "tde_delay=1.5", f"'tde_delay' = 1.5 {WHOLE} [1, 1e+06]"),
    bad("tde-delay-list", "tde_delay=1,2", "'tde_delay' takes one number, got a list [1.0, 2.0]",
        "a per-joint list for the TDE delay (one number for all joints)"),
    bad("encoder-fraction", "encoder_counts=4096.5",
        f"'encoder_counts' = 4096.5 {WHOLE} [0, 1e+12] counts/rev"),
    bad("encoder-negative", "encoder_counts=-4096",
        "'encoder_counts' = -4096 is outside its valid range [0, 1e+12]"),
    bad("encoder-infinite", "encoder_counts=inf",
        "'encoder_counts' = inf is outside its valid range [0, 1e+12]"),
    Case(id="timing-config-fraction", what="[scenario] sensor_delay = 0.5 in a --config file",
         args=("{two_link}", "--config", "{tmp}/c.toml", "--duration", "0.01", "--out",
               "{tmp}/out"),
         files={"c.toml": b"[scenario]\nsensor_delay = 0.5\n"},
         message=f"'sensor_delay' = 0.5 {WHOLE} [0, 1e+06]", check=_nothing_written),
    Case(id="timing-sweep-tde-zero", program="tdefx-sweep",
         what="tdefx-sweep --vary tde_delay=0,1 (the first value is out of range)",
         args=("{two_link}", "--vary", "tde_delay=0,1", "--duration", "0.01", "--out",
               "{tmp}/sw", "--backend", "serial"),
         message="run r0000 (tde_delay=0.0): scenario parameter 'tde_delay' = 0 is outside",
         kept="nothing: the plan is checked before any run starts", check=_no_sweep_folder),
    Case(id="timing-sweep-delay-fraction", program="tdefx-sweep",
         what="tdefx-sweep --vary sensor_delay=1,2.5 (the second value is not whole)",
         args=("{two_link}", "--vary", "sensor_delay=1,2.5", "--duration", "0.01", "--out",
               "{tmp}/sw", "--backend", "serial"),
         message="(sensor_delay=2.5): scenario parameter 'sensor_delay' = 2.5 is not a whole",
         kept="nothing: the plan is checked before any run starts", check=_no_sweep_folder),
]  # fmt: skip
# The cases found before any kernel loads (the plain suite skips them): all of them.
CASES = ends_before_the_engine(CASES)
