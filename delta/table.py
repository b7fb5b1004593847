"""Table-1 style text rendering of parameter sets (mm and degrees, like the paper)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from delta.params import DeltaParams

_ROWS = (("a", "a_i [mm]", 1e3), ("b", "b_i [mm]", 1e3), ("h", "h_i [mm]", 1e3),
         ("theta0", "theta0_i [deg]", 180 / np.pi), ("phi", "phi_i [deg]", 180 / np.pi),
         ("H", "H_i [mm]", 1e3))


def table1_text(columns: Mapping[str, DeltaParams], p0: Mapping[str, np.ndarray] | None = None) -> str:
    """A Markdown table with one group of three leg columns per parameter set.

    Parameters
    ----------
    columns : mapping of column title -> DeltaParams
    p0 : optional mapping of column title -> reference platform position P0 (m, shape (3,))
        rendered as the P_x, P_y, P_z rows of the paper's Table 1.
    """
    titles = list(columns)
    header = "| parameter | " + " | ".join(f"{t} i={i}" for t in titles for i in (1, 2, 3)) + " |"
    rule = "|---|" + "---:|" * (3 * len(titles))
    lines = [header, rule]
    for field, label, scale in _ROWS:
        cells = [f"{v * scale:.4f}" for t in titles for v in getattr(columns[t], field)]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    if p0:
        for k, axis in enumerate("xyz"):
            cells = []
            for t in titles:
                value = p0.get(t)
                cells += [f"{value[k] * 1e3:.4f}" if value is not None else "", "", ""]
            lines.append(f"| P{axis}0 [mm] | " + " | ".join(cells) + " |")
    return "\n".join(lines)
