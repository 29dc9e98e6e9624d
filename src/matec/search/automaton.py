"""One AGV's possible seconds as a finite automaton: the local states of the joint-state search.

A *local state* says where one AGV is and how far its route has come, independent of the clock:

* travelling on leg ``i`` (PROBLEM.md's legs: ``to_pod``, ``to_station`` for a chosen workstation,
  ``back_to_pod``, ``to_depot``) at cell ``c``, with a *mode* (below);
* in the middle of the service dwell that ends leg ``i`` at its destination, ``left`` seconds to
  go, with the leg that follows already chosen (the workstation of a task is chosen when its lift
  starts, so every workstation may serve every task);
* finished (parked on its final cell for ever).

Every transition is one second: a move to a 4-neighbour the leg allows (free cells, except the
depots of idle AGVs, plus the leg's origin and destination: the movement rule), a wait, the start
or continuation of a dwell, and — on the ``to_depot`` leg — finishing on arrival at the depot.
Each transition carries its cost: 1 s of running time, its energy (``per_second``: the loaded or
unloaded rate of that second, waits included; ``per_metre``: the rate of a move, waits free) and
the service event it starts.

Canonical dwells. Inside one stay at a cell (consecutive seconds there) only the position of the
dwell among the waits is free, and it changes no position of any second; the automaton keeps one
position per kind, the cheapest:

* a lift comes *last* in its stay: after the lift the AGV moves on at once (mode ``MUST_MOVE``);
  waiting before the lift is unloaded, after it loaded, so moving the waits before the lift never
  costs more (per_second: 200 instead of 500 J/s; per_metre: both free);
* a station or release dwell comes *first* in its stay: an AGV that waits at the destination
  without starting the dwell may not start it in the same stay (mode ``NO_SERVICE``); waiting
  before the station dwell and after it are both loaded, after a release cheaper (unloaded) or
  free (finished);
* on the ``to_depot`` leg an AGV finishes on arrival or does not finish in that stay: finishing
  later in the same stay only adds running seconds.

Each exchange keeps every AGV's cell at every second (so no conflict appears or disappears) and
makes no AGV's running time or energy larger, so every schedule has a canonical one at least as
good in each of G1..G4 — the automaton loses no optimum of any level of a lexicographic order.
"""

from __future__ import annotations

import heapq
from collections import deque
from dataclasses import dataclass, field
from fractions import Fraction
from math import gcd, lcm

from matec.grid import Cell
from matec.instance import Instance

FREE, NO_SERVICE, MUST_MOVE = 0, 1, 2
FINISH = -1  # "successor" of the last dwell when the AGV finishes at its end
EVENT_OF_KIND = {"to_pod": "lift", "to_station": "station", "back_to_pod": "release"}


@dataclass(frozen=True)
class SearchLeg:
    """A leg of the route with the dwell that ends it and the legs that may follow."""

    kind: str  # to_pod | to_station | back_to_pod | to_depot
    task: str | None
    station: str | None
    origin: Cell
    destination: Cell
    loaded: bool  # load status while travelling
    dwell: int  # service seconds at the destination (0: to_depot, which ends on arrival)
    successors: tuple[int, ...]  # legs entered after the dwell; (FINISH,) = finished then


def route_legs(instance: Instance, agv_id: str, tasks: tuple[str, ...]) -> list[SearchLeg]:
    """The legs of one AGV's route, one ``to_station`` / ``back_to_pod`` pair per workstation."""
    p = instance.parameters
    stations = instance.workstations
    legs: list[SearchLeg] = []
    here = instance.agv(agv_id).start
    for j, task_id in enumerate(tasks):
        pod = instance.task(task_id).pod
        first = len(legs)
        station_legs = [first + 1 + 2 * s for s in range(len(stations))]
        legs.append(
            SearchLeg("to_pod", task_id, None, here, pod, False, p.lift_time, tuple(station_legs))
        )
        after = first + 1 + 2 * len(stations)  # the next task's to_pod, or to_depot
        last = j == len(tasks) - 1
        follow = (FINISH,) if last and not p.return_to_depot else (after,)
        for w in stations:
            legs.append(
                SearchLeg(
                    "to_station", task_id, w.id, pod, w.cell, True, p.station_time, (len(legs) + 1,)
                )
            )
            legs.append(
                SearchLeg("back_to_pod", task_id, w.id, w.cell, pod, True, p.release_time, follow)
            )
        here = pod
    if tasks and p.return_to_depot:
        start = instance.agv(agv_id).start
        legs.append(SearchLeg("to_depot", None, None, here, start, False, 0, (FINISH,)))
    return legs


def energy_unit(instance: Instance) -> Fraction:
    """The largest ``u`` with both energy rates whole multiples of it (exact integer sums; the
    rates are read as the decimals they print as, so 0.2 J is 1/5 J)."""
    p = instance.parameters
    rates = [Fraction(str(p.energy_loaded)), Fraction(str(p.energy_unloaded))]
    denominator = lcm(*(r.denominator for r in rates))
    numerators = [int(r * denominator) for r in rates]
    return Fraction(gcd(*numerators), denominator)


def local_bound(instance: Instance, tasks: tuple[str, ...]) -> int:
    """An upper bound on the automaton's size, computed without building it.

    Travel states: per leg at most (free cells + its two end cells) x 3 modes; dwell states: per
    task and workstation the seconds of each dwell but the last; plus the finished state.
    """
    p = instance.parameters
    stations = len(instance.workstations)
    cells = int(instance.grid.free_mask.sum()) + 2
    legs = len(tasks) * (1 + 2 * stations) + (1 if tasks and p.return_to_depot else 0)
    dwells = len(tasks) * stations * (p.lift_time + p.station_time + p.release_time - 3)
    return legs * cells * 3 + dwells + 1


# a local state before numbering: (cell, leg, successor or None, dwell seconds left, mode);
# the finished state is (cell, FINISH, None, 0, FREE)
Key = tuple[Cell, int, int | None, int, int]


@dataclass
class Step:
    """One transition of the automaton."""

    target: int  # local state id after the second
    cell: Cell  # its cell
    energy: int  # energy of the second, in units of :func:`energy_unit`
    event: tuple[str, str, str | None] | None  # (kind, task, station) of a dwell it starts


@dataclass
class AGVAutomaton:
    """The reachable local states of one AGV, their transitions and exact costs-to-go."""

    agv: str
    tasks: tuple[str, ...]
    legs: list[SearchLeg]
    keys: list[Key] = field(default_factory=list)
    steps: list[list[Step]] = field(default_factory=list)
    time_to_go: list[int | None] = field(default_factory=list)
    energy_to_go: list[int | None] = field(default_factory=list)

    @property
    def size(self) -> int:
        """Number of reachable local states."""
        return len(self.keys)

    def cell(self, state: int) -> Cell:
        """The cell of a local state."""
        return self.keys[state][0]

    def finished(self, state: int) -> bool:
        """True for the finished state."""
        return self.keys[state][1] == FINISH

    @property
    def can_finish(self) -> bool:
        """False when the AGV cannot complete its route even alone (a structural proof)."""
        return self.time_to_go[0] is not None


def build_automaton(
    instance: Instance, agv_id: str, tasks: tuple[str, ...], blocked: frozenset[Cell]
) -> AGVAutomaton:
    """The automaton of one busy AGV; ``blocked`` are cells nobody may enter (idle depots)."""
    grid = instance.grid
    p = instance.parameters
    unit = energy_unit(instance)
    loaded_rate = int(Fraction(str(p.energy_loaded)) / unit)
    unloaded_rate = int(Fraction(str(p.energy_unloaded)) / unit)
    per_second = p.energy_model == "per_second"
    legs = route_legs(instance, agv_id, tasks)
    auto = AGVAutomaton(agv_id, tasks, legs)
    index: dict[Key, int] = {}

    def state(key: Key) -> int:
        if key not in index:
            index[key] = len(auto.keys)
            auto.keys.append(key)
            auto.steps.append([])
        return index[key]

    def rate(loaded: bool) -> int:
        return loaded_rate if loaded else unloaded_rate

    def after_dwell(cell: Cell, leg: int, succ: int | None) -> Key:
        if succ is None:
            raise ValueError("a dwell knows the leg that follows it")
        if succ == FINISH:
            return (cell, FINISH, None, 0, FREE)
        mode = MUST_MOVE if legs[leg].kind == "to_pod" else FREE
        return (cell, succ, None, 0, mode)

    def dwell_loaded(leg: int) -> bool:
        return legs[leg].kind != "to_pod"  # the lift is unloaded, station and release loaded

    def expand(key: Key) -> list[tuple[Key, int, tuple | None]]:
        cell, i, succ, left, mode = key
        if i == FINISH:
            return []
        leg = legs[i]
        if left > 0:  # inside a dwell
            nxt = (cell, i, succ, left - 1, FREE) if left > 1 else after_dwell(cell, i, succ)
            return [(nxt, rate(dwell_loaded(i)) if per_second else 0, None)]
        out: list[tuple[Key, int, tuple | None]] = []
        at_end = cell == leg.destination
        if mode != MUST_MOVE:
            service_later = at_end and leg.kind != "to_pod"
            wait_mode = NO_SERVICE if service_later else FREE
            out.append(((cell, i, None, 0, wait_mode), rate(leg.loaded) if per_second else 0, None))
        if at_end and mode == FREE and leg.dwell > 0:
            event_kind = EVENT_OF_KIND[leg.kind]
            event = (event_kind, leg.task, leg.station if leg.kind == "to_station" else None)
            for s in leg.successors:
                nxt = (
                    (cell, i, s, leg.dwell - 1, FREE) if leg.dwell > 1 else after_dwell(cell, i, s)
                )
                out.append((nxt, rate(dwell_loaded(i)) if per_second else 0, event))
        for n in grid.neighbours(cell):
            allowed = n in (leg.origin, leg.destination) or (grid.is_free(n) and n not in blocked)
            if not allowed:
                continue
            out.append(((n, i, None, 0, FREE), rate(leg.loaded), None))
            if n == leg.destination and leg.kind == "to_depot":
                out.append(((n, FINISH, None, 0, FREE), rate(leg.loaded), None))
        return out

    start_cell = instance.agv(agv_id).start
    queue = deque([state((start_cell, 0, None, 0, FREE))])
    while queue:
        s = queue.popleft()
        for nxt, energy, event in expand(auto.keys[s]):
            known = nxt in index
            t = state(nxt)
            auto.steps[s].append(Step(t, nxt[0], energy, event))
            if not known:
                queue.append(t)
    _costs_to_go(auto)
    return auto


def _costs_to_go(auto: AGVAutomaton) -> None:
    """Exact single-AGV remaining seconds and energy to finishing (None: cannot finish)."""
    n = auto.size
    reverse: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for s, steps in enumerate(auto.steps):
        for step in steps:
            reverse[step.target].append((s, step.energy))
    goals = [s for s in range(n) if auto.finished(s)]
    time: list[int | None] = [None] * n
    queue = deque(goals)
    for g in goals:
        time[g] = 0
    while queue:
        s = queue.popleft()
        for pred, _ in reverse[s]:
            if time[pred] is None:
                time[pred] = time[s] + 1  # type: ignore[operator]
                queue.append(pred)
    energy: list[int | None] = [None] * n
    heap = [(0, g) for g in goals]
    while heap:
        e, s = heapq.heappop(heap)
        if energy[s] is not None:
            continue
        energy[s] = e
        for pred, cost in reverse[s]:
            if energy[pred] is None:
                heapq.heappush(heap, (e + cost, pred))
    auto.time_to_go, auto.energy_to_go = time, energy
