"""The certified gap of a front against a lower-bound set.

For every weight ``w`` of the bound set, the true optimum of ``w · z`` over all schedules lies
in ``[b(w), min over the front of w · z]``: the front's best point is an achievable value (a
validated schedule) and ``b(w)`` is a proven lower bound. The relative width of that interval,
``(upper - lower) / lower``, says how far the front can at most be from optimal in that
direction; per objective (the ideal point) it is the front's best ``G_i`` against the bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from matec.bounds.boundset import BoundSet
from matec.objectives import OBJECTIVE_NAMES


@dataclass(frozen=True)
class CertifiedGap:
    """Per bound: the interval holding the optimum and its relative width."""

    table: pd.DataFrame  # kind, trade_off, shares, bound, best, width
    largest_width: float  # over the weighted grid
    ideal_widths: dict[str, float]  # per objective

    def __post_init__(self) -> None:
        if (self.table["width"] < -1e-9).any():
            raise ValueError(
                "a front point lies below a lower bound: the bound or the point is wrong"
            )


def relative_width(upper: float, lower: float) -> float:
    """``(upper - lower) / lower`` (0 when both are 0, inf when only the bound is 0)."""
    if lower > 0:
        return (upper - lower) / lower
    return 0.0 if upper <= 0 else float("inf")


def certified_gap(front: np.ndarray, bound_set: BoundSet) -> CertifiedGap:
    """The gap of a front (``(k, 4)`` G1..G4 of validated schedules) against the bound set."""
    points = np.asarray(front, dtype=float).reshape(-1, len(OBJECTIVE_NAMES))
    if not len(points):
        raise ValueError("an empty front has no certified gap")
    table = bound_set.table()
    weights = table[[f"w_{g}" for g in OBJECTIVE_NAMES]].to_numpy()
    best = (points @ weights.T).min(axis=0)
    table = table.assign(best=best)
    table["width"] = [relative_width(u, lo) for u, lo in zip(best, table["bound"], strict=True)]
    ideal = table[table["kind"] == "ideal"]
    weighted = table[table["kind"] == "weighted"]
    return CertifiedGap(
        table=table,
        largest_width=float(weighted["width"].max()) if len(weighted) else float("nan"),
        ideal_widths=dict(zip(ideal["trade_off"], ideal["width"].astype(float), strict=True)),
    )
