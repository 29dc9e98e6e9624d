"""The least weighted routing cost over all scenarios: an assignment MILP with route cuts (HiGHS).

Variables (all binary): ``s[i, k]`` AGV ``i`` starts with task ``k``; ``z[k, l]`` task ``l``
follows task ``k``; ``e[k, j]`` task ``k`` is the last task and the AGV returns to depot ``j``;
``o[i]`` AGV ``i`` stays idle (fixed to 0 unless idle AGVs are allowed). Degree rows: every task
has one predecessor and one successor, every depot one start and one end (or is idle). That is
an assignment problem: its LP is integral. Every scenario is such an assignment (its routes), so
its optimum is a lower bound; an assignment may however close *cycles* among tasks or end a path
at another AGV's depot. Both are cut off, iteratively, by valid inequalities:

* cycle ``C``:               ``z(C, C) <= |C| - 1`` (no scenario has a cycle of tasks);
* path of set ``S`` from ``start_i`` to ``end_j``, ``j != i``:
  ``s(i, S) + z(S, S) + e(S, j) <= |S|`` (in a scenario, S's tasks form ``q >= 1`` route pieces,
  ``z(S, S) = |S| - q``; the left side is ``|S| + 1`` only if ``q = 1`` and that single piece
  runs from ``start_i`` to ``end_j`` — a route ending at a foreign depot, which no scenario has).

LP rounds first (cycle cuts of the fractional support), then MILP rounds, each solved to a
proven optimum (or until the time limit: then HiGHS's dual bound is taken). After a MILP round
that is not a scenario, :func:`repair` makes one from it: its cost is an upper bound, the next
round's incumbent, and proves the bound optimal when it meets it. Every round's optimum is a
lower bound (a relaxation of the scenarios); when an optimum has no cycle and no foreign end it
*is* a scenario, and the bound is the exact optimum of the relaxation. See docs/bounds.md.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from matec.bounds.arcs import ArcCosts
from matec.milp.solvers import run_interruptibly

#: relative slack taken off every solver bound (HiGHS works to feasibility tolerances)
SOLVER_SLACK = 1e-7
#: share of the time limit the LP rounds (cycle cuts of the fractional support) may use
LP_SHARE = 0.3


@dataclass(frozen=True)
class RoutingBound:
    """A lower bound of ``min over scenarios of the weighted relaxation cost``."""

    value: float  # the bound (slack already taken off)
    proven_optimal: bool  # True: the relaxation's optimum itself (a scenario attains it)
    rounds: int
    cuts: int
    seconds: float
    routes: tuple[tuple[int, ...], ...] | None = None  # task indices per AGV of the last round
    stats: dict[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not math.isfinite(self.value):
            raise ValueError(f"a routing bound must be finite, got {self.value}")
        if self.proven_optimal and self.routes is None:
            raise ValueError("a proven optimum comes with its routes")


class RoutingInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM) during :func:`routing_bound` after its first solve, with the bound
    its rounds had proven by then (``bound``: every round's optimum or dual bound is a lower
    bound, module docstring; not the relaxation's optimum). A caller that does not handle it
    sees a KeyboardInterrupt."""

    def __init__(self, bound: RoutingBound) -> None:
        super().__init__(bound)
        self.bound = bound


class _Model:
    """The assignment MILP in highspy, with columns for s, z, e, o (see the module docstring)."""

    def __init__(
        self, arcs: ArcCosts, time_weight: float, energy_weight: float, allow_idle: bool
    ) -> None:
        import highspy

        from matec.milp.solvers import quiet_stdout

        self.highspy = highspy
        m, n = arcs.n_agvs, arcs.n_tasks
        self.m, self.n = m, n
        start = arcs.start_cost(time_weight, energy_weight)
        inner = arcs.inner_cost(time_weight, energy_weight)
        end = arcs.end_cost(time_weight, energy_weight)
        self.s = np.arange(m * n).reshape(m, n)
        off = m * n
        self.z = np.full((n, n), -1, dtype=np.int64)
        pairs = [(k, h) for k in range(n) for h in range(n) if k != h]
        for c, (k, h) in enumerate(pairs):
            self.z[k, h] = off + c
        off += len(pairs)
        self.e = off + np.arange(n * m).reshape(n, m)
        off += n * m
        self.o = off + np.arange(m)
        self.columns = off + m
        self.start_cost, self.inner_cost, self.end_cost = start, inner, end
        cost = np.concatenate(
            [start.ravel(), [inner[k, h] for k, h in pairs], end.ravel(), np.zeros(m)]
        )
        self.scale = max(1.0, float(np.abs(cost).max()))
        with quiet_stdout(True):
            highs = highspy.Highs()  # prints a banner on stdout the first time
        highs.setOptionValue("output_flag", False)
        highs.setOptionValue("threads", 1)
        self.h, self.inf = highs, highspy.kHighsInf
        self.allow_idle = allow_idle
        self.integral = False
        upper = np.ones(self.columns)
        if not allow_idle:
            upper[self.o] = 0.0
        highs.addVars(self.columns, np.zeros(self.columns), upper)
        highs.changeColsCost(
            self.columns, np.arange(self.columns, dtype=np.int32), cost / self.scale
        )
        for k in range(n):  # one predecessor, one successor
            into = np.concatenate([self.s[:, k], self.z[np.arange(n) != k, k]])
            out = np.concatenate([self.e[k, :], self.z[k, np.arange(n) != k]])
            self._row(into, 1.0, 1.0)
            self._row(out, 1.0, 1.0)
        for i in range(m):  # one start and one end per depot, or idle
            self._row(np.append(self.s[i, :], self.o[i]), 1.0, 1.0)
            self._row(np.append(self.e[:, i], self.o[i]), 1.0, 1.0)

    def _row(self, cols: np.ndarray, lower: float, upper: float) -> None:
        c = np.asarray(cols, dtype=np.int32)
        self.h.addRow(lower, upper, len(c), c, np.ones(len(c)))

    def make_integral(self, whole_costs: bool) -> None:
        """Turn the LP into the MILP (every column binary).

        With whole-number costs a gap below 1 already proves the rounded-up bound optimal.
        """
        self.integral = True
        self.h.setOptionValue("mip_rel_gap", 0.0)
        if whole_costs:
            self.h.setOptionValue("mip_abs_gap", 0.999 / self.scale)
        kind = self.highspy.HighsVarType.kInteger
        self.h.changeColsIntegrality(
            self.columns, np.arange(self.columns, dtype=np.int32), np.array([kind] * self.columns)
        )

    def route_cost(self, routes: list[list[int]]) -> float:
        """Cost of routes (task indices per AGV) with the model's arc costs."""
        total = 0.0
        for i, route in enumerate(routes):
            if route:
                total += self.start_cost[i, route[0]] + self.end_cost[route[-1], i]
                total += sum(self.inner_cost[a, b] for a, b in itertools.pairwise(route))
        return float(total)

    def start_from(self, routes: list[list[int]]) -> None:
        """Give HiGHS these routes as its incumbent."""
        x = np.zeros(self.columns)
        for i, route in enumerate(routes):
            if not route:
                x[self.o[i]] = 1.0
                continue
            x[self.s[i, route[0]]] = x[self.e[route[-1], i]] = 1.0
            for a, b in itertools.pairwise(route):
                x[self.z[a, b]] = 1.0
        self.h.setSolution(self.columns, np.arange(self.columns, dtype=np.int32), x)

    def cap(self, cols: list[int], limit: int) -> None:
        """Add ``sum of cols <= limit``."""
        c = np.asarray(cols, dtype=np.int32)
        self.h.addRow(-self.inf, float(limit), len(c), c, np.ones(len(c)))

    def solve(self, seconds: float) -> tuple[str, float, float, np.ndarray | None]:
        """``(status, dual bound, primal value, x or None)`` in cost units.

        For the MILP the bound is HiGHS's dual bound (its "optimal" allows a small gap); for
        the LP it is the optimum.
        """
        h = self.h
        h.setOptionValue("time_limit", max(0.05, seconds) if math.isfinite(seconds) else self.inf)
        run_interruptibly(h)
        status = h.getModelStatus()
        ms = self.highspy.HighsModelStatus
        info = h.getInfo()
        x = None
        if info.primal_solution_status == 2:  # feasible
            x = np.asarray(h.getSolution().col_value)
        primal = info.objective_function_value * self.scale if x is not None else math.inf
        dual = info.mip_dual_bound * self.scale if self.integral else primal
        if status == ms.kOptimal:
            return "optimal", dual, primal, x
        if status == ms.kTimeLimit:
            return "time_limit", dual if self.integral else -math.inf, primal, x
        if status == ms.kInfeasible:
            return "infeasible", math.inf, math.inf, None
        return h.modelStatusToString(status), -math.inf, primal, x


def _pieces(
    model: _Model, x: np.ndarray
) -> tuple[list[tuple[int, list[int], int]], list[list[int]]]:
    """Paths ``(start depot, tasks, end depot)`` and the cycles of an integral solution."""
    m, n = model.m, model.n
    on = x > 0.5
    succ = {k: h for k in range(n) for h in range(n) if k != h and on[model.z[k, h]]}
    end_of = {k: j for k in range(n) for j in range(m) if on[model.e[k, j]]}
    seen: set[int] = set()
    paths = []
    for i in range(m):
        firsts = [k for k in range(n) if on[model.s[i, k]]]
        if not firsts:
            continue
        k, tasks = firsts[0], []
        while True:
            tasks.append(k)
            seen.add(k)
            if k in end_of:
                paths.append((i, tasks, end_of[k]))
                break
            k = succ[k]
    cycles = []
    for k0 in range(n):
        if k0 in seen:
            continue
        cycle, k = [], k0
        while k not in seen:
            cycle.append(k)
            seen.add(k)
            k = succ[k]
        cycles.append(cycle)
    return paths, cycles


def routing_bound(
    arcs: ArcCosts,
    *,
    time_weight: float = 1.0,
    energy_weight: float = 0.0,
    allow_idle: bool | None = None,
    time_limit: float = 30.0,
    integral: bool = True,
    on_round: Callable[[int, float], None] | None = None,
) -> RoutingBound:
    """Least ``time_weight * G1* + energy_weight * G3*`` over all scenarios (module docstring).

    ``integral`` cost values (whole seconds) let the bound be rounded up to the next integer;
    ``on_round(round, bound)`` is told about every solve (progress).
    """
    started = time.perf_counter()
    idle = arcs.parameters.allow_idle_agvs if allow_idle is None else allow_idle
    model = _Model(arcs, time_weight, energy_weight, idle)
    # the assignment LP is integral and solved in polynomial time: its optimum is the first bound,
    # whatever the time limit
    status, best, primal, x = model.solve(math.inf)
    if status == "infeasible":
        raise ValueError("the routing relaxation has no solution (too few tasks for the AGVs?)")
    rounds, cuts = 1, 0
    try:  # Ctrl-C keeps the bound proven so far (RoutingInterrupted)
        while status == "optimal" and x is not None:  # LP rounds: cycle cuts of fractional support
            found = _fractional_cycles(model, x)
            if not found or time.perf_counter() - started >= LP_SHARE * time_limit:
                break
            cuts += _cut(model, found, [])
            status, bound, primal, x = model.solve(math.inf)
            rounds += 1  # rounds solved (an interrupted one does not count)
            best = max(best, bound)
            if on_round:
                on_round(rounds, best)
        model.make_integral(integral)
        status, x = "optimal", (x if x is not None and _is_integral(x) else None)
        while True:
            if x is not None and status == "optimal":
                paths, cycles = _pieces(model, x)
                foreign = [(i, tasks, j) for i, tasks, j in paths if i != j]
                if not cycles and not foreign:  # a scenario: its cost is an upper bound too
                    routes: list[tuple[int, ...]] = [()] * model.m
                    for i, tasks, _ in paths:
                        routes[i] = tuple(tasks)
                    return _finish(
                        best,
                        _closed(best, primal, integral),
                        rounds,
                        cuts,
                        started,
                        tuple(routes),
                        integral,
                    )
                repaired = repair(model, paths, cycles)
                if _closed(best, model.route_cost(repaired), integral):
                    return _finish(
                        best,
                        True,
                        rounds,
                        cuts,
                        started,
                        tuple(tuple(r) for r in repaired),
                        integral,
                    )
                cuts += _cut(model, cycles, foreign)
                model.start_from(repaired)
            elif status != "optimal":
                break
            left = time_limit - (time.perf_counter() - started)
            if left <= 0:
                break
            status, bound, primal, x = model.solve(left)
            rounds += 1
            best = max(best, bound)
            if on_round:
                on_round(rounds, best)
            if x is None and status == "optimal":
                break
            if x is not None and not _is_integral(x):
                break
    except KeyboardInterrupt:
        proven_so_far = _finish(best, False, rounds, cuts, started, None, integral)
        raise RoutingInterrupted(proven_so_far) from None
    return _finish(best, False, rounds, cuts, started, None, integral)


def repair(
    model: _Model, paths: list[tuple[int, list[int], int]], cycles: list[list[int]]
) -> list[list[int]]:
    """A scenario near an assignment: every path ends at its own depot, every cycle is opened
    at its cheapest place and inserted where the route cost grows least."""
    routes: list[list[int]] = [[] for _ in range(model.m)]
    for i, tasks, _ in paths:
        routes[i] = list(tasks)
    start, inner, end = model.start_cost, model.inner_cost, model.end_cost

    def into(i: int, before: int | None, task: int) -> float:
        return start[i, task] if before is None else inner[before, task]

    def out_of(i: int, task: int, after: int | None) -> float:
        return end[task, i] if after is None else inner[task, after]

    for cycle in cycles:
        best: tuple[float, int, int, list[int]] | None = None
        for j in range(len(cycle)):
            path = cycle[j + 1 :] + cycle[: j + 1]  # the arc cycle[j] -> cycle[j + 1] removed
            saved = inner[cycle[j], cycle[(j + 1) % len(cycle)]]
            for i, route in enumerate(routes):
                nodes: list[int | None] = [None, *route, None]
                for at in range(len(nodes) - 1):
                    u, v = nodes[at], nodes[at + 1]
                    old = (
                        0.0
                        if not route
                        else (
                            start[i, v]
                            if u is None and v is not None
                            else end[u, i]
                            if v is None and u is not None
                            else inner[u, v]
                            if u is not None and v is not None
                            else 0.0
                        )
                    )
                    delta = into(i, u, path[0]) + out_of(i, path[-1], v) - old - saved
                    if best is None or delta < best[0]:
                        best = (delta, i, at, path)
        assert best is not None
        _, i, at, path = best
        routes[i][at:at] = path
    return relocate(model, routes)


def relocate(model: _Model, routes: list[list[int]], passes: int = 20) -> list[list[int]]:
    """Move single tasks to where they cost least while that lowers the total (a local search;
    every AGV keeps a task unless idle AGVs are allowed)."""
    start, inner, end = model.start_cost, model.inner_cost, model.end_cost
    idle = model.allow_idle

    def link(i: int, u: int | None, v: int | None) -> float:
        if u is None and v is None:
            return 0.0
        if u is None:
            return float(start[i, v])
        if v is None:
            return float(end[u, i])
        return float(inner[u, v])

    for _ in range(passes):
        improved = False
        for i in range(len(routes)):
            at = 0
            while at < len(routes[i]):
                route = routes[i]
                if len(route) == 1 and not idle:
                    at += 1
                    continue
                k = route[at]
                before = route[at - 1] if at else None
                after = route[at + 1] if at + 1 < len(route) else None
                saving = link(i, before, k) + link(i, k, after) - link(i, before, after)
                best = (0.0, i, at)
                for j, other in enumerate(routes):
                    nodes: list[int | None] = [None, *(t for t in other if t != k), None]
                    for pos in range(len(nodes) - 1):
                        u, v = nodes[pos], nodes[pos + 1]
                        delta = link(j, u, k) + link(j, k, v) - link(j, u, v) - saving
                        if delta < best[0] - 1e-9:
                            best = (delta, j, pos)
                if best[0] < 0:
                    _, j, pos = best
                    del route[at]
                    routes[j].insert(pos, k)
                    improved = True
                else:
                    at += 1
        improved = _exchange_tails(routes, link, end, idle) or improved
        if not improved:
            break
    return routes


def _exchange_tails(
    routes: list[list[int]],
    link,
    end: np.ndarray,  # noqa: ANN001
    idle: bool,
) -> bool:
    """Apply the best swap of two routes' tails (``a[:p] + b[q:]``, ``b[:q] + a[p:]``) if it
    lowers the total; True when one was applied."""
    best = (0.0, -1, -1, -1, -1)
    for a, b in itertools.combinations(range(len(routes)), 2):
        ra, rb = routes[a], routes[b]
        for p in range(len(ra) + 1):
            ua = ra[p - 1] if p else None
            va = ra[p] if p < len(ra) else None
            move_a = 0.0 if va is None else float(end[ra[-1], b] - end[ra[-1], a])
            for q in range(len(rb) + 1):
                if not idle and ((p == 0 and q == len(rb)) or (q == 0 and p == len(ra))):
                    continue  # a route would become empty
                ub = rb[q - 1] if q else None
                vb = rb[q] if q < len(rb) else None
                move_b = 0.0 if vb is None else float(end[rb[-1], a] - end[rb[-1], b])
                delta = (
                    link(a, ua, vb)
                    + link(b, ub, va)
                    - link(a, ua, va)
                    - link(b, ub, vb)
                    + move_a
                    + move_b
                )
                if delta < best[0] - 1e-9:
                    best = (delta, a, b, p, q)
    if best[0] >= 0:
        return False
    _, a, b, p, q = best
    routes[a], routes[b] = routes[a][:p] + routes[b][q:], routes[b][:q] + routes[a][p:]
    return True


def _is_integral(x: np.ndarray) -> bool:
    return bool(np.allclose(x, np.round(x), atol=1e-6))


def _fractional_cycles(model: _Model, x: np.ndarray) -> list[list[int]]:
    """Task sets of the LP support not joined to any depot whose cycle cut is violated."""
    n = model.n
    parent = list(range(n + 1))  # n = the depots, all together

    def root(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    def join(a: int, b: int) -> None:
        parent[root(a)] = root(b)

    support = x > 1e-6
    for k in range(n):
        if support[model.s[:, k]].any() or support[model.e[k, :]].any():
            join(k, n)
        for h in range(n):
            if h != k and support[model.z[k, h]]:
                join(k, h)
    groups: dict[int, list[int]] = {}
    for k in range(n):
        groups.setdefault(root(k), []).append(k)
    out = []
    for r, members in groups.items():
        if r == root(n) or len(members) < 2:
            continue
        inside = sum(x[model.z[k, h]] for k in members for h in members if k != h)
        if inside > len(members) - 1 + 1e-6:
            out.append(members)
    return out


def _closed(bound: float, primal: float, integral: bool) -> bool:
    """True when a scenario's cost ``primal`` meets the bound (after rounding, for whole costs)."""
    if integral:
        return math.ceil(bound - SOLVER_SLACK * max(1.0, abs(bound)) - 1e-9) >= round(primal)
    return primal - bound <= 1e-6 * max(1.0, abs(primal))


def _cut(model: _Model, cycles: list[list[int]], foreign: list[tuple[int, list[int], int]]) -> int:
    """Add the cycle and foreign-depot cuts of one solution (module docstring); their number."""
    for cycle in cycles:
        model.cap([int(model.z[k, h]) for k in cycle for h in cycle if k != h], len(cycle) - 1)
    for i, tasks, j in foreign:
        cols = (
            [int(model.s[i, k]) for k in tasks]
            + [int(model.e[k, j]) for k in tasks]
            + [int(model.z[k, h]) for k in tasks for h in tasks if k != h]
        )
        model.cap(cols, len(tasks))
    return len(cycles) + len(foreign)


def _finish(
    value: float,
    proven: bool,
    rounds: int,
    cuts: int,
    started: float,
    routes: tuple[tuple[int, ...], ...] | None,
    integral: bool,
) -> RoutingBound:
    """The bound with the solver slack taken off (rounded up for whole costs)."""
    if not math.isfinite(value):
        value = 0.0  # nothing was proven in time: the trivial bound of non-negative costs
    safe = value - SOLVER_SLACK * max(1.0, abs(value))
    if integral:
        safe = float(math.ceil(safe - 1e-9))
    return RoutingBound(
        value=max(0.0, safe),
        proven_optimal=proven,
        rounds=rounds,
        cuts=cuts,
        seconds=time.perf_counter() - started,
        routes=routes,
    )
