"""Hypervolume and CSS / C(X, Y) against hand-computed small fronts and brute force."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from matec.metrics import (
    coverage,
    coverage_table,
    hypervolume,
    hypervolumes,
    ideal_nadir,
    normalise,
)


def inclusion_exclusion_hv(points: np.ndarray, ref: float) -> float:
    """Exact HV of a union of boxes [p, ref] by inclusion-exclusion (independent of moocore)."""
    total = 0.0
    for size in range(1, len(points) + 1):
        for subset in itertools.combinations(points, size):
            corner = np.max(subset, axis=0)
            total += (-1) ** (size + 1) * float(np.prod(np.clip(ref - corner, 0, None)))
    return total


def test_hv_2d_staircase_by_hand() -> None:
    """(1,3),(2,2),(3,1) scale to (0,1),(.5,.5),(1,0); the staircase to 1.1 has area .05+.3+.11."""
    front = np.array([[1, 3], [2, 2], [3, 1]])
    ideal, nadir = ideal_nadir([front])
    assert ideal.tolist() == [1, 1] and nadir.tolist() == [3, 3]
    assert hypervolume(front, ideal, nadir) == pytest.approx(0.46)


def test_hv_3d_three_boxes_by_hand() -> None:
    """Three boxes of volume 1.1*.6*.6 whose pairwise and triple overlaps are all .6**3."""
    front = np.array([[0, 0.5, 0.5], [0.5, 0, 0.5], [0.5, 0.5, 0]])
    hv = hypervolume(front, ideal=[0, 0, 0], nadir=[1, 1, 1])
    assert hv == pytest.approx(3 * 0.396 - 3 * 0.216 + 0.216)


def test_hv_matches_inclusion_exclusion_on_random_4d_fronts() -> None:
    """moocore's HV equals inclusion-exclusion on random normalised 4-D point sets."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        points = rng.random((6, 4))
        expected = inclusion_exclusion_hv(points, 1.1)
        assert hypervolume(points, np.zeros(4), np.ones(4)) == pytest.approx(expected)


def test_hv_matches_monte_carlo() -> None:
    """A Monte-Carlo estimate of the dominated share of [0, 1.1]^3 agrees within 1 %."""
    rng = np.random.default_rng(5)
    points = rng.random((8, 3))
    samples = rng.random((200_000, 3)) * 1.1
    dominated = (points[None, :, :] <= samples[:, None, :]).all(axis=2).any(axis=1)
    estimate = dominated.mean() * 1.1**3
    assert hypervolume(points, np.zeros(3), np.ones(3)) == pytest.approx(estimate, rel=0.01)


def test_shared_normalisation_ranks_a_dominating_front_higher() -> None:
    """With one reference for both fronts, a front that dominates the other has the larger HV."""
    good = np.array([[1.0, 4.0], [2.0, 2.0], [4.0, 1.0]])
    bad = good + 1.0
    values = hypervolumes({"good": good, "bad": bad})
    assert values["good"] > values["bad"] > 0
    # union ideal (1,1) nadir (5,5): bad scales to (.25,1),(.5,.5),(1,.25); its staircase by hand
    assert values["bad"] == pytest.approx(0.25 * 0.1 + 0.5 * 0.6 + 0.1 * 0.85)


def test_normalise_constant_objective_becomes_zero() -> None:
    """An objective with nadir == ideal does not divide by zero."""
    scaled = normalise([[3.0, 1.0], [3.0, 2.0]], ideal=[3.0, 1.0], nadir=[3.0, 2.0])
    assert scaled.tolist() == [[0.0, 0.0], [0.0, 1.0]]


def test_coverage_weak_dominance_by_hand() -> None:
    """C(X, Y) counts Y points with some X point <= them in every objective (equal counts)."""
    x = [[1, 2], [2, 1]]
    y = [[1, 2], [3, 3], [0, 5]]
    assert coverage(x, y) == pytest.approx(2 / 3)
    assert coverage(y, x) == pytest.approx(1 / 2)
    assert coverage(x, x) == 1.0


def test_coverage_3d_and_empty_cases() -> None:
    """A 3-D case by hand, an empty X covers nothing and an empty Y is an error."""
    x = [[1, 1, 5]]
    y = [[1, 1, 5], [2, 2, 6], [0, 9, 9], [2, 2, 4]]
    assert coverage(x, y) == 0.5
    assert coverage([], y) == 0.0
    with pytest.raises(ValueError):
        coverage(x, [])


def test_coverage_table_layout() -> None:
    """Rows cover columns; the diagonal is empty like the paper's Table 3."""
    table = coverage_table({"A": [[1, 1]], "B": [[2, 2], [0, 3]]})
    assert np.isnan(table.loc["A", "A"])
    assert table.loc["A", "B"] == 0.5
    assert table.loc["B", "A"] == 0.0


@pytest.mark.timeout(60, method="thread")  # a hang in C ignores signals
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_point_that_is_not_finite_is_refused(bad: float) -> None:
    """moocore's 4-D hypervolume never returns on a NaN: the front is refused first."""
    front = np.array([[1.0, bad, 3.0, 4.0], [2.0, 1.0, 1.0, 1.0]])
    with pytest.raises(ValueError, match="not a finite number"):
        hypervolumes({"a": front, "b": np.ones((1, 4))})
