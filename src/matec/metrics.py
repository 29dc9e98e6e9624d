"""Quality indicators of Pareto fronts: hypervolume (HV) and coverage CSS / C(X, Y).

Both follow the paper's Section 5.1; all objectives are minimised.

Hypervolume normalisation (shared by every front of one comparison)
    The fronts being compared are pooled; per objective the *ideal* is the minimum and the *nadir*
    the maximum over the union. Each front is scaled to ``(f - ideal) / (nadir - ideal)`` (an
    objective with ``nadir == ideal`` is scaled by 1, so it becomes 0 everywhere) and its
    hypervolume is taken against the reference point ``1.1`` in every objective (moocore's exact
    algorithm). A single front therefore has HV in ``[0, 1.1 ** d]``; values of fronts are
    comparable only inside one call of :func:`hypervolumes`, never across comparisons with
    different unions.

Coverage (the paper's equation for CSS)
    ``C(X, Y) = |{a_Y in Y : exists a_X in X with a_X <= a_Y}| / |Y|`` with ``<=`` in every
    objective (weak dominance): the share of Y's points that some point of X is no worse than.
    So ``C(X, X) = 1`` and two fronts that share a point cover it both ways.
"""

from __future__ import annotations

from collections.abc import Mapping

import moocore
import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

REFERENCE_LEVEL = 1.1


def _matrix(points: ArrayLike, dims: int | None = None) -> np.ndarray:
    array = np.asarray(points, dtype=float)
    if array.size == 0:
        return np.zeros((0, dims or 0))
    if array.ndim != 2:
        raise ValueError("a front must be a 2-D array: one row per point")
    if dims is not None and array.shape[1] != dims:
        raise ValueError(f"all fronts must have {dims} objectives, got {array.shape[1]}")
    if not np.isfinite(array).all():  # moocore's hypervolume never returns on a NaN
        raise ValueError("a front point has an objective that is not a finite number")
    return array


def ideal_nadir(fronts: Mapping[str, ArrayLike] | list[ArrayLike]) -> tuple[np.ndarray, np.ndarray]:
    """Per-objective minimum (ideal) and maximum (nadir) over the union of the fronts."""
    values = list(fronts.values()) if isinstance(fronts, Mapping) else list(fronts)
    matrices = [m for m in (_matrix(v) for v in values) if len(m)]
    if not matrices:
        raise ValueError("need at least one non-empty front")
    union = np.vstack(matrices)
    return union.min(axis=0), union.max(axis=0)


def normalise(front: ArrayLike, ideal: ArrayLike, nadir: ArrayLike) -> np.ndarray:
    """Scale to ``(f - ideal) / (nadir - ideal)``; a constant objective is scaled by 1."""
    ideal = np.asarray(ideal, dtype=float)
    span = np.asarray(nadir, dtype=float) - ideal
    span = np.where(span > 0, span, 1.0)
    return (_matrix(front, len(ideal)) - ideal) / span


def hypervolume(
    front: ArrayLike, ideal: ArrayLike, nadir: ArrayLike, reference: float = REFERENCE_LEVEL
) -> float:
    """HV of one front after normalisation by ``ideal``/``nadir``, reference ``reference`` per axis.

    Points beyond the reference point in some objective contribute nothing (moocore's convention).
    """
    scaled = normalise(front, ideal, nadir)
    if len(scaled) == 0:
        return 0.0
    return float(moocore.hypervolume(scaled, ref=np.full(scaled.shape[1], reference)))


def hypervolumes(
    fronts: Mapping[str, ArrayLike], reference: float = REFERENCE_LEVEL
) -> dict[str, float]:
    """HV of every front with one shared normalisation (ideal/nadir of the union)."""
    ideal, nadir = ideal_nadir(fronts)
    return {name: hypervolume(front, ideal, nadir, reference) for name, front in fronts.items()}


def coverage(x: ArrayLike, y: ArrayLike) -> float:
    """CSS ``C(X, Y)``: share of Y's points weakly dominated (``a_X <= a_Y``) by a point of X."""
    ys = _matrix(y)
    if len(ys) == 0:
        raise ValueError("C(X, Y) is undefined for an empty Y")
    xs = _matrix(x, ys.shape[1])
    if len(xs) == 0:
        return 0.0
    covered = np.any(np.all(xs[None, :, :] <= ys[:, None, :], axis=2), axis=1)
    return float(covered.mean())


def coverage_table(fronts: Mapping[str, ArrayLike]) -> pd.DataFrame:
    """Matrix of ``C(row, column)`` as in the paper's Table 3 (diagonal left empty)."""
    names = list(fronts)
    table = pd.DataFrame(index=names, columns=names, dtype=float)
    for a in names:
        for b in names:
            table.loc[a, b] = np.nan if a == b else coverage(fronts[a], fronts[b])
    return table
