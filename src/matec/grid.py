"""The warehouse grid: cell kinds, neighbours and breadth-first distances.

Coordinates are ``(x, y)``: ``x`` is the column from the left, ``y`` the row from the top, as in
MovingAI maps and in the schedule file. The grid imports nothing else of matec.

Cell characters:

``.``  free floor (aisles, cross-aisles, open floor, depots)
``P``  storage cell holding one pod
``W``  workstation
``#``  obstacle (wall, pillar): never entered

Movement rule shared by every module (see ``docs`` in the README): an AGV walks on free cells;
a storage or workstation cell is a *service cell* that it enters only as the origin or the
destination of its current leg. Distances are therefore computed over free cells, with the two
end cells allowed to be service cells.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from functools import cached_property

import numpy as np

Cell = tuple[int, int]
UNREACHABLE = -1


class CellKind(StrEnum):
    """What a grid cell is."""

    FREE = "."
    STORAGE = "P"
    WORKSTATION = "W"
    OBSTACLE = "#"


GRID_CHARS = frozenset(kind.value for kind in CellKind)
STEPS: tuple[Cell, ...] = ((1, 0), (-1, 0), (0, 1), (0, -1))


@dataclass(frozen=True)
class Grid:
    """An immutable rectangular grid given as rows of cell characters (row 0 at the top)."""

    rows: tuple[str, ...]
    _kinds: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.rows:
            raise ValueError("a grid needs at least one row")
        width = len(self.rows[0])
        if width == 0 or any(len(row) != width for row in self.rows):
            raise ValueError("all grid rows must have the same, non-zero length")
        bad = set("".join(self.rows)) - GRID_CHARS
        if bad:
            raise ValueError(f"unknown grid characters {sorted(bad)}; allowed: . P W #")
        kinds = np.array([list(row) for row in self.rows], dtype="<U1")
        object.__setattr__(self, "_kinds", kinds)

    @classmethod
    def from_rows(cls, rows: Sequence[str]) -> Grid:
        """Build a grid from any sequence of equal-length strings."""
        return cls(tuple(rows))

    @property
    def width(self) -> int:
        """Number of columns (x range)."""
        return len(self.rows[0])

    @property
    def height(self) -> int:
        """Number of rows (y range)."""
        return len(self.rows)

    def contains(self, cell: Cell) -> bool:
        """True when the cell lies on the grid."""
        x, y = cell
        return 0 <= x < self.width and 0 <= y < self.height

    def kind(self, cell: Cell) -> CellKind:
        """The kind of an on-grid cell."""
        x, y = cell
        return CellKind(self.rows[y][x])

    def is_free(self, cell: Cell) -> bool:
        """True for on-grid free floor cells."""
        return self.contains(cell) and self.rows[cell[1]][cell[0]] == CellKind.FREE.value

    def cells(self, kind: CellKind) -> list[Cell]:
        """All cells of one kind, in row-major order."""
        ys, xs = np.nonzero(self._kinds == kind.value)
        return [(int(x), int(y)) for y, x in zip(ys, xs, strict=True)]

    @cached_property
    def free_mask(self) -> np.ndarray:
        """Boolean array ``[y, x]``: True on free floor."""
        return self._kinds == CellKind.FREE.value

    def neighbours(self, cell: Cell) -> Iterator[Cell]:
        """The on-grid 4-neighbours of a cell (any kind)."""
        x, y = cell
        for dx, dy in STEPS:
            nxt = (x + dx, y + dy)
            if self.contains(nxt):
                yield nxt

    def free_neighbours(self, cell: Cell) -> list[Cell]:
        """The free 4-neighbours of a cell."""
        return [n for n in self.neighbours(cell) if self.is_free(n)]

    def index(self, cell: Cell) -> int:
        """Row-major integer index of ``(x, y)``."""
        return cell[1] * self.width + cell[0]

    @cached_property
    def free_flat(self) -> tuple[bool, ...]:
        """Free-floor flag of every cell, by :meth:`index`."""
        return tuple(bool(v) for v in self.free_mask.ravel())

    @cached_property
    def neighbour_table(self) -> tuple[tuple[int, ...], ...]:
        """Indices of the non-obstacle 4-neighbours of every cell, by :meth:`index`."""
        h, w = self.height, self.width
        index = np.arange(h * w).reshape(h, w)
        open_cell = self._kinds != CellKind.OBSTACLE.value
        columns = []  # per step: the neighbour's index, or -1 (off the grid or an obstacle)
        for dx, dy in STEPS:
            target = np.full((h, w), -1)
            ys = slice(max(0, -dy), h - max(0, dy))
            xs = slice(max(0, -dx), w - max(0, dx))
            ny = slice(max(0, dy), h - max(0, -dy))
            nx = slice(max(0, dx), w - max(0, -dx))
            target[ys, xs] = np.where(open_cell[ny, nx], index[ny, nx], -1)
            columns.append(target.ravel().tolist())
        return tuple(tuple(n for n in row if n >= 0) for row in zip(*columns, strict=True))

    def distances_flat(self, source: Cell) -> list[int]:
        """:meth:`distances_from` as a flat list by :meth:`index` (the fast path for searches)."""
        start = self.index(source)
        free, neighbours = self.free_flat, self.neighbour_table
        dist = [UNREACHABLE] * (self.width * self.height)
        dist[start] = 0
        frontier, d = [start], 0
        while frontier:
            d += 1
            reached = []
            for cell in frontier:
                if cell != start and not free[cell]:
                    continue  # a service cell ends a path
                for n in neighbours[cell]:
                    if dist[n] == UNREACHABLE:
                        dist[n] = d
                        reached.append(n)
            frontier = reached
        return dist

    def distances_from(self, source: Cell) -> np.ndarray:
        """Shortest step counts ``[y, x]`` from ``source`` under the movement rule.

        Paths run over free cells; the source itself and the final cell may be service cells
        (storage, workstation), which are reached but never passed through. Unreachable cells and
        obstacles hold :data:`UNREACHABLE`.
        """
        flat = np.asarray(self.distances_flat(source), dtype=np.int64)
        return flat.reshape(self.height, self.width)

    def shortest_path(self, source: Cell, target: Cell) -> list[Cell] | None:
        """One shortest path ``[source, ..., target]`` under the movement rule, or None."""
        dist = self.distances_from(target)
        if dist[source[1], source[0]] == UNREACHABLE:
            return None
        path = [source]
        cell = source
        while cell != target:
            here = dist[cell[1], cell[0]]
            cell = next(
                n
                for n in self.neighbours(cell)
                if dist[n[1], n[0]] == here - 1 and (n == target or self.is_free(n))
            )
            path.append(cell)
        return path

    def render(self, marks: dict[Cell, str] | None = None) -> str:
        """The grid as text, with optional single-character marks over cells."""
        lines = [list(row) for row in self.rows]
        for (x, y), mark in (marks or {}).items():
            lines[y][x] = mark[0]
        return "\n".join("".join(line) for line in lines)
