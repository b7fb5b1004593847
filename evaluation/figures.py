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
    """Per trajectory: |tracking error| (mm) in the scored window, and each set's paired difference.

    Only samples after the settling time are drawn (those TIP scores): the
    acquisition transient (~20 mm) would otherwise hide the sub-millimetre
    differences between parameter sets. The right column is ``|e_set| -
    |e_nominal|`` on the same frames (the trials share motion and noise seed),
    averaged over 0.25 s so that the systematic part stands out of the noise.
    """
    names = list(results)
    fig, axes = plt.subplots(len(names), 2, figsize=(12, 2.3 * len(names) + 0.6), squeeze=False,
                             sharex=True)
    for (ax, ax_d), name in zip(axes, names, strict=True):
        row = results[name]
        base = row.get("nominal")
        for label, result in row.items():
            keep = result.t >= result.settle_time
            err = np.linalg.norm(result.error_vis, axis=1) * 1e3
            ax.plot(result.t[keep], err[keep], lw=0.7, color=_COLOURS.get(label), label=label)
            if base is not None and label != "nominal" and len(base.t) == len(result.t):
                diff = err - np.linalg.norm(base.error_vis, axis=1) * 1e3
                ax_d.plot(result.t[keep], _running_mean(diff, 30)[keep], lw=1.0, color=_COLOURS.get(label),
                          label=f"{label} - nominal")
        ax.set_ylabel("|e| [mm]")
        ax.set_title(f"{name}: scored window", fontsize=9, loc="left")
        ax_d.axhline(0.0, color="black", lw=0.5)
        ax_d.set_ylabel("Δ|e| [mm]")
        ax_d.set_title(f"{name}: paired difference to nominal (0.25 s mean)", fontsize=9, loc="left")
        for a in (ax, ax_d):
            a.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[0, 1].legend(loc="upper right", fontsize=8, ncol=2)
    for a in axes[-1]:
        a.set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _running_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Centred running mean over ``n`` samples (NaN-tolerant: NaNs count as missing)."""
    ok = np.isfinite(x)
    kernel = np.ones(n)
    num = np.convolve(np.where(ok, x, 0.0), kernel, mode="same")
    den = np.convolve(ok.astype(float), kernel, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return num / den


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
