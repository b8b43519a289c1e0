"""The result of a run: logged arrays, metadata and metrics; saves and reloads itself.

On disk (SPEC §8, a contract other tools read): ``summary.json`` and ``timeseries.npz``.
Both are written to a temporary name and renamed, so a crash never leaves a half-written file.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .exceptions import ConfigError
from .frames import to_dataframe, to_xarray
from .reprs import result_html, result_text

__all__ = ["SUMMARY_FILE", "TIMESERIES_FILE", "SimulationResult"]

SUMMARY_FILE = "summary.json"
TIMESERIES_FILE = "timeseries.npz"

#: Arrays of timeseries.npz that the contract fixes (more may be present).
CONTRACT_ARRAYS = ("t", "q", "q_ref", "dq", "dq_ref", "ddq", "ddq_meas", "u", "psi", "psi_hat", "s")


@dataclass(eq=False, repr=False)
class SimulationResult:
    """A finished (or stopped) run.

    Attributes:
        arrays: Logged time series by name, first axis = logged row (see SPEC §8).
        summary: Everything of ``summary.json``: run description, parameters, versions,
            ``status`` (``"ok"``, ``"diverged"``, ``"interrupted"``) and ``metrics``.
    """

    arrays: dict[str, NDArray[np.float64]]
    summary: dict[str, Any] = field(default_factory=dict)

    @property
    def status(self) -> str:
        """``"ok"``, ``"diverged"`` or ``"interrupted"``."""
        return str(self.summary.get("status", "ok"))

    @property
    def metrics(self) -> dict[str, Any]:
        """The metrics dict (per-joint lists and scalars)."""
        return self.summary.get("metrics", {})

    def __getattr__(self, name: str) -> NDArray[np.float64]:
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    def save(self, directory: str | Path) -> Path:
        """Write ``summary.json`` and ``timeseries.npz`` into ``directory`` (created if needed).

        Raises:
            ConfigError: If the directory cannot be created or written.
        """
        out = Path(directory)
        text = json.dumps(self.summary, indent=2, allow_nan=False) + "\n"  # fails before writing
        try:
            out.mkdir(parents=True, exist_ok=True)
            atomic_write(out / TIMESERIES_FILE, lambda f: _write_npz(f, self.arrays))
            atomic_write(out / SUMMARY_FILE, lambda f: f.write(text.encode()))
        except OSError as exc:
            raise ConfigError(
                f"cannot write results to {str(out)!r}: {exc.strerror or exc}; "
                "choose a writable --out directory"
            ) from None
        return out

    @classmethod
    def load(cls, directory: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save`."""
        d = Path(directory)
        try:
            summary = json.loads((d / SUMMARY_FILE).read_text())
            with np.load(d / TIMESERIES_FILE) as npz:
                arrays = {k: npz[k] for k in npz.files}
        except (OSError, ValueError) as exc:
            raise ConfigError(f"cannot read a result from {str(d)!r}: {exc}") from None
        return cls(arrays=arrays, summary=summary)

    def __repr__(self) -> str:
        return result_text(self.summary, len(self.arrays.get("t", ())))

    def _repr_html_(self) -> str:
        return result_html(self.summary, len(self.arrays.get("t", ())))

    def __eq__(self, other: object) -> bool:
        """Equal when the summaries are equal and every array is equal (NaN equals NaN)."""
        if not isinstance(other, SimulationResult):
            return NotImplemented
        return (
            self.summary == other.summary
            and self.arrays.keys() == other.arrays.keys()
            and all(
                np.array_equal(a, other.arrays[k], equal_nan=True) for k, a in self.arrays.items()
            )
        )

    __hash__ = None  # type: ignore[assignment]  # mutable, compared by value

    def to_dataframe(self) -> Any:
        """The logged arrays as a pandas DataFrame indexed by ``t`` [s].

        Columns ``<array>.<joint>`` (``q.joint1``, ``psi_hat.joint2``), scalar arrays by name;
        units in ``df.attrs["units"]``. Needs ``pip install 'tdefx-pin[data]'``.
        """
        return to_dataframe(self.arrays, self.summary)

    def to_xarray(self) -> Any:
        """The logged arrays as an xarray Dataset (dims ``t``, ``joint``, ``coordinate``).

        Every variable has a ``units`` attribute; the run's description is in ``attrs``. Needs
        ``pip install 'tdefx-pin[data]'``.
        """
        return to_xarray(self.arrays, self.summary)

    def plot(
        self,
        joints: list[int] | None = None,
        panels: Sequence[str] | None = None,
        *,
        axes: Any = None,
        t_max: float | None = None,
    ) -> Any:
        """Plot the run, one column per joint; returns the matplotlib figure.

        Rows: position vs reference, tracking error, torque, Ψ vs Ψ̂ by default; ``panels``
        picks any of :data:`tdefx_pin.plotting.PANELS` (``"s"`` adds the sliding variable).
        ``axes`` draws into your own Axes (``len(panels) x len(joints)``). Needs matplotlib
        (``pip install 'tdefx-pin[plot]'``); never calls ``show()``.
        """
        from .plotting import DEFAULT_PANELS, plot_result

        return plot_result(self, joints, panels or DEFAULT_PANELS, t_max, axes=axes)


def _write_npz(f: Any, arrays: dict[str, NDArray[np.float64]]) -> None:
    """``np.savez_compressed`` with fixed zip timestamps: same arrays, same bytes."""
    with zipfile.ZipFile(f, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(arrays):
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            with zf.open(info, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asarray(arrays[name]), allow_pickle=False)


def atomic_write(path: Path, write: Any) -> None:
    """Write ``path`` through ``write(f)`` on a temporary file, then rename it into place."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)  # mkstemp makes 0600; results are ordinary files
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
