"""The compiled count of a node's conflicts against numpy written out."""

from __future__ import annotations

import numpy as np
import pytest

from matec.search.meetings import count_meetings


def numpy_meetings(tracks: np.ndarray) -> int:
    """Per pair ``a < b`` and second: on one cell, or exchanging cells to the next second."""
    first, second = np.triu_indices(len(tracks), 1)
    at_a, at_b = tracks[first], tracks[second]
    meet = at_a == at_b
    meet[:, :-1] |= (at_a[:, 1:] == at_b[:, :-1]) & (at_b[:, 1:] == at_a[:, :-1])
    return int(np.count_nonzero(meet))


@pytest.mark.parametrize("seed", range(20))
def test_the_compiled_count_is_the_numpy_count(seed: int) -> None:
    rng = np.random.default_rng(seed)
    agents, horizon, cells = (
        int(rng.integers(1, 7)),
        int(rng.integers(1, 40)),
        int(rng.integers(2, 6)),
    )
    tracks = rng.integers(0, cells, size=(agents, horizon))
    assert count_meetings(tracks) == numpy_meetings(tracks)


def test_a_swap_on_one_cell_pair_is_one_conflict_and_a_shared_cell_another() -> None:
    swap = np.array([[1, 2, 3], [2, 1, 4]])  # exchange cells 1 and 2 from second 0 to 1
    assert count_meetings(swap) == 1
    shared = np.array([[1, 5, 5], [2, 5, 6], [7, 8, 5]])  # AGVs 0,1 at 1; AGVs 0,2 at 2
    assert count_meetings(shared) == 2
    assert count_meetings(np.array([[3, 3]])) == 0  # one AGV alone
