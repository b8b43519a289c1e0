"""When the batch backend may fork its shard workers: only from a process with no other thread."""

from __future__ import annotations

import threading

import pytest

from tdefx_pin.progress import Progress, TqdmProgress
from tdefx_pin.sweep import batch


def _pool() -> batch._ShardPool:
    return batch._ShardPool.__new__(batch._ShardPool)  # only its start-method choice is used


def test_a_progress_bar_starts_no_thread(monkeypatch):
    """A tqdm bar's monitor thread would make every interactive sweep spawn its workers."""
    bars = TqdmProgress(delay=0.0, disable=True)
    before = threading.active_count()
    bars(Progress("run", 0, 10, "step", stage="running"))
    bars(Progress("run", 5, 10, "step", stage="running"))
    assert threading.active_count() == before


def test_fork_only_without_other_threads(monkeypatch):
    if "fork" not in batch.multiprocessing.get_all_start_methods():
        pytest.skip("no fork on this platform")
    monkeypatch.setattr(batch, "_THREADED", [])
    monkeypatch.setattr(batch.threading, "active_count", lambda: 1)
    assert _pool()._start_method() == "fork"
    monkeypatch.setattr(batch.threading, "active_count", lambda: 2)
    assert _pool()._start_method() == "spawn"


def test_no_fork_after_batched_calls_ran_on_several_threads(monkeypatch):
    """An OpenMP pool (abaInParallel with threads > 1) is invisible to threading."""
    monkeypatch.setattr(batch, "_THREADED", [True])
    monkeypatch.setattr(batch.threading, "active_count", lambda: 1)
    assert _pool()._start_method() == "spawn"
