"""An ignored SIGTERM (nohup, a supervisor) stays ignored while a result is scored or written."""

from __future__ import annotations

import logging
import signal

import pytest

from tdefx_pin.run_dir import deferred_signals


def test_an_ignored_signal_is_left_alone(caplog: pytest.LogCaptureFixture) -> None:
    previous = signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        with caplog.at_level(logging.WARNING, logger="tdefx_pin"), deferred_signals("testing"):
            assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN  # not swapped
            signal.raise_signal(signal.SIGTERM)  # ignored: nothing held, nothing said
        assert "SIGTERM received" not in caplog.text
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_a_handled_signal_is_held_and_delivered_after() -> None:
    got: list[int] = []
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: got.append(signum))
    try:
        with deferred_signals("testing"):
            signal.raise_signal(signal.SIGTERM)
            assert got == []  # held
        assert got == [signal.SIGTERM]  # delivered to the program's handler
    finally:
        signal.signal(signal.SIGTERM, previous)
