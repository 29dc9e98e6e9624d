"""Benchmark warehouse maps -> matec instances: MovingAI ``.map`` files and RHCR's Kiva maps.

Reading goes in layers (file -> :class:`MapGrid` -> :class:`~matec.instance.Instance`):

* :func:`parse_movingai` reads ``type octile`` / ``height H`` / ``width W`` / ``map`` and H rows of
  W characters. ``.``, ``G`` and ``S`` are free; ``@`` (and the other blocked characters ``T``,
  ``O``, ``W``) are blocked.
* :func:`parse_kiva` reads RHCR's format: ``rows,cols``, then the number of endpoints, of robots
  and a time limit, then the grid: ``.`` free, ``@`` shelf, ``e`` endpoint (the free cell a shelf
  is served from), ``r`` robot home / station cell.

Conversion to matec cells: a shelf character (``@``) next to a free cell becomes a pod ``P``; every
other blocked cell becomes an obstacle ``#``; with ``border_as_obstacle`` (default) the map's
outermost ring is always ``#`` (MovingAI warehouses are walled with ``@``, and a wall is not a
shelf). Trees and out-of-bounds (``T``, ``O``) are never shelves.

:func:`map_instance` then adds workstations, AGV depots and tasks: given by the caller, or placed by
a rule seeded with a :class:`numpy.random.Generator` (see :func:`is_station_candidate` and
:func:`is_depot_candidate`). Any problem with a file raises :class:`~matec.errors.MatecInputError`
naming the file, the line and the field.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from matec.errors import MatecInputError
from matec.grid import UNREACHABLE, Cell, CellKind, Grid
from matec.instance import AGV, Instance, Parameters, Task, Workstation, check_grid_size

MOVINGAI_FREE = frozenset(".GS")
MOVINGAI_BLOCKED = frozenset("@OTW")
SHELF = "@"
KIVA_CHARS = frozenset(".@er")
_STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1))


@dataclass(frozen=True)
class MapGrid:
    """A converted map: the matec grid (no workstations yet) and where stations/depots may go."""

    name: str
    grid: Grid
    station_cells: tuple[Cell, ...] = ()  # preferred workstation cells (Kiva 'r'); empty: rule
    depot_cells: tuple[Cell, ...] = ()  # preferred depot cells (Kiva 'r'); empty: rule
    meta: dict[str, int] = field(default_factory=dict)


# ----- parsing ---------------------------------------------------------------------------------
def _read(path: str | Path) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise MatecInputError(str(path), f"cannot read file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise MatecInputError(str(path), "file is not UTF-8 text") from None


def _int_field(text: str, where: str, what: str) -> int:
    try:
        value = int(text.strip())
    except ValueError:
        raise MatecInputError(
            where, f"{what} must be a whole number, got {text.strip()!r}"
        ) from None
    if value < 0:
        raise MatecInputError(where, f"{what} must not be negative, got {value}")
    return value


def _grid_rows(
    lines: list[str], first: int, height: int, width: int, allowed: frozenset[str], source: str
) -> list[str]:
    """The ``height`` grid rows starting at line index ``first`` (0-based), checked."""
    body = lines[first:]
    while body and not body[-1].strip():
        body.pop()  # trailing blank lines
    if len(body) != height:
        raise MatecInputError(
            f"{source}:line {first + 1}", f"expected {height} grid rows, found {len(body)}"
        )
    for i, row in enumerate(body):
        where = f"{source}:line {first + i + 1}"
        if len(row) != width:
            raise MatecInputError(where, f"row has {len(row)} characters, expected {width}")
        bad = sorted(set(row) - allowed)
        if bad:
            raise MatecInputError(
                where, f"unknown map characters {bad}; allowed: {' '.join(sorted(allowed))}"
            )
    return body


def _convert(raw: list[str], free: frozenset[str], border_as_obstacle: bool) -> list[str]:
    """Map characters -> matec cells: shelves next to free cells become pods, the rest '#'."""
    height, width = len(raw), len(raw[0])

    def is_free(x: int, y: int) -> bool:
        return 0 <= x < width and 0 <= y < height and raw[y][x] in free

    rows = []
    for y, line in enumerate(raw):
        out = []
        for x, ch in enumerate(line):
            if ch in free:
                out.append(CellKind.FREE.value)
                continue
            border = x in (0, width - 1) or y in (0, height - 1)
            shelf = ch == SHELF and not (border and border_as_obstacle)
            beside_free = any(is_free(x + dx, y + dy) for dx, dy in _STEPS)
            out.append(CellKind.STORAGE.value if shelf and beside_free else CellKind.OBSTACLE.value)
        rows.append("".join(out))
    return rows


def parse_movingai(text: str, *, source: str = "map", border_as_obstacle: bool = True) -> MapGrid:
    """Parse the text of a MovingAI ``.map`` file."""
    lines = [line.rstrip("\r\n").rstrip() for line in text.splitlines()]
    header: dict[str, int] = {}
    i = 0
    while True:
        if i >= len(lines):
            raise MatecInputError(f"{source}:line {i + 1}", "missing 'map' line before the grid")
        line = lines[i].strip()
        where = f"{source}:line {i + 1}"
        i += 1
        if not line:
            continue
        key, _, value = line.partition(" ")
        if key == "map":
            break
        if key == "type":
            if value.strip() != "octile":
                raise MatecInputError(where, f"type must be 'octile', got {value.strip()!r}")
            header["type"] = 1
        elif key in ("height", "width"):
            header[key] = _int_field(value, where, key)
        elif set(line) <= MOVINGAI_FREE | MOVINGAI_BLOCKED:
            raise MatecInputError(where, "missing 'map' line before the grid")
        else:
            raise MatecInputError(
                where, f"unknown header field {key!r} (expected type, height, width, map)"
            )
    for key in ("type", "height", "width"):
        if key not in header:
            raise MatecInputError(f"{source}:header", f"'{key}' line is missing")
    height, width = header["height"], header["width"]
    if height == 0 or width == 0:
        raise MatecInputError(f"{source}:header", "height and width must be positive")
    check_grid_size(height, width, f"{source}:header")
    raw = _grid_rows(lines, i, height, width, MOVINGAI_FREE | MOVINGAI_BLOCKED, source)
    rows = _convert(raw, MOVINGAI_FREE, border_as_obstacle)
    return MapGrid(Path(source).stem, Grid(tuple(rows)), meta={"height": height, "width": width})


def parse_kiva(text: str, *, source: str = "map", border_as_obstacle: bool = True) -> MapGrid:
    """Parse the text of an RHCR Kiva map (``rows,cols``, endpoints, robots, time limit, grid)."""
    lines = [line.rstrip("\r\n").rstrip() for line in text.splitlines()]
    if len(lines) < 4:
        raise MatecInputError(
            f"{source}:line {len(lines) + 1}",
            "a Kiva map needs 'rows,cols', endpoints, robots, time limit lines",
        )
    size = lines[0].split(",")
    if len(size) != 2:
        raise MatecInputError(f"{source}:line 1", f"expected 'rows,cols', got {lines[0]!r}")
    height = _int_field(size[0], f"{source}:line 1", "rows")
    width = _int_field(size[1], f"{source}:line 1", "cols")
    if height == 0 or width == 0:
        raise MatecInputError(f"{source}:line 1", "rows and cols must be positive")
    check_grid_size(height, width, f"{source}:line 1")
    endpoints = _int_field(lines[1], f"{source}:line 2", "number of endpoints")
    robots = _int_field(lines[2], f"{source}:line 3", "number of robots")
    time_limit = _int_field(lines[3], f"{source}:line 4", "time limit")
    raw = _grid_rows(lines, 4, height, width, KIVA_CHARS, source)
    text_grid = "".join(raw)
    if text_grid.count("e") != endpoints:
        raise MatecInputError(
            f"{source}:line 2",
            f"header says {endpoints} endpoints, the grid has {text_grid.count('e')} 'e' cells",
        )
    homes = [(x, y) for y, row in enumerate(raw) for x, ch in enumerate(row) if ch == "r"]
    if len(homes) != robots:
        raise MatecInputError(
            f"{source}:line 3", f"header says {robots} robots, the grid has {len(homes)} 'r' cells"
        )
    rows = _convert(raw, frozenset(".er"), border_as_obstacle)
    return MapGrid(
        Path(source).stem,
        Grid(tuple(rows)),
        station_cells=tuple(homes),
        depot_cells=tuple(homes),
        meta={"endpoints": endpoints, "robots": robots, "time_limit": time_limit},
    )


def read_map(path: str | Path, *, border_as_obstacle: bool = True) -> MapGrid:
    """Read a MovingAI or a Kiva map, told apart by the first line (``type`` or ``rows,cols``)."""
    text = _read(path)
    first = next((line.strip() for line in text.splitlines() if line.strip()), "")
    parse = parse_movingai if first.startswith("type") else parse_kiva
    return parse(text, source=str(path), border_as_obstacle=border_as_obstacle)


# ----- placing stations, depots and tasks ------------------------------------------------------
_RING = ((-1, -1), (0, -1), (1, -1), (1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0))


def _keeps_neighbours_connected(grid: Grid, cell: Cell, blocked: set[Cell]) -> bool:
    """Blocking ``cell`` leaves its free 4-neighbours connected around it (a local cut test)."""
    x, y = cell

    def open_(c: Cell) -> bool:
        return grid.is_free(c) and c not in blocked

    free_ring = [open_((x + dx, y + dy)) for dx, dy in _RING]
    if not any(free_ring[i] for i in (1, 3, 5, 7)):
        return False  # no way in: a depot or station here would be unreachable
    if all(free_ring):
        return True
    start = free_ring.index(False)
    arcs_with_side, in_arc, has_side = 0, False, False
    for k in range(1, 9):  # walk once around the ring, ending on the blocked start cell
        i = (start + k) % 8
        if free_ring[i]:
            in_arc, has_side = True, has_side or i % 2 == 1
        else:
            arcs_with_side += in_arc and has_side
            in_arc, has_side = False, False
    return arcs_with_side <= 1


def _near(grid: Grid, cell: Cell, kind: CellKind) -> bool:
    return any(grid.kind(n) == kind for n in grid.neighbours(cell))


def _squeezed(grid: Grid, cell: Cell) -> bool:
    """True for a cell of a 1-wide corridor (non-free on two opposite sides)."""
    x, y = cell
    return (not grid.is_free((x - 1, y)) and not grid.is_free((x + 1, y))) or (
        not grid.is_free((x, y - 1)) and not grid.is_free((x, y + 1))
    )


def is_station_candidate(grid: Grid, cell: Cell) -> bool:
    """The station rule: a free cell against an outer wall or the grid edge, not next to a pod,
    not in a 1-wide corridor, and not a cut cell of the free floor."""
    x, y = cell
    if not grid.is_free(cell) or _near(grid, cell, CellKind.STORAGE) or _squeezed(grid, cell):
        return False
    against_wall = any(
        not grid.contains(n) or grid.kind(n) == CellKind.OBSTACLE
        for n in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1))
    )
    return against_wall and _keeps_neighbours_connected(grid, cell, set())


def is_depot_candidate(grid: Grid, cell: Cell) -> bool:
    """The depot rule: a free cell not next to a pod or a workstation, not in a 1-wide corridor
    (so never in an aisle), and not a cut cell of the free floor."""
    return (
        grid.is_free(cell)
        and not _near(grid, cell, CellKind.STORAGE)
        and not _near(grid, cell, CellKind.WORKSTATION)
        and not _squeezed(grid, cell)
        and _keeps_neighbours_connected(grid, cell, set())
    )


def station_candidates(grid: Grid) -> list[Cell]:
    """All cells the station rule accepts (row-major order)."""
    return [c for c in grid.cells(CellKind.FREE) if is_station_candidate(grid, c)]


def depot_candidates(grid: Grid) -> list[Cell]:
    """All cells the depot rule accepts (row-major order)."""
    return [c for c in grid.cells(CellKind.FREE) if is_depot_candidate(grid, c)]


def _pick(
    grid: Grid,
    pool: Sequence[Cell],
    count: int,
    rng: np.random.Generator,
    taken: set[Cell],
    what: str,
    accept=None,
) -> list[Cell]:
    """``count`` cells of ``pool`` in random order that ``accept`` (if given) takes, skipping any
    that would touch or cut off earlier picks; returned in row-major order."""
    picked: list[Cell] = []
    for i in rng.permutation(len(pool)):
        cell = pool[int(i)]
        if cell in taken or any(n in taken for n in grid.neighbours(cell)):
            continue
        if accept is not None and not accept(grid, cell):
            continue
        if not _keeps_neighbours_connected(grid, cell, taken):
            continue
        picked.append(cell)
        taken.add(cell)
        if len(picked) == count:
            return sorted(picked, key=lambda c: (c[1], c[0]))
    raise MatecInputError(what, f"found room for only {len(picked)} of {count} {what} on this map")


def _with_stations(grid: Grid, stations: Sequence[Cell]) -> Grid:
    rows = [list(r) for r in grid.rows]
    for i, (x, y) in enumerate(stations):
        where = f"workstations[{i}]"
        if not grid.contains((x, y)):
            raise MatecInputError(
                where, f"cell {[x, y]} is off the {grid.height}x{grid.width} (rows x columns) map"
            )
        if rows[y][x] != CellKind.FREE.value:
            raise MatecInputError(where, f"cell {[x, y]} is not a free cell of the map")
        rows[y][x] = CellKind.WORKSTATION.value
    return Grid(tuple("".join(r) for r in rows))


def _cell(value: Sequence[int]) -> Cell:
    """A cell from a user-given ``[x, y]`` pair."""
    x, y = value
    return (int(x), int(y))


def _reachable_pods(grid: Grid, start: Cell) -> list[Cell]:
    dist = grid.distances_from(start)
    return [p for p in grid.cells(CellKind.STORAGE) if dist[p[1], p[0]] != UNREACHABLE]


def map_instance(
    map_grid: MapGrid,
    *,
    n_tasks: int,
    n_agvs: int | None = None,
    n_workstations: int | None = None,
    workstations: Sequence[Cell] | None = None,
    agvs: Sequence[Cell] | None = None,
    seed: int = 0,
    name: str | None = None,
    parameters: Parameters | None = None,
) -> Instance:
    """An instance on a converted map.

    Workstation cells and depot cells are taken from ``workstations`` / ``agvs`` when given, else
    drawn with ``numpy.random.default_rng(seed)`` from the map's own station/depot cells (Kiva
    ``r`` cells) or, for maps without them, from :func:`is_station_candidate` /
    :func:`is_depot_candidate`. Tasks are ``n_tasks`` distinct pods drawn with the same generator
    among the pods reachable from the first depot, numbered in row-major order.
    """
    rng = np.random.default_rng(seed)
    grid = map_grid.grid
    taken: set[Cell] = set()
    if workstations is None:
        count = 2 if n_workstations is None else n_workstations
        if map_grid.station_cells:
            pool, accept = list(map_grid.station_cells), None
        else:
            pool, accept = grid.cells(CellKind.FREE), is_station_candidate
        workstations = _pick(grid, pool, count, rng, taken, "workstations", accept)
    else:
        taken.update(_cell(c) for c in workstations)
    grid = _with_stations(grid, [_cell(c) for c in workstations])
    if agvs is None:
        count = 3 if n_agvs is None else n_agvs
        if map_grid.depot_cells:
            pool, accept = [c for c in map_grid.depot_cells if grid.is_free(c)], None
        else:
            pool, accept = grid.cells(CellKind.FREE), is_depot_candidate
        agvs = _pick(grid, pool, count, rng, taken, "agvs", accept)
    starts = [_cell(c) for c in agvs]
    if not starts:
        raise MatecInputError("agvs", "at least one AGV is needed")
    if not grid.contains(starts[0]):
        raise MatecInputError("agvs[0].start", f"cell {list(starts[0])} is off the map")
    pods = _reachable_pods(grid, starts[0])
    if not 1 <= n_tasks <= len(pods):
        raise MatecInputError("tasks", f"need 1..{len(pods)} tasks on this map, got {n_tasks}")
    chosen = sorted(
        (pods[int(i)] for i in rng.choice(len(pods), n_tasks, replace=False)),
        key=lambda c: (c[1], c[0]),
    )
    return Instance(
        name=name or map_grid.name,
        description=f"Imported from the map {map_grid.name} (seed {seed}).",
        grid=grid,
        workstations=tuple(Workstation(f"W{i}", c) for i, c in enumerate(workstations, 1)),
        agvs=tuple(AGV(f"A{i}", c) for i, c in enumerate(starts, 1)),
        tasks=tuple(Task(f"K{i}", c) for i, c in enumerate(chosen, 1)),
        parameters=parameters or Parameters(),
    )


def read_movingai(path: str | Path, *, border_as_obstacle: bool = True, **options) -> Instance:
    """Read a MovingAI ``.map`` file into an instance (options as :func:`map_instance`)."""
    text = _read(path)
    return map_instance(
        parse_movingai(text, source=str(path), border_as_obstacle=border_as_obstacle), **options
    )


def read_kiva(path: str | Path, *, border_as_obstacle: bool = True, **options) -> Instance:
    """Read an RHCR Kiva map into an instance (options as :func:`map_instance`)."""
    text = _read(path)
    return map_instance(
        parse_kiva(text, source=str(path), border_as_obstacle=border_as_obstacle), **options
    )
