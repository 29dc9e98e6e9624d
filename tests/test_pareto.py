"""Non-dominated filtering (pairwise numpy on small sets, moocore on large ones), cross-checked
against a brute-force dominance check."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from matec import pareto
from matec.pareto import (
    distinct_count,
    dominates,
    front_table,
    nondominated_mask,
    weakly_dominated_mask,
)


def brute_force_nondominated(points: np.ndarray, keep_duplicates: bool) -> np.ndarray:
    """O(n^2): a row survives unless another row is <= everywhere and < somewhere; with
    ``keep_duplicates=False`` only the first copy of an equal vector survives."""
    keep = np.ones(len(points), dtype=bool)
    for i, p in enumerate(points):
        for j, q in enumerate(points):
            if i == j:
                continue
            if all(q <= p) and any(q < p):
                keep[i] = False
            if not keep_duplicates and j < i and all(q == p):
                keep[i] = False
    return keep


@pytest.mark.parametrize("dims", [2, 3, 4])
@pytest.mark.parametrize("keep_duplicates", [True, False])
@pytest.mark.parametrize("pairwise_limit", [0, pareto.PAIRWISE_LIMIT])
def test_moocore_agrees_with_brute_force(dims, keep_duplicates, pairwise_limit, monkeypatch):
    """Random integer points with many ties and duplicates, sizes beyond moocore's naive path;
    every set through moocore (limit 0) and through the pairwise comparison (the default)."""
    monkeypatch.setattr(pareto, "PAIRWISE_LIMIT", pairwise_limit)
    rng = np.random.default_rng(7 + dims)
    for size in (1, 5, 60, 250):
        points = rng.integers(0, 6, size=(size, dims)).astype(float)
        expected = brute_force_nondominated(points, keep_duplicates)
        got = nondominated_mask(points, keep_duplicates=keep_duplicates)
        assert np.array_equal(got, expected), (size, dims)


def test_duplicates_by_hand():
    """Two copies of (1, 2): both kept by default, only the first with keep_duplicates=False."""
    points = [[1, 2], [1, 2], [2, 1], [2, 2], [0, 5]]
    assert nondominated_mask(points).tolist() == [True, True, True, False, True]
    unique = nondominated_mask(points, keep_duplicates=False).tolist()
    assert unique == [True, False, True, False, True]
    assert distinct_count(points) == 4 and distinct_count([[1, 2], [1, 2]]) == 1
    assert nondominated_mask(np.zeros((0, 3))).tolist() == []


def test_weakly_dominated_mask_against_brute_force():
    """The pruning test: a row goes when a reference is <= it everywhere (ties too)."""
    rng = np.random.default_rng(3)
    points = rng.integers(0, 5, size=(5000, 3)).astype(float)  # > one 4096-row block
    refs = rng.integers(0, 5, size=(6, 3)).astype(float)
    expected = [any(all(r <= p) for r in refs) for p in points]
    assert weakly_dominated_mask(points, refs).tolist() == expected
    assert weakly_dominated_mask([[1, 1]], [[1, 1]]).tolist() == [True]
    assert weakly_dominated_mask([[1, 1]], np.zeros((0, 2))).tolist() == [False]


def test_dominates():
    """Strict somewhere, never worse."""
    assert dominates([1, 2], [1, 3])
    assert not dominates([1, 2], [1, 2]) and not dominates([0, 3], [1, 2])


def test_front_table_on_the_reference_relaxation(reference):
    """front_table keeps exactly the brute-force non-dominated rows of the 720 bounds, sorted."""
    from matec.relaxation.enumerate import scenario_table

    table = scenario_table(reference)
    front = front_table(table)
    values = table[["G1", "G2", "G3", "G4"]].to_numpy(float)
    expected = set(table.key[brute_force_nondominated(values, True)])
    assert set(front.key) == expected and len(front) == len(expected)
    assert front[["G1", "G2", "G3", "G4"]].apply(tuple, axis=1).is_monotonic_increasing
    unique = front_table(table, keep_duplicates=False)
    assert len(unique) == distinct_count(front[["G1", "G2", "G3", "G4"]].to_numpy())
    assert front_table(pd.DataFrame({"G1": [], "G2": []}), ["G1", "G2"]).empty
