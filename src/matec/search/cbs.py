"""Conflict-based search (CBS, Sharon et al. 2015): an exact prover of the (G1, G3) levels of one
fixed scenario, one AGV at a time.

The semantics are those of the joint-state search (:mod:`matec.search.joint`): each busy AGV
follows its automaton (:mod:`matec.search.automaton`: local states, canonical dwells, idle AGVs'
depots removed), one transition per second; two AGVs may not end a second in one cell (vertex
conflict; a finished AGV keeps its final cell for ever) nor swap cells (following is allowed).

**Low level.** For one AGV and a set of *constraints* — vertex ``(c, t)``: not at cell ``c`` at
second ``t`` (for its final cell this includes being parked there after finishing: finishing at
``f`` occupies the cell at every ``t >= f``); edge ``(u, v, t)``: not moving ``u -> v`` from
second ``t`` to ``t + 1`` — an A* over ``(local state, second)`` finds a path minimising the
AGV's ``(running time, energy)`` lexicographically (packed into one integer). Its heuristic is the
AGV's exact lexicographic cost-to-go alone, without constraints (a backward Dijkstra over the
automaton): admissible and consistent, constraints only remove arcs. Once a popped state lies
after the last constraint, its unconstrained optimal completion is feasible and exact, and the
search ends there.

**High level.** A node holds per-AGV constraints and one constrained optimal path per AGV; its
cost is the sum of the per-AGV packed costs, i.e. ``(G1, G3)`` compared lexicographically (both
are sums of per-AGV terms, and the lexicographic minimum of independent per-AGV choices is the
per-AGV lexicographic minimum). Nodes are expanded best first. A conflict-free node is a valid
schedule. Otherwise its first conflict splits it into two children, each adding one constraint
to one AGV and re-planning it:

* vertex conflict of AGVs ``a, b`` at ``(c, t)`` (either may be parked there): ``a`` not at
  ``(c, t)`` / ``b`` not at ``(c, t)``;
* swap of ``a: u -> v`` and ``b: v -> u`` from ``t``: edge ``(u, v, t)`` for ``a`` / ``(v, u, t)``
  for ``b``.

**Optimality proof.** (i) Every valid schedule has a canonical one at least as good in G1 and G3
(the exchange argument of :mod:`matec.search.automaton`); the exchanges keep every AGV's cell at
every second, so they keep every vertex and edge constraint satisfied as well. (ii) *Soundness of
the split*: a conflict-free schedule cannot have both ``a`` and ``b`` at ``(c, t)``, nor both
moves of a swap, so every conflict-free canonical schedule satisfying a node's constraints
satisfies those of at least one child. By induction from the root (no constraints), at any time
every conflict-free canonical schedule satisfies the constraints of some open node (or of a
conflict-free node already found). (iii) *Monotonicity*: the low level is exact, so a node's cost
is at most the cost of every schedule satisfying its constraints (each AGV's part of such a
schedule is a constrained path of that AGV, no cheaper than the optimal one). Hence the least
cost over the open nodes is a lower bound of the (G1, G3) optimum — also when the search stops at
a budget: its G1 component is a proven lower bound of G1 — and the first conflict-free node
popped is lexicographically optimal. (iv) Every schedule returned goes through the project
validator; its objectives are recomputed from it.
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass, field, replace
from enum import StrEnum

from matec.instance import Instance
from matec.milp.network import idle_blocks
from matec.objectives import Objectives
from matec.scenario import Scenario
from matec.schedule import AGVRoute, Event, Schedule
from matec.search.automaton import AGVAutomaton, build_automaton
from matec.validator import validate_schedule

#: bits of the energy part of a packed ``(time, energy)`` cost (energies in automaton units)
ENERGY_BITS = 40
ONE_SECOND = 1 << ENERGY_BITS
ENERGY_MASK = ONE_SECOND - 1

# a constraint: ("v", cell, t) or ("e", from cell, to cell, t), cells numbered x + width * y
Vertex = tuple[int, int]
Edge = tuple[int, int, int]


class CBSStatus(StrEnum):
    """How a conflict-based search ended."""

    OPTIMAL = "optimal"  # lexicographic (G1, G3) optimum proven
    INFEASIBLE = "infeasible"  # every node exhausted: no schedule (only without a budget stop)
    LIMIT = "limit"  # stopped at the node or time budget: ``bound`` is a proven lower bound


@dataclass(frozen=True)
class CBSResult:
    """The outcome of :func:`cbs_scenario`."""

    status: CBSStatus
    bound_g1: int | None  # least G1 of any valid schedule, proven (None: no open node left)
    bound_g3: float | None  # least G3 among schedules with G1 = bound_g1 (None unless optimal)
    schedule: Schedule | None  # the optimal schedule (validated), when optimal
    objectives: Objectives | None
    nodes: int  # high-level nodes expanded
    generated: int  # high-level nodes generated
    low_level: int  # low-level searches
    seconds: float
    certificate: str


@dataclass
class _Agent:
    """One busy AGV's automaton as integer tables for the low level."""

    auto: AGVAutomaton
    steps: list[list[tuple[int, int, int]]]  # per state: (target, cell number, packed cost)
    cells: list[int]
    to_go: list[int]  # exact lexicographic (time, energy) cost-to-go, packed (-1: cannot finish)
    finished: list[bool]
    reverse: list[list[tuple[int, int]]] = field(default_factory=list)
    avoided: dict[frozenset[int], list[int]] = field(default_factory=dict)

    def avoiding(self, cells: frozenset[int]) -> list[int]:
        """The exact packed cost-to-go of the automaton without the states on ``cells``."""
        if cells not in self.avoided:
            if not cells:
                self.avoided[cells] = self.to_go
            else:
                banned = [c in cells for c in self.cells]
                self.avoided[cells] = _costs_to_go(self.reverse, self.finished, banned)
        return self.avoided[cells]


def _costs_to_go(
    reverse: list[list[tuple[int, int]]], finished: list[bool], banned: list[bool]
) -> list[int]:
    """Backward Dijkstra of the packed costs to a finished state, avoiding ``banned`` states."""
    n = len(finished)
    to_go = [-1] * n
    heap = [(0, i) for i in range(n) if finished[i] and not banned[i]]
    while heap:
        c, s = heapq.heappop(heap)
        if to_go[s] >= 0:
            continue
        to_go[s] = c
        for pred, cost in reverse[s]:
            if to_go[pred] < 0 and not banned[pred]:
                heapq.heappush(heap, (c + cost, pred))
    return to_go


def _agent_tables(auto: AGVAutomaton, width: int, energy: bool) -> _Agent:
    """The integer tables of one automaton, with the exact packed cost-to-go: lexicographic
    ``(time, energy)``, or time alone when ``energy`` is false."""
    n = auto.size
    cells = [x + width * y for x, y in (auto.cell(i) for i in range(n))]
    alive = [t is not None for t in auto.time_to_go]
    steps = [
        [
            (s.target, cells[s.target], ONE_SECOND + (s.energy if energy else 0))
            for s in auto.steps[i]
            if alive[s.target]
        ]
        for i in range(n)
    ]
    reverse: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for i, out in enumerate(steps):
        for target, _, cost in out:
            reverse[target].append((i, cost))
    finished = [auto.finished(i) for i in range(n)]
    to_go = _costs_to_go(reverse, finished, [False] * n)
    return _Agent(auto, steps, cells, to_go, finished, reverse)


@dataclass(frozen=True)
class Constraints:
    """The constraints of one AGV in one constraint-tree node.

    ``vertex``: ``(cell, t)`` not at ``cell`` at second ``t``; ``edge``: ``(u, v, t)`` not
    moving ``u -> v`` from ``t`` to ``t + 1``; ``off_from``: ``(cell, t0)`` not at ``cell`` at
    any second ``t >= t0``; the finish ``f`` (first second parked for ever on the final cell)
    must satisfy ``finish_after < f <= finish_by``.
    """

    vertex: frozenset[Vertex] = frozenset()
    edge: frozenset[Edge] = frozenset()
    off_from: frozenset[Vertex] = frozenset()
    finish_after: int = -1
    finish_by: int | None = None

    def last(self) -> int:
        """The last second a vertex, edge or finish constraint speaks of (-1: none)."""
        return max(
            [t for _, t in self.vertex] + [t for _, _, t in self.edge] + [self.finish_after],
            default=-1,
        )

    def allows(self, agent: _Agent, path: list[int]) -> bool:
        """True when ``path`` (local states per second, parked after its end) meets them all."""
        cells = [agent.cells[s] for s in path]
        finish = len(path) - 1
        if finish <= self.finish_after or (self.finish_by is not None and finish > self.finish_by):
            return False
        final = cells[-1]
        for c, t in self.vertex:
            if (cells[t] if t < finish else final) == c:
                return False
        for u, v, t in self.edge:
            if t + 1 <= finish and cells[t] == u and cells[t + 1] == v:
                return False
        return not any(c == final or c in cells[t0:] for c, t0 in self.off_from)


def plan_agent(agent: _Agent, cons: Constraints) -> tuple[int, list[int]] | None:
    """The least packed-cost path of one AGV under its constraints: (packed cost, local state
    per second up to its finish), None when no path exists.

    A* over ``(local state, second)``. Up to the last second ``L`` any constraint speaks of, the
    heuristic is the unconstrained exact cost-to-go; a state generated after ``L`` only has the
    ``off_from`` cells to avoid for ever, so its exact cost-to-go is that of the automaton
    without those cells (:meth:`_Agent.avoiding`): it is queued with it, and when popped its
    optimal completion ends the search (the mixed heuristic is admissible and consistent, the
    exact one being at least the unconstrained one). Ties of the key go to the deeper entry."""
    vertex_at: dict[int, set[int]] = {}
    for c, t in cons.vertex:
        vertex_at.setdefault(t, set()).add(c)
    edge_at: dict[int, set[tuple[int, int]]] = {}
    for u, v, t in cons.edge:
        edge_at.setdefault(t, set()).add((u, v))
    off = {c: t0 for c, t0 in sorted(cons.off_from, reverse=True)}  # earliest t0 per cell
    steps, to_go, cells, finished = agent.steps, agent.to_go, agent.cells, agent.finished
    last = max(cons.last(), max(off.values(), default=-1))
    beyond = agent.avoiding(frozenset(off))
    parked_off = {c for c, t in cons.vertex}  # cells a vertex constraint may keep it off later
    deadline = None if cons.finish_by is None else (cons.finish_by + 1) << ENERGY_BITS
    first = to_go[0] if last >= 0 else beyond[0]
    if first < 0 or cells[0] in vertex_at.get(0, ()):
        return None
    if deadline is not None and first >= deadline:
        return None
    n = len(cells)
    parent: dict[int, int] = {0: -1}
    best: dict[int, int] = {0: 0}
    heap = [(first, 0, 0)]  # (f, -g, key = second * n + state)
    pop, push = heapq.heappop, heapq.heappush
    while heap:
        f, g, key = pop(heap)
        g = -g
        if best[key] != g:
            continue
        t, s = divmod(key, n)
        if t > last or finished[s]:  # exact completion (or parked from t on, checked)
            path = _walk(parent, key, n)
            while not finished[path[-1]]:
                here = path[-1]
                path.append(
                    next(
                        tgt
                        for tgt, _, cost in steps[here]
                        if beyond[tgt] >= 0 and cost + beyond[tgt] == beyond[here]
                    )
                )
            return f, path
        here_cell = cells[s]
        nt = t + 1
        late = nt > last
        banned = vertex_at.get(nt, ())
        moves = edge_at.get(t, ())
        base = nt * n
        for tgt, cell, cost in steps[s]:
            h = beyond[tgt] if late else to_go[tgt]
            if h < 0 or cell in banned or (moves and (here_cell, cell) in moves):
                continue
            if cell in off and nt >= off[cell]:
                continue
            if finished[tgt] and not late:  # parked from nt on
                if nt <= cons.finish_after or cell in off:
                    continue
                if cell in parked_off and any(
                    cell in vertex_at.get(u, ()) for u in range(nt, last + 1)
                ):
                    continue
            ng = g + cost
            if deadline is not None and ng + h >= deadline:
                continue
            k = base + tgt
            old = best.get(k)
            if old is not None and old <= ng:
                continue
            best[k] = ng
            parent[k] = key
            push(heap, (ng + h, -ng, k))
    return None


def _walk(parent: dict[int, int], end: int, n: int) -> list[int]:
    path = []
    key = end
    while key >= 0:
        path.append(key % n)
        key = parent[key]
    return path[::-1]


# a conflict: (time, kind, a, b, cell or from cell, to cell); kinds below
VERTEX, SWAP, PARKED = 0, 1, 2
Conflict = tuple[int, int, int, int, int, int]


@dataclass(order=True)
class _Node:
    """A constraint-tree node: ``key`` is a proven lower bound of the packed cost of every
    schedule meeting its constraints (at least ``cost``, the sum of its paths' costs)."""

    key: int
    conflicts: int
    order: int
    cost: int = field(compare=False)
    constraints: list[Constraints] = field(compare=False)
    paths: list[list[int]] = field(compare=False)
    costs: list[int] = field(compare=False)
    splits: list[tuple[Conflict, list[_Node]]] | None = field(default=None, compare=False)


def find_conflicts(agents: list[_Agent], paths: list[list[int]]) -> list[Conflict]:
    """The conflicts of the node's paths in time order.

    A vertex conflict where one AGV is parked (finished, on its final cell) is ``PARKED`` with
    that AGV as ``b``."""
    n = len(agents)
    horizon = max(len(p) for p in paths)
    tracks = [
        [agents[a].cells[s] for s in paths[a]]
        + [agents[a].cells[paths[a][-1]]] * (horizon - len(paths[a]))
        for a in range(n)
    ]
    out: list[Conflict] = []
    for t in range(horizon):
        for a in range(n):
            ca = tracks[a][t]
            for b in range(a + 1, n):
                cb = tracks[b][t]
                if ca == cb:
                    if t >= len(paths[a]) - 1:
                        out.append((t, PARKED, b, a, ca, ca))
                    elif t >= len(paths[b]) - 1:
                        out.append((t, PARKED, a, b, ca, ca))
                    else:
                        out.append((t, VERTEX, a, b, ca, ca))
                elif t + 1 < horizon and tracks[a][t + 1] == cb and tracks[b][t + 1] == ca:
                    out.append((t, SWAP, a, b, ca, cb))
    return out


def split(conflict: Conflict, constraints: list[Constraints]) -> list[list[Constraints]]:
    """The children's constraints: every conflict-free schedule meeting ``constraints`` meets
    those of at least one child (module docstring)."""
    t, kind, a, b, u, v = conflict
    out = []
    if kind == PARKED:  # b parked on u at t: b finishes after t, or by t and nobody else on u
        late = list(constraints)
        late[b] = replace(late[b], finish_after=max(late[b].finish_after, t))
        early = [
            c if i == b else replace(c, off_from=c.off_from | {(u, t)})
            for i, c in enumerate(constraints)
        ]
        fb = early[b].finish_by
        early[b] = replace(early[b], finish_by=t if fb is None else min(fb, t))
        return [late, early]
    for who, move in ((a, (u, v)), (b, (v, u))):
        cons = list(constraints)
        if kind == VERTEX:
            cons[who] = replace(cons[who], vertex=cons[who].vertex | {(u, t)})
        else:
            cons[who] = replace(cons[who], edge=cons[who].edge | {(move[0], move[1], t)})
        out.append(cons)
    return out


@dataclass
class _Search:
    """One conflict-based search: the agents, the counters and a cache of low-level results."""

    agents: list[_Agent]
    low_level: int = 0
    cache: dict[tuple[int, Constraints], tuple[int, list[int]] | None] = field(default_factory=dict)

    def plan(self, who: int, cons: Constraints) -> tuple[int, list[int]] | None:
        key = (who, cons)
        if key not in self.cache:
            self.low_level += 1
            if len(self.cache) > CACHE_SIZE:
                self.cache.clear()
            self.cache[key] = plan_agent(self.agents[who], cons)
        return self.cache[key]

    def child(self, node: _Node, cons: list[Constraints]) -> _Node | None:
        """The node with constraints ``cons``, re-planning the AGVs whose path breaks them."""
        paths, costs = list(node.paths), list(node.costs)
        for who, (old, new) in enumerate(zip(node.constraints, cons, strict=True)):
            if old is new or new.allows(self.agents[who], paths[who]):
                continue
            found = self.plan(who, new)
            if found is None:
                return None
            costs[who], paths[who] = found
        conflicts = len(find_conflicts(self.agents, paths))
        total = sum(costs)
        return _Node(max(total, node.key), conflicts, 0, total, cons, paths, costs)


#: low-level results kept (cleared when full)
CACHE_SIZE = 200_000
#: conflicts tried per node when looking for a cardinal one (both children dearer in G1)
CONFLICTS_TRIED = 4


def cbs_scenario(
    instance: Instance,
    scenario: Scenario,
    *,
    max_nodes: int = 100_000,
    time_limit: float | None = None,
    stop_at_g1: int | None = None,
    with_g3: bool = False,
) -> CBSResult:
    """Conflict-based search for the lexicographic (G1, G3) optimum of one scenario (see the
    module docstring). Stops at ``max_nodes`` expanded nodes or ``time_limit`` seconds with
    status ``limit`` and a proven G1 lower bound; with ``stop_at_g1`` it stops (status
    ``limit``) as soon as that bound reaches the given value (a known schedule's G1 is then
    proven optimal)."""
    started = time.perf_counter()
    width = instance.grid.width
    sequences = dict(scenario.items())
    blocked = idle_blocks(instance, sequences)
    busy = [(a, tasks) for a, tasks in scenario.items() if tasks]
    agents = [
        _agent_tables(build_automaton(instance, a, t, blocked), width, with_g3) for a, t in busy
    ]
    run = _Search(agents)
    counts = {"nodes": 0, "generated": 0}

    def result(
        status: CBSStatus, bound: int | None, why: str, node: _Node | None = None
    ) -> CBSResult:
        schedule = objectives = None
        g3 = None
        if node is not None:
            schedule = _schedule(instance, scenario, agents, node.paths)
            report = validate_schedule(schedule, instance)
            if not report.ok:
                raise AssertionError("CBS built an invalid schedule: " + report.summary())
            objectives = report.objectives
            schedule = schedule.with_values(objectives, solver="cbs", status=status.value)
            g3 = objectives.G3
        return CBSResult(
            status,
            bound,
            g3,
            schedule,
            objectives,
            counts["nodes"],
            counts["generated"],
            run.low_level,
            time.perf_counter() - started,
            why,
        )

    root_cons = [Constraints() for _ in agents]
    planned = []
    for who, cons in enumerate(root_cons):
        found = run.plan(who, cons)
        if found is None:
            return result(CBSStatus.INFEASIBLE, None, "an AGV cannot complete its route even alone")
        planned.append(found)
    paths = [p for _, p in planned]
    costs = [c for c, _ in planned]
    total = sum(costs)
    conflicts = len(find_conflicts(agents, paths))
    root = _Node(total, conflicts, 0, total, root_cons, paths, costs)
    heap = [root]
    counts["generated"] = 1
    while heap:
        node = heapq.heappop(heap)
        bound = node.key >> ENERGY_BITS
        if stop_at_g1 is not None and bound >= stop_at_g1:
            return result(CBSStatus.LIMIT, bound, f"G1 >= {bound} proven")
        if node.splits is None:
            conflicts_here = find_conflicts(agents, node.paths)
            if not conflicts_here:
                return result(CBSStatus.OPTIMAL, bound, "conflict-free node of least cost", node)
            if counts["nodes"] >= max_nodes or (
                time_limit is not None and time.perf_counter() - started > time_limit
            ):
                return result(CBSStatus.LIMIT, bound, "budget reached")
            bypass = _evaluate(run, node, conflicts_here)
            if bypass is not None:  # same cost, fewer conflicts: the node keeps the new paths
                node.paths, node.costs = bypass.paths, bypass.costs
                node.conflicts, node.splits = bypass.conflicts, None
                heapq.heappush(heap, node)
                continue
            splits: list[tuple[Conflict, list[_Node]]] = node.splits or []
            if any(not kids for _, kids in splits):
                continue  # some conflict has no feasible child: nothing meets the constraints
            lower = _split_bound(node, splits)
            if lower > node.key:  # a proven better bound: back into the queue
                node.key = lower
                heapq.heappush(heap, node)
                continue
        counts["nodes"] += 1
        kids = _choose(node)
        for k in kids:
            counts["generated"] += 1
            k.key = max(k.key, node.key)
            k.order = counts["generated"]
            heapq.heappush(heap, k)
    return result(CBSStatus.INFEASIBLE, None, "every constraint-tree node exhausted")


def _conflict_sample(conflicts: list[Conflict]) -> list[Conflict]:
    """The conflicts whose splits are evaluated: the first of each pair of AGVs, then the next
    ones in time order, at most :data:`CONFLICTS_TRIED`."""
    firsts: dict[tuple[int, int], Conflict] = {}
    for c in conflicts:
        firsts.setdefault((min(c[2], c[3]), max(c[2], c[3])), c)
    chosen = sorted(firsts.values())
    chosen += [c for c in conflicts if c not in chosen]
    return chosen[:CONFLICTS_TRIED]


def _evaluate(run: _Search, node: _Node, conflicts: list[Conflict]) -> _Node | None:
    """Compute the children of the sampled conflicts into ``node.splits``; a child with the
    node's cost and fewer conflicts is returned at once (bypass)."""
    node.splits = []
    for conflict in _conflict_sample(conflicts):
        kids = []
        for cons in split(conflict, node.constraints):
            kid = run.child(node, cons)
            if kid is None:
                continue
            if kid.cost == node.cost and kid.conflicts < node.conflicts:
                return kid
            kids.append(kid)
        node.splits.append((conflict, kids))
    return None


def _split_bound(node: _Node, splits: list[tuple[Conflict, list[_Node]]]) -> int:
    """A proven lower bound of the packed cost below ``node`` from its evaluated splits.

    Every schedule meeting the node's constraints meets, for each evaluated conflict, those of
    one of its children, so each AGV costs at least the largest of its constrained optima in
    the children so chosen; the bound is the least, over the choices, of the node's cost plus
    the sum over AGVs of those largest rises in running time."""
    base = [c >> ENERGY_BITS for c in node.costs]
    rises = [
        [[(k.costs[i] >> ENERGY_BITS) - base[i] for i in range(len(base))] for k in kids]
        for _, kids in splits
    ]
    best: int | None = None
    for choice in itertools.product(*rises):
        extra = sum(max(r[i] for r in choice) for i in range(len(base)))
        if best is None or extra < best:
            best = extra
            if best == 0:
                break
    extra = best or 0
    return max(node.key, (((node.cost >> ENERGY_BITS) + extra) << ENERGY_BITS) if extra else 0)


def _choose(node: _Node) -> list[_Node]:
    """The children of the evaluated conflict to split on: the one whose cheapest child rises
    most in running time (a cardinal conflict first), then the one with fewest children."""
    assert node.splits is not None
    base = node.cost >> ENERGY_BITS

    def score(item: tuple[Conflict, list[_Node]]) -> tuple[int, int, int]:
        conflict, kids = item
        rise = min((k.cost >> ENERGY_BITS) - base for k in kids)
        return (rise, -len(kids), -conflict[0])

    return max(node.splits, key=score)[1]


def _schedule(
    instance: Instance, scenario: Scenario, agents: list[_Agent], paths: list[list[int]]
) -> Schedule:
    """The schedule of a node's paths (idle AGVs parked on their depots)."""
    by_agv = {agent.auto.agv: (agent, path) for agent, path in zip(agents, paths, strict=True)}
    routes = []
    for agv_id, tasks in scenario.items():
        if agv_id not in by_agv:
            routes.append(AGVRoute(agv_id, (), [instance.agv(agv_id).start], []))
            continue
        agent, path = by_agv[agv_id]
        auto = agent.auto
        positions = [auto.cell(s) for s in path]
        events = []
        for t in range(len(path) - 1):
            step = next(s for s in auto.steps[path[t]] if s.target == path[t + 1])
            if step.event is not None:
                events.append(Event(t, *step.event))
        routes.append(AGVRoute(agv_id, tasks, positions, events))
    return Schedule(instance.name, routes, meta={"scenario": scenario.key})
