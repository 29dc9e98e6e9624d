"""The independent validator — the judge of every solver and planner.

:func:`validate_schedule` checks a schedule (:mod:`matec.schedule`) against the instance from first
principles (it shares no routing code with the solvers) and reports *every* violation with AGV,
second and cell; it also recomputes G1..G4 from the positions. Array fast paths check the common
valid case; the second-by-second checks run whenever they find something, so messages and their
order are those of the plain checks.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from collections import defaultdict
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from matec.display import number
from matec.grid import Cell, CellKind, Grid
from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES, Objectives
from matec.schedule import (
    EVENT_KINDS,
    OBJECTIVE_TOLERANCE,
    AGVRoute,
    Event,
    Schedule,
    agv_energy,
)


@dataclass(frozen=True)
class Violation:
    """One broken rule, located."""

    kind: str
    message: str
    agv: str | None = None
    t: int | None = None
    cell: Cell | None = None

    def __str__(self) -> str:
        where = ", ".join(
            part
            for part in (
                f"AGV {self.agv}" if self.agv else "",
                f"t={self.t}" if self.t is not None else "",
                f"cell {list(self.cell)}" if self.cell else "",
            )
            if part
        )
        return f"[{self.kind}] {where + ': ' if where else ''}{self.message}"


@dataclass
class ValidationReport:
    """What the validator found, and the objectives recomputed from the positions."""

    violations: list[Violation]
    objectives: Objectives
    agv_times: dict[str, int]
    agv_energies: dict[str, float]

    @property
    def ok(self) -> bool:
        """True when the schedule breaks no rule."""
        return not self.violations

    def kinds(self) -> set[str]:
        """The kinds of violation found."""
        return {v.kind for v in self.violations}

    def summary(self) -> str:
        """Human-readable verdict, one violation per line."""
        head = "valid" if self.ok else f"INVALID: {len(self.violations)} violation(s)"
        objs = "  ".join(f"{k}={number(v)}" for k, v in self.objectives.as_dict().items())
        return "\n".join([f"{head}; recomputed {objs}", *map(str, self.violations)])


# ----- the validator --------------------------------------------------------------------------
def _event_cell(event: Event, instance: Instance) -> Cell | None:
    if event.kind == "station":
        if event.station not in instance.workstation_index:
            return None
        return instance.workstation(event.station).cell
    if event.task not in instance.task_index:
        return None
    return instance.task(event.task).pod


COORDINATE_LIMIT = 2**20  # the array fast paths take cells with |x|, |y| below this


def _xy(route: AGVRoute) -> np.ndarray | None:
    """The positions as an integer array ``(seconds, 2)``, or None when they are not plain cells
    of moderate integers (then only the second-by-second checks judge them)."""
    try:
        xy = np.asarray(route.positions)
    except (TypeError, ValueError, OverflowError):
        return None
    if xy.ndim != 2 or xy.shape[1] != 2 or xy.dtype.kind not in "iu" or not len(xy):
        return None
    if not ((xy > -COORDINATE_LIMIT).all() and (xy < COORDINATE_LIMIT).all()):
        return None
    return xy.astype(np.int64)


@lru_cache(maxsize=16)
def _kind_masks(grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """Boolean arrays ``[y, x]``: not an obstacle; a storage or workstation cell."""
    kinds = np.array([list(row) for row in grid.rows])
    return (
        kinds != CellKind.OBSTACLE.value,
        (kinds == CellKind.STORAGE.value) | (kinds == CellKind.WORKSTATION.value),
    )


def _on_grid(xy: np.ndarray, grid: Grid) -> np.ndarray:
    return (xy[:, 0] >= 0) & (xy[:, 0] < grid.width) & (xy[:, 1] >= 0) & (xy[:, 1] < grid.height)


def _shape_clean(xy: np.ndarray, grid: Grid) -> bool:
    """True when every cell is on the grid and no obstacle, and every step is a move or a wait."""
    if not _on_grid(xy, grid).all():
        return False
    open_cell, _ = _kind_masks(grid)
    if not open_cell[xy[:, 1], xy[:, 0]].all():
        return False
    return bool((np.abs(np.diff(xy, axis=0)).sum(axis=1) <= 1).all())


def _service_seconds(route: AGVRoute, grid: Grid, xy: np.ndarray | None) -> list[int]:
    """The seconds the route spends on an on-grid storage or workstation cell, ascending (every
    second when there is no position array)."""
    if xy is None:
        return list(range(len(route.positions)))
    inside = _on_grid(xy, grid)
    _, service = _kind_masks(grid)
    on_service = np.zeros(len(xy), dtype=bool)
    on_service[inside] = service[xy[inside, 1], xy[inside, 0]]
    return np.flatnonzero(on_service).tolist()


def _between(seconds: list[int] | None, lo: int, hi: int) -> Any:
    """The seconds of ``seconds`` in ``lo .. hi`` (all of them when ``seconds`` is None)."""
    if seconds is None:
        return range(lo, hi + 1)
    return seconds[bisect_left(seconds, lo) : bisect_right(seconds, hi)]


def _check_route_shape(
    route: AGVRoute, instance: Instance, out: list[Violation], xy: np.ndarray | None = None
) -> None:
    """Start cell, cells on the grid, steps of one cell or waits."""
    grid = instance.grid
    if not route.positions:
        out.append(Violation("positions", "no positions", route.id))
        return
    start = instance.agv(route.id).start
    if route.positions[0] != start:
        out.append(
            Violation(
                "start",
                f"starts at {list(route.positions[0])}, depot is {list(start)}",
                route.id,
                0,
                route.positions[0],
            )
        )
    if xy is not None and _shape_clean(xy, grid):
        return
    for t, cell in enumerate(route.positions):
        if not grid.contains(cell):
            out.append(Violation("off_grid", "cell is off the grid", route.id, t, cell))
        elif grid.kind(cell) == CellKind.OBSTACLE:
            out.append(Violation("forbidden_cell", "obstacle cell", route.id, t, cell))
    for t in range(route.finish):
        (x0, y0), (x1, y1) = route.positions[t], route.positions[t + 1]
        if abs(x0 - x1) + abs(y0 - y1) > 1:
            out.append(
                Violation("teleport", f"jumps to {[x1, y1]} in one second", route.id, t, (x0, y0))
            )


def _check_events(
    route: AGVRoute, instance: Instance, out: list[Violation], seconds: list[int] | None = None
) -> dict[int, set[Cell]]:
    """Event order, dwells and service cells; returns the service cells allowed at each second
    (at each of ``seconds``, ascending, when given: the only ones asked about)."""
    p = instance.parameters
    dwell = {"lift": p.lift_time, "station": p.station_time, "release": p.release_time}
    expected = [(kind, task) for task in route.tasks for kind in EVENT_KINDS]
    got = [(e.kind, e.task) for e in route.events]
    if got != expected:
        out.append(
            Violation(
                "event_order",
                f"events {got} do not follow lift, station, release for "
                f"each task of {list(route.tasks)} in order",
                route.id,
            )
        )
    allowed: dict[int, set[Cell]] = defaultdict(set)
    previous_cell: Cell | None = None
    previous_end = 0
    last = route.finish
    for e in route.events:
        cell = _event_cell(e, instance)
        if cell is None:
            out.append(
                Violation(
                    "event",
                    f"{e.kind} event names unknown task/station {e.task}/{e.station}",
                    route.id,
                    e.t,
                )
            )
            continue
        if e.t < 0:
            out.append(
                Violation(
                    "event_time",
                    f"{e.kind} of {e.task} starts at negative second {e.t}",
                    route.id,
                    e.t,
                    cell,
                )
            )
            continue
        if e.t < previous_end:
            out.append(
                Violation(
                    "event_time",
                    f"{e.kind} of {e.task} starts at {e.t}, before the "
                    f"previous dwell ends at {previous_end}",
                    route.id,
                    e.t,
                    cell,
                )
            )
        ends = {cell} if previous_cell is None else {previous_cell, cell}
        for t in _between(seconds, previous_end, min(e.t, last)):
            allowed[t] |= ends
        end = e.t + dwell[e.kind]
        for t in range(e.t, end + 1):
            allowed[t].add(cell)
            if t > last:
                out.append(
                    Violation(
                        "dwell",
                        f"{e.kind} of {e.task} lasts past the route's end",
                        route.id,
                        t,
                        cell,
                    )
                )
                break
            if route.positions[t] != cell:
                out.append(
                    Violation(
                        "dwell",
                        f"{e.kind} of {e.task} needs the AGV at {list(cell)} for {dwell[e.kind]} s",
                        route.id,
                        t,
                        route.positions[t],
                    )
                )
        previous_cell, previous_end = cell, max(end, previous_end)
    for t in _between(seconds, previous_end, last):
        if previous_cell is not None:
            allowed[t].add(previous_cell)
    return allowed


def _check_service_cells(
    route: AGVRoute,
    instance: Instance,
    allowed: dict[int, set[Cell]],
    out: list[Violation],
    seconds: list[int] | None = None,
) -> None:
    """Storage and workstation cells only as the origin/destination of the current leg
    (checked at ``seconds`` when given: the seconds spent on such cells)."""
    grid = instance.grid
    for t in range(len(route.positions)) if seconds is None else seconds:
        cell = route.positions[t]
        if seconds is not None and cell in allowed.get(t, ()):
            continue  # the common case, decided without looking up the cell's kind
        if not grid.contains(cell):
            continue
        kind = grid.kind(cell)
        if kind in (CellKind.STORAGE, CellKind.WORKSTATION) and cell not in allowed.get(t, set()):
            what = "pod cell" if kind == CellKind.STORAGE else "workstation"
            out.append(
                Violation(
                    "forbidden_cell",
                    f"{what} entered outside its own leg (not the pod or station being served)",
                    route.id,
                    t,
                    cell,
                )
            )


def _check_finish(route: AGVRoute, instance: Instance, out: list[Violation]) -> None:
    """Return to depot, or end exactly at the last release."""
    p = instance.parameters
    start = instance.agv(route.id).start
    if p.return_to_depot:
        if route.positions and route.positions[-1] != start:
            out.append(
                Violation(
                    "return_to_depot",
                    f"ends at {list(route.positions[-1])}, not at its depot {list(start)}",
                    route.id,
                    route.finish,
                    route.positions[-1],
                )
            )
    elif route.events and route.events[-1].kind == "release":
        end = route.events[-1].t + p.release_time
        if route.finish != end:
            out.append(
                Violation(
                    "finish",
                    f"route ends at {route.finish}, last release ends at {end}",
                    route.id,
                    route.finish,
                )
            )


def _conflict_free(
    routes: list[AGVRoute], horizon: int, arrays: list[np.ndarray | None] | None
) -> bool:
    """True when arrays prove there is no vertex and no swap conflict (False: look closer)."""
    codes = np.empty((len(routes), horizon + 1), dtype=np.int64)
    for i, r in enumerate(routes):
        xy = _xy(r) if arrays is None else arrays[i]
        if xy is None:
            return False
        codes[i, : len(xy)] = xy[:, 0] * (4 * COORDINATE_LIMIT) + xy[:, 1]
        codes[i, len(xy) :] = codes[i, len(xy) - 1]
    ordered = np.sort(codes, axis=0)
    if (ordered[1:] == ordered[:-1]).any():
        return False
    here, there = codes[:, :-1], codes[:, 1:]
    for i in range(len(routes)):
        moving = here[i] != there[i]
        if ((here[i] == there) & (there[i] == here) & moving).any():
            return False
    return True


def _check_conflicts(
    routes: list[AGVRoute], out: list[Violation], arrays: list[np.ndarray | None] | None = None
) -> None:
    """Vertex and swap conflicts; finished AGVs keep occupying their last cell.

    ``arrays``: the routes' position arrays (:func:`_xy`), when the caller has them already.
    """
    if arrays is not None:
        arrays = [xy for r, xy in zip(routes, arrays, strict=True) if r.positions]
    routes = [r for r in routes if r.positions]
    horizon = max((r.finish for r in routes), default=0)
    if _conflict_free(routes, horizon, arrays):
        return

    def at(r: AGVRoute, t: int) -> Cell:
        return r.positions[min(t, r.finish)]

    for t in range(horizon + 1):
        occupants: dict[Cell, list[str]] = defaultdict(list)
        for r in routes:
            occupants[at(r, t)].append(r.id)
        for cell, ids in occupants.items():
            if len(ids) > 1:
                out.append(
                    Violation(
                        "vertex_conflict", f"AGVs {', '.join(ids)} share a cell", ids[0], t, cell
                    )
                )
        if t == horizon:
            break
        moves = {(at(r, t), at(r, t + 1)): r.id for r in routes if at(r, t) != at(r, t + 1)}
        for (u, v), agv in moves.items():
            other = moves.get((v, u))
            if other is not None and agv < other:
                out.append(
                    Violation(
                        "swap_conflict",
                        f"AGVs {agv} and {other} swap cells {list(u)} <-> {list(v)}",
                        agv,
                        t,
                        u,
                    )
                )


def _check_assignment(
    schedule: Schedule, instance: Instance, out: list[Violation]
) -> list[AGVRoute]:
    """Every instance AGV exactly once, every task exactly once; returns the known routes."""
    if schedule.instance and schedule.instance != instance.name:
        out.append(
            Violation("instance", f"schedule is for {schedule.instance!r}, not {instance.name!r}")
        )
    known: list[AGVRoute] = []
    ids = [r.id for r in schedule.agvs]
    for r in schedule.agvs:
        if r.id not in instance.agv_index:
            out.append(Violation("unknown_agv", f"unknown AGV id {r.id!r}", r.id))
        elif all(r.id != k.id for k in known):
            known.append(r)  # a repeated AGV is reported below and judged by its first route
    for a in instance.agvs:
        if ids.count(a.id) != 1:
            out.append(
                Violation("agv_count", f"AGV appears {ids.count(a.id)} times (must be once)", a.id)
            )
    served: dict[str, list[str]] = defaultdict(list)
    for r in known:
        for k in r.tasks:
            served[k].append(r.id)
            if k not in instance.task_index:
                out.append(Violation("unknown_task", f"unknown task id {k!r}", r.id))
    for task in instance.tasks:
        if len(served[task.id]) != 1:
            out.append(
                Violation(
                    "task_count",
                    f"task {task.id} served {len(served[task.id])} times (must be exactly once)",
                )
            )
    for r in known:
        if r.tasks:
            continue
        if not instance.parameters.allow_idle_agvs:
            out.append(Violation("idle_agv", "AGV has no task but idle AGVs are not allowed", r.id))
        elif len(r.positions) > 1:
            out.append(
                Violation("idle_moved", "an idle AGV stays parked at its depot (finish 0)", r.id)
            )
    return known


def validate_schedule(schedule: Schedule, instance: Instance) -> ValidationReport:
    """Check every rule of PROBLEM.md; report all violations and the recomputed objectives."""
    out: list[Violation] = []
    routes = _check_assignment(schedule, instance, out)
    arrays = [_xy(r) for r in routes]
    for r, xy in zip(routes, arrays, strict=True):
        _check_route_shape(r, instance, out, xy)
        if not r.positions:
            continue
        seconds = _service_seconds(r, instance.grid, xy)
        allowed = _check_events(r, instance, out, seconds)
        _check_service_cells(r, instance, allowed, out, seconds)
        _check_finish(r, instance, out)
    _check_conflicts(routes, out, arrays)
    valid_routes = [r for r in routes if r.positions]
    times = {r.id: r.finish for r in valid_routes}
    energies = {r.id: agv_energy(r, instance) for r in valid_routes}
    objectives = Objectives.from_agvs(list(times.values()), list(energies.values()))
    if schedule.objectives is not None:
        for name, stated, real in zip(
            OBJECTIVE_NAMES, schedule.objectives.as_tuple(), objectives.as_tuple(), strict=True
        ):
            if not abs(stated - real) <= OBJECTIVE_TOLERANCE * max(1.0, abs(real)):  # NaN too
                out.append(
                    Violation(
                        "objective", f"{name} stated {number(stated)}, recomputed {number(real)}"
                    )
                )
    return ValidationReport(out, objectives, times, energies)
