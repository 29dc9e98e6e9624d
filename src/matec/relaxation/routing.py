"""The relaxation as an OR-Tools routing problem (multi-depot), for instances too big to enumerate.

Nodes are the AGV depots and the tasks; vehicle ``i`` starts and ends at depot ``i``. Entering a
task node costs the unloaded trip to its pod plus the task's fixed cost (lift dwell, the loaded
round trip to the nearest workstation, station and release dwells); entering the end depot costs
the unloaded return (zero without ``return_to_depot``). One scalarisation
``w1 G1 + w2 G2 + w3 G3 + w4 G4`` is minimised: G1 and G3 through the arc costs, G2 and G4 through
the global span cost of a time and an energy dimension (all cumuls start at 0, so the span is the
largest AGV's value). Energies enter the solver rounded to whole joules and all weighted costs are
scaled to integers; the returned bound is recomputed by :func:`scenario_bound`, never read from the
solver.

Guided local search is a heuristic: the scenario is a good relaxation point, not a proven optimum.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from matec.errors import MatecInputError
from matec.instance import Instance
from matec.objectives import Objectives, normalise_weights
from matec.scenario import Scenario
from matec.travel import TravelGraph

from .bounds import ScenarioBound, scenario_bound
from .vectorised import RelaxationCosts

COST_SCALE = 1000  # weighted costs are multiplied by this before rounding to integers
#: a second above a vehicle's time cap costs as much as this many seconds of weighted time
CAP_PENALTY = 100
#: time the solver may take to read a start back (the search itself has the caller's limit)
START_SECONDS = 60


@contextlib.contextmanager
def stopped_by_signals(routing: Any) -> Iterator[None]:
    """While the block runs, Ctrl-C or SIGTERM finish the search of ``routing`` (an OR-Tools
    ``RoutingModel``, before its model is closed) at its next solution, and reach the caller as
    :class:`KeyboardInterrupt` afterwards.

    The routing search holds the interpreter until its time limit: Python's signal handlers
    would wait for it (``matec relax --routing --time-limit 300`` ignored Ctrl-C for minutes).
    A callback at every solution (cheap: one Python call per accepted solution, the search's
    trajectory unchanged) lets a pending signal be seen there. A signal whose handler is not
    Python's (ignored, as in the process pool's workers, or the default) is left alone, and so
    is every signal outside the main thread.
    """
    import signal
    import threading

    stop: list[int] = []

    def at_solution() -> None:
        if stop:
            routing.solver().FinishCurrentSearch()

    routing.AddAtSolutionCallback(at_solution)
    previous: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for signum in (signal.SIGINT, signal.SIGTERM):
            handler = signal.getsignal(signum)
            if callable(handler):
                previous[signum] = handler
                signal.signal(signum, lambda number, frame: stop.append(number))
    try:
        yield
    finally:
        for restored, handler in previous.items():
            signal.signal(restored, handler)
    if stop:
        raise KeyboardInterrupt


@dataclass(frozen=True)
class RoutingResult:
    """A scenario found by the routing solver and its (recomputed) relaxation bound."""

    scenario: Scenario
    bound: ScenarioBound
    weights: dict[str, float]
    solver_cost: int
    seconds: float
    stats: dict[str, object] = field(default_factory=dict)

    @property
    def objectives(self) -> Objectives:
        """G1..G4 of the relaxation for the scenario."""
        return self.bound.objectives

    @property
    def scalarised(self) -> float:
        """``sum(w_i * G_i)`` of the recomputed bound."""
        values = self.objectives.as_dict()
        return sum(w * values[name] for name, w in self.weights.items())


class _ArcCosts:
    """Time and energy of entering node ``v`` from node ``u`` (depots first, then tasks)."""

    def __init__(self, costs: RelaxationCosts) -> None:
        self.c = costs
        self.m = costs.n_agvs

    def parts(self, u: int, v: int) -> tuple[int, int, int]:
        """``(unloaded metres, loaded metres, tasks entered)`` of the arc."""
        m, c = self.m, self.c
        if v >= m:  # into a task
            k = v - m
            metres = c.depot_to_task[u, k] if u < m else c.task_to_task[u - m, k]
            return int(metres), int(c.loaded_metres[k]), 1
        if u >= m:  # a task back to the end depot v
            return int(c.task_to_depot[v, u - m]), 0, 0
        return 0, 0, 0  # empty route

    def time(self, u: int, v: int) -> int:
        p = self.c.parameters
        unloaded, loaded, tasks = self.parts(u, v)
        return unloaded + loaded + p.service_time * tasks

    def energy(self, u: int, v: int) -> int:
        p = self.c.parameters
        unloaded, loaded, tasks = self.parts(u, v)
        if p.energy_model == "per_second":
            value = p.energy_unloaded * (unloaded + p.lift_time * tasks) + p.energy_loaded * (
                loaded + (p.station_time + p.release_time) * tasks
            )
        else:
            value = p.energy_unloaded * unloaded + p.energy_loaded * loaded
        return round(value)


def greedy_routes(
    arc: _ArcCosts,
    w: dict[str, float],
    time_of: list[list[int]],
    energy_of: list[list[int]],
    idle: bool,
) -> list[list[int]]:
    """Append each task to the route where the scalarised cost grows least; then give every idle
    AGV (if idle AGVs are not allowed) the last task of the longest route. Node ids as in routing.
    """
    m, n = arc.m, arc.c.n_tasks
    routes: list[list[int]] = [[] for _ in range(m)]
    times, energies = [0] * m, [0] * m

    def extended(v: int, node: int) -> tuple[float, int, int]:
        last = routes[v][-1] if routes[v] else v
        back_old = time_of[last][v] if routes[v] else 0
        back_e_old = energy_of[last][v] if routes[v] else 0
        t = times[v] - back_old + time_of[last][node] + time_of[node][v]
        e = energies[v] - back_e_old + energy_of[last][node] + energy_of[node][v]
        score = (
            w["G1"] * (t - times[v])
            + w["G3"] * (e - energies[v])
            + w["G2"] * max(0, t - max(times))
            + w["G4"] * max(0, e - max(energies))
            + 1e-6 * (t - times[v])
        )  # ties (a pure makespan weight): the shorter detour
        return score, t, e

    for node in range(m, m + n):
        best = min(range(m), key=lambda v: extended(v, node)[0])
        _, times[best], energies[best] = extended(best, node)
        routes[best].append(node)
    if not idle:
        for v in range(m):
            if not routes[v]:
                donor = max((u for u in range(m) if len(routes[u]) > 1), key=lambda u: times[u])
                routes[v].append(routes[donor].pop())
    return routes


def _routes_scenario(costs: RelaxationCosts, routes: Sequence[Sequence[int]]) -> Scenario:
    """The scenario of routes given as task indices per vehicle."""
    return Scenario(costs.agv_ids, tuple(tuple(costs.task_ids[k] for k in r) for r in routes))


@dataclass(frozen=True)
class RoutesFound:
    """Routes of one routing solve on a cost table: task indices per vehicle, in cost order."""

    routes: tuple[tuple[int, ...], ...]
    solver_cost: int
    seconds: float
    status: int
    start: tuple[tuple[int, ...], ...]


def solve_routes(
    costs: RelaxationCosts,
    weights: Mapping[str, float],
    *,
    idle: bool,
    time_limit: float = 2.0,
    solution_limit: int | None = None,
    start: list[list[int]] | None = None,
    descent: bool = False,
    time_offsets: Sequence[int] | None = None,
    time_caps: Sequence[int] | None = None,
) -> RoutesFound:
    """Minimise ``sum(w_i G_i)`` of the relaxation over the routes of ``costs`` (local search).

    ``start`` (task indices per vehicle) is the first solution; without it, the greedy insertion of
    :func:`greedy_routes`. The best solution found is never worse than the start in the solver's
    (integer-rounded) cost. ``solution_limit`` stops after that many solutions: with it (and a time
    limit that is not reached) the result depends only on the input, not on the machine's speed.
    ``descent``: greedy descent to a local optimum instead of guided local search until the limit.
    ``time_offsets`` (seconds per vehicle) start a vehicle's clock later, so the G2 term minimises
    ``max(offset_v + time_v)``: the time a vehicle is known to lose outside the relaxation (its
    waits) counts toward the makespan.
    ``time_caps`` (seconds per vehicle): a vehicle's clock at its end depot (its offset
    included) should stay within its cap; each second above costs :data:`CAP_PENALTY` seconds of
    weighted time, so the search starts from any solution and is driven under the caps (a soft
    bound: callers check the caps on the returned routes, :func:`routes_within_caps`).
    """
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    w = normalise_weights(weights)
    arc = _ArcCosts(costs)
    m, n = costs.n_agvs, costs.n_tasks
    nodes = m + n
    time_of = [[arc.time(u, v) for v in range(nodes)] for u in range(nodes)]
    energy_of = [[arc.energy(u, v) for v in range(nodes)] for u in range(nodes)]

    manager = pywrapcp.RoutingIndexManager(nodes, m, list(range(m)), list(range(m)))
    routing = pywrapcp.RoutingModel(manager)

    cost_of = [
        [
            round(COST_SCALE * (w["G1"] * time_of[u][v] + w["G3"] * energy_of[u][v]))
            for v in range(nodes)
        ]
        for u in range(nodes)
    ]
    time_index = routing.RegisterTransitMatrix(time_of)
    energy_index = routing.RegisterTransitMatrix(energy_of)
    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitMatrix(cost_of))
    offsets = [int(v) for v in time_offsets] if time_offsets is not None else [0] * m
    horizon_t = (n + 1) * max(max(row) for row in time_of) + 1 + max(offsets)
    horizon_e = (n + 1) * max(max(row) for row in energy_of) + 1
    routing.AddDimension(time_index, 0, horizon_t, not any(offsets), "time")
    clock = routing.GetDimensionOrDie("time")
    if any(offsets):
        for vehicle, offset in enumerate(offsets):
            clock.CumulVar(routing.Start(vehicle)).SetValue(offset)
    if time_caps is not None:
        if len(time_caps) != m:
            raise ValueError(f"time_caps needs one cap per vehicle ({m}), got {len(time_caps)}")
        penalty = max(1, round(COST_SCALE * CAP_PENALTY * max(w["G1"], w["G2"], 1e-3)))
        for vehicle, cap in enumerate(time_caps):
            clock.SetCumulVarSoftUpperBound(routing.End(vehicle), int(cap), penalty)
    routing.AddDimension(energy_index, 0, horizon_e, True, "energy")
    for name, dimension in (("G2", "time"), ("G4", "energy")):
        if w[name]:
            span = routing.GetDimensionOrDie(dimension)
            span.SetGlobalSpanCostCoefficient(round(COST_SCALE * w[name]))
    if not idle:
        if n < m:
            raise MatecInputError("allow_idle", "fewer tasks than AGVs: some AGV must be idle")
        demand = routing.RegisterUnaryTransitVector([int(v >= m) for v in range(nodes)])
        routing.AddDimension(demand, 0, n, True, "tasks")
        served = routing.GetDimensionOrDie("tasks")
        for vehicle in range(m):
            routing.solver().Add(served.CumulVar(routing.End(vehicle)) >= 1)

    params = pywrapcp.DefaultRoutingSearchParameters()
    strategies = routing_enums_pb2.FirstSolutionStrategy
    params.first_solution_strategy = strategies.PARALLEL_CHEAPEST_INSERTION
    metaheuristics = routing_enums_pb2.LocalSearchMetaheuristic
    params.local_search_metaheuristic = (
        metaheuristics.GREEDY_DESCENT if descent else metaheuristics.GUIDED_LOCAL_SEARCH
    )
    params.time_limit.FromMilliseconds(max(1, int(time_limit * 1000)))
    if solution_limit is not None:
        params.solution_limit = max(1, int(solution_limit))
    started = time.perf_counter()
    # the model is closed without the time limit: reading the start back (a small search of
    # its own) must not run out of time on a busy machine, or there would be no solution at all
    unlimited = pywrapcp.DefaultRoutingSearchParameters()
    unlimited.CopyFrom(params)
    unlimited.time_limit.FromSeconds(START_SECONDS)
    with stopped_by_signals(routing):
        routing.CloseModelWithParameters(unlimited)
        # a start in which every AGV has a task, so the "no idle AGV" constraint holds from it
        start_routes = (
            [[m + k for k in route] for route in start]
            if start is not None
            else greedy_routes(arc, w, time_of, energy_of, idle)
        )
        initial = routing.ReadAssignmentFromRoutes(start_routes, True)
        solution = routing.SolveFromAssignmentWithParameters(initial, params)
    if solution is None and initial is not None:
        # the time limit ran out before the search restored its start: the start is a solution
        solution = initial
    seconds = time.perf_counter() - started
    if solution is None:
        raise MatecInputError("routing", f"OR-Tools found no solution (status {routing.status()})")
    routes = []
    for vehicle in range(m):  # read the routes back from the solution
        route, index = [], solution.Value(routing.NextVar(routing.Start(vehicle)))
        while not routing.IsEnd(index):
            route.append(manager.IndexToNode(index) - m)
            index = solution.Value(routing.NextVar(index))
        routes.append(tuple(route))
    if not idle and any(not r for r in routes):
        raise MatecInputError(
            "routing", "OR-Tools left an AGV idle although idle AGVs are not allowed"
        )
    return RoutesFound(
        tuple(routes),
        int(solution.ObjectiveValue()),
        seconds,
        int(routing.status()),
        tuple(tuple(v - m for v in route) for route in start_routes),
    )


def solve_relaxation(
    instance: Instance,
    *,
    weights: Mapping[str, float] | None = None,
    objective: str | None = None,
    time_limit: float = 2.0,
    allow_idle: bool | None = None,
    solution_limit: int | None = None,
) -> RoutingResult:
    """Minimise one scalarisation of the relaxation with OR-Tools routing (guided local search)."""
    w = normalise_weights(weights, objective)
    idle = instance.parameters.allow_idle_agvs if allow_idle is None else allow_idle
    travel = TravelGraph(instance)
    costs = RelaxationCosts.from_instance(instance, travel)
    found = solve_routes(costs, w, idle=idle, time_limit=time_limit, solution_limit=solution_limit)
    scenario = _routes_scenario(costs, found.routes)
    bound = scenario_bound(instance, scenario, travel)
    return RoutingResult(
        scenario,
        bound,
        w,
        found.solver_cost,
        found.seconds,
        {
            "status": found.status,
            "time_limit": time_limit,
            "start": _routes_scenario(costs, found.start).key,
        },
    )
