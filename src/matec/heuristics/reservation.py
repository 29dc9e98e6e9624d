"""Space-time reservation table of the routes already planned.

Cells are integer indices ``y * width + x``. Two kinds of entries:

- *timed* entries ``(t, cell) -> agv``: the AGV is at the cell at second ``t`` (moves, waits and
  dwells of committed legs);
- *blocks* ``cell -> [(from_t, agv), ...]``: the AGV stays at the cell from ``from_t`` on, for as
  long as its next leg is not planned (forever once it has finished). Depots of AGVs whose first
  leg is not planned yet are blocks from ``t = 0``; this is what keeps routes planned earlier off
  the depots and parking cells of AGVs planned later.

The table also keeps, per *watched* cell (every cell unless the table is told which), the seconds
each AGV is there (:attr:`ReservationTable.times_at`), which the parking checks need.

Conflicts follow PROBLEM.md: vertex (same cell, same second) and swap (two AGVs exchange cells in
one step); following is allowed. Blocks are stationary, so they never swap.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable
from itertools import repeat
from operator import add

Entries = tuple[list[int], list[tuple[int, int]]]  # keys t * n_cells + cell; watched (cell, t)


class ReservationTable:
    """Who is where, when: timed entries plus open-ended blocks."""

    def __init__(self, n_cells: int, watched: Iterable[int] | None = None) -> None:
        """An empty table; ``watched``: the cells :meth:`free_from` is asked about (None: all)."""
        self.n_cells = n_cells
        self.timed: dict[int, int] = {}
        self.times_at: defaultdict[int, dict[int, int]] = defaultdict(dict)
        self.watched: frozenset[int] = frozenset(range(n_cells) if watched is None else watched)
        self.blocks: defaultdict[int, list[tuple[int, int]]] = defaultdict(list)
        self.shared: set[int] = set()  # cells with blocks of more than one entry

    # ----- queries (hot path of the A*) --------------------------------------------------------
    def owner(self, cell: int, t: int, me: int) -> int | None:
        """Another AGV at ``cell`` at second ``t`` (``me`` is ignored), or None."""
        other = self.timed.get(t * self.n_cells + cell)
        if other is not None and other != me:
            return other
        for start, agv in self.blocks.get(cell, ()):
            if agv != me and t >= start:
                return agv
        return None

    def swap_owner(self, u: int, v: int, t: int, me: int) -> int | None:
        """Another AGV moving ``v -> u`` during step ``t -> t+1`` (while ``me`` moves u -> v)."""
        nc = self.n_cells
        other = self.timed.get(t * nc + v)
        if other is not None and other != me and self.timed.get((t + 1) * nc + u) == other:
            return other
        return None

    def free_from(self, cell: int, t: int, me: int) -> bool:
        """True when no other AGV is at ``cell`` at any second ``>= t`` (safe to park forever).

        ``cell`` must be watched."""
        if cell not in self.watched:
            raise ValueError(f"cell {cell} is not watched by this reservation table")
        if any(agv != me for _, agv in self.blocks.get(cell, ())):
            return False
        return all(s < t or agv == me for s, agv in self.times_at.get(cell, {}).items())

    def window_free(self, cell: int, t_from: int, t_to: int, me: int) -> bool:
        """True when ``cell`` is free for ``me`` at every second of ``t_from .. t_to``."""
        if t_from > t_to:
            return True
        entries = self.blocks.get(cell)
        if entries:
            for start, agv in entries:
                if agv != me and start <= t_to:
                    return False  # another AGV's block covers the window's end
        timed, nc = self.timed, self.n_cells
        for key in range(t_from * nc + cell, t_to * nc + cell + 1, nc):
            other = timed.get(key)
            if other is not None and other != me:
                return False
        return True

    def last_visit(self, cell: int, me: int) -> int:
        """The last second another AGV's timed entry is at ``cell`` (-1: none); ``cell`` must be
        watched."""
        if cell not in self.watched:
            raise ValueError(f"cell {cell} is not watched by this reservation table")
        return max((t for t, agv in self.times_at.get(cell, {}).items() if agv != me), default=-1)

    def earliest_window(self, cell: int, t_min: int, dwell: int, me: int) -> int:
        """First second ``>= t_min`` from which ``cell`` is free of other AGVs' timed entries for
        ``dwell + 1`` seconds (blocks are not looked at)."""
        get, nc = self.timed.get, self.n_cells
        key = t_min * nc + cell  # second t is key t * nc + cell
        last = key + dwell * nc  # the window's last second
        busy = -1  # the last busy second's key
        while key <= last:
            other = get(key, me)
            if other != me:
                busy, last = key, key + (dwell + 1) * nc
            key += nc
        return t_min if busy < 0 else busy // nc + 1

    # ----- updates -----------------------------------------------------------------------------
    def reserve(self, cell: int, t: int, agv: int) -> None:
        """Put ``agv`` at ``cell`` at second ``t``."""
        self.timed[t * self.n_cells + cell] = agv
        if cell in self.watched:
            self.times_at[cell][t] = agv

    def entries_of(self, start: int, cells: list[int]) -> Entries:
        """The entries that put an AGV at ``cells[i]`` at second ``start + i`` for ``i >= 1``."""
        nc = self.n_cells
        keys = list(map(add, cells[1:], range((start + 1) * nc, (start + len(cells)) * nc, nc)))
        if self.watched.isdisjoint(cells):
            return keys, []
        return keys, [
            (cell, t) for t, cell in enumerate(cells[1:], start + 1) if cell in self.watched
        ]

    def reserve_entries(self, agv: int, entries: Entries) -> None:
        """Put ``agv`` on the entries of :meth:`entries_of`."""
        keys, watched = entries
        self.timed.update(zip(keys, repeat(agv)))
        for cell, t in watched:
            self.times_at[cell][t] = agv

    def release_entries(self, agv: int, entries: Entries) -> None:
        """Take ``agv`` off the entries of :meth:`entries_of` (entries of other AGVs stay)."""
        keys, watched = entries
        timed = self.timed
        popped = list(map(timed.pop, keys, repeat(None)))
        if popped.count(agv) != len(popped):  # put back what was not the AGV's
            for key, other in zip(keys, popped, strict=True):
                if other is not None and other != agv:
                    timed[key] = other
        for cell, t in watched:
            at = self.times_at[cell]
            if at.get(t) == agv:
                del at[t]

    def release(self, cell: int, t: int, agv: int) -> None:
        """Remove ``agv``'s timed entry at ``(cell, t)`` (no-op if it is not there)."""
        key = t * self.n_cells + cell
        if self.timed.get(key) == agv:
            del self.timed[key]
            if cell in self.watched:
                del self.times_at[cell][t]

    def block(self, cell: int, start: int, agv: int) -> None:
        """``agv`` stays at ``cell`` from second ``start`` on."""
        entries = self.blocks[cell]
        entries.append((start, agv))
        if len(entries) > 1:
            self.shared.add(cell)

    def unblock(self, cell: int, agv: int) -> None:
        """Remove ``agv``'s block on ``cell``."""
        entries = self.blocks.get(cell)
        if not entries:
            return
        if len(entries) == 1:
            if entries[0][1] == agv:
                del self.blocks[cell]
            return
        entries = [e for e in entries if e[1] != agv]
        if len(entries) < 2:
            self.shared.discard(cell)
        if entries:
            self.blocks[cell] = entries
        else:
            self.blocks.pop(cell, None)
