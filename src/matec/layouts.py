"""Parallel-aisle warehouse layouts: the paper's 21 m x 47 m RMFS and the 10 m x 10 m case.

A layout is a rectangle of *storage blocks* (``block_depth`` pods across the aisles x
``block_length`` pods along them) separated by 1-wide *aisles* (between blocks side by side) and
*cross-aisles* (between blocks in a line), surrounded by free *margins*. One margin holds the
*station line*: workstations ``station_offset`` cells beyond the outermost pods, each in line with
a pod column so that its distance to the nearest pod is exactly ``station_offset``. The opposite
margin is the depot side. See docs/layouts.md for how the paper's dimensions are read.

Everything is expressed in the final grid frame: ``aisle_direction="horizontal"`` means aisles run
along x (blocks are wider than tall), ``"vertical"`` along y.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from matec.aisles import label_pods
from matec.errors import MatecInputError
from matec.grid import Cell, CellKind, Grid
from matec.instance import AGV, Instance, Parameters, Task, Workstation

SIDES = ("top", "bottom", "left", "right")
OPPOSITE = {"top": "bottom", "bottom": "top", "left": "right", "right": "left"}


def _nearest(positions: list[int], wanted: int) -> int:
    """The position closest to ``wanted`` (the smaller one on a tie)."""
    return min(positions, key=lambda p: (abs(p - wanted), p))


@dataclass(frozen=True)
class Margins:
    """Free cells around the storage area (top, bottom, left, right)."""

    top: int = 0
    bottom: int = 0
    left: int = 0
    right: int = 0

    def of(self, side: str) -> int:
        """The margin of one side."""
        return int(getattr(self, side))


@dataclass(frozen=True)
class ParallelAisleLayout:
    """Parameters of a parallel-aisle layout (defaults: the paper's 21 m x 47 m warehouse)."""

    aisle_direction: str = "horizontal"
    block_depth: int = 2  # pods across the aisles (each pod touches one aisle when 2)
    block_length: int = 7  # pods along the aisles
    blocks_across: int = 6  # blocks side by side, an aisle between two of them
    blocks_along: int = 5  # blocks in a line, a cross-aisle between two of them
    aisle_width: int = 1
    cross_aisle_width: int = 3
    margins: Margins = field(default_factory=lambda: Margins(top=2, bottom=2))
    station_side: str = "bottom"
    station_offset: int = 2  # cells from the station line to the nearest pod
    workstations: int | tuple[int, ...] = 3  # a count (spread evenly) or positions along the line
    depot_line: int = 0  # cells from the outer edge of the depot side to the depot line

    def __post_init__(self) -> None:
        self._check()

    def _check(self) -> None:
        if self.aisle_direction not in ("horizontal", "vertical"):
            raise MatecInputError("aisle_direction", "must be 'horizontal' or 'vertical'")
        for name in (
            "block_depth",
            "block_length",
            "blocks_across",
            "blocks_along",
            "aisle_width",
            "cross_aisle_width",
            "station_offset",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise MatecInputError(name, f"must be a whole number >= 1, got {value!r}")
        if self.station_offset < 2:
            raise MatecInputError(
                "station_offset",
                "must be >= 2: the workstation line needs a free lane between it and the pods",
            )
        for side in SIDES:
            if self.margins.of(side) < 0:
                raise MatecInputError(f"margins.{side}", "must be >= 0")
        if self.station_side not in SIDES:
            raise MatecInputError("station_side", f"must be one of {list(SIDES)}")
        if self.margins.of(self.station_side) < self.station_offset:
            raise MatecInputError(
                f"margins.{self.station_side}",
                f"must be at least station_offset={self.station_offset} to hold the station line",
            )
        depot_margin = self.margins.of(OPPOSITE[self.station_side])
        if not 0 <= self.depot_line < max(depot_margin, 1):
            raise MatecInputError(
                "depot_line", f"must lie inside the depot margin ({depot_margin})"
            )
        if isinstance(self.workstations, int) and self.workstations < 1:
            raise MatecInputError("workstations", "at least one workstation is needed")

    # ----- sizes ----------------------------------------------------------------------------
    @property
    def _across(self) -> int:
        """Extent of the storage area across the aisles."""
        return self.blocks_across * self.block_depth + (self.blocks_across - 1) * self.aisle_width

    @property
    def _along(self) -> int:
        """Extent of the storage area along the aisles."""
        return (
            self.blocks_along * self.block_length + (self.blocks_along - 1) * self.cross_aisle_width
        )

    @property
    def width(self) -> int:
        """Number of columns (x)."""
        inner = self._along if self.aisle_direction == "horizontal" else self._across
        return self.margins.left + inner + self.margins.right

    @property
    def height(self) -> int:
        """Number of rows (y)."""
        inner = self._across if self.aisle_direction == "horizontal" else self._along
        return self.margins.top + inner + self.margins.bottom

    @property
    def n_pods(self) -> int:
        """Number of storage cells."""
        return self.blocks_across * self.blocks_along * self.block_depth * self.block_length

    # ----- cells ----------------------------------------------------------------------------
    def _starts(self, count: int, size: int, gap: int) -> list[int]:
        return [i * (size + gap) for i in range(count)]

    def block_origins(self) -> list[Cell]:
        """Top-left cell of every storage block, row-major."""
        across = self._starts(self.blocks_across, self.block_depth, self.aisle_width)
        along = self._starts(self.blocks_along, self.block_length, self.cross_aisle_width)
        m = self.margins
        if self.aisle_direction == "horizontal":
            return [(m.left + x, m.top + y) for y in across for x in along]
        return [(m.left + x, m.top + y) for y in along for x in across]

    def block_size(self) -> tuple[int, int]:
        """(width, height) of one storage block in grid cells."""
        if self.aisle_direction == "horizontal":
            return (self.block_length, self.block_depth)
        return (self.block_depth, self.block_length)

    def pod_cells(self) -> list[Cell]:
        """Every storage cell, row-major."""
        w, h = self.block_size()
        cells = {
            (x0 + dx, y0 + dy)
            for x0, y0 in self.block_origins()
            for dx in range(w)
            for dy in range(h)
        }
        return sorted(cells, key=lambda c: (c[1], c[0]))

    def _line(self, side: str, distance: int) -> tuple[str, int]:
        """('row'|'col', index) of the line ``distance`` cells beyond the pods on ``side``."""
        m = self.margins
        if side == "top":
            return "row", m.top - distance
        if side == "bottom":
            return "row", self.height - m.bottom - 1 + distance
        if side == "left":
            return "col", m.left - distance
        return "col", self.width - m.right - 1 + distance

    def _line_cells(self, kind: str, index: int, positions: Sequence[int]) -> list[Cell]:
        return [(p, index) if kind == "row" else (index, p) for p in positions]

    def _pod_positions_along_line(self, kind: str) -> list[int]:
        """Coordinates along a row (x) or column (y) that lie in line with a pod."""
        pods = self.pod_cells()
        return sorted({c[0] for c in pods} if kind == "row" else {c[1] for c in pods})

    def workstation_cells(self) -> list[Cell]:
        """The workstation cells on the station line (in order along it)."""
        kind, index = self._line(self.station_side, self.station_offset)
        length = self.width if kind == "row" else self.height
        if isinstance(self.workstations, int):
            in_line = self._pod_positions_along_line(kind)
            wanted = [int((i + 0.5) * length / self.workstations) for i in range(self.workstations)]
            positions = [_nearest(in_line, w) for w in wanted]
            if len(set(positions)) != len(positions):
                raise MatecInputError("workstations", "too many workstations for the station line")
        else:
            positions = list(self.workstations)
            for p in positions:
                if not 0 <= p < length:
                    raise MatecInputError("workstations", f"position {p} is off the station line")
        return self._line_cells(kind, index, positions)

    def depot_cells(self, count: int) -> list[Cell]:
        """``count`` depot cells spread evenly along the depot line (opposite the stations).

        The depot line lies in the margin on the far side from the stations, so parked or finished
        AGVs never stand in an aisle or a cross-aisle.
        """
        side = OPPOSITE[self.station_side]
        margin = self.margins.of(side)
        if margin == 0:
            raise MatecInputError(f"margins.{side}", "the depot side needs a margin for depots")
        kind, index = self._line(side, margin - self.depot_line)
        length = self.width if kind == "row" else self.height
        if not 1 <= count <= length:
            raise MatecInputError("agvs", f"{count} depots do not fit on a line of {length} cells")
        positions = [int((i + 0.5) * length / count) for i in range(count)]
        return self._line_cells(kind, index, positions)

    def grid(self) -> Grid:
        """The grid: storage blocks, workstations, everything else free."""
        rows = [["."] * self.width for _ in range(self.height)]
        for x, y in self.pod_cells():
            rows[y][x] = CellKind.STORAGE.value
        for x, y in self.workstation_cells():
            rows[y][x] = CellKind.WORKSTATION.value
        return Grid(tuple("".join(r) for r in rows))

    def aisle_labels(self) -> dict[Cell, str]:
        """Aisle label of every pod (:func:`matec.aisles.label_pods` on the grid)."""
        return label_pods(self.grid())


def paper_layout(**changes: object) -> ParallelAisleLayout:
    """The paper's RMFS: 21 rows x 47 columns (see docs/layouts.md), optionally modified."""
    return ParallelAisleLayout(**changes)  # type: ignore[arg-type]


def small_layout(**changes: object) -> ParallelAisleLayout:
    """The 10 m x 10 m case: 3 x 2 blocks of 2 x 3 pods, vertical aisles, two workstations.

    Reproduces the grid of ``instances/paper-10x10-5t-3a.json`` exactly.
    """
    params: dict[str, object] = dict(
        aisle_direction="vertical",
        block_depth=2,
        block_length=3,
        blocks_across=3,
        blocks_along=2,
        aisle_width=1,
        cross_aisle_width=1,
        margins=Margins(top=1, bottom=2, left=1, right=1),
        station_side="bottom",
        station_offset=2,
        workstations=2,
    )
    params.update(changes)
    return ParallelAisleLayout(**params)  # type: ignore[arg-type]


# ----- instances on a layout -------------------------------------------------------------------
def spread_pods(layout: ParallelAisleLayout, count: int, rng: np.random.Generator) -> list[Cell]:
    """``count`` distinct pods spread over the blocks: round-robin over the blocks in a fresh random
    order each round, a random pod of the block each time. Any two blocks' task counts differ by
    at most one, and a longer draw with the same generator state extends a shorter one.
    """
    if not 1 <= count <= layout.n_pods:
        raise MatecInputError("tasks", f"need 1..{layout.n_pods} tasks, got {count}")
    w, h = layout.block_size()
    blocks = [
        [(x0 + dx, y0 + dy) for dy in range(h) for dx in range(w)]
        for x0, y0 in layout.block_origins()
    ]
    shuffled = [[block[i] for i in rng.permutation(len(block))] for block in blocks]
    picks: list[Cell] = []
    for round_ in range(w * h):
        for b in rng.permutation(len(blocks)):
            picks.append(shuffled[int(b)][round_])
            if len(picks) == count:
                return picks
    return picks  # pragma: no cover - count <= n_pods ends the loop above


def layout_instance(
    layout: ParallelAisleLayout,
    *,
    name: str,
    n_tasks: int,
    n_agvs: int,
    seed: int,
    parameters: Parameters | None = None,
    description: str = "",
) -> Instance:
    """An instance on a layout: depots spread along the depot line, tasks spread by ``seed``."""
    rng = np.random.default_rng(seed)
    grid = layout.grid()
    stations = [Workstation(f"W{i}", c) for i, c in enumerate(layout.workstation_cells(), 1)]
    agvs = [AGV(f"A{i}", c) for i, c in enumerate(layout.depot_cells(n_agvs), 1)]
    tasks = [Task(f"K{i}", c) for i, c in enumerate(spread_pods(layout, n_tasks, rng), 1)]
    return Instance(
        name=name,
        grid=grid,
        workstations=tuple(stations),
        agvs=tuple(agvs),
        tasks=tuple(tasks),
        parameters=parameters or Parameters(),
        description=description,
    )
