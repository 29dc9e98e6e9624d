"""Min-max assignments from the relaxation: capped routing, bisected downward (ours).

OR-Tools' global span cost optimises the makespan weakly (one vehicle's end cumul carries the
cost, so most local moves do not change it). Here the makespan is a **cap** instead: every
vehicle's end clock (its start offset included) is held under ``L`` (a soft upper bound with a
large penalty per second above, :func:`~matec.relaxation.routing.solve_routes` ``time_caps``)
and the total time is minimised. A solve is *feasible* when the returned routes, recomputed by
:func:`~matec.assign.repair.route_time`, all end within ``L``; the cap is then lowered by
bisection between a lower limit (the average work per AGV) and the best feasible makespan.

**Wait-aware** (``offsets``): each AGV's clock starts at the waits the planner saw on it (its
planned time minus its relaxation time), as the wait balancing does
(:mod:`matec.assign.balancing`), so the caps hold what the AGV will really need.

Every solve runs greedy descent with a solution limit, so the routes depend only on the input
(reproducible under an evaluation budget) as long as the safety time limit is not reached.
The routes are relaxation points only: the hybrid evaluates them by the planner like any seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from matec.assign.evaluators import Evaluation
from matec.assign.operators import Sequences
from matec.assign.repair import route_time
from matec.relaxation.routing import solve_routes
from matec.relaxation.vectorised import RelaxationCosts

Routes = tuple[tuple[int, ...], ...]
#: the capped solves minimise total time under the caps
CAPPED_WEIGHTS = {"G1": 1.0}


@dataclass(frozen=True)
class CapSettings:
    """Bisection steps and one capped solve's limits."""

    steps: int = 5
    solutions_per_task: int = 4
    first_drop: float = 0.08  # the bisection's lower end: at most this far below the start
    time_limit: float = 10.0  # safety limit per capped solve (seconds)
    descent: bool = True  # greedy descent (else guided local search up to the limits)

    def __post_init__(self) -> None:
        if self.steps < 1 or self.solutions_per_task < 1 or not self.time_limit > 0:
            raise ValueError("steps >= 1, solutions_per_task >= 1 and time_limit > 0")
        if not 0 < self.first_drop < 1:
            raise ValueError("first_drop must be in (0, 1)")


@dataclass(frozen=True)
class CappedSolve:
    """One capped solve: the cap, the routes found and their makespan (offsets included)."""

    cap: int
    routes: Routes
    makespan: int

    @property
    def feasible(self) -> bool:
        """Every route ends within the cap."""
        return self.makespan <= self.cap


def clock_ends(
    costs: RelaxationCosts, routes: Sequence[Sequence[int]], offsets: Sequence[int] | None = None
) -> list[int]:
    """Each vehicle's relaxation time plus its offset."""
    extra = offsets if offsets is not None else [0] * costs.n_agvs
    return [int(extra[v]) + route_time(costs, v, route) for v, route in enumerate(routes)]


def average_limit(costs: RelaxationCosts, offsets: Sequence[int] | None = None) -> int:
    """A makespan no scenario beats: the fixed work of all tasks plus the offsets, spread evenly
    (every route's time is at least its tasks' fixed work)."""
    p = costs.parameters
    fixed = int(costs.loaded_metres.sum()) + p.service_time * costs.n_tasks
    return math.ceil((fixed + sum(offsets or ())) / costs.n_agvs)


def capped_solve(
    costs: RelaxationCosts,
    cap: int,
    start: Sequence[Sequence[int]],
    *,
    idle: bool,
    offsets: Sequence[int] | None = None,
    settings: CapSettings | None = None,
) -> CappedSolve:
    """Minimise total time with every vehicle's end clock under ``cap``, from ``start``."""
    settings = settings or CapSettings()
    found = solve_routes(
        costs,
        CAPPED_WEIGHTS,
        idle=idle,
        descent=settings.descent,
        solution_limit=settings.solutions_per_task * costs.n_tasks,
        time_limit=settings.time_limit,
        start=[list(r) for r in start],
        time_offsets=offsets,
        time_caps=[cap] * costs.n_agvs,
    )
    return CappedSolve(cap, found.routes, max(clock_ends(costs, found.routes, offsets)))


def bisect_makespan(
    costs: RelaxationCosts,
    start: Sequence[Sequence[int]],
    *,
    idle: bool,
    offsets: Sequence[int] | None = None,
    lower: int | None = None,
    settings: CapSettings | None = None,
) -> list[CappedSolve]:
    """Bisect the cap below the start's makespan ``M``, from the larger of ``lower`` (a known
    makespan bound; default :func:`average_limit`) and ``(1 - first_drop) M`` (a capped descent
    rarely gets further in one step, and a cap far below what it reaches wastes the solve);
    every solve in order, each from the best feasible routes so far. The feasible ones have
    strictly decreasing makespans."""
    settings = settings or CapSettings()
    best: Routes = tuple(tuple(r) for r in start)
    hi = max(clock_ends(costs, best, offsets)) - 1  # the cap must improve on the start
    floor = average_limit(costs, offsets) if lower is None else int(lower)
    lo = max(floor, math.floor((1 - settings.first_drop) * (hi + 1)))
    solves: list[CappedSolve] = []
    for _ in range(settings.steps):
        if lo > hi:
            break
        cap = (lo + hi) // 2
        solve = capped_solve(costs, cap, best, idle=idle, offsets=offsets, settings=settings)
        solves.append(solve)
        if solve.feasible:
            best, hi = solve.routes, solve.makespan - 1
        else:
            lo = cap + 1
    return solves


@dataclass(frozen=True)
class MasterResult:
    """The restricted master's choice: one pool route per AGV (duplicates removed), its
    makespan as the IP saw it and recomputed on the final routes, and the solver's status."""

    routes: Routes
    ip_makespan: int
    makespan: int
    optimal: bool
    columns: int


def restricted_master(
    costs: RelaxationCosts,
    pool: Sequence[Sequence[int]],
    *,
    idle: bool,
    offsets: Sequence[int] | None = None,
    time_limit: float = 10.0,
) -> MasterResult | None:
    """Pick one route of ``pool`` (task sequences, each usable by any AGV) per AGV so that
    every task is covered and the largest ``offset + route time`` is least (ties: least total
    time); None if the pool cannot cover the tasks.

    HiGHS solves the covering IP; a task covered twice is then kept by one route only (the
    other routes drop it, which never lengthens them: the legs are shortest paths), so the
    recomputed makespan is at most the IP's. Without ``idle`` every AGV gets a non-empty route.
    """
    import highspy
    import numpy as np

    from matec.milp.solvers import quiet_stdout

    m, n = costs.n_agvs, costs.n_tasks
    extra = list(offsets) if offsets is not None else [0] * m
    routes = list(dict.fromkeys(tuple(r) for r in pool if r or idle))
    if idle and () not in routes:
        routes.append(())
    covered = {k for r in routes for k in r}
    if len(covered) < n:
        return None
    columns = [(v, r, route_time(costs, v, r)) for v in range(m) for r in routes]
    with quiet_stdout(True):
        h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("threads", 1)
    h.setOptionValue("time_limit", float(time_limit))
    inf = highspy.kHighsInf
    total_weight = 1.0 / (1 + sum(t for _, _, t in columns))  # a tie-break below one second
    # rows: n covering (>= 1), m one route per AGV (= 1), m makespan links (z - t x >= offset)
    lower = np.concatenate([np.ones(n), np.ones(m), np.asarray(extra, dtype=float)])
    upper = np.concatenate([np.full(n, inf), np.ones(m), np.full(m, inf)])
    none = np.array([], dtype=np.int32)
    h.addRows(2 * m + n, lower, upper, 0, none, none, np.array([]))
    z_links = np.arange(n + m, n + 2 * m, dtype=np.int32)
    h.addCol(1.0, 0.0, inf, m, z_links, np.ones(m))  # z
    for v, r, t in columns:
        rows = np.array([*sorted(set(r)), n + v, n + m + v], dtype=np.int32)
        values = np.array([1.0] * len(set(r)) + [1.0, -float(t)])
        h.addCol(total_weight * t, 0.0, 1.0, len(rows), rows, values)
    h.changeColsIntegrality(
        len(columns),
        np.arange(1, len(columns) + 1, dtype=np.int32),
        np.full(len(columns), highspy.HighsVarType.kInteger),
    )
    h.run()
    status = h.getModelStatus()
    if h.getInfo().primal_solution_status != 2:  # no feasible solution found
        return None
    x = np.asarray(h.getSolution().col_value[1:])
    chosen = [columns[i] for i in np.nonzero(x > 0.5)[0]]
    by_agv = {v: list(r) for v, r, _ in chosen}
    ip = max(extra[v] + t for v, _, t in chosen)
    final = _without_duplicates(costs, [by_agv[v] for v in range(m)], extra)
    return MasterResult(
        final,
        int(ip),
        max(clock_ends(costs, final, extra)),
        status == highspy.HighsModelStatus.kOptimal,
        len(columns),
    )


def _without_duplicates(
    costs: RelaxationCosts, routes: list[list[int]], offsets: Sequence[int]
) -> Routes:
    """Each task kept by one route only: a copy is dropped from the route that ends latest,
    never emptying a route (so an AGV with a task keeps one)."""
    routes = [list(r) for r in routes]
    while True:
        seen: dict[int, list[int]] = {}
        for v, r in enumerate(routes):
            for k in r:
                seen.setdefault(k, []).append(v)
        twice = [(k, vs) for k, vs in seen.items() if len(vs) > 1]
        if not twice:
            return tuple(tuple(r) for r in routes)
        k, holders = twice[0]
        ends = clock_ends(costs, routes, offsets)
        donors = [v for v in holders if len(routes[v]) > 1] or holders[1:]
        donor = max(donors, key=lambda v: (ends[v], v))
        routes[donor].remove(k)


#: under a time budget, the most of it one capped solve of the hybrid's starts may take
BUDGET_SHARE = 0.03


def capped_followups(
    costs: RelaxationCosts,
    evaluated: list[Evaluation],
    evaluate: Callable[[Sequences], Evaluation],
    *,
    allow_idle: bool,
    settings: CapSettings | None = None,
    budget_seconds: float | None = None,
) -> list[Evaluation]:
    """The hybrid's capped starts: the cap bisected below the relaxation makespan of the
    lowest-G2 solution of ``evaluated`` (:func:`bisect_makespan`), every feasible solve
    evaluated (one evaluation each; ``evaluate`` may raise when a budget is spent). Under a
    time budget each solve gets at most :data:`BUDGET_SHARE` of it."""
    from matec.assign.balancing import lowest_makespan, within_budget

    start = lowest_makespan(evaluated)
    if start is None:
        return []
    settings = within_budget(settings or CapSettings(), budget_seconds, BUDGET_SHARE)
    index_of = {task: k for k, task in enumerate(costs.task_ids)}
    routes = [[index_of[t] for t in sequence] for sequence in start.sequences]
    made = []
    for solve in bisect_makespan(costs, routes, idle=allow_idle, settings=settings):
        if solve.feasible:
            made.append(evaluate(tuple(tuple(costs.task_ids[k] for k in r) for r in solve.routes)))
    return made
