"""Build a sweep backend by name: the one module that knows every backend class.

It sits above :mod:`.backends` (serial, process, Dask) and :mod:`.batch` (which builds on the
process backend), so neither imports the other back.
"""

from __future__ import annotations

from ..exceptions import ConfigError, unknown_choice
from ..wording import label
from .backends import BACKENDS, Backend, DaskBackend, ProcessBackend, SerialBackend
from .batch import BatchBackend

__all__ = ["check_backend", "make_backend"]


def check_backend(name: str, workers: int | None = None, scheduler: str | None = None) -> None:
    """Refuse a backend choice that cannot run, before anything is planned or loaded.

    Raises:
        ConfigError: An unknown name, ``workers`` < 1, or a scheduler for a non-Dask backend.
    """
    if not isinstance(name, str) or name not in BACKENDS:
        raise ConfigError(unknown_choice("backend", str(name), BACKENDS))
    at_least_one = isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1
    if workers is not None and not at_least_one:
        raise ConfigError(label(f"--workers must be >= 1, got {workers}",
                                f"workers= must be an integer >= 1 (or None: one per core), "
                                f"got {workers!r}"))  # fmt: skip
    if scheduler is not None and not isinstance(scheduler, str):
        raise ConfigError(f"scheduler= takes a Dask scheduler's address 'tcp://host:port', "
                          f"got {scheduler!r}")  # fmt: skip
    if scheduler and name != "dask":
        raise ConfigError(label("--scheduler is for --backend dask",
                                "scheduler= is for backend='dask'"))  # fmt: skip


def make_backend(name: str, workers: int | None = None, scheduler: str | None = None) -> Backend:
    """Build the backend called ``name`` (see :data:`~.backends.BACKENDS`).

    Raises:
        ConfigError: As :func:`check_backend`.
    """
    check_backend(name, workers, scheduler)
    if name == "serial":
        return SerialBackend()
    if name == "process":
        return ProcessBackend(workers)
    if name == "batch":
        return BatchBackend(workers)
    return DaskBackend(workers, scheduler)
