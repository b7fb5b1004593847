"""PNG figures of a Table 2 run: tracking error over time, TIP per trajectory."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never open a window
import matplotlib.pyplot as plt
import numpy as np

from evaluation.experiment import TrialResult
from evaluation.table2 import LABELS, TipCell

_COLOURS = {"nominal": "tab:red", "calibrated": "tab:blue", "as_built": "tab:green"}


def plot_errors(results: Mapping[str, Mapping[str, TrialResult]], path: Path) -> None:
    """One panel per trajectory: |tracking error| (mm) over time for each parameter set."""
    names = list(results)
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.2 * len(names) + 0.6), squeeze=False,
                             sharex=True)
    for ax, name in zip(axes[:, 0], names, strict=True):
        for label, result in results[name].items():
            ax.plot(result.t, np.linalg.norm(result.error_vis, axis=1) * 1e3, lw=0.8,
                    color=_COLOURS.get(label), label=label)
        ax.set_ylabel("|e| [mm]")
        ax.set_title(name, fontsize=9, loc="left")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_tip(cells: Mapping[str, Mapping[str, TipCell]], path: Path) -> None:
    """Grouped bars: TIP per trajectory for each parameter set."""
    names = list(cells)
    x = np.arange(len(names))
    width = 0.8 / len(LABELS)
    fig, ax = plt.subplots(figsize=(max(6, 1.4 * len(names)), 3.6))
    for j, label in enumerate(LABELS):
        values = [cells[n][label].tip if label in cells[n] else np.nan for n in names]
        ax.bar(x + (j - 1) * width, values, width, color=_COLOURS[label], label=label)
    ax.set_xticks(x, names, rotation=20, ha="right")
    ax.set_ylabel("TIP (eq. 23)")
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
