"""The route-configuration bound on the largest AGV: G2 (time costs) or G4 (energy costs).

A scenario gives every AGV ``i`` one route ``start_i -> k_1 -> ... -> k_c -> end_i``; its
relaxation cost (:mod:`matec.bounds.arcs`) is at most ``T`` for every AGV exactly when the
scenario's largest relaxation value is at most ``T``. Call a **q-route** of AGV ``i`` any such
walk, tasks allowed to repeat (each visit at its full cost); every route is a q-route.

For prices ``pi_k`` in ``[0, 1]`` let ``v_i(T)`` be the largest ``sum of pi`` over the visits of
a q-route of ``i`` of cost at most ``T`` (0 for the empty route). If some scenario kept every AGV
within ``T``, its routes would visit every task, so ``sum_k pi_k <= sum_i pi(route_i) <=
sum_i v_i(T)``. Hence ``sum_k pi_k > sum_i v_i(T)`` **certifies** that every scenario has an
AGV above ``T``: ``G2 >= T + 1`` (whole seconds). ``v_i`` is computed exactly by dynamic
programming over (task, cost so far); the prices come from the dual of the covering LP of
column generation (tasks covered at least once, at most one column per AGV), so the bound is
that LP's threshold. Bisection over ``T`` finds the largest certified value; every step's
certificate is checked by the exact dynamic programme, never read from the solver.

Costs are in whole units: seconds for G2; for G4 the energies are floored to a unit ``q`` (a
lower cost for every route, so a certificate at ``C`` units proves ``G4 >= q (C + 1)``). Proof
and sizes in docs/bounds.md ("Route configurations").
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from matec.bounds.arcs import ArcCosts

#: most cost units the dynamic programme spans (the unit of G4 is chosen to stay below)
MAX_UNITS = 2000
#: a certificate needs ``sum pi - sum v`` above this (the prices are in [0, 1])
CERTIFICATE_MARGIN = 1e-7
#: predecessors per task in the fast (incomplete) pricing that generates most columns
NEAR_PREDECESSORS = 12
#: columns per AGV and pricing round (the best walks ending at distinct tasks)
COLUMNS_PER_AGV = 3
_UNREACHED = -1e18


@dataclass(frozen=True)
class RouteCosts:
    """Whole-unit costs of the q-route arcs; ``unit`` objective units per cost unit."""

    start: np.ndarray  # (m, n) start_i -> task k served
    step: np.ndarray  # (n, n) task k served -> task l served (diagonal: never used)
    end: np.ndarray  # (m, n) task k served -> end_i
    unit: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.unit) and self.unit > 0):
            raise ValueError(f"unit must be positive, got {self.unit}")
        if min(self.start.min(), self.step.min(), self.end.min()) < 0:
            raise ValueError("route costs must be >= 0")
        if self.step.size and self.step.min() < 1:
            raise ValueError("every step between tasks must cost at least one unit")

    @property
    def n_agvs(self) -> int:
        """Number of AGVs."""
        return int(self.start.shape[0])

    @property
    def n_tasks(self) -> int:
        """Number of tasks."""
        return int(self.start.shape[1])

    def walk_cost(self, agv: int, walk: Sequence[int]) -> int:
        """Cost in units of AGV ``agv`` serving ``walk`` (task indices) in order."""
        if not walk:
            return 0
        inner = sum(int(self.step[a, b]) for a, b in zip(walk, walk[1:], strict=False))
        return int(self.start[agv, walk[0]]) + inner + int(self.end[agv, walk[-1]])


def route_costs(
    arcs: ArcCosts, time_weight: float, energy_weight: float, horizon: float
) -> RouteCosts:
    """The arcs' costs in whole units, a unit small enough that ``horizon`` spans at most
    :data:`MAX_UNITS` of them: the costs' greatest common divisor when they are whole numbers
    and that fits (then nothing is rounded), else ``horizon / MAX_UNITS`` (costs floored)."""
    start = arcs.start_cost(time_weight, energy_weight)
    inner = arcs.inner_cost(time_weight, energy_weight)
    end = arcs.end_cost(time_weight, energy_weight).T
    steps = inner[~np.eye(len(inner), dtype=bool)]
    values = np.concatenate([start.ravel(), steps, end.ravel()])
    unit = max(1.0, horizon / MAX_UNITS)
    if np.all(np.abs(values - np.rint(values)) < 1e-9) and values.max() < 2**53:
        common = float(np.gcd.reduce(np.rint(values).astype(np.int64)))
        if common > 0 and horizon / common <= MAX_UNITS:
            unit = common  # exact: every cost a multiple of it
    if len(steps) and steps.min() < unit:
        unit = float(steps.min())  # every step at least one unit (the programme needs it)
    if not unit > 0 or horizon / unit > 20 * MAX_UNITS:
        raise ValueError("steps between tasks too cheap for the route programme's units")

    def floored(a: np.ndarray) -> np.ndarray:
        return np.floor(a / unit).astype(np.int64)  # never above the cost: still a bound

    step = floored(inner)
    np.fill_diagonal(step, np.iinfo(np.int32).max)  # a task never follows itself directly
    return RouteCosts(floored(start), step, floored(end), unit)


def best_route(
    costs: RouteCosts,
    agv: int,
    prices: np.ndarray,
    limit: int,
    predecessors: np.ndarray | None = None,
) -> tuple[float, list[int]]:
    """The q-route of ``agv`` with cost ``<= limit`` and the largest sum of visit prices.

    Dynamic programme over ``best[t, l]``: the largest value of a walk from the AGV's start
    that has just served task ``l`` at cost exactly ``t``. With ``predecessors`` ((n, K) task
    indices) only those tasks may precede ``l``: a fast, incomplete pricing (never used for a
    certificate). Returns the value and the walk (0 and an empty walk when no task fits).
    """
    found = best_routes(costs, agv, prices, limit, predecessors, count=1)
    return found[0] if found else (0.0, [])


def best_routes(
    costs: RouteCosts,
    agv: int,
    prices: np.ndarray,
    limit: int,
    predecessors: np.ndarray | None = None,
    count: int = 1,
) -> list[tuple[float, list[int]]]:
    """Up to ``count`` q-routes of positive value with distinct last tasks, best first (the
    first is :func:`best_route`'s)."""
    n = costs.n_tasks
    if limit < 0 or n == 0:
        return []
    pred = np.tile(np.arange(n), (n, 1)) if predecessors is None else predecessors
    shift = costs.step[pred, np.arange(n)[:, None]]  # (l, K): cost of pred[l, j] -> l
    best = np.full((limit + 1, n), _UNREACHED)
    came = np.full((limit + 1, n), -1, dtype=np.int64)
    first = costs.start[agv]
    fits = np.nonzero(first <= limit)[0]
    best[first[fits], fits] = prices[fits]
    block = max(1, int(shift.min()))  # a block's sources all lie before the block
    for t0 in range(int(first.min()) if len(fits) else limit + 1, limit + 1, block):
        t1 = min(limit + 1, t0 + block)
        src = np.arange(t0, t1)[:, None, None] - shift[None, :, :]  # (b, l, K)
        valid = src >= 0
        values = np.where(valid, best[np.where(valid, src, 0), pred[None, :, :]], _UNREACHED)
        pick = values.argmax(axis=2)
        value = np.take_along_axis(values, pick[:, :, None], 2)[:, :, 0] + prices[None, :]
        better = (value > best[t0:t1]) & (value > _UNREACHED / 2)
        window, origin = best[t0:t1], came[t0:t1]
        window[better] = value[better]
        origin[better] = np.take_along_axis(pred, pick.T, 1).T[better]
    room = limit - costs.end[agv]  # (n,) the walk may end at l if it served l by then
    ends = np.where(np.arange(limit + 1)[:, None] <= room[None, :], best, _UNREACHED)
    when = ends.argmax(axis=0)  # (n,) the best time to have served each last task
    value_at = ends[when, np.arange(n)]
    out = []
    for last in np.argsort(-value_at, kind="stable")[:count]:
        if value_at[last] <= 0:
            break
        t, task = int(when[last]), int(last)
        walk = [task]
        while came[t, task] >= 0:
            before = int(came[t, task])
            t, task = t - int(costs.step[before, task]), before
            walk.append(task)
        out.append((float(value_at[last]), walk[::-1]))
    return out


class Verdict(StrEnum):
    """What column generation says about a limit ``T``."""

    ABOVE = "certified"  # every scenario has an AGV above T (a checked certificate)
    FITS = "lp_feasible"  # the covering LP fits within T: no certificate exists at T
    UNKNOWN = "time_limit"  # the time ran out first


@dataclass
class _Master:
    """The covering LP: tasks covered >= 1 (or by an artificial at cost 1), <= 1 column per AGV."""

    costs: RouteCosts

    def __post_init__(self) -> None:
        import highspy

        from matec.milp.solvers import quiet_stdout

        m, n = self.costs.n_agvs, self.costs.n_tasks
        with quiet_stdout(True):
            h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("threads", 1)
        inf, none = highspy.kHighsInf, np.array([], dtype=np.int32)
        h.addRows(n, np.ones(n), np.full(n, inf), 0, none, none, np.array([]))
        h.addRows(m, np.full(m, -inf), np.ones(m), 0, none, none, np.array([]))
        for k in range(n):
            h.addCol(1.0, 0.0, inf, 1, np.array([k], dtype=np.int32), np.array([1.0]))
        self.h, self.inf = h, inf

    def add(self, agv: int, walk: Sequence[int]) -> None:
        """A column: the visits of ``walk`` and AGV ``agv``'s row."""
        n = self.costs.n_tasks
        visits = np.bincount(np.asarray(walk, dtype=np.int64), minlength=n).astype(float)
        rows = np.nonzero(visits)[0]
        index = np.append(rows, n + agv).astype(np.int32)
        self.h.addCol(0.0, 0.0, self.inf, len(index), index, np.append(visits[rows], 1.0))

    def prices(self) -> tuple[np.ndarray, np.ndarray]:
        """Solve; ``(task prices in [0, 1], AGV row prices >= 0)`` from the duals."""
        self.h.run()
        duals = np.asarray(self.h.getSolution().row_dual, dtype=float)
        n = self.costs.n_tasks
        return np.clip(duals[:n], 0.0, 1.0), np.maximum(0.0, -duals[n:])


def verdict(
    costs: RouteCosts,
    limit: int,
    deadline: float,
    pool: list[tuple[int, tuple[int, ...]]],
) -> Verdict:
    """Column generation for the covering LP within ``limit`` (module docstring).

    ``pool`` holds the columns found so far (AGV, walk) and is extended; those that fit the
    limit start the LP.
    """
    master = _Master(costs)
    m, n = costs.n_agvs, costs.n_tasks
    for agv, column in pool:
        if costs.walk_cost(agv, column) <= limit:
            master.add(agv, column)
    for agv in range(m):
        for k in range(n):
            if costs.walk_cost(agv, [k]) <= limit:
                master.add(agv, [k])
    near = np.argsort(costs.step, axis=0)[: min(n, NEAR_PREDECESSORS)].T  # (l, K) cheapest into l
    while time.perf_counter() < deadline:
        prices, agv_prices = master.prices()
        added = 0
        if n > NEAR_PREDECESSORS:
            for agv in range(m):
                for value, fast in best_routes(costs, agv, prices, limit, near, COLUMNS_PER_AGV):
                    if value > agv_prices[agv] + 1e-9:
                        master.add(agv, fast)
                        pool.append((agv, tuple(fast)))
                        added += 1
        if added:
            continue
        total = float(prices.sum())
        for agv in range(m):  # exact pricing: new columns and the certificate
            found = best_routes(costs, agv, prices, limit, None, COLUMNS_PER_AGV)
            total -= found[0][0] if found else 0.0
            for value, exact in found:
                if value > agv_prices[agv] + 1e-9:
                    master.add(agv, exact)
                    pool.append((agv, tuple(exact)))
                    added += 1
        if total > CERTIFICATE_MARGIN:
            return Verdict.ABOVE
        if not added:
            return Verdict.FITS
    return Verdict.UNKNOWN


@dataclass(frozen=True)
class ConfigurationBound:
    """The largest AGV is at least ``value`` in every scenario and schedule."""

    value: float  # objective units
    certified: bool  # False: no limit above ``lower`` was certified (value is lower's rounding)
    proven_optimal: bool  # the bisection closed: the covering LP's threshold itself
    seconds: float
    steps: int  # limits tried
    columns: int

    def __post_init__(self) -> None:
        if not (math.isfinite(self.value) and self.value >= 0):
            raise ValueError(f"a configuration bound must be finite and >= 0, got {self.value}")


def configuration_bound(
    arcs: ArcCosts,
    time_weight: float,
    energy_weight: float,
    *,
    lower: float,
    seconds: float,
) -> ConfigurationBound:
    """The bisection of the module docstring, starting above ``lower`` (a known bound).

    Within ``seconds``; when the time runs out the largest certified value is returned
    (``proven_optimal`` False). ``certified`` False: nothing above ``lower`` was certified.
    """
    started = time.perf_counter()
    deadline = started + seconds
    costs = route_costs(arcs, time_weight, energy_weight, horizon=1.5 * max(lower, 1.0))
    # ``known``: G >= unit (known + 1) is established; ``fits``: the LP fits in that many units
    known = max(-1, math.ceil(lower / costs.unit - 1e-9) - 1)
    fits: int | None = None
    stride = max(2, known // 50)  # small steps up: a certificate comes faster than a fit
    pool: list[tuple[int, tuple[int, ...]]] = []
    steps, certified = 0, False
    while time.perf_counter() < deadline and (fits is None or fits - known > 1):
        trial = known + stride if fits is None else (known + fits) // 2
        found = verdict(costs, trial, deadline, pool)
        steps += 1
        if found is Verdict.ABOVE:
            known, certified = trial, True
            stride *= 2
        elif found is Verdict.FITS:
            fits = trial
        else:
            break
    return ConfigurationBound(
        value=max(0.0, costs.unit * (known + 1)),
        certified=certified,
        proven_optimal=fits is not None and fits - known <= 1,
        seconds=time.perf_counter() - started,
        steps=steps,
        columns=len(pool),
    )
