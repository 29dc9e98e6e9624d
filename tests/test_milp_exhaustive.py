"""Optimality of both MILP formulations checked by an exhaustive search over joint AGV moves.

The search below is written from PROBLEM.md alone (it shares no code with the MILPs, the travel
graph or the validator): a joint state holds, per AGV, its cell, the leg it is on, the seconds of
service dwell still to go and whether it has finished. Every second each AGV waits, moves to a
neighbour its leg allows (free cells plus the leg's two end cells), starts the service dwell at
the leg's destination, or — on its last leg, at the end cell — finishes. Vertex and swap conflicts
are forbidden; finished AGVs keep their cell. Dijkstra on the joint states with the cost of a
second (1 per running AGV for G1; its loaded / unloaded rate for G3) gives the true optimum,
independent of any horizon; the path it finds is also replayed through the validator.
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass

import pytest

from matec.grid import Cell, Grid
from matec.instance import Instance
from matec.milp.solve import solve_scenario
from matec.scenario import Scenario
from matec.schedule import AGVRoute, Event, Schedule
from matec.search.generate import make_instance
from matec.validator import validate_schedule

pytestmark = pytest.mark.solver


@dataclass(frozen=True)
class Leg:
    """Travel from ``origin`` to ``destination``, then ``dwell`` seconds of service there."""

    origin: Cell
    destination: Cell
    dwell: int
    loaded: bool  # load status while travelling
    dwell_loaded: bool  # load status during the dwell
    event: tuple[str, str, str | None] | None  # (kind, task, station) of the dwell


def legs_of(instance: Instance, agv: str, tasks: tuple[str, ...]) -> list[Leg]:
    """The legs of PROBLEM.md for one AGV (single-workstation instances only)."""
    p = instance.parameters
    (station,) = instance.workstations
    here = instance.agv(agv).start
    legs = []
    for k in tasks:
        pod = instance.task(k).pod
        legs += [
            Leg(here, pod, p.lift_time, False, False, ("lift", k, None)),
            Leg(pod, station.cell, p.station_time, True, True, ("station", k, station.id)),
            Leg(station.cell, pod, p.release_time, True, True, ("release", k, None)),
        ]
        here = pod
    if p.return_to_depot and tasks:
        legs.append(Leg(here, instance.agv(agv).start, 0, False, False, None))
    return legs


# local state: (cell, leg index, dwell seconds left, finished)
Local = tuple[Cell, int, int, bool]


def local_options(
    grid: Grid, legs: list[Leg], state: Local, return_home: bool
) -> list[tuple[Local, bool | None, tuple | None]]:
    """``(next state, load status during this second or None if finished, event started)``."""
    cell, i, left, done = state
    if done:
        return [(state, None, None)]
    if left > 0:  # inside a dwell: stay; the leg ends when the dwell does
        return [
            (_after_dwell(cell, i, left - 1, len(legs), return_home), legs[i].dwell_loaded, None)
        ]
    if i == len(legs):  # an AGV without tasks (idle) has finished at its depot
        return [((cell, i, 0, True), None, None)]
    leg = legs[i]
    options: list[tuple[Local, bool | None, tuple | None]] = []
    if cell == leg.destination and leg.dwell > 0:
        options.append(
            (
                _after_dwell(cell, i, leg.dwell - 1, len(legs), return_home),
                leg.dwell_loaded,
                leg.event,
            )
        )
    x, y = cell
    for nxt in ((x, y), (x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
        if not grid.contains(nxt):
            continue
        allowed = grid.is_free(nxt) or nxt in (leg.origin, leg.destination)
        if allowed:
            options.append(((nxt, i, 0, False), leg.loaded, None))
            if nxt == leg.destination and leg.dwell == 0 and i == len(legs) - 1:
                options.append(((nxt, i, 0, True), leg.loaded, None))  # home: finish on arrival
    return options


def _after_dwell(cell: Cell, i: int, left: int, n_legs: int, return_home: bool) -> Local:
    if left > 0:
        return (cell, i, left, False)
    if i + 1 == n_legs and not return_home:
        return (cell, i + 1, 0, True)  # no return: finished at the end of the last release
    return (cell, i + 1, 0, False)


def exhaustive_optimum(
    instance: Instance, scenario: Scenario, objective: str
) -> tuple[float, Schedule]:
    """The optimum of G1 or G3 (per_second) over all joint move sequences, and a schedule."""
    p = instance.parameters
    grid = instance.grid
    agvs = [a.id for a in instance.agvs]
    legs = {a: legs_of(instance, a, scenario.tasks_of(a)) for a in agvs}

    def rate(status: bool | None) -> float:
        if status is None:
            return 0.0
        if objective == "G1":
            return 1.0
        return p.energy_loaded if status else p.energy_unloaded

    start = tuple((instance.agv(a).start, 0, 0, not legs[a]) for a in agvs)
    best = {start: 0.0}
    parent: dict = {start: None}
    queue = [(0.0, 0, start)]
    counter = itertools.count(1)
    while queue:
        cost, _, state = heapq.heappop(queue)
        if cost > best[state]:
            continue
        if all(local[3] for local in state):
            return cost, _replay(instance, scenario, parent, state)
        per_agv = [
            local_options(grid, legs[a], s, p.return_to_depot)
            for a, s in zip(agvs, state, strict=True)
        ]
        for combo in itertools.product(*per_agv):
            cells = [nxt[0] for nxt, _, _ in combo]
            if len(set(cells)) < len(cells):
                continue  # vertex conflict
            moves = {
                (s[0], nxt[0])
                for s, (nxt, _, _) in zip(state, combo, strict=True)
                if s[0] != nxt[0]
            }
            if any((v, u) in moves for u, v in moves):
                continue  # swap conflict
            nxt_state = tuple(nxt for nxt, _, _ in combo)
            new_cost = cost + sum(rate(status) for _, status, _ in combo)
            if new_cost < best.get(nxt_state, float("inf")):
                best[nxt_state] = new_cost
                parent[nxt_state] = (state, tuple(event for _, _, event in combo))
                heapq.heappush(queue, (new_cost, next(counter), nxt_state))
    raise AssertionError("no schedule exists")


def _replay(instance: Instance, scenario: Scenario, parent: dict, final: tuple) -> Schedule:
    """Turn the Dijkstra path back into a PROBLEM.md schedule."""
    path, events = [final], []
    while parent[path[-1]] is not None:
        before, started = parent[path[-1]]
        events.append(started)
        path.append(before)
    path.reverse()
    events.reverse()
    routes = []
    for j, agv in enumerate(instance.agvs):
        finish = next((t for t, state in enumerate(path) if state[j][3]), len(path) - 1)
        positions = [state[j][0] for state in path[: finish + 1]]
        evs = [
            Event(t, kind, task, station)
            for t, started in enumerate(events)
            if started[j] is not None
            for kind, task, station in [started[j]]
        ]
        routes.append(AGVRoute(agv.id, scenario.tasks_of(agv.id), positions, evs))
    return Schedule(instance.name, routes)


def corridor() -> Instance:
    """Head-on: two AGVs in a 1-wide corridor must pass each other to reach opposite pods; the
    only pocket is the cell in front of the single workstation both need."""
    return make_instance(
        "corridor",
        ["P...P", "##.##", "##W##"],
        {"W1": (2, 2)},
        {"A1": (1, 0), "A2": (3, 0)},
        {"K1": (4, 0), "K2": (0, 0)},
    )


def open_square() -> Instance:
    """A 4x4 floor, two pods and one workstation; A1 serves two tasks, A2 one."""
    return make_instance(
        "square",
        ["P..P", "....", "....", ".W.."],
        {"W1": (1, 3)},
        {"A1": (0, 1), "A2": (3, 2)},
        {"K1": (0, 0), "K2": (3, 0)},
    )


def blocked_square() -> Instance:
    """3x4 with an idle AGV parked in the middle: A1 serves two pods around it."""
    return make_instance(
        "blocked",
        ["P.P", "...", "...", ".W."],
        {"W1": (1, 3)},
        {"A1": (0, 3), "A2": (1, 1)},
        {"K1": (0, 0), "K2": (2, 0)},
        allow_idle_agvs=True,
    )


# (case, scenario, objective). The head-on variant of the corridor (A1:K1|A2:K2) is left out: its
# LP relaxation is so weak (38 vs 53) that proving it takes minutes; the station-pocket variant
# below still makes both AGVs queue for the one cell in front of the workstation.
CASES = [
    (corridor, "A1:K2|A2:K1", "G1"),
    (open_square, "A1:K1|A2:K2", "G1"),
    (open_square, "A1:K1|A2:K2", "G3"),
    (blocked_square, "A1:K1,K2|A2:-", "G1"),
    (blocked_square, "A1:K1,K2|A2:-", "G3"),
]


@pytest.mark.parametrize(
    "case, key, objective", CASES, ids=[f"{f.__name__}-{k}-{o}" for f, k, o in CASES]
)
def test_milp_optimum_equals_exhaustive_search(case, key, objective):
    """Both formulations prove the same optimum as the brute-force search, with valid schedules."""
    instance = case()
    scenario = Scenario.from_key(instance, key)
    value, witness = exhaustive_optimum(instance, scenario, objective)
    report = validate_schedule(witness, instance)
    assert report.ok, report.summary()
    assert getattr(report.objectives, objective) == pytest.approx(value)
    for formulation in ("staged", "paper"):
        result = solve_scenario(instance, scenario, formulation=formulation, objective=objective)
        assert result.status == "optimal", (formulation, result.certificate)
        check = validate_schedule(result.schedule, instance)
        assert check.ok, check.summary()
        assert check.objectives == result.objectives
        assert getattr(result.objectives, objective) == pytest.approx(value), formulation


def test_exhaustive_search_needs_the_pocket():
    """The corridor case really is a head-on meeting: without conflicts both AGVs could finish
    sooner than the search's optimum, so the comparison above exercises conflict resolution."""
    instance = corridor()
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    value, _ = exhaustive_optimum(instance, scenario, "G1")
    alone = 0.0
    for agv in ("A1", "A2"):
        single = make_instance(
            "alone",
            ["P...P", "##.##", "##W##"],
            {"W1": (2, 2)},
            {agv: instance.agv(agv).start},
            {k: instance.task(k).pod for k in scenario.tasks_of(agv)},
        )
        alone += exhaustive_optimum(
            single, Scenario.from_lists(single, [scenario.tasks_of(agv)]), "G1"
        )[0]
    assert value > alone
