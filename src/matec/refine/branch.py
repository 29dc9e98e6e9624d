"""Branch-and-bound over assignments: the exact front without a table of all scenarios.

The search tree builds a scenario one decision at a time, in the order of its encoding
(:mod:`matec.relaxation.vectorised`): the task list of AGV 1 is extended one task at a time until
the search *closes* it, then that of AGV 2, and so on. A node is a partial assignment — the closed
AGVs' lists, the *current* AGV's list so far, the *remaining* tasks, the *open* AGVs after the
current one (no task yet). Every scenario is exactly one leaf (all tasks placed; open AGVs idle),
reached on exactly one path, so each scenario is explored at most once.

**Node bound.** Each node carries a vector ``LB(node)`` on G1..G4 that is below the collision-free
MDTSP bound (:mod:`matec.relaxation.bounds`) of *every* completion, hence below every achievable
point of every scenario in its subtree. Write ``R`` for the remaining tasks, ``x`` for the end of
the current list (its last pod, or its depot while the list is empty), ``active`` for the current
and the open AGVs. In a completion the unloaded metres not yet fixed are exactly the arcs leaving
``x``, the tasks of ``R`` and the depots of open AGVs that get work (one arc each), and equally the
arcs entering the tasks of ``R`` and the depots of active AGVs that end a route (one each). So

* ``U_rest >= max(sum of each tail's cheapest possible out-arc, sum of each head's cheapest
  possible in-arc)`` — the cheapest over the arcs the node still allows: into a task of ``R`` from
  ``x``, another task of ``R`` or an open depot; back to a depot from ``R`` (or from ``x``, for the
  current AGV's own depot); an idle AGV (where allowed) has no arc at all. No triangle inequality
  is used (the movement rule can make a detour through a pod shorter than the direct leg).
* Loaded metres and dwells of every task are fixed (round trip to the nearest workstation), so
  ``G1 >= closed times + current time so far + work of R + U_rest``, and G3 likewise with the
  energy rates (energy is ``E_L`` x loaded and ``E_UL`` x unloaded quantities, both models).
* ``G2 >= max(closed AGVs' times; the current AGV's time so far plus its cheapest way to finish;
  for each task of ``R`` the cheapest active AGV that can serve it: its work plus its cheapest
  in-arc and out-arc; (G1 bound - closed times) / number of active AGVs)`` — the maximum is at
  least every AGV's time and at least their mean; G4 the same with energies.

Every term is a minimum over a superset of what the completion does, so ``LB(node)`` is below the
completion's MDTSP vector; a child's bound is raised to its parent's (also valid for it). At a
leaf the formula *is* the scenario's MDTSP bound (same integers, the same float sums as the
table), and where the capacity relaxation is affordable the leaf takes that instead
(:mod:`matec.relaxation.capacity`, never lower). With non-integer energy rates the inner nodes'
energy bounds are lowered by a relative 1e-9 so that rounding can never lift them above a
completion's.

**Pruning.** A node is dropped as soon as a true point found so far weakly dominates its bound
(``e <= LB(node)``): every point ``z`` of every scenario below it has ``z >= LB(node) >= e``, so it
is weakly dominated by the achieved ``e`` and adds no new non-dominated vector — the same argument
as Algorithm 1's screening and bound-and-prune's (docs/refinement.md). Leaves that survive go to
the MILP through the same :class:`~matec.refine.execute.SolveRunner` (executors, results store,
resume). So the front's *vectors* equal those of enumeration; its rows name the solved scenarios
reaching each vector (like bound-and-prune's, not every scenario that would reach it).

**Order.** Best-first on the sum of the four bounds, each divided by the root's bound (ties:
deeper first, then creation order), so good true points come early. A leaf whose bound is weakly
dominated by the bound of a leaf still being solved is *held* until that result is in (on open
layouts most true points equal their bound, and then the held leaf is pruned for free).

**Anytime.** With a time budget the search stops picking and stops the solves still running
(their leaves stay open). The bounds of the open nodes, of the held and stopped leaves and of the
leaves whose solve was not conclusive form a certified lower-bound set: every point of every
scenario is weakly dominated by a point found, or lies above one of them. The *gap* is the
multiplicative epsilon indicator of the found front over that set: the least ``g`` such that each
lower bound ``l`` has a found point ``f <= (1+g) l`` in all four objectives (0 when nothing is
open).
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pandas as pd

from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES
from matec.refine.evaluation import Evaluation
from matec.refine.execute import DeadlineReached, SolveRunner

if TYPE_CHECKING:
    from matec.refine.algorithm import Refinement

INF = math.inf
Vector = tuple[float, float, float, float]
G = list(OBJECTIVE_NAMES)
#: Node expansions per call of the picker while waiting for a held leaf's solve.
EXPANSIONS_WHILE_WAITING = 200_000
#: Seconds between two progress reports.
PROGRESS_EVERY = 2.0
#: Open nodes kept in the best-first queue (about 600 bytes each); beyond, the search dives.
MAX_OPEN = 1_000_000


# ----- the instance's data, as Python lists for fast scalar access -----------------------------
@dataclass(frozen=True)
class SearchCosts:
    """Distances and per-task work of one instance (tasks and AGVs in instance order).

    Energy is ``E_L * loaded quantity + E_UL * unloaded quantity``: seconds under ``per_second``
    (lift dwells unloaded; station and release dwells loaded), metres under ``per_metre``.
    """

    agv_ids: tuple[str, ...]
    task_ids: tuple[str, ...]
    depot_to_task: list[list[int]]
    task_to_depot: list[list[int]]
    task_to_task: list[list[int]]
    work_time: list[int]  # loaded round trip + lift + station + release
    work_loaded: list[int]  # energy quantity at the loaded rate
    work_unloaded: list[int]  # energy quantity at the unloaded rate (arcs excluded)
    energy_loaded: float
    energy_unloaded: float
    allow_idle: bool

    @classmethod
    def from_instance(cls, instance: Instance) -> SearchCosts:
        """Read the relaxation's distances once."""
        from matec.relaxation.vectorised import RelaxationCosts

        base = RelaxationCosts.from_instance(instance)
        p = instance.parameters
        loaded = [int(v) for v in base.loaded_metres]
        dwell = p.station_time + p.release_time
        if p.energy_model == "per_second":
            work_loaded = [v + dwell for v in loaded]
            work_unloaded = [p.lift_time] * len(loaded)
        else:
            work_loaded, work_unloaded = list(loaded), [0] * len(loaded)
        return cls(
            base.agv_ids,
            base.task_ids,
            base.depot_to_task.tolist(),
            base.task_to_depot.tolist(),
            base.task_to_task.tolist(),
            [v + dwell + p.lift_time for v in loaded],
            work_loaded,
            work_unloaded,
            float(p.energy_loaded),
            float(p.energy_unloaded),
            p.allow_idle_agvs,
        )

    @property
    def n_agvs(self) -> int:
        """Number of AGVs."""
        return len(self.agv_ids)

    @property
    def integral_rates(self) -> bool:
        """True when both energy rates are whole numbers (then all energy sums are exact)."""
        return self.energy_loaded.is_integer() and self.energy_unloaded.is_integer()

    def energy(self, loaded: float, unloaded: float) -> float:
        """One AGV's energy from its two quantities (the same float operations as the table)."""
        return self.energy_loaded * float(loaded) + self.energy_unloaded * unloaded


class Node(NamedTuple):
    """A partial assignment: closed lists, the current list, the remaining tasks as a bit mask.

    ``closed_*`` aggregate the closed AGVs (times and energies exactly as in the relaxation);
    ``time``, ``loaded``, ``unloaded`` are the current AGV's so far (its arcs up to its last task,
    no return yet).
    """

    lists: tuple[tuple[int, ...], ...]
    remaining: int
    closed_time_sum: int
    closed_time_max: int
    closed_energy_sum: float
    closed_energy_max: float
    time: int
    loaded: int
    unloaded: int
    bound: Vector

    @property
    def agv(self) -> int:
        """Index of the current AGV."""
        return len(self.lists) - 1

    @property
    def depth(self) -> int:
        """Decisions taken so far (tasks placed plus AGVs closed)."""
        return sum(len(t) for t in self.lists) + len(self.lists) - 1

    @property
    def is_leaf(self) -> bool:
        """All tasks are placed (the AGVs after the current one stay idle)."""
        return self.remaining == 0


def tasks_of(mask: int) -> list[int]:
    """Task indices of a bit mask, ascending."""
    out, index = [], 0
    while mask:
        if mask & 1:
            out.append(index)
        mask >>= 1
        index += 1
    return out


def scenario_key(costs: SearchCosts, lists: tuple[tuple[int, ...], ...]) -> str:
    """The scenario key of a leaf (AGVs after the listed ones idle)."""
    parts = []
    for i, agv in enumerate(costs.agv_ids):
        tasks = lists[i] if i < len(lists) else ()
        parts.append(f"{agv}:{','.join(costs.task_ids[t] for t in tasks) if tasks else '-'}")
    return "|".join(parts)


# ----- bounds ----------------------------------------------------------------------------------
def node_bound(costs: SearchCosts, node: Node) -> Vector:
    """``LB(node)``: G1..G4 below the MDTSP bound of every completion (module docstring)."""
    c, m = node.agv, costs.n_agvs
    rest = tasks_of(node.remaining)
    d_dt, d_td, d_tt = costs.depot_to_task, costs.task_to_depot, costs.task_to_task
    idle = costs.allow_idle
    busy = bool(node.lists[c])
    last = node.lists[c][-1] if busy else -1
    row_x = d_tt[last] if busy else d_dt[c]  # arcs out of the current end x
    stop = d_td[c][last] if busy else (0 if idle else INF)  # the current AGV ends now
    opened = range(c + 1, m)

    in_rest = {t: min((d_tt[u][t] for u in rest if u != t), default=INF) for t in rest}
    out_rest = {t: min((d_tt[t][u] for u in rest if u != t), default=INF) for t in rest}
    home = {i: min((d_td[i][u] for u in rest), default=INF) for i in range(c, m)}

    heads = sum(
        min(row_x[t], in_rest[t], min((d_dt[i][t] for i in opened), default=INF)) for t in rest
    )
    heads += min(stop, home[c]) + sum(0 if idle else home[i] for i in opened)
    tails = min(stop, min((row_x[u] for u in rest), default=INF))
    tails += sum(min(out_rest[t], min(d_td[i][t] for i in range(c, m))) for t in rest)
    tails += sum(0 if idle else min(d_dt[i][u] for u in rest) for i in opened)
    arcs = max(heads, tails)

    work_time = sum(costs.work_time[t] for t in rest)
    work_loaded = sum(costs.work_loaded[t] for t in rest)
    work_unloaded = sum(costs.work_unloaded[t] for t in rest)
    active_time = node.time + work_time + arcs
    active_energy = costs.energy(node.loaded + work_loaded, node.unloaded + work_unloaded + arcs)
    k = m - c

    # the current AGV: stop now, or serve at least one more task and go home
    finish = stop
    finish_energy = costs.energy(node.loaded, node.unloaded + stop) if stop < INF else INF
    if rest:
        first = min(row_x[t] + costs.work_time[t] for t in rest)
        finish = min(finish, first + home[c])
        first_e = min(
            costs.energy_loaded * costs.work_loaded[t]
            + costs.energy_unloaded * (row_x[t] + costs.work_unloaded[t])
            for t in rest
        )
        finish_energy = min(
            finish_energy, costs.energy(node.loaded, node.unloaded + home[c]) + first_e
        )
    g2 = max(node.closed_time_max, node.time + finish, math.ceil(active_time / k))
    g4 = max(node.closed_energy_max, finish_energy, active_energy / k)
    for t in rest:  # some active AGV serves t: its work plus a way in and a way out
        own_in, own_out = min(row_x[t], in_rest[t]), min(d_td[c][t], out_rest[t])
        serve = node.time + costs.work_time[t] + own_in + own_out
        serve_e = costs.energy(
            node.loaded + costs.work_loaded[t],
            node.unloaded + costs.work_unloaded[t] + own_in + own_out,
        )
        for i in opened:
            way = min(d_dt[i][t], in_rest[t]) + min(d_td[i][t], out_rest[t])
            serve = min(serve, costs.work_time[t] + way)
            serve_e = min(serve_e, costs.energy(costs.work_loaded[t], costs.work_unloaded[t] + way))
        g2, g4 = max(g2, serve), max(g4, serve_e)
    g1 = node.closed_time_sum + active_time
    g3 = node.closed_energy_sum + active_energy
    if rest and not costs.integral_rates:
        g3, g4 = g3 * (1 - 1e-9), g4 * (1 - 1e-9)
    return (float(g1), float(g2), g3, g4)


def leaf_objectives(costs: SearchCosts, node: Node) -> Vector:
    """The MDTSP bound of a leaf's scenario (bit-identical to the enumerated table's)."""
    c = node.agv
    back = costs.task_to_depot[c][node.lists[c][-1]] if node.lists[c] else 0
    time_ = node.time + back
    energy = costs.energy(node.loaded, node.unloaded + back) if node.lists[c] else 0.0
    times = max(node.closed_time_max, time_)
    return (
        float(node.closed_time_sum + time_),
        float(times),
        node.closed_energy_sum + energy,
        max(node.closed_energy_max, energy),
    )


def root(costs: SearchCosts, n_tasks: int) -> Node:
    """The empty assignment."""
    node = Node(((),), (1 << n_tasks) - 1, 0, 0, 0.0, 0.0, 0, 0, 0, (0.0, 0.0, 0.0, 0.0))
    return node._replace(bound=node_bound(costs, node))


def children(costs: SearchCosts, node: Node) -> list[Node]:
    """Every feasible one-decision extension: append a remaining task, or close the current AGV.

    Infeasible ones are never generated: without idle AGVs each open AGV must keep a task it can
    get, and the last AGV is never closed while tasks remain.
    """
    c, m = node.agv, costs.n_agvs
    rest = tasks_of(node.remaining)
    current = node.lists[c]
    need = 0 if costs.allow_idle else m - 1 - c  # tasks the open AGVs still need
    out: list[Node] = []
    if len(rest) - 1 >= need:
        start = costs.task_to_task[current[-1]] if current else costs.depot_to_task[c]
        for t in rest:
            out.append(
                node._replace(
                    lists=(*node.lists[:c], (*current, t)),
                    remaining=node.remaining & ~(1 << t),
                    time=node.time + start[t] + costs.work_time[t],
                    loaded=node.loaded + costs.work_loaded[t],
                    unloaded=node.unloaded + start[t] + costs.work_unloaded[t],
                )
            )
    if c < m - 1 and (current or costs.allow_idle) and len(rest) >= need:
        back = costs.task_to_depot[c][current[-1]] if current else 0
        time_ = node.time + back if current else 0
        energy = costs.energy(node.loaded, node.unloaded + back) if current else 0.0
        out.append(
            node._replace(
                lists=(*node.lists, ()),
                closed_time_sum=node.closed_time_sum + time_,
                closed_time_max=max(node.closed_time_max, time_),
                closed_energy_sum=node.closed_energy_sum + energy,
                closed_energy_max=max(node.closed_energy_max, energy),
                time=0,
                loaded=0,
                unloaded=0,
            )
        )
    bounded = []
    for child in out:
        own = leaf_objectives(costs, child) if child.is_leaf else node_bound(costs, child)
        if not child.is_leaf:
            own = tuple(max(a, b) for a, b in zip(own, node.bound, strict=True))  # type: ignore
        bounded.append(child._replace(bound=own))
    return bounded


# ----- front bookkeeping -----------------------------------------------------------------------
def weakly_covered(bound: Vector, points: list[Vector]) -> bool:
    """True when some point is <= ``bound`` in every objective."""
    return any(
        p[0] <= bound[0] and p[1] <= bound[1] and p[2] <= bound[2] and p[3] <= bound[3]
        for p in points
    )


def add_point(points: list[Vector], point: Vector) -> None:
    """Keep ``points`` the non-dominated (distinct) set of everything added."""
    if weakly_covered(point, points):
        return
    points[:] = [p for p in points if not all(a <= b for a, b in zip(point, p, strict=True))]
    points.append(point)


def epsilon_gap(front: list[Vector], lower: np.ndarray) -> float | None:
    """Least ``g`` with: every row ``l`` of ``lower`` has a front point ``f <= (1+g) l``.

    ``0.0`` when ``lower`` is empty; ``None`` when the front is empty but bounds are open.
    """
    if len(lower) == 0:
        return 0.0
    if not front:
        return None
    f = np.asarray(front, dtype=float)
    low = np.maximum(np.asarray(lower, dtype=float), 1e-12)
    worst = 0.0
    for start in range(0, len(low), 8192):
        ratios = (f[None, :, :] / low[start : start + 8192, None, :]).max(axis=2).min(axis=1)
        worst = max(worst, float(ratios.max()) - 1.0)
    return max(worst, 0.0)


# ----- the search ------------------------------------------------------------------------------
@dataclass
class SearchStats:
    """What the search did so far (reported as progress and in the summary)."""

    explored: int = 0
    pruned: int = 0
    open: int = 0
    held: int = 0
    leaves_solved: int = 0
    leaves_pruned: int = 0
    peak_open: int = 0
    gap: float | None = None
    stopped: bool = False
    elapsed: float = 0.0

    def line(self) -> str:
        """One progress line."""
        gap = "-" if self.gap is None else f"{100 * self.gap:.2f}%"
        return (
            f"bnb {self.elapsed:7.1f} s: nodes explored {self.explored}, pruned "
            f"{self.pruned}, open {self.open}, leaves solved {self.leaves_solved}, "
            f"gap {gap}"
        )


@dataclass
class SearchResult:
    """The outcome of :func:`branch_and_bound` besides the evaluations."""

    stats: SearchStats
    leaf_bounds: dict[str, Vector]  # bound of every evaluated leaf
    lower_set: np.ndarray  # (k, 4) open bounds left (empty when the search ran to the end)
    complete: bool  # False when the time budget stopped it
    relaxation: str
    abandoned: list[str] = field(default_factory=list)  # solves stopped by the time budget


class LeafBounds:
    """A leaf's bound: the MDTSP vector, or the capacity relaxation's where asked and affordable."""

    def __init__(self, instance: Instance, relaxation: str) -> None:
        from matec.vocabulary import Relaxation, parse

        self.relaxation = parse(Relaxation, relaxation, "relaxation")
        self.used: set[str] = set()
        self._station = None
        if relaxation != "mdtsp":
            from matec.relaxation.capacity import StationCosts

            self._station = StationCosts.from_instance(instance)

    def __call__(self, node: Node) -> Vector:
        """The leaf's bound vector."""
        if self._station is None:
            self.used.add("mdtsp")
            return node.bound
        from matec.relaxation.capacity import (
            DEFAULT_MAX_COMBINATIONS,
            capacity_bounds,
            combinations_per_scenario,
        )

        counts = [len(t) for t in node.lists] + [0] * (self._station.base.n_agvs - len(node.lists))
        if (
            self.relaxation == "auto"
            and combinations_per_scenario(self._station.n_stations, counts)
            > DEFAULT_MAX_COMBINATIONS
        ):
            self.used.add("mdtsp")
            return node.bound
        perm = [t for tasks in node.lists for t in tasks]
        tight = capacity_bounds(self._station, np.array([perm]), np.array([counts]))[0]
        self.used.add("capacity")
        return tuple(max(float(a), b) for a, b in zip(tight, node.bound, strict=True))  # type: ignore


def branch_and_bound(
    instance: Instance,
    runner: SolveRunner,
    *,
    relaxation: str = "auto",
    time_budget: float | None = None,
    stored_first: bool = True,
    on_progress: Callable[[SearchStats], None] | None = None,
    max_open: int = MAX_OPEN,
) -> tuple[dict[str, Evaluation], SearchResult]:
    """Best-first branch-and-bound over assignments; leaves solved by ``runner``.

    Returns every evaluation (keyed by scenario) and the search's own record. ``time_budget``
    (seconds) stops the search after that long, the running solves included (their keys are in
    ``SearchResult.abandoned``; the caller stops the workers by leaving the executor).
    ``stored_first``: feed every stored result of the store first (a resumed run prunes with
    all it has); ``False`` uses the store only as a cache in search order.
    ``max_open``: while the queue holds that many nodes, new children go on a depth-first stack
    instead (best child first), so memory stays bounded: at most ``max_open`` plus one stack of
    children per level, whatever the instance.
    """
    started = time.perf_counter()
    costs = SearchCosts.from_instance(instance)
    leaf_bound = LeafBounds(instance, relaxation)
    stats = SearchStats()
    start_node = root(costs, len(costs.task_ids))
    scale = tuple(v if v > 0 else 1.0 for v in start_node.bound)
    counter = itertools.count()
    heap: list[tuple[float, int, int, Node, bool]] = []
    points: list[Vector] = []  # non-dominated true points found
    evaluations: dict[str, Evaluation] = {}
    leaf_bounds: dict[str, Vector] = {}
    in_flight: dict[str, Vector] = {}
    held: list[Node] = []
    dive: list[Node] = []  # depth-first stack while the queue is full
    last_report = [started]

    def scalar(vector: Vector) -> float:
        return sum(b / s for b, s in zip(vector, scale, strict=True))

    def push(node: Node, key: float | None = None, estimated: bool = False) -> None:
        key = scalar(node.bound) if key is None else key
        heapq.heappush(heap, (key, -node.depth, next(counter), node, estimated))

    def report() -> None:
        now = time.perf_counter()
        if on_progress is None or now - last_report[0] < PROGRESS_EVERY:
            return
        last_report[0] = now
        stats.elapsed = now - started
        stats.open, stats.held = len(heap) + len(dive), len(held)
        stats.gap = epsilon_gap(points, open_bounds()) if points else None
        on_progress(stats)

    def open_bounds() -> np.ndarray:
        rows = [entry[3].bound for entry in heap] + [n.bound for n in held + dive]
        rows += list(in_flight.values())
        rows += [leaf_bounds[k] for k, e in evaluations.items() if not e.proven]
        return np.array(rows, dtype=float).reshape(-1, 4)

    def over_budget() -> bool:
        if time_budget is not None and time.perf_counter() - started >= time_budget:
            stats.stopped = True
        return stats.stopped

    def pick() -> str | None:
        expansions = 0
        while (heap or dive) and not over_budget():
            report()
            if in_flight and expansions >= EXPANSIONS_WHILE_WAITING:
                return None
            node, estimated = (dive.pop(), False) if dive else heapq.heappop(heap)[3:]
            if weakly_covered(node.bound, points):
                stats.pruned += 1
                stats.leaves_pruned += node.is_leaf
                continue
            if node.is_leaf:
                if not estimated:  # once: the leaf's capacity bound and a planned schedule
                    node = node._replace(bound=leaf_bound(node))
                    if weakly_covered(node.bound, points):
                        stats.pruned += 1
                        stats.leaves_pruned += 1
                        continue
                    full = len(heap) >= max_open  # then no leaf goes back into the queue
                    guess = (
                        None if full else planned_point(instance, scenario_key(costs, node.lists))
                    )
                    if not full and guess != node.bound:
                        later = INF if guess is None else scalar(guess)
                        push(node, later, estimated=True)  # after the leaves that reach theirs
                        continue
                bound = node.bound
                key = scenario_key(costs, node.lists)
                if key in evaluations or key in in_flight:
                    continue
                if any(weakly_covered(bound, [b]) for b in in_flight.values()):
                    held.append(node)  # wait: the running solve may reach its bound
                    continue
                in_flight[key] = bound
                leaf_bounds[key] = bound
                return key
            stats.explored += 1
            expansions += 1
            kept = []
            for child in children(costs, node):
                if weakly_covered(child.bound, points):
                    stats.pruned += 1
                    stats.leaves_pruned += child.is_leaf
                else:
                    kept.append(child)
            if len(heap) < max_open:
                for child in kept:
                    push(child)
            else:  # bounded memory: depth first below this node, the best child first
                dive.extend(sorted(kept, key=lambda n: scalar(n.bound), reverse=True))
            stats.peak_open = max(stats.peak_open, len(heap) + len(dive))
        if not in_flight and held and not stats.stopped:
            node = held.pop()  # nothing runs that could prune it: solve it now
            key = scenario_key(costs, node.lists)
            in_flight[key] = leaf_bounds[key] = node.bound
            return key
        return None

    def done(evaluation: Evaluation) -> None:
        evaluations[evaluation.key] = evaluation
        in_flight.pop(evaluation.key, None)
        stats.leaves_solved = len(evaluations)
        for point in evaluation.points:
            add_point(points, point.objectives.as_tuple())
        for node in held:  # back into the search: pruned at once if now covered
            push(node, estimated=True)
        held.clear()
        runner.announce_total(len(evaluations) + len(in_flight))
        report()

    if stored_first:  # stored results cost nothing and prune (resume)
        stored = sorted(runner.stored_keys)
        for key in stored:
            leaf_bounds[key] = stored_leaf_bound(costs, instance, key)
        runner.drive(iter_picker(stored), done)
    push(start_node)
    deadline = None if time_budget is None else started + time_budget
    abandoned: list[str] = []
    try:
        runner.drive(pick, done, deadline=deadline)
    except DeadlineReached as stop:  # their leaves stay open (in_flight)
        stats.stopped = True
        abandoned = stop.keys
    stats.open, stats.held = len(heap) + len(dive), len(held)
    lower = open_bounds()
    stats.gap = epsilon_gap(points, lower)
    stats.elapsed = time.perf_counter() - started
    if on_progress is not None:
        on_progress(stats)
    if len(lower):
        from matec.pareto import nondominated_mask

        lower = np.unique(lower[nondominated_mask(lower, keep_duplicates=False)], axis=0)
    used = "capacity" if "capacity" in leaf_bound.used else "mdtsp"
    if leaf_bound.used == {"capacity", "mdtsp"}:
        used = "capacity+mdtsp"
    return evaluations, SearchResult(
        stats, leaf_bounds, lower, complete=not stats.stopped, relaxation=used, abandoned=abandoned
    )


def planned_point(instance: Instance, key: str) -> Vector | None:
    """G1..G4 of the priority planner's schedule for a scenario (``None`` if it finds none).

    Used for the *order* only: a leaf whose planned schedule reaches its bound is solved first
    (its MILP optimum is then that bound), the others wait until their planned value's turn.
    """
    from matec.heuristics.planner import plan
    from matec.scenario import Scenario

    try:
        result = plan(instance, Scenario.from_key(instance, key))
    except Exception:  # noqa: BLE001 - only a priority hint
        return None
    if not result.ok or result.objectives is None:
        return None
    return tuple(float(v) for v in result.objectives.as_tuple())  # type: ignore[return-value]


def iter_picker(keys: list[str]) -> Callable[[], str | None]:
    """A picker that hands out ``keys`` in order."""
    iterator = iter(keys)
    return lambda: next(iterator, None)


def stored_leaf_bound(costs: SearchCosts, instance: Instance, key: str) -> Vector:
    """The MDTSP bound of a stored scenario (for the report)."""
    from matec.relaxation.bounds import scenario_bound
    from matec.scenario import Scenario

    objectives = scenario_bound(instance, Scenario.from_key(instance, key)).objectives
    return tuple(float(v) for v in objectives.as_tuple())  # type: ignore[return-value]


def leaf_table(leaf_bounds: dict[str, Vector], relaxation: str) -> pd.DataFrame:
    """The evaluated leaves with their bounds, shaped like the enumeration's bound table."""
    table = pd.DataFrame([(k, *v) for k, v in leaf_bounds.items()], columns=["key", *G])
    table.attrs["relaxation"] = relaxation
    return table


def search_refinement(
    instance: Instance,
    runner: SolveRunner,
    *,
    relaxation: str = "auto",
    time_budget: float | None = None,
    stored_first: bool = True,
    on_progress: Callable[[SearchStats], None] | None = None,
) -> Refinement:
    """:func:`branch_and_bound` as a :class:`~matec.refine.algorithm.Refinement` for the report.

    Its ``bounds`` table holds the evaluated leaves only; ``extra`` carries the search counts,
    the gap and the certified lower-bound set (``summary``, written to summary.json).
    """
    from matec.refine.algorithm import Refinement, final_front

    started = time.perf_counter()
    evaluations, search = branch_and_bound(
        instance,
        runner,
        relaxation=relaxation,
        time_budget=time_budget,
        stored_first=stored_first,
        on_progress=on_progress,
    )
    s = search.stats
    from matec.relaxation.enumerate import count_for

    counts = {
        "scenarios": count_for(instance),
        "p_init": None,
        "c_add": None,
        "pruned": None,
        "nodes_explored": s.explored,
        "nodes_pruned": s.pruned,
        "nodes_open": s.open,
        "leaves_held": s.held,
        "leaves_solved": s.leaves_solved,
        "peak_open": s.peak_open,
    }
    summary = {
        "gap": s.gap,
        "stopped_by_time_budget": s.stopped,
        "time_budget": time_budget,
        "solves_stopped_by_time_budget": search.abandoned,
        "lower_bound_set": [dict(zip(G, map(float, row), strict=True)) for row in search.lower_set],
    }
    return Refinement(
        "bnb",
        runner.mode,
        leaf_table(search.leaf_bounds, search.relaxation),
        [],
        [],
        [],
        evaluations,
        final_front(evaluations),
        runner.stats,
        time.perf_counter() - started,
        extra={"counts": counts, "summary": summary},
        complete=search.complete,
    )
