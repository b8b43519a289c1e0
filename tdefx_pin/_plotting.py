"""Matplotlib figures of a result (imported lazily: matplotlib is an optional extra)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .result import SimulationResult


def plot_result(result: SimulationResult, joints: list[int] | None = None) -> Any:
    """Four stacked panels: ε, u, Ψ and Ψ̂, S, against time."""
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise ImportError("plotting needs matplotlib: pip install 'tdefx-pin[plot]'") from exc
    a = result.arrays
    t = a["t"]
    joints = list(range(a["u"].shape[1])) if joints is None else joints
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    for j in joints:
        axes[0].plot(t, a["error"][:, j], label=f"ε{j + 1}")
        axes[1].plot(t, a["u"][:, j], label=f"u{j + 1}")
        (line,) = axes[2].plot(t, a["psi"][:, j], label=f"Ψ{j + 1}")
        axes[2].plot(t, a["psi_hat"][:, j], "--", color=line.get_color(), label=f"Ψ̂{j + 1}")
        if np.isfinite(a["s"][:, j]).any():
            axes[3].plot(t, a["s"][:, j], label=f"S{j + 1}")
    labels = ("ε [rad]", "u [N·m]", "Ψ, Ψ̂ [rad/s²]", "S")
    for ax, label in zip(axes, labels, strict=True):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel("t [s]")
    s = result.summary
    fig.suptitle(f"{s.get('controller', '')} on {s.get('robot', '')} ({s.get('scenario', '')})")
    fig.tight_layout()
    return fig
