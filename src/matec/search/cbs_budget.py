"""Conflict-based search under a budget on the AGVs' total energy: the lexicographic
``(G1, G3)`` optimum of one scenario among the schedules with ``G3 <= budget``.

A front's zone ``G3 <= u`` (:mod:`matec.milp.cbs_zones`) is no per-AGV cap: its least-G1
schedules may trade time for energy (an AGV waiting unloaded before a pickup instead of loaded
after it), which :func:`matec.search.cbs.cbs_scenario` — each AGV's path of least time, then
least energy — never looks at. Here each AGV's low level returns its whole *frontier* under the
node's constraints, and the high level chooses one point per AGV within the budget.

**Low level.** AGV ``a`` under constraints ``C`` (each with a finish cap and an energy cap, see
below): its frontier ``F_a(C)`` is the list of ``(time, energy)`` points, time ascending and
energy strictly descending, of the least-time path with energy at most ``e`` for
``e = cap, e_1 - 1, e_2 - 1, ...`` until no path is left
(:func:`matec.search.cbs.plan_frontier`, one layered search lowering its energy cap below each
point found). Every path of ``a`` meeting ``C`` with time ``T`` and energy ``E`` is weakly
dominated by a point of ``F_a(C)``: the point of the last cap at least ``E`` has time at most
``T`` (the least time under that cap) and energy at most ``E`` (else the next cap would be at
least ``E`` too, and a path within it exists).

**High level.** A node holds the AGVs' constraints and frontiers; its cost is the least packed
``(sum T_a, sum E_a)`` over one point per AGV with ``sum E_a <= budget`` (a multiple-choice
knapsack, :func:`_cheapest_choices`, exact by dynamic programming over the partial sums'
Pareto set). Nodes are expanded best first on that cost (a child's at least its parent's). The
chosen points' paths conflict-free: a schedule within the budget; otherwise a conflict splits the
node as in :func:`matec.search.cbs.split` (the children of up to
:data:`matec.search.cbs.CONFLICTS_TRIED` conflicts are computed, the split is on the one whose
cheapest child is dearest). A node whose knapsack has no solution holds no schedule within the
budget and is dropped.

**Why it is exact.** (i) Canonical schedules suffice, and the exchanges that make a schedule
canonical raise no AGV's time or energy (:mod:`matec.search.cbs`, caps), so they keep it within
the budget. (ii) The splits are those of :mod:`matec.search.cbs`: every conflict-free schedule
meeting a node's constraints meets some child's. (iii) A node's cost is a lower bound of every
schedule meeting its constraints within the budget: each AGV's part is dominated by a frontier
point, those points are a feasible choice of the knapsack (their energies sum to at most the
schedule's ``G3 <= budget``) with sums at most ``(G1, G3)``. So the least key of the open nodes
bounds the optimum, at a budget stop too, and the first conflict-free node popped is optimal.
The AGVs' caps are implied by the budget (and the zone's caps): an AGV's energy is at most the
budget less the others' least energies, and under ``per_second`` energy each of its seconds
costs at least the unloaded rate beyond its least loaded excess (``E_a >= E_UL T_a + X_a``), so
its time is at most ``(cap - X_a) / E_UL``; with finite finish caps the constraint tree is
finite and an exhausted search proves that no schedule meets the budget. (iv) Every schedule
returned goes through the project validator, objectives recomputed.
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass, field
from fractions import Fraction
from math import ceil, floor

from matec.instance import Instance
from matec.scenario import Scenario
from matec.search.automaton import energy_unit
from matec.search.cbs import (
    CACHE_SIZE,
    ENERGY_BITS,
    ENERGY_MASK,
    Budget,
    CBSResult,
    CBSStatus,
    Conflict,
    Constraints,
    _conflict_sample,
    _Search,
    _search_of,
    count_conflicts,
    find_conflicts,
    out_of_budget,
    plan_frontier,
    push_children,
    split,
    validated_schedule,
)

#: optimal choices of the knapsack tried per node (the one with fewest conflicts is kept)
TIES_KEPT = 4

Point = tuple[int, list[int]]  # (packed cost, path)


@dataclass(order=True)
class _BudgetNode:
    """A constraint-tree node: ``key`` a proven lower bound of every schedule meeting its
    constraints within the budget; ``paths`` the chosen frontier points' paths."""

    key: int
    conflicts: int
    order: int
    constraints: list[Constraints] = field(compare=False)
    frontiers: list[list[Point]] = field(compare=False)
    paths: list[list[int]] = field(compare=False)
    #: the children of the evaluated conflicts (one list per conflict), once evaluated
    splits: list[list[_BudgetNode]] | None = field(default=None, compare=False)


@dataclass
class _Frontiers:
    """The frontiers of one scenario's AGVs, by AGV and constraints (a frontier depends on
    nothing else: it is kept for every search of the scenario)."""

    run: _Search
    kept: dict[tuple[int, Constraints], list[Point]] = field(default_factory=dict)

    def of(self, who: int, cons: Constraints) -> list[Point]:
        """``F_who(cons)`` (module docstring); ``cons`` must have an energy cap."""
        key = (who, cons)
        if key not in self.kept:
            self.run.low_level += 1
            if len(self.kept) > CACHE_SIZE:
                self.kept.clear()
            self.kept[key] = plan_frontier(self.run.agents[who], cons)
        return self.kept[key]


_FRONTIERS: dict[int, _Frontiers] = {}


def _frontiers_of(run: _Search) -> _Frontiers:
    """The frontier cache of one scenario's search (:func:`matec.search.cbs._search_of`)."""
    if id(run) not in _FRONTIERS or _FRONTIERS[id(run)].run is not run:
        _FRONTIERS.clear()  # the scenario's search was replaced: its frontiers go with it
        _FRONTIERS[id(run)] = _Frontiers(run)
    return _FRONTIERS[id(run)]


def _cheapest_choices(frontiers: list[list[Point]], budget: int) -> list[tuple[int, ...]]:
    """The choices (one point index per AGV) of least packed ``(sum time, sum energy)`` with
    ``sum energy <= budget``, at most :data:`TIES_KEPT` of them (empty: none within it).

    Dynamic programming over the AGVs: the partial sums' Pareto set in (time, energy), each
    with its choices; a partial sum that cannot be completed within the budget by the remaining
    AGVs' least energies is dropped (exact: the dropped sums have no feasible completion, and
    a dominated sum has a completion at least as good from the one dominating it)."""
    least = [min(c & ENERGY_MASK for c, _ in f) for f in frontiers]
    rest = [sum(least[i:]) for i in range(len(frontiers) + 1)]
    states: dict[tuple[int, int], list[tuple[int, ...]]] = {(0, 0): [()]}
    for a, points in enumerate(frontiers):
        grown: dict[tuple[int, int], list[tuple[int, ...]]] = {}
        for (t, e), choices in states.items():
            for i, (cost, _) in enumerate(points):
                energy = e + (cost & ENERGY_MASK)
                if energy + rest[a + 1] > budget:
                    continue
                key = (t + (cost >> ENERGY_BITS), energy)
                into = grown.setdefault(key, [])
                into += [c + (i,) for c in choices][: TIES_KEPT - len(into)]
        pareto: dict[tuple[int, int], list[tuple[int, ...]]] = {}
        best_energy = None
        for key in sorted(grown):  # time ascending, then energy: keep energy strictly falling
            if best_energy is None or key[1] < best_energy:
                pareto[key] = grown[key]
                best_energy = key[1]
        states = pareto
    if not states:
        return []
    return states[min(states)]


def _node(
    agents: list, frontiers: list[list[Point]], cons: list[Constraints], budget: int, floor_: int
) -> _BudgetNode | None:
    """The node of ``cons`` with these frontiers (None: no choice within the budget): the
    cheapest choice with the fewest conflicts."""
    choices = _cheapest_choices(frontiers, budget)
    if not choices:
        return None
    best: tuple[int, list[list[int]]] | None = None
    for choice in choices:
        paths = [frontiers[a][i][1] for a, i in enumerate(choice)]
        conflicts = count_conflicts(agents, paths)
        if best is None or conflicts < best[0]:
            best = (conflicts, paths)
    assert best is not None
    choice = choices[0]
    cost = sum(frontiers[a][i][0] for a, i in enumerate(choice))
    return _BudgetNode(max(cost, floor_), best[0], 0, cons, frontiers, best[1])


def _children(
    agents: list,
    frontier: _Frontiers,
    node: _BudgetNode,
    conflicts: list[Conflict],
    budget: int,
) -> list[list[_BudgetNode]]:
    """Per sampled conflict (:func:`matec.search.cbs._conflict_sample`) its children with a
    choice within the budget (an AGV's frontier is recomputed only when one of its points
    breaks the child's constraints: else it is the same frontier); stops after a conflict
    without children."""
    options = []
    for conflict in _conflict_sample(conflicts):
        kids = []
        for cons in split(conflict, node.constraints):
            fronts = list(node.frontiers)
            for who, (old, new) in enumerate(zip(node.constraints, cons, strict=True)):
                if old is not new and not all(
                    new.allows(agents[who], path, cost) for cost, path in fronts[who]
                ):
                    fronts[who] = frontier.of(who, new)
            if all(fronts):
                kid = _node(agents, fronts, cons, budget, node.key)
                if kid is not None:
                    kids.append(kid)
        options.append(kids)
        if not kids:
            break
    return options


def _staircase_max(frontiers: list[list[Point]]) -> list[Point]:
    """The Pareto points of ``t -> max_k g_k(t)``, ``g_k(t)`` the least energy of frontier
    ``k``'s points of time at most ``t``: a path dominated by a point of every frontier is
    dominated by one of these (paths left empty: a bound, not a plan)."""
    times = sorted({c >> ENERGY_BITS for f in frontiers for c, _ in f})
    out: list[Point] = []
    for t in times:
        worst = -1
        for f in frontiers:
            below = [c & ENERGY_MASK for c, _ in f if c >> ENERGY_BITS <= t]
            if not below:
                worst = -1
                break
            worst = max(worst, min(below))
        if worst >= 0 and (not out or worst < out[-1][0] & ENERGY_MASK):
            out.append(((t << ENERGY_BITS) + worst, []))
    return out


def _split_bound(node: _BudgetNode, splits: list[list[_BudgetNode]], budget: int) -> int:
    """A proven lower bound of every schedule of ``node`` within the budget from its evaluated
    splits: such a schedule meets one child per conflict, so each AGV's part is dominated by a
    point of each chosen child's frontier of it, hence by a point of their staircase maximum
    (:func:`_staircase_max`); the knapsack over those, least over the choices (at least the
    node's key)."""
    best: int | None = None
    for choice in itertools.product(*splits):
        fronts = [
            _staircase_max([node.frontiers[a], *(k.frontiers[a] for k in choice)])
            for a in range(len(node.frontiers))
        ]
        if not all(fronts):
            continue
        picks = _cheapest_choices(fronts, budget)
        if not picks:
            continue  # no schedule of this choice within the budget
        total = sum(fronts[a][i][0] for a, i in enumerate(picks[0]))
        if best is None or total < best:
            best = total
            if best <= node.key:
                break
    return node.key if best is None else max(node.key, best)


def cbs_budget(
    instance: Instance,
    scenario: Scenario,
    budget: float,
    agv_finish_by: dict[str, int],
    agv_energy_by: dict[str, float],
    *,
    max_nodes: int = 100_000,
    time_limit: float | None = None,
    stop_at_g1: int | None = None,
    stop_at_g3: float | None = None,
    within: Budget | None = None,
) -> CBSResult:
    """The lexicographic ``(G1, G3)`` optimum of ``scenario`` over the schedules with ``G3 <=
    budget`` (J), every busy AGV ``a`` finishing by ``agv_finish_by[a]`` and using at most
    ``agv_energy_by[a]`` J (caps every such schedule meets: the caller proves them, see the
    module docstring), by conflict-based search with per-AGV frontiers.

    Status ``optimal`` (with the validated schedule), ``infeasible`` (no such schedule), or
    ``limit`` at ``max_nodes`` expanded nodes, ``time_limit`` CPU seconds (of this thread), once
    ``within``'s ``stop()`` is true, or once the bound
    reaches ``(stop_at_g1, stop_at_g3)`` (``stop_at_g3`` None: ``stop_at_g1`` alone); at a limit
    ``bound_g1`` is a proven lower bound of G1 over those schedules (and ``bound_g3``, at the
    stop of a reached target, of G3 among those with ``G1 <= bound_g1``). ``within`` (if given)
    stands for ``max_nodes`` and ``time_limit``, and adds its ``stop()``."""
    stop = None
    if within is not None:
        max_nodes, time_limit, stop = within.nodes, within.seconds, within.stop
    started, cpu_started = time.perf_counter(), time.thread_time()
    run = _search_of(instance, scenario, True)
    agents = run.agents
    low_before = run.low_level
    unit = energy_unit(instance)
    units = floor(Fraction(str(budget)) / unit)
    target = None
    if stop_at_g1 is not None:
        target = stop_at_g1 << ENERGY_BITS
        if stop_at_g3 is not None:
            target += ceil(Fraction(str(stop_at_g3)) / unit)
    counts = {"nodes": 0, "generated": 0}

    def result(
        status: CBSStatus, key: int | None, why: str, paths: list | None = None
    ) -> CBSResult:
        schedule = objectives = None
        g1 = None if key is None else key >> ENERGY_BITS
        g3 = None if key is None else float((key & ENERGY_MASK) * unit)
        if paths is not None:
            schedule = validated_schedule(instance, scenario, agents, paths, status)
            objectives = schedule.values()
            g3 = objectives.G3
        return CBSResult(
            status,
            g1,
            g3,
            schedule,
            objectives,
            counts["nodes"],
            counts["generated"],
            run.low_level - low_before,
            time.perf_counter() - started,
            why,
        )

    frontier = _frontiers_of(run)
    busy = [a for a, tasks in scenario.items() if tasks]
    root = [
        Constraints(
            finish_by=agv_finish_by[a],
            energy_by=floor(Fraction(str(agv_energy_by[a])) / unit),
        )
        for a in busy
    ]
    fronts = [frontier.of(who, cons) for who, cons in enumerate(root)]
    if any(not f for f in fronts):
        return result(
            CBSStatus.INFEASIBLE, None, "an AGV cannot complete its route within its caps"
        )
    node = _node(agents, fronts, root, units, 0)
    if node is None:
        return result(CBSStatus.INFEASIBLE, None, "the AGVs alone exceed the energy budget")
    heap = [node]
    counts["generated"] = 1
    while heap:
        node = heapq.heappop(heap)
        if target is not None and node.key >= target:
            return result(CBSStatus.LIMIT, node.key, "the target bound is proven")
        if node.splits is None:
            conflicts = find_conflicts(agents, node.paths)
            if not conflicts:
                return result(
                    CBSStatus.OPTIMAL, node.key, "conflict-free node of least cost", node.paths
                )
            if out_of_budget(counts["nodes"], max_nodes, cpu_started, time_limit, stop):
                bound = (node.key >> ENERGY_BITS) << ENERGY_BITS  # G3 no bound at other G1
                return result(CBSStatus.LIMIT, bound, "budget reached")
            options = _children(agents, frontier, node, conflicts, units)
            bypass = next(
                (
                    k
                    for kids in options
                    for k in kids
                    if k.key == node.key and k.conflicts < node.conflicts
                ),
                None,
            )
            if bypass is not None:  # same cost, fewer conflicts: the node takes its paths
                node.paths, node.conflicts = bypass.paths, bypass.conflicts
                heapq.heappush(heap, node)
                continue
            if any(not kids for kids in options):
                continue  # some conflict has no child within the budget: nor has the node
            node.splits = options
            lower = _split_bound(node, options, units)
            if lower > node.key:  # a proven better bound: back into the queue
                node.key = lower
                heapq.heappush(heap, node)
                continue
        counts["nodes"] += 1
        chosen = max(node.splits, key=lambda kids: (min(k.key for k in kids), -len(kids)))
        push_children(heap, node, chosen, counts)
    return result(CBSStatus.INFEASIBLE, None, "every constraint-tree node exhausted")


def least_alone(
    instance: Instance,
    scenario: Scenario,
    agv_finish_by: dict[str, int],
    agv_energy_by: dict[str, float],
) -> dict[str, tuple[int, float]] | None:
    """Per busy AGV alone (no other AGV's constraints) within its caps: its least running time
    and its least energy (J), each over its paths within the caps (None: some AGV has none)."""
    run = _search_of(instance, scenario, True)
    unit = energy_unit(instance)
    frontier = _frontiers_of(run)
    busy = [a for a, tasks in scenario.items() if tasks]
    out = {}
    for who, a in enumerate(busy):
        cons = Constraints(
            finish_by=agv_finish_by[a], energy_by=floor(Fraction(str(agv_energy_by[a])) / unit)
        )
        points = frontier.of(who, cons)
        if not points:
            return None
        out[a] = (points[0][0] >> ENERGY_BITS, float((points[-1][0] & ENERGY_MASK) * unit))
    return out
