"""Aisle labels: which 1-wide corridor each pod is reached from.

An *aisle cell* is a free cell squeezed between two non-free cells on opposite sides (storage,
workstation, obstacle or the grid edge): left and right for a vertical aisle, above and below for a
horizontal one. An aisle is a maximal straight run of aisle cells of one direction. A pod belongs to
an adjacent aisle; where it touches several, the longest wins (ties: the first label). Pods that
touch no aisle (they face open floor only) get no label.

Labels are ``L1, L2, ...`` numbered by the aisle's first cell in column-major order (x, then y), so
parallel vertical aisles are numbered left to right.
"""

from __future__ import annotations

from dataclasses import dataclass

from matec.grid import Cell, CellKind, Grid


@dataclass(frozen=True)
class Aisle:
    """A maximal straight 1-wide corridor."""

    label: str
    direction: str  # "vertical" or "horizontal"
    cells: tuple[Cell, ...]


def _blocked(grid: Grid, cell: Cell) -> bool:
    return not grid.is_free(cell)


def _aisle_direction(grid: Grid, cell: Cell) -> list[str]:
    x, y = cell
    directions = []
    if _blocked(grid, (x - 1, y)) and _blocked(grid, (x + 1, y)):
        directions.append("vertical")
    if _blocked(grid, (x, y - 1)) and _blocked(grid, (x, y + 1)):
        directions.append("horizontal")
    return directions


def find_aisles(grid: Grid) -> list[Aisle]:
    """All aisles of the grid, labelled in column-major order of their first cell."""
    runs: list[tuple[str, list[Cell]]] = []
    for direction, step in (("vertical", (0, 1)), ("horizontal", (1, 0))):
        members = {c for c in grid.cells(CellKind.FREE) if direction in _aisle_direction(grid, c)}
        for cell in sorted(members):
            before = (cell[0] - step[0], cell[1] - step[1])
            if before in members:
                continue  # not the first cell of its run
            run = [cell]
            nxt = (cell[0] + step[0], cell[1] + step[1])
            while nxt in members:
                run.append(nxt)
                nxt = (nxt[0] + step[0], nxt[1] + step[1])
            runs.append((direction, run))
    runs.sort(key=lambda r: (r[1][0], r[0]))
    return [Aisle(f"L{i}", d, tuple(cells)) for i, (d, cells) in enumerate(runs, start=1)]


def _block_is_tall(grid: Grid) -> dict[Cell, bool]:
    """For each storage cell: is its storage block at least as tall (y) as it is wide (x)?"""
    tall: dict[Cell, bool] = {}
    for seed in grid.cells(CellKind.STORAGE):
        if seed in tall:
            continue
        block, stack = {seed}, [seed]
        while stack:
            for n in grid.neighbours(stack.pop()):
                if n not in block and grid.kind(n) == CellKind.STORAGE:
                    block.add(n)
                    stack.append(n)
        xs = [c[0] for c in block]
        ys = [c[1] for c in block]
        is_tall = max(xs) - min(xs) <= max(ys) - min(ys)
        tall.update(dict.fromkeys(block, is_tall))
    return tall


def label_pods(grid: Grid) -> dict[Cell, str]:
    """Aisle label of every storage cell that touches an aisle.

    A pod is reached from the side of its block: a block at least as tall as wide is served from
    vertical aisles, a wider one from horizontal aisles. Among those aisles the longest wins (ties:
    the first label); a pod touching only aisles of the other direction takes the longest of those.
    """
    aisles = find_aisles(grid)
    order = {a.label: i for i, a in enumerate(aisles)}
    by_cell: dict[Cell, list[Aisle]] = {}
    for aisle in aisles:
        for cell in aisle.cells:
            by_cell.setdefault(cell, []).append(aisle)
    tall = _block_is_tall(grid)
    labels: dict[Cell, str] = {}
    for pod in grid.cells(CellKind.STORAGE):
        touching = [a for n in grid.neighbours(pod) for a in by_cell.get(n, [])]
        if touching:
            wanted = "vertical" if tall[pod] else "horizontal"
            best = min(touching, key=lambda a: (a.direction != wanted, -len(a.cells), order[a.label]))
            labels[pod] = best.label
    return labels
