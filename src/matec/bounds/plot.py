"""Fronts drawn over a lower-bound set: the (G1, G2) and (G3, G4) planes.

In each plane the ideal-point bounds are a vertical and a horizontal line and every weighted
bound of that trade-off is the line ``w_a G_a + w_b G_b = b(w)``: no achievable point lies below
any of them, so the shaded region is certified empty and the distance of a front from it bounds
how far the front can be from optimal.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from matec.bounds.boundset import BoundSet, TradeOff
from matec.objectives import OBJECTIVE_NAMES
from matec.render import literal_text

PLANES = ((TradeOff.TIME, "G1", "G2"), (TradeOff.ENERGY, "G3", "G4"))
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def _plane_limits(points: list[np.ndarray], lows: tuple[float, float]) -> tuple[float, ...]:
    """Axis ranges covering the points and the bounds, with a margin."""
    stacked = np.vstack(points) if points else np.array([lows])
    x_hi, y_hi = stacked.max(axis=0)
    x_lo, y_lo = min(lows[0], stacked[:, 0].min()), min(lows[1], stacked[:, 1].min())
    dx, dy = max(1.0, x_hi - x_lo), max(1.0, y_hi - y_lo)
    return x_lo - 0.1 * dx, x_hi + 0.1 * dx, y_lo - 0.1 * dy, y_hi + 0.1 * dy


@literal_text
def draw_fronts_over_bounds(
    fronts: Mapping[str, ArrayLike], bounds: BoundSet, path: str | Path, *, title: str = ""
) -> Path:
    """Write a PNG: every front (``(k, 4)`` G1..G4) over the bound set, two panels."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 4.2))
    arrays = {k: np.asarray(v, dtype=float).reshape(-1, 4) for k, v in fronts.items()}
    for panel, (trade, a, b) in enumerate(PLANES):
        ax = fig.add_subplot(1, 2, panel + 1)
        ia, ib = OBJECTIVE_NAMES.index(a), OBJECTIVE_NAMES.index(b)
        low_a, low_b = bounds.ideal[a].value, bounds.ideal[b].value
        shown = [p[:, [ia, ib]] for p in arrays.values() if len(p)]
        x0, x1, y0, y1 = _plane_limits(shown, (low_a, low_b))
        xs = np.linspace(x0, x1, 200)
        floor = np.full_like(xs, low_b)
        floor[xs < low_a] = np.inf  # left of the G_a bound: nothing achievable at all
        for wb in bounds.weighted:
            if wb.trade_off != trade:
                continue
            w = wb.bound.weights
            if w[a] > 0 and w[b] > 0:
                line = (wb.bound.value - w[a] * xs) / w[b]
                floor = np.maximum(floor, line)
                ax.plot(xs, line, color="0.6", linewidth=0.6, zorder=1)
        ax.fill_between(
            xs, y0, np.minimum(floor, y1), color="0.85", zorder=0, label="certified empty"
        )
        ax.axvline(low_a, color="black", linewidth=1.0, linestyle="--", zorder=1)
        ax.axhline(
            low_b, color="black", linewidth=1.0, linestyle="--", zorder=1, label="ideal-point bound"
        )
        for k, (label, points) in enumerate(arrays.items()):
            if len(points):
                ax.scatter(
                    points[:, ia],
                    points[:, ib],
                    s=24,
                    marker=MARKERS[k % len(MARKERS)],
                    alpha=0.8,
                    label=label,
                    zorder=2,
                )
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_xlabel(a)
        ax.set_ylabel(b)
        ax.tick_params(labelsize=7)
        if panel == 0:
            ax.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return Path(path)
