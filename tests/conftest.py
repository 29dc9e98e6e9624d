"""Shared fixtures: the shipped instances and a simple route builder for hand-made schedules."""

from __future__ import annotations

from pathlib import Path

import pytest

from matec.grid import Cell
from matec.instance import Instance, load_instance
from matec.schedule import AGVRoute, Event

ROOT = Path(__file__).resolve().parents[1]
INSTANCES = ROOT / "instances"
SHARED_MAPS = ROOT.parent / "shared" / "maps"


@pytest.fixture(scope="session")
def tiny() -> Instance:
    """6x6, 3 tasks, 2 AGVs: small enough for the free-assignment MILP."""
    return load_instance(INSTANCES / "tiny-6x6-3t-2a.json")


@pytest.fixture(scope="session")
def reference() -> Instance:
    """The paper's 10x10 case: 5 tasks, 3 AGVs, 720 scenarios."""
    return load_instance(INSTANCES / "paper-10x10-5t-3a.json")


def walk(instance: Instance, start: Cell, goal: Cell) -> list[Cell]:
    """Shortest path under the movement rule, without the start cell."""
    path = instance.grid.shortest_path(start, goal)
    assert path is not None, f"{goal} unreachable from {start}"
    return path[1:]


def straight_route(
    instance: Instance, agv_id: str, tasks: tuple[str, ...], delay: int = 0
) -> AGVRoute:
    """Shortest-path route through the tasks (nearest-by-list workstation W1), no collision care.

    Test helper written independently of the solvers: ``delay`` seconds of waiting at the depot.
    """
    p = instance.parameters
    here = instance.agv(agv_id).start
    positions = [here] * (delay + 1)
    events: list[Event] = []
    station = instance.workstations[0]
    for task_id in tasks:
        pod = instance.task(task_id).pod
        for kind, target, dwell in (
            ("lift", pod, p.lift_time),
            ("station", station.cell, p.station_time),
            ("release", pod, p.release_time),
        ):
            positions += walk(instance, positions[-1], target)
            events.append(
                Event(len(positions) - 1, kind, task_id, station.id if kind == "station" else None)
            )
            positions += [target] * dwell
    if p.return_to_depot and tasks:
        positions += walk(instance, positions[-1], here)
    return AGVRoute(agv_id, tuple(tasks), positions, events)
