"""Aisle labels: which 1-wide corridor each pod is reached from.

An *aisle* is a maximal straight run of *lane cells* of one direction. A free cell is a lane cell
of a direction (``vertical`` = the corridor runs along y, ``horizontal`` = along x) when

* it is squeezed between two non-free cells on the two perpendicular sides (storage,
  workstation, obstacle or the grid edge): a 1-wide corridor, or
* one perpendicular side is a storage cell whose block runs in that direction (a block taller
  than wide is served from vertical aisles, a wider one from horizontal aisles; squares count as
  tall): the outermost aisle of a warehouse, open on its far side (e.g. towards a depot row).

``Aisle.enclosed`` tells the two apart: True when every cell is walled in on both sides (an AGV
meeting another head-on there cannot step aside).

A pod belongs to an adjacent aisle of its block's direction; among several, the longest wins
(ties: the lower label). A pod touching only aisles of the other direction takes the longest of
those; pods that touch no aisle (they face open floor only) get no label.

Numbering: the aisles that serve pods come first, ``L1, L2, ...``, in reading order across the
aisles (vertical aisles left to right, then top to bottom; horizontal aisles top to bottom, then
left to right; the direction serving more pods first); the other corridors (1-wide cross-aisle
stretches) follow in the same order. So the storage aisles of a parallel-aisle layout are
numbered without gaps.
"""

from __future__ import annotations

from dataclasses import dataclass

from matec.grid import Cell, CellKind, Grid

VERTICAL = "vertical"
HORIZONTAL = "horizontal"
_SIDES = {VERTICAL: ((-1, 0), (1, 0)), HORIZONTAL: ((0, -1), (0, 1))}
_STEP = {VERTICAL: (0, 1), HORIZONTAL: (1, 0)}


@dataclass(frozen=True)
class Aisle:
    """A maximal straight 1-wide corridor."""

    label: str
    direction: str  # "vertical" or "horizontal"
    cells: tuple[Cell, ...]
    serves_pods: bool = True  # False for corridors no pod is labelled with (cross-aisle stretches)
    enclosed: bool = True  # True when non-free on both sides all along (no way to step aside)


def storage_blocks(grid: Grid) -> list[set[Cell]]:
    """The 4-connected groups of storage cells, in row-major order of their first cell."""
    seen: set[Cell] = set()
    blocks: list[set[Cell]] = []
    for seed in grid.cells(CellKind.STORAGE):
        if seed in seen:
            continue
        block, stack = {seed}, [seed]
        while stack:
            for n in grid.neighbours(stack.pop()):
                if n not in block and grid.kind(n) == CellKind.STORAGE:
                    block.add(n)
                    stack.append(n)
        seen |= block
        blocks.append(block)
    return blocks


def _block_direction(grid: Grid) -> dict[Cell, str]:
    """For each storage cell: the direction of the aisles serving its block."""
    direction: dict[Cell, str] = {}
    for block in storage_blocks(grid):
        xs = [c[0] for c in block]
        ys = [c[1] for c in block]
        tall = max(xs) - min(xs) <= max(ys) - min(ys)
        direction.update(dict.fromkeys(block, VERTICAL if tall else HORIZONTAL))
    return direction


def _squeezed(grid: Grid, cell: Cell, direction: str) -> bool:
    x, y = cell
    return all(not grid.is_free((x + dx, y + dy)) for dx, dy in _SIDES[direction])


def _is_lane_cell(grid: Grid, cell: Cell, direction: str, block_dir: dict[Cell, str]) -> bool:
    if _squeezed(grid, cell, direction):
        return True
    x, y = cell
    return any(block_dir.get((x + dx, y + dy)) == direction for dx, dy in _SIDES[direction])


def _runs(grid: Grid, block_dir: dict[Cell, str]) -> list[tuple[str, tuple[Cell, ...]]]:
    """Maximal straight runs of lane cells, per direction."""
    runs: list[tuple[str, tuple[Cell, ...]]] = []
    free = grid.cells(CellKind.FREE)
    for direction, (sx, sy) in _STEP.items():
        members = {c for c in free if _is_lane_cell(grid, c, direction, block_dir)}
        for cell in sorted(members):
            if (cell[0] - sx, cell[1] - sy) in members:
                continue  # not the first cell of its run
            run = [cell]
            nxt = (cell[0] + sx, cell[1] + sy)
            while nxt in members:
                run.append(nxt)
                nxt = (nxt[0] + sx, nxt[1] + sy)
            runs.append((direction, tuple(run)))
    return runs


def _assign(
    grid: Grid, runs: list[tuple[str, tuple[Cell, ...]]], block_dir: dict[Cell, str]
) -> dict[Cell, int]:
    """Pod -> index into ``runs`` of the aisle it is reached from."""
    by_cell: dict[Cell, list[int]] = {}
    for i, (_, cells) in enumerate(runs):
        for cell in cells:
            by_cell.setdefault(cell, []).append(i)
    rank = {i: _reading_key(runs[i]) for i in range(len(runs))}
    chosen: dict[Cell, int] = {}
    for pod in grid.cells(CellKind.STORAGE):
        touching = [i for n in grid.neighbours(pod) for i in by_cell.get(n, [])]
        if touching:
            wanted = block_dir[pod]
            chosen[pod] = min(
                touching, key=lambda i: (runs[i][0] != wanted, -len(runs[i][1]), rank[i])
            )
    return chosen


def _reading_key(run: tuple[str, tuple[Cell, ...]]) -> tuple[int, int]:
    direction, cells = run
    x, y = cells[0]
    return (x, y) if direction == VERTICAL else (y, x)


def _analyse(grid: Grid) -> tuple[list[Aisle], dict[Cell, str]]:
    block_dir = _block_direction(grid)
    runs = _runs(grid, block_dir)
    chosen = _assign(grid, runs, block_dir)
    served = set(chosen.values())
    pods_per_direction = {VERTICAL: 0, HORIZONTAL: 0}
    for i in chosen.values():
        pods_per_direction[runs[i][0]] += 1
    first = max((VERTICAL, HORIZONTAL), key=lambda d: (pods_per_direction[d], d == VERTICAL))
    order = sorted(
        range(len(runs)),
        key=lambda i: (i not in served, runs[i][0] != first, _reading_key(runs[i])),
    )
    label = {i: f"L{n}" for n, i in enumerate(order, start=1)}
    aisles = [
        Aisle(
            label[i],
            runs[i][0],
            runs[i][1],
            i in served,
            all(_squeezed(grid, c, runs[i][0]) for c in runs[i][1]),
        )
        for i in order
    ]
    return aisles, {pod: label[i] for pod, i in chosen.items()}


def find_aisles(grid: Grid) -> list[Aisle]:
    """All aisles of the grid in label order (pod-serving aisles first, then other corridors)."""
    return _analyse(grid)[0]


def label_pods(grid: Grid) -> dict[Cell, str]:
    """Aisle label of every storage cell that touches an aisle (see the module docstring)."""
    return _analyse(grid)[1]


def aisle_of_cells(grid: Grid) -> dict[Cell, str]:
    """Label of the aisle each lane cell belongs to (the first, if it lies in two)."""
    where: dict[Cell, str] = {}
    for aisle in find_aisles(grid):
        for cell in aisle.cells:
            where.setdefault(cell, aisle.label)
    return where
