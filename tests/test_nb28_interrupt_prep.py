"""An interrupt while a run is prepared is ``RunInterrupted`` too (outside test F1).

Ctrl-C or SIGTERM while ``simulate``/``run_spec`` prepared the run (settings resolved, the
loop's kernels loaded or compiled) raised a plain ``KeyboardInterrupt`` or the internal
``TerminatedCall``; now ``RunInterrupted`` with ``result=None`` (nothing was computed).
"""

from __future__ import annotations

import _thread
import subprocess
import sys

import pytest

import tdefx_pin as tp
import tdefx_pin.simulator as simulator

from .conftest import TWO_LINK


def _interrupt_on_first_report(stages: list[str]):
    def progress(report: tp.Progress) -> None:
        stages.append(report.stage)
        if len(stages) == 1:
            _thread.interrupt_main()  # Ctrl-C, as a notebook's kernel interrupt sends it

    return progress


def test_ctrl_c_while_the_run_is_prepared(two_link):
    stages: list[str] = []
    with pytest.raises(tp.RunInterrupted) as stop:
        tp.simulate(two_link, tp.TDEFxFSMC(), duration=0.05,
                    progress=_interrupt_on_first_report(stages))  # fmt: skip
    assert stages == ["preparing"] and stop.value.result is None
    assert "before its first step" in str(stop.value)


def test_ctrl_c_while_run_spec_prepares(two_link):
    spec = tp.resolve_spec(TWO_LINK, api={"simulation": {"duration": 0.05}})
    with pytest.raises(tp.RunInterrupted) as stop:
        tp.run_spec(spec, two_link, progress=_interrupt_on_first_report([]))
    assert stop.value.result is None


def test_ctrl_c_while_the_settings_are_resolved(two_link, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("tdefx_pin.spec.resolve_call", interrupted)
    with pytest.raises(tp.RunInterrupted) as stop:
        tp.simulate(two_link, tp.TDC(), duration=0.05)
    assert stop.value.result is None


def test_compare_stopped_in_its_first_preparation(two_link):
    with pytest.raises(tp.RunInterrupted) as stop:
        tp.compare(two_link, [tp.TDC(), tp.CTC()], duration=0.05,
                   progress=_interrupt_on_first_report([]))  # fmt: skip
    assert stop.value.result is None


def test_sigterm_while_the_run_is_prepared():
    """In a child: SIGTERM to itself from the first progress report (SIGTERM's default)."""
    code = (
        "import os, signal, tdefx_pin as tp\n"
        "def progress(report):\n"
        "    if report.stage == 'preparing':\n"
        "        os.kill(os.getpid(), signal.SIGTERM)\n"
        "try:\n"
        "    tp.simulate(tp.load_robot('two_link'), tp.TDC(), duration=0.05, progress=progress)\n"
        "except tp.RunInterrupted as stop:\n"
        "    print(type(stop).__name__, stop.result, 'SIGTERM' in str(stop))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == ["RunInterrupted", "None", "True"]


def _make_engine_interrupted(monkeypatch):
    def interrupted(run):
        raise KeyboardInterrupt

    monkeypatch.setattr(simulator, "make_engine", interrupted)


def test_the_cli_stopped_while_preparing_exits_3_in_one_line(tmp_path, monkeypatch, capsys):
    from tdefx_pin.cli import main

    _make_engine_interrupted(monkeypatch)
    for extra in ([], ["--controllers", "tdc,ctc"]):
        code = main([str(TWO_LINK), "--duration", "0.01", "--out", str(tmp_path / f"o{len(extra)}"),
                     *extra])  # fmt: skip
        err = capsys.readouterr().err
        assert code == 3 and err == "tdefx-sim: interrupted\n", err


def test_a_serial_sweep_stopped_while_preparing_stops_and_records_no_failed_row(
    tmp_path, monkeypatch
):
    from tdefx_pin.sweep import SweepSpec, parse_axis, read_rows, run_sweep

    _make_engine_interrupted(monkeypatch)
    spec = SweepSpec(str(TWO_LINK), [parse_axis("kappa1=2,5")], simulation={"duration": 0.01})
    with pytest.raises(tp.RunInterrupted):
        run_sweep(spec, tmp_path / "o", backend="serial")
    assert [r for r in read_rows(tmp_path / "o") if r["status"] == "failed"] == []
