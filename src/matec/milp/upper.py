"""A quick feasible schedule by prioritized planning on the staged networks (an upper bound).

The solve layer uses it only to choose the horizon: a feasible schedule of value ``v`` tells how
late any AGV of a schedule at least as good can finish (:mod:`matec.milp.horizon`), so one model
with those deadlines already contains the optimum. AGVs are planned one at a time in each of a few
priority orders; each takes the earliest-finishing route in its own network that avoids the cells,
swaps and parking spots of the AGVs planned before it, and never parks on a cell they still need.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise, permutations

import numpy as np

from matec.grid import Cell
from matec.instance import Instance
from matec.milp.network import FINISH, AGVNetwork, build_network, idle_blocks
from matec.scenario import Scenario
from matec.schedule import AGVRoute, Event, Schedule
from matec.validator import validate_schedule


class _Reservations:
    """Cells, moves and parking spots taken by the AGVs planned so far."""

    def __init__(self) -> None:
        self.cells: set[tuple[Cell, int]] = set()
        self.moves: set[tuple[Cell, Cell, int]] = set()
        self.parked: dict[Cell, int] = {}  # cell -> first second it is parked on for good
        self.last_use: dict[Cell, int] = {}  # cell -> last second some planned AGV is on it

    def free(self, cell: Cell, t: int) -> bool:
        return (cell, t) not in self.cells and not (cell in self.parked and t >= self.parked[cell])

    def add(self, positions: list[Cell]) -> None:
        for t, c in enumerate(positions):
            self.cells.add((c, t))
            self.last_use[c] = max(self.last_use.get(c, -1), t)
        for t in range(len(positions) - 1):
            self.moves.add((positions[t], positions[t + 1], t))
        self.parked[positions[-1]] = len(positions) - 1


def _earliest_route(
    net: AGVNetwork, res: _Reservations, depots_later: set[Cell], hold: int = 0
) -> tuple[list[Cell], list[Event]] | None:
    """Earliest-finishing route avoiding the reservations: dynamic programming over the arcs in
    order of their start second (the first arc reaching a node is its predecessor; the first
    finish arc met is the earliest), one second at a time in numpy."""
    arrays = net.arc_arrays()
    finishing = arrays.kind == FINISH
    usable = free_arcs(net, res, depots_later) & ~finishing
    if hold:  # the first AGV held at its start for ``hold`` seconds
        usable &= ~((arrays.start < hold) & (arrays.target != arrays.origin))
    done = np.zeros(len(net.arcs), dtype=bool)  # finish arcs after every planned use of the cell
    for j in np.flatnonzero(finishing).tolist():
        done[j] = net.arcs[j].t > res.last_use.get(net.arcs[j].cell, -1)
    reached = np.zeros(len(net.nodes), dtype=bool)
    reached[net.source] = True
    pred = np.full(len(net.nodes), UNREACHED, dtype=np.int64)
    pred[net.source] = -1
    for lo, hi in pairwise(arrays.steps.tolist()):
        step = arrays.order[lo:hi]
        live = step[reached[arrays.tail[step]]]
        finished = live[done[live]]
        if len(finished):
            return trace_route(net, pred, int(finished[0]))
        go = live[usable[live]]
        heads = arrays.head[go]
        fresh = ~reached[heads]
        first_heads, first = np.unique(heads[fresh], return_index=True)
        pred[first_heads] = go[fresh][first]
        reached[first_heads] = True
    return None


#: ``pred`` of a node no route reached
UNREACHED = -2


def trace_route(
    net: AGVNetwork, pred: Sequence[int] | np.ndarray, last_arc: int
) -> tuple[list[Cell], list[Event]]:
    """The cells (one per second) and events of the path ending with ``last_arc``, followed back
    through ``pred`` (per node the arc that reached it; -1 at the start node)."""
    arcs = [last_arc]
    node = net.arcs[last_arc].tail
    while pred[node] != -1:
        arcs.append(int(pred[node]))
        node = net.arcs[arcs[-1]].tail
    arcs.reverse()
    positions = [net.arcs[arcs[0]].cell]
    events = []
    for j in arcs:
        arc = net.arcs[j]
        if arc.event is not None:
            events.append(Event(arc.t, *arc.event))
        positions.extend([arc.to] * arc.duration)
    return positions, events


def free_arcs(net: AGVNetwork, res: _Reservations, depots_later: set[Cell]) -> np.ndarray:
    """Per arc of ``net``: the cell it goes to is free at each of its seconds (no planned AGV
    there, none parked there by then), at second 1 not the depot of an AGV planned later, and
    it is no move a planned AGV makes the other way in the same second (a swap)."""
    arrays = net.arc_arrays()
    ids = arrays.cell_ids
    taken = np.zeros((len(ids), arrays.horizon + 1), dtype=bool)  # planned AGVs per second
    for c, t in res.cells:
        if c in ids and t <= arrays.horizon:
            taken[ids[c], t] = True
    parked = np.full(len(ids), arrays.horizon + 1, dtype=np.int64)  # parked there from
    for c, t0 in res.parked.items():
        if c in ids:
            parked[ids[c]] = t0
    blocked = taken[arrays.cells, arrays.seconds] | (arrays.seconds >= parked[arrays.cells])
    if depots_later:
        depot = np.zeros(len(ids), dtype=bool)
        depot[[ids[c] for c in depots_later if c in ids]] = True
        blocked |= (arrays.seconds <= 1) & depot[arrays.cells]
    bad = np.bincount(arrays.index[blocked], minlength=len(net.arcs)) > 0
    # a swap needs a planned AGV on the move's target at its start and on its origin after it
    moves = arrays.moves
    start = arrays.start[moves]
    maybe = taken[arrays.target[moves], start] & taken[arrays.origin[moves], start + 1]
    for j in moves[maybe].tolist():
        arc = net.arcs[j]
        bad[j] |= (arc.to, arc.cell, arc.t) in res.moves
    return ~bad


#: arc visits of the earliest-route passes one call may spend (priority orders x depot holds x
#: the networks' arcs): the reference case's networks get all 24 passes, a 21x47 scenario's
#: (0.8M arcs at slack 8 on 100 tasks, where every pass failed) a few
ORDER_WORK = 4_000_000


def prioritized_schedule(
    instance: Instance, scenario: Scenario, slack: int, max_orders: int = 6
) -> Schedule | None:
    """The best valid schedule found over a few priority orders (None if every order fails), at
    most :data:`ORDER_WORK` arc visits of passes."""
    from matec.relaxation.bounds import scenario_bound

    bound = {b.agv: b.time for b in scenario_bound(instance, scenario).agvs}
    sequences = dict(scenario.items())
    blocked = idle_blocks(instance, sequences)
    nets = {}
    for agv_id, tasks in scenario.items():
        if tasks:
            net = build_network(instance, agv_id, tasks, bound[agv_id] + slack, blocked)
            if net.unreachable or net.source < 0:
                return None
            nets[agv_id] = net
    busy = [a for a in scenario.agv_ids if sequences[a]]
    best: Schedule | None = None
    orders = list(permutations(sorted(busy, key=lambda a: -bound[a])))[:max_orders]
    runs = max(1, ORDER_WORK // max(1, sum(len(net.arcs) for net in nets.values())))
    for hold in (0, 2, 4, 8):  # hold the first AGV at its depot when nobody else gets through
        for order in orders:
            runs -= 1
            if runs < 0:
                return best
            schedule = _plan_order(instance, scenario, nets, order, blocked, hold)
            if schedule is None:
                continue
            report = validate_schedule(schedule, instance)
            if report.ok and (best is None or report.objectives.G1 < best.values().G1):
                best = schedule.with_values(report.objectives)
                total = report.objectives.G1
                if total <= sum(bound.values()):
                    return best  # attains the relaxation bound: no order can do better
        if best is not None:
            return best
    return best


def _plan_order(
    instance: Instance,
    scenario: Scenario,
    nets: dict[str, AGVNetwork],
    order: tuple[str, ...],
    blocked: frozenset[Cell],
    hold: int = 0,
) -> Schedule | None:
    res = _Reservations()
    for c in blocked:
        res.parked[c] = 0
    routes: dict[str, AGVRoute] = {}
    for i, agv_id in enumerate(order):
        later = {instance.agv(a).start for a in order[i + 1 :]}
        found = _earliest_route(nets[agv_id], res, later, hold if i == 0 else 0)
        if found is None:
            return None
        positions, events = found
        res.add(positions)
        routes[agv_id] = AGVRoute(agv_id, scenario.tasks_of(agv_id), positions, events)
    all_routes = [
        routes.get(a) or AGVRoute(a, (), [instance.agv(a).start], []) for a in scenario.agv_ids
    ]
    return Schedule(
        instance.name, all_routes, None, {"method": "prioritized", "order": list(order)}
    )
