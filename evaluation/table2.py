"""The paper's Table 2, reproduced: TIP for nominal, calibrated and as-built parameters.

A cell holds the TIP of one trial (eq. 23) and the two sums it is the ratio of,
so trajectories can be pooled honestly: the aggregate TIP is
``sum(|e|) / sum(|v|)`` over every sample of every trajectory — what eq. (23)
gives for the concatenated run — not a mean of ratios.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

#: The paper's Table 2 (velocity of the object < 1 m/s).
PAPER_TIP = {"nominal": 0.54344, "calibrated": 0.43732}
#: Column order of our table: the paper's two plus the oracle it could not have.
LABELS = ("nominal", "calibrated", "as_built")


@dataclass(frozen=True)
class TipCell:
    """TIP of one (trajectory, parameter set) trial and its sums (see :mod:`evaluation.tip`)."""

    error_sum: float
    velocity_sum: float
    true_error_sum: float
    true_velocity_sum: float

    @property
    def tip(self) -> float:
        return self.error_sum / self.velocity_sum

    @property
    def tip_true(self) -> float:
        return self.true_error_sum / self.true_velocity_sum

    def __add__(self, other: TipCell) -> TipCell:
        return TipCell(self.error_sum + other.error_sum, self.velocity_sum + other.velocity_sum,
                       self.true_error_sum + other.true_error_sum,
                       self.true_velocity_sum + other.true_velocity_sum)


def improvement(nominal: float, calibrated: float) -> float:
    """Relative TIP reduction of calibrated over nominal, in % (the paper: 19.5 %)."""
    return 100.0 * (nominal - calibrated) / nominal


def aggregate(cells: Mapping[str, Mapping[str, TipCell]]) -> dict[str, TipCell]:
    """Pool every trajectory's sums per parameter set."""
    pooled: dict[str, TipCell] = {}
    for row in cells.values():
        for label, cell in row.items():
            pooled[label] = pooled[label] + cell if label in pooled else cell
    return pooled


def table2_json(cells: Mapping[str, Mapping[str, TipCell]], units: str) -> dict:
    """Machine-readable Table 2: ``{"units", "aggregate", "trajectories", ...}``."""

    def row(r: Mapping[str, TipCell]) -> dict:
        out: dict = {label: r[label].tip for label in LABELS if label in r}
        out["true"] = {label: r[label].tip_true for label in LABELS if label in r}
        if "nominal" in r and "calibrated" in r:
            out["improvement_pct"] = improvement(r["nominal"].tip, r["calibrated"].tip)
            out["improvement_true_pct"] = improvement(r["nominal"].tip_true, r["calibrated"].tip_true)
        return out

    return {
        "units": units,
        "paper": {**PAPER_TIP, "improvement_pct": improvement(**PAPER_TIP)},
        "aggregate": row(aggregate(cells)),
        "trajectories": {name: row(r) for name, r in cells.items()},
    }


def table2_markdown(cells: Mapping[str, Mapping[str, TipCell]]) -> str:
    """Human-readable Table 2 with the paper's values beside ours."""
    lines = [
        "| trajectory | nominal | calibrated | as-built (oracle) | improvement | "
        "true TIP nominal | true TIP calibrated | true TIP as-built |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]

    def fmt(r: Mapping[str, TipCell], name: str) -> str:
        tips = [f"{r[label].tip:.5f}" if label in r else "–" for label in LABELS]
        trues = [f"{r[label].tip_true:.5f}" if label in r else "–" for label in LABELS]
        imp = (f"{improvement(r['nominal'].tip, r['calibrated'].tip):+.1f} %"
               if "nominal" in r and "calibrated" in r else "–")
        return f"| {name} | " + " | ".join([*tips, imp, *trues]) + " |"

    for name, r in cells.items():
        lines.append(fmt(r, name))
    lines.append(fmt(aggregate(cells), "**aggregate**"))
    paper = PAPER_TIP
    lines.append(
        f"| *paper (Table 2)* | {paper['nominal']:.5f} | {paper['calibrated']:.5f} | – | "
        f"{improvement(**paper):+.1f} % | – | – | – |"
    )
    return "\n".join(lines)
