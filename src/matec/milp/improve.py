"""Local improvement of a valid schedule: AGVs rerouted with the others fixed (a primal heuristic).

The solve layer starts from a prioritized-planning schedule (:mod:`matec.milp.upper`). This module
improves it before it becomes the MIP start and the value behind the first deadlines: a *best
response* reroutes one AGV through its own network with every other AGV's route fixed (their
cells, swaps and parking spots are reserved), taking the earliest finish and, among those, the
least energy; a *pair replan* frees two AGVs and plans them one after the other against the rest.
A move is kept when the validated schedule is lexicographically better in the objective order
asked for; the loop stops when no move improves it. Nothing here is a bound: the result is a
feasible schedule, used as an incumbent only.
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import permutations

from matec.grid import Cell
from matec.instance import Instance
from matec.milp.network import FINISH, AGVNetwork
from matec.milp.upper import UNREACHED, _Reservations, free_arcs, trace_route
from matec.objectives import Objectives
from matec.scenario import Scenario
from matec.schedule import AGVRoute, Event, Schedule
from matec.validator import validate_schedule

#: Improvement rounds at most (each round tries every move once).
MAX_ROUNDS = 8


def cheapest_route(
    net: AGVNetwork, res: _Reservations, depots_later: set[Cell]
) -> tuple[list[Cell], list[Event]] | None:
    """The earliest-finishing route avoiding the reservations and, among those, the one of least
    energy (dynamic programming over the network's nodes in time order: a node's cost is final
    when it is reached, every arc taking at least a second, and no node after the earliest
    finish second can finish earlier)."""
    free = free_arcs(net, res, depots_later).tolist()
    inf = float("inf")
    cost = [inf] * len(net.nodes)
    cost[net.source] = 0.0
    pred = [UNREACHED] * len(net.nodes)
    pred[net.source] = -1
    times = net.node_times()
    arcs, out_arcs, last_use = net.arcs, net.out_arcs, res.last_use
    best: tuple[int, float, int] | None = None
    for n in net.time_order():
        here = cost[n]
        if here == inf:
            continue
        if best is not None and times[n] > best[0]:
            break
        for j in out_arcs[n]:
            arc = arcs[j]
            if arc.kind == FINISH:
                if arc.t > last_use.get(arc.cell, -1):
                    key = (arc.t, here, j)
                    if best is None or key[:2] < best[:2]:
                        best = key
                continue
            if not free[j]:
                continue
            value = here + arc.energy
            if value < cost[arc.head]:
                cost[arc.head] = value
                pred[arc.head] = j
    if best is None:
        return None
    return trace_route(net, pred, best[2])


def _replan(
    instance: Instance,
    scenario: Scenario,
    nets: dict[str, AGVNetwork],
    schedule: Schedule,
    free: tuple[str, ...],
    blocked: frozenset[Cell],
) -> Schedule | None:
    """The schedule with the AGVs ``free`` replanned in that order, the others kept."""
    res = _Reservations()
    for c in blocked:
        res.parked[c] = 0
    for route in schedule.agvs:
        if route.id not in free and route.id in nets:
            res.add(route.positions)
    routes = {r.id: r for r in schedule.agvs}
    for i, agv_id in enumerate(free):
        later = {instance.agv(a).start for a in free[i + 1 :]}
        found = cheapest_route(nets[agv_id], res, later)
        if found is None:
            return None
        positions, events = found
        res.add(positions)
        routes[agv_id] = AGVRoute(agv_id, scenario.tasks_of(agv_id), positions, events)
    return Schedule(
        instance.name,
        [routes[r.id] for r in schedule.agvs],
        None,
        {**schedule.meta, "method": "prioritized+improved"},
    )


def improve_schedule(
    instance: Instance,
    scenario: Scenario,
    schedule: Schedule,
    nets: dict[str, AGVNetwork],
    blocked: frozenset[Cell],
    key: Callable[[Objectives], tuple[float, ...]],
    *,
    pairs: bool = True,
    rounds: int = MAX_ROUNDS,
) -> Schedule:
    """A valid schedule at least as good as ``schedule`` by ``key`` (smaller is better,
    compared as tuples: a lexicographic order).

    ``schedule`` must be valid and carry its objectives; ``nets`` are the busy AGVs' networks
    (any deadlines: a move that leaves them is simply not found). ``pairs``: try the pair
    replans too (each costs two routes); ``rounds``: at most this many rounds.
    """
    best, best_key = schedule, key(schedule.values())
    busy = [a for a in scenario.agv_ids if a in nets]
    moves = [(a,) for a in busy] + (list(permutations(busy, 2)) if pairs else [])
    for _ in range(rounds):
        improved = False
        for free in moves:
            candidate = _replan(instance, scenario, nets, best, free, blocked)
            if candidate is None:
                continue
            report = validate_schedule(candidate, instance)
            if report.ok and key(report.objectives) < best_key:
                best = candidate.with_values(report.objectives)
                best_key = key(report.objectives)
                improved = True
        if not improved:
            break
    return best
