"""The conflicts of a constraint-tree node's paths, counted compiled (numba).

Every child of the conflict-based search is ranked by its number of conflicts
(:func:`matec.search.cbs.count_conflicts`): per pair of AGVs and second, whether the two are
on one cell or exchange cells to the next second. ``tracks`` holds per AGV its cell per
second, each AGV on its last cell after its path.
"""

from __future__ import annotations

import numpy as np

from matec.search.jit import compiled


@compiled
def count_meetings(tracks: np.ndarray) -> int:
    """The number of (pair of AGVs, second) at which the pair shares a cell or swaps cells to
    the next second (one per pair and second, both at once counted once)."""
    agents, horizon = tracks.shape
    count = 0
    for a in range(agents):
        for b in range(a + 1, agents):
            for t in range(horizon):
                here_a, here_b = tracks[a, t], tracks[b, t]
                swap = t + 1 < horizon and tracks[a, t + 1] == here_b and tracks[b, t + 1] == here_a
                if here_a == here_b or swap:
                    count += 1
    return count
