"""Re-planning a complete schedule to remove the planner's waits (ours, MAPF-LNS style).

The planner (:mod:`matec.heuristics.planner`) plans legs once, in the order of their start
seconds: whoever starts a leg first takes the aisle or the workstation, and the legs planned
later wait. On the 21x47 sets with 8 and 10 AGVs those waits are most of the gap between the
best validated G1/G2 and the lower bounds. This pass starts from a complete valid schedule and,
in a large-neighbourhood search over AGVs:

1. takes a *neighbourhood*: a target AGV (for G2 the one that finishes last first, then every
   AGV by its waits; for G1 every AGV by its waits: running time minus its collision-free
   time) alone, then with the AGVs it waited for (those next to it while it stood still outside
   a dwell), up to :attr:`ReplanSettings.group` AGVs;
2. removes their routes and re-plans them one after the other, whole routes (same task
   sequences, every workstation tried on each loaded leg, the earliest arrival plus the way back
   wins), each leg by the planner's space-time A* (:func:`~matec.heuristics.astar.find_path`)
   against a reservation table of every other AGV's fixed route (and the group members planned
   before it; a member not planned yet holds its depot at second 0, a finished AGV its last cell
   for ever), in up to :attr:`ReplanSettings.orders` orders (the target first, then the others
   by their waits; further orders shuffled by the seeded generator);
3. keeps the result when it is lexicographically better on (target, other) of G1/G2 and starts
   over from it; stops when no neighbourhood improves, or at the rounds or seconds budget.

Each re-planned route has its lifts moved as late as its positions allow (the AGV waits on its
pod unloaded, not loaded after the lift: same cells, less energy under ``per_second``). Routes
of AGVs outside the neighbourhood are kept as they are, so the result is never worse than the
input in the target objective, and the schedule returned is checked by the validator
(:func:`~matec.validator.validate_schedule`, objectives recomputed): an invalid result would be
a bug of this module and raises.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from matec.heuristics.astar import LegPath, LegRequest, SearchLimits, Space, find_path
from matec.heuristics.planner import EVENT_OF_LEG, route_energy, space_of
from matec.heuristics.reservation import ReservationTable
from matec.instance import Instance
from matec.objectives import Objectives
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.schedule import AGVRoute, Event, Schedule
from matec.validator import validate_schedule

TARGETS = ("G1", "G2")


@dataclass(frozen=True)
class ReplanSettings:
    """The pass's target objective and budget."""

    objective: str = "G2"  # G1 | G2: compared first, then the other one
    seconds: float = 10.0  # wall-time budget (checked between re-plans)
    rounds: int = 400  # at most this many group re-plans
    group: int = 3  # AGVs per neighbourhood at most (the target and whom it waited for)
    orders: int = 2  # planning orders tried per neighbourhood
    shuffle: bool = True  # after the systematic neighbourhoods, random ones until the budget
    seed: int = 0
    limits: SearchLimits = field(default_factory=SearchLimits)

    def __post_init__(self) -> None:
        if self.objective not in TARGETS:
            raise ValueError(f"objective must be one of {TARGETS}, got {self.objective!r}")
        if self.seconds < 0 or self.rounds < 0 or self.group < 1 or self.orders < 1:
            raise ValueError("seconds >= 0, rounds >= 0, group >= 1 and orders >= 1")


@dataclass(frozen=True)
class Route:
    """One AGV's route as cell indices per second (0 .. finish) and its service events."""

    cells: tuple[int, ...]
    events: tuple[Event, ...]

    @property
    def finish(self) -> int:
        """Running time: the last second."""
        return len(self.cells) - 1


@dataclass(frozen=True)
class Leg:
    """One leg of a task sequence: where to (every candidate cell with its workstation)."""

    kind: str  # to_pod | to_station | back_to_pod | to_depot
    task: str | None
    dwell: int
    dests: tuple[tuple[int, str | None], ...]
    park: bool = False


@dataclass
class ReplanResult:
    """What :func:`replan` produced: the schedule (validated), before/after values, counts."""

    schedule: Schedule
    before: Objectives
    after: Objectives
    replans: int  # group re-plans tried
    accepted: int  # of which kept
    seconds: float

    @property
    def improved(self) -> bool:
        """True when the schedule changed."""
        return self.accepted > 0


def objective_key(objectives: Objectives, target: str) -> tuple[float, float]:
    """(target, other) of G1/G2: the order the pass compares schedules in."""
    if target == "G1":
        return objectives.G1, objectives.G2
    return objectives.G2, objectives.G1


def legs_of(instance: Instance, space: Space, tasks: Sequence[str], depot: int) -> list[Leg]:
    """The legs of a task sequence (as the planner builds them, every workstation a candidate
    of the loaded legs to a workstation)."""
    p = instance.parameters
    stations = tuple((space.index(w.cell), w.id) for w in instance.workstations)
    legs: list[Leg] = []
    for task in tasks:
        pod = ((space.index(instance.task(task).pod), None),)
        legs += [
            Leg("to_pod", task, p.lift_time, pod),
            Leg("to_station", task, p.station_time, stations),
            Leg("back_to_pod", task, p.release_time, pod),
        ]
    if tasks and p.return_to_depot:
        legs.append(Leg("to_depot", None, 0, ((depot, None),), park=True))
    elif tasks:
        last = legs[-1]
        legs[-1] = Leg(last.kind, last.task, last.dwell, last.dests, park=True)
    return legs


def routes_of(schedule: Schedule, instance: Instance, space: Space) -> list[Route]:
    """The schedule's routes in instance AGV order, as cell indices."""
    return [
        Route(
            tuple(space.index(c) for c in schedule.route(a.id).positions),
            tuple(schedule.route(a.id).events),
        )
        for a in instance.agvs
    ]


def table_of(
    space: Space, routes: Sequence[Route | None], depots: Sequence[int]
) -> ReservationTable:
    """Every known route's cells (a finished AGV blocks its last cell for ever); an AGV whose
    route is None (still to be re-planned) holds only its depot at second 0."""
    table = ReservationTable(space.n_cells)
    for agv, route in enumerate(routes):
        if route is None:
            table.reserve(depots[agv], 0, agv)
            continue
        table.reserve(route.cells[0], 0, agv)
        table.reserve_entries(agv, table.entries_of(0, list(route.cells)))
        table.block(route.cells[-1], route.finish, agv)
    return table


def route_agv(
    space: Space,
    table: ReservationTable,
    agv: int,
    depot: int,
    legs: Sequence[Leg],
    limits: SearchLimits,
    finish_by: int | None = None,
    rest: Sequence[int] = (),
) -> Route | None:
    """The whole route of one AGV against ``table``, leg after leg, each at its earliest
    arrival (on a loaded leg to a workstation: the least arrival plus way back to the pod);
    None when a leg finds no route within ``limits``, or when the end of leg ``k`` plus
    ``rest[k]`` (a lower bound on the seconds still to go) exceeds ``finish_by``."""
    cells, events = [depot], []
    here, now, station = depot, 0, None
    for k, leg in enumerate(legs):
        dests = leg.dests if leg.kind != "back_to_pod" else ((leg.dests[0][0], station),)
        best: tuple[int, LegPath, str | None] | None = None
        to_here = space.distances_to(here)
        # nearest first; a destination whose collision-free score cannot win is not searched
        for dest, ws in sorted(dests, key=lambda d: (2 * to_here[d[0]], d[0])):
            if best is not None and now + 2 * to_here[dest] >= best[0]:
                continue
            leg_limits = limits
            if finish_by is not None:
                # the latest arrival that can still finish by ``finish_by`` bounds the delay
                slack = (
                    finish_by
                    - now
                    - to_here[dest]
                    - leg.dwell
                    - _after(legs, rest, k, dest, to_here)
                )
                if slack < 0:
                    continue
                if slack < limits.max_delay:
                    leg_limits = replace(limits, max_delay=slack)
            path = find_path(
                space, table, LegRequest(agv, here, dest, now, leg.dwell, leg.park), leg_limits
            )
            if path is None:
                continue
            score = path.arrival
            if leg.kind == "to_station":
                score += to_here[dest]
            if best is None or score < best[0]:
                best = (score, path, ws)
        if best is None:
            return None
        _, path, ws = best
        cells += path.cells[1:] + [path.request.dest] * leg.dwell
        if leg.kind in EVENT_OF_LEG:
            assert leg.task is not None
            events.append(
                Event(
                    path.arrival,
                    EVENT_OF_LEG[leg.kind],
                    leg.task,
                    ws if leg.kind == "to_station" else None,
                )
            )
        station = ws if leg.kind == "to_station" else station
        here, now = path.request.dest, path.end
        if finish_by is not None and now + (rest[k] if rest else 0) > finish_by:
            return None
    return Route(tuple(cells), tuple(events))


def _after(legs: Sequence[Leg], rest: Sequence[int], k: int, dest: int, back: list[int]) -> int:
    """A lower bound on the seconds from the end of leg ``k`` (at ``dest``) to the finish:
    ``rest[k]``, or after a leg to a workstation the way ``back`` to the pod, its release and
    ``rest[k + 1]``."""
    if not rest:
        return 0
    if legs[k].kind != "to_station":
        return rest[k]
    return back[dest] + legs[k + 1].dwell + rest[k + 1]


def rest_after(ideal: Route, legs: Sequence[Leg], dwells: dict[str, int]) -> list[int]:
    """Per leg, a lower bound on the seconds from its end to the finish, read off the AGV's
    collision-free route ``ideal`` (exact after the legs ending on a pod, 0 after a leg to a
    workstation, where another workstation could be nearer to the pod)."""
    ends = iter(e.t + dwells[e.kind] for e in ideal.events)
    out = []
    for leg in legs:
        end = next(ends) if leg.kind in EVENT_OF_LEG else ideal.finish
        out.append(0 if leg.kind == "to_station" else ideal.finish - end)
    return out


def lift_late(route: Route, lift_time: int) -> Route:
    """The same cells with every lift as late as the AGV stays on its pod (it waits unloaded
    before the lift instead of loaded after it)."""
    events = []
    for event in route.events:
        if event.kind == "lift":
            pod, last = route.cells[event.t], event.t
            while last + 1 < len(route.cells) and route.cells[last + 1] == pod:
                last += 1
            event = Event(max(event.t, last - lift_time), event.kind, event.task, event.station)
        events.append(event)
    return Route(route.cells, tuple(events))


def blockers(table: ReservationTable, route: Route, agv: int) -> list[int]:
    """The AGVs of ``table`` in the way of ``route`` (vertex or swap conflicts with it, a
    parked AGV included), most conflicts first: run on the collision-free route of ``agv``,
    the AGVs it waited for."""
    counts: dict[int, int] = {}
    cells = route.cells
    for t in range(1, len(cells)):
        other = table.owner(cells[t], t, agv)
        if other is None and cells[t] != cells[t - 1]:
            other = table.swap_owner(cells[t - 1], cells[t], t - 1, agv)
        if other is not None:
            counts[other] = counts.get(other, 0) + 1
    return sorted(counts, key=lambda b: (-counts[b], b))


@dataclass
class PassState:
    """The current routes, their per-AGV energies and objectives."""

    routes: list[Route]
    energies: list[float]
    objectives: Objectives


def _objectives(routes: Sequence[Route], energies: Sequence[float]) -> Objectives:
    return Objectives.from_agvs([r.finish for r in routes], list(energies))


def _energy(
    route: Route, agv_id: str, tasks: tuple[str, ...], space: Space, instance: Instance
) -> float:
    return route_energy(_agv_route(route, agv_id, tasks, space), instance)


def _agv_route(route: Route, agv_id: str, tasks: tuple[str, ...], space: Space) -> AGVRoute:
    cell = space.cells
    return AGVRoute(agv_id, tasks, [cell[c] for c in route.cells], list(route.events))


class ReplanPass:
    """One run of the pass over one schedule (:mod:`matec.heuristics.reassign` extends it with
    task moves between AGVs)."""

    def __init__(self, instance: Instance, schedule: Schedule, settings: ReplanSettings) -> None:
        self.instance, self.settings = instance, settings
        self.space = space_of(instance)
        self.ids = [a.id for a in instance.agvs]
        self.tasks = [tuple(schedule.route(agv).tasks) for agv in self.ids]
        self.depots = [self.space.index(a.start) for a in instance.agvs]
        self.legs = [
            legs_of(instance, self.space, tasks, depot)
            for tasks, depot in zip(self.tasks, self.depots, strict=True)
        ]
        scenario = Scenario(tuple(self.ids), tuple(self.tasks))
        self.relaxed = [a.time for a in scenario_bound(instance, scenario, self.space.travel).agvs]
        p = instance.parameters
        self.dwells = {"lift": p.lift_time, "station": p.station_time, "release": p.release_time}
        self.rng = np.random.default_rng(settings.seed)
        routes = routes_of(schedule, instance, self.space)
        energies = [self._energy(a, r) for a, r in enumerate(routes)]
        self.state = PassState(routes, energies, _objectives(routes, energies))
        empty = ReservationTable(self.space.n_cells)
        self.ideal = [
            route_agv(self.space, empty, a, depot, legs, settings.limits) if legs else None
            for a, (depot, legs) in enumerate(zip(self.depots, self.legs, strict=True))
        ]
        self.rest = [
            rest_after(ideal, legs, self.dwells) if ideal is not None else []
            for ideal, legs in zip(self.ideal, self.legs, strict=True)
        ]
        self.replans = self.accepted = 0

    def _energy(self, agv: int, route: Route) -> float:
        return _energy(route, self.ids[agv], self.tasks[agv], self.space, self.instance)

    def _key(self, objectives: Objectives) -> tuple[float, float]:
        return objective_key(objectives, self.settings.objective)

    def full_table(self, agv: int) -> ReservationTable:
        """The table of every route but ``agv``'s."""
        routes: list[Route | None] = list(self.state.routes)
        routes[agv] = None
        return table_of(self.space, routes, self.depots)

    def targets(self) -> list[int]:
        """AGVs with tasks and waits, in the order they are tried."""
        routes = self.state.routes
        waits = {a: routes[a].finish - self.relaxed[a] for a in range(len(routes)) if self.legs[a]}
        order = sorted((a for a in waits if waits[a] > 0), key=lambda a: (-waits[a], a))
        if self.settings.objective == "G2" and order:
            critical = max(order, key=lambda a: (routes[a].finish, -a))
            order.remove(critical)
            order.insert(0, critical)
        return order

    def neighbourhoods(self, target: int) -> list[list[int]]:
        """The target alone, then with the AGVs it waited for (at most ``group`` AGVs)."""
        ideal = self.ideal[target]
        if ideal is None:
            return [[target]]
        found = blockers(self.full_table(target), ideal, target)
        partners = [b for b in found if self.legs[b]]
        return [
            [target, *partners[:size]]
            for size in range(min(len(partners), self.settings.group - 1) + 1)
        ]

    def orders(self, group: list[int]) -> list[list[int]]:
        """The target first and the others by their waits, then shuffles of the others."""
        routes = self.state.routes
        rest = sorted(group[1:], key=lambda b: (self.relaxed[b] - routes[b].finish, b))
        out = [[group[0], *rest]]
        for _ in range(self.settings.orders - 1):
            if len(group) < 2:
                break
            shuffled = [int(x) for x in self.rng.permutation(group)]
            if shuffled not in out:
                out.append(shuffled)
        return out

    def attempt(self, order: list[int]) -> PassState | None:
        """The state with the AGVs of ``order`` re-planned in that order (None: a leg failed)."""
        routes: list[Route | None] = list(self.state.routes)
        for agv in order:
            routes[agv] = None
        lift = self.instance.parameters.lift_time
        current = self.state.objectives
        # no member may finish after the current G2 (target G2), or past the G1 left over
        # once the others' finishes and the later members' collision-free times are taken
        spare = sum(self.state.routes[a].finish for a in order)
        for i, agv in enumerate(order):
            later = sum(self.relaxed[b] for b in order[i + 1 :])
            finish_by = int(current.G2) if self.settings.objective == "G2" else spare - later
            table = table_of(self.space, routes, self.depots)
            found = route_agv(
                self.space,
                table,
                agv,
                self.depots[agv],
                self.legs[agv],
                self.settings.limits,
                finish_by,
                self.rest[agv],
            )
            if found is None:
                return None
            routes[agv] = lift_late(found, lift)
            spare -= found.finish
        new = [r for r in routes if r is not None]
        energies = list(self.state.energies)
        for agv in order:
            energies[agv] = self._energy(agv, new[agv])
        return PassState(new, energies, _objectives(new, energies))

    def systematic(self) -> Iterator[list[int]]:
        """Every target, alone then with its blockers, in :meth:`orders`."""
        for target in self.targets():
            for group in self.neighbourhoods(target):
                yield from self.orders(group)

    def shuffled(self) -> Iterator[list[int]]:
        """Random neighbourhoods for ever: a target drawn by its waits, some of its blockers
        and other AGVs with tasks (2 .. ``group`` + 1 AGVs), in a random order."""
        busy = [a for a in range(len(self.ids)) if self.legs[a]]
        if len(busy) < 2:
            return
        while self.targets():
            routes = self.state.routes
            weights = np.array([routes[a].finish - self.relaxed[a] + 1.0 for a in busy])
            target = busy[int(self.rng.choice(len(busy), p=weights / weights.sum()))]
            near = self.neighbourhoods(target)[-1][1:]
            others = [b for b in busy if b != target and b not in near]
            pool = near + [others[int(i)] for i in self.rng.permutation(len(others))]
            size = int(self.rng.integers(2, min(len(busy), self.settings.group + 1) + 1))
            group = [target, *pool[: size - 1]]
            if self.rng.random() < 0.5:
                yield group
            else:
                yield [group[int(i)] for i in self.rng.permutation(len(group))]

    def run(self) -> None:
        """Improve until the budget is spent (or no neighbourhood of :meth:`systematic` does
        and ``shuffle`` is off)."""
        settings, started = self.settings, time.perf_counter()
        while True:
            improved = False
            candidates = itertools.chain(
                self.systematic(), self.shuffled() if settings.shuffle else ()
            )
            for order in candidates:
                if (
                    self.replans >= settings.rounds
                    or time.perf_counter() - started > settings.seconds
                ):
                    return
                self.replans += 1
                new = self.attempt(order)
                if new is not None and self._key(new.objectives) < self._key(self.state.objectives):
                    self.state, improved = new, True
                    self.accepted += 1
                    break
            if not improved:
                return

    def schedule(self, meta: dict) -> Schedule:
        """The current routes as a schedule carrying its objectives."""
        routes = [
            _agv_route(route, self.ids[a], self.tasks[a], self.space)
            for a, route in enumerate(self.state.routes)
        ]
        return Schedule(self.instance.name, routes, self.state.objectives, meta)


def replan(
    instance: Instance, schedule: Schedule, settings: ReplanSettings | None = None
) -> ReplanResult:
    """The pass of the module docstring over a complete valid ``schedule`` (returned as it is
    when nothing improves)."""
    settings = settings or ReplanSettings()
    started = time.perf_counter()
    run = ReplanPass(instance, schedule, settings)
    before = run.state.objectives
    run.run()
    if run.accepted == 0:
        out = schedule.with_values(before) if schedule.objectives is None else schedule
    else:
        out = run.schedule({**schedule.meta, "replanned": run.accepted})
        report = validate_schedule(out, instance)
        if not report.ok:
            raise RuntimeError(f"the re-planning pass made an invalid schedule: {report.summary()}")
        out = out.with_values(report.objectives)
    return ReplanResult(
        out, before, out.values(), run.replans, run.accepted, time.perf_counter() - started
    )
