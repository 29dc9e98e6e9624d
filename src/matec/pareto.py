"""Pareto dominance and non-dominated filtering (minimisation), on moocore.

Duplicates: two scenarios with the *same* objective vector do not dominate each other. By default
:func:`nondominated_mask` keeps every copy (``keep_duplicates=True``), because different scenarios
with equal bounds must all be carried forward by the Pareto refinement; pass ``False`` to keep only
the first copy of each vector (for reporting a front as a set of points).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    import pandas as pd

#: up to this many points :func:`nondominated_mask` compares all pairs with numpy (no moocore
#: import: the MILP's horizon bounds filter a few dozen capacity combinations per solve)
PAIRWISE_LIMIT = 512


def _as_matrix(points: ArrayLike) -> np.ndarray:
    array = np.asarray(points, dtype=float)
    if array.ndim != 2:
        raise ValueError("points must be a 2-D array: one row per point")
    return array


def nondominated_mask(points: ArrayLike, *, keep_duplicates: bool = True) -> np.ndarray:
    """Boolean mask of the rows that no other row dominates."""
    array = _as_matrix(points)
    if len(array) == 0:
        return np.zeros(0, dtype=bool)
    if len(array) <= PAIRWISE_LIMIT:
        return _pairwise_nondominated(array, keep_duplicates)
    import moocore

    return np.asarray(moocore.is_nondominated(array, keep_weakly=keep_duplicates), dtype=bool)


def _pairwise_nondominated(array: np.ndarray, keep_duplicates: bool) -> np.ndarray:
    """:func:`nondominated_mask` by comparing every pair (small sets): a row is dropped when
    another is no worse everywhere and better somewhere, and without ``keep_duplicates`` when an
    equal row comes before it."""
    no_worse = np.all(array[None, :, :] <= array[:, None, :], axis=2)  # [i, j]: j <= i
    equal = np.all(array[None, :, :] == array[:, None, :], axis=2)
    dominated = (no_worse & ~equal).any(axis=1)
    if not keep_duplicates:
        dominated |= np.tril(equal, k=-1).any(axis=1)
    return ~dominated


def weakly_dominated_mask(points: ArrayLike, references: ArrayLike) -> np.ndarray:
    """For each row of ``points``: is it weakly dominated (<= in every objective) by a reference?

    This is the pruning test of the two-stage refinement: a lower-bound vector weakly dominated by
    an achieved true point cannot lead to a new non-dominated point.
    """
    array = _as_matrix(points)
    refs = _as_matrix(references) if len(np.asarray(references)) else np.zeros((0, array.shape[1]))
    if len(refs) == 0 or len(array) == 0:
        return np.zeros(len(array), dtype=bool)
    out = np.zeros(len(array), dtype=bool)
    for start in range(0, len(array), 4096):  # bounded memory for large candidate sets
        block = array[start : start + 4096]
        covered = np.all(refs[None, :, :] <= block[:, None, :], axis=2)
        out[start : start + len(block)] = np.any(covered, axis=1)
    return out


def dominates(a: ArrayLike, b: ArrayLike) -> bool:
    """True when ``a`` is no worse than ``b`` everywhere and better somewhere."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return bool(np.all(x <= y) and np.any(x < y))


def front_table(
    table: pd.DataFrame,
    objectives: Sequence[str] = ("G1", "G2", "G3", "G4"),
    *,
    keep_duplicates: bool = True,
) -> pd.DataFrame:
    """The rows of a table whose objective vectors are non-dominated, sorted by the objectives.

    With ``keep_duplicates=True`` (default) every row whose vector equals a non-dominated vector is
    kept (several scenarios may share one bound); with ``False`` only the first such row.
    """
    columns = list(objectives)
    if table.empty:
        return table.copy()
    mask = nondominated_mask(table[columns].to_numpy(dtype=float), keep_duplicates=keep_duplicates)
    return table.loc[mask].sort_values(columns, kind="stable")


def distinct_count(points: ArrayLike) -> int:
    """Number of distinct objective vectors among the rows."""
    array = _as_matrix(points)
    return int(len(np.unique(array, axis=0))) if len(array) else 0
