"""The route-partition bound on the largest AGV: the relaxation's exact min-max over scenarios.

A scenario splits the tasks into one elementary route per AGV; its largest relaxation value is
at most ``T`` exactly when every AGV's route costs at most ``T``. Enumerate, per AGV ``i``,
every task set ``S`` that some route of ``i`` through exactly ``S`` serves within ``T``, with
the least such cost (an exact Held-Karp programme over (set, last task)). Then some scenario
keeps every AGV within ``T`` **if and only if** the set-partitioning MIP "every task in exactly
one chosen set, at most one set per AGV" has a solution. HiGHS deciding it infeasible proves
``G2 >= T + 1`` for every schedule (section 0 of docs/bounds.md); a solution is a scenario
whose relaxation fits ``T``, so the search may stop. Unlike the covering LP of
:mod:`matec.bounds.configuration`, this sees integrality: it is the relaxation's min-max
itself, affordable while the task sets within the limit stay few (routes of a handful of
tasks: the 36-task sets with 8 or 10 AGVs). Proof and sizes in docs/bounds.md ("Route
partitions").
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from matec.bounds.arcs import ArcCosts
from matec.bounds.configuration import RouteCosts, route_costs

#: most task sets (over all AGVs) the MIP takes; more and the bound is not attempted (at
#: 185,000 sets, 36 tasks / 8 AGVs, HiGHS needs more than a minute before its first LP)
MAX_COLUMNS = 100_000
#: most (set, last task) states one layer of the enumeration may hold (each is grown by every
#: task: the arrays of a layer take about ``states x tasks`` entries)
MAX_STATES = 100_000
#: the first limit tried lies this share above the known bound
FIRST_STEP = 0.01
#: task sets are bit masks of one int64 (and the state key packs the last task in 6 bits)
MAX_TASKS = 57


@dataclass(frozen=True)
class TaskSets:
    """Every AGV's elementary task sets within a limit and their least route costs (units)."""

    agv: np.ndarray  # (N,) the AGV of each set
    mask: np.ndarray  # (N,) int64 bit mask of the set's tasks
    cost: np.ndarray  # (N,) least cost of a route of that AGV through exactly that set

    def __len__(self) -> int:
        return len(self.mask)

    def tasks(self, column: int) -> list[int]:
        """The task indices of one set."""
        mask = int(self.mask[column])
        return [k for k in range(mask.bit_length()) if mask >> k & 1]


def completion_costs(costs: RouteCosts) -> np.ndarray:
    """``(m, n)`` the least cost from "task k served" to ``end_i`` through any tasks (Bellman-Ford;
    no triangle inequality assumed) — a valid look-ahead for pruning partial routes."""
    out = costs.end.astype(np.int64).copy()
    step = costs.step.astype(np.int64)
    for _ in range(costs.n_tasks):
        better = np.minimum(out, (step[None, :, :] + out[:, None, :]).min(axis=2))
        if np.array_equal(better, out):
            break
        out = better
    return out


def agv_task_sets(
    costs: RouteCosts, agv: int, limit: int, completion: np.ndarray, max_columns: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """``(masks, least costs)`` of every task set a route of ``agv`` serves within ``limit``;
    None if a layer exceeds :data:`MAX_STATES` or the routes (per order) ``max_columns``.

    Layer ``c`` holds, per (set of ``c`` tasks, last task), the least cost of a route from
    ``start_agv`` through exactly that set ending with that task; a state is kept only if it
    can still reach ``end_agv`` within ``limit`` (``completion``).
    """
    n = costs.n_tasks
    tasks = np.arange(n)
    step = costs.step.astype(np.int64)
    end, ahead = costs.end[agv].astype(np.int64), completion[agv]
    first = costs.start[agv].astype(np.int64)
    budget = max_columns
    alive = first + ahead <= limit
    mask, last, cost = np.left_shift(np.int64(1), tasks[alive]), tasks[alive], first[alive]
    masks, totals = [], []
    while len(mask):
        if len(mask) > MAX_STATES:
            return None
        whole = cost + end[last]
        done = whole <= limit
        masks.append(mask[done])
        totals.append(whole[done])
        budget -= int(done.sum())
        if budget < 0:
            return None
        grown = cost[:, None] + step[last]  # (states, n)
        free = (np.right_shift(mask[:, None], tasks[None, :]) & 1) == 0
        state, nxt = np.nonzero(free & (grown + ahead[None, :] <= limit))
        mask = mask[state] | np.left_shift(np.int64(1), nxt)
        cost, last = grown[state, nxt], nxt
        key = mask * 64 + last
        order = np.lexsort((cost, key))
        key, mask, last, cost = key[order], mask[order], last[order], cost[order]
        keep = np.ones(len(key), dtype=bool)
        keep[1:] = key[1:] != key[:-1]
        mask, last, cost = mask[keep], last[keep], cost[keep]
    if not masks:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    mask, cost = np.concatenate(masks), np.concatenate(totals)
    order = np.lexsort((cost, mask))
    mask, cost = mask[order], cost[order]
    keep = np.ones(len(mask), dtype=bool)
    keep[1:] = mask[1:] != mask[:-1]
    return mask[keep], cost[keep]


def task_sets(costs: RouteCosts, limit: int, max_columns: int = MAX_COLUMNS) -> TaskSets | None:
    """Every AGV's task sets within ``limit`` (:func:`agv_task_sets`); None if too many."""
    if costs.n_tasks > MAX_TASKS:
        return None
    completion = completion_costs(costs)
    agvs, masks, totals, count = [], [], [], 0
    for agv in range(costs.n_agvs):
        found = agv_task_sets(costs, agv, limit, completion, max_columns - count)
        if found is None:
            return None
        count += len(found[0])
        if count > max_columns:
            return None
        agvs.append(np.full(len(found[0]), agv, dtype=np.int64))
        masks.append(found[0])
        totals.append(found[1])
    return TaskSets(np.concatenate(agvs), np.concatenate(masks), np.concatenate(totals))


class Partition(StrEnum):
    """What the set-partitioning MIP says about a limit."""

    NONE = "infeasible"  # no scenario keeps every AGV within the limit (proven by HiGHS)
    FOUND = "feasible"  # a scenario does: the relaxation's min-max is at most the limit
    UNKNOWN = "time_limit"


@dataclass(frozen=True)
class Decision:
    """The MIP's verdict on a limit and, when feasible, the chosen sets (columns of the sets)."""

    verdict: Partition
    chosen: tuple[int, ...] = ()


def partition_exists(
    sets: TaskSets,
    n_tasks: int,
    n_agvs: int,
    limit: int,
    seconds: float,
    least_total: float = 0.0,
) -> Decision:
    """Decide with HiGHS whether the sets of cost ``<= limit`` partition the tasks, at most one
    set per AGV (module docstring), their costs summing to at least ``least_total`` units: the
    chosen sets, each in its cheapest order, are a scenario, whose total relaxation cost no
    scenario beats the G1 bound on (a row that halves HiGHS's time on the 36-task sets)."""
    import highspy
    import scipy.sparse as sp

    from matec.milp.solvers import quiet_stdout

    if seconds <= 0:
        return Decision(Partition.UNKNOWN)
    chosen = np.nonzero(sets.cost <= limit)[0]
    mask, agv = sets.mask[chosen], sets.agv[chosen]
    cols = len(chosen)
    held = (np.right_shift(mask[:, None], np.arange(n_tasks)[None, :]) & 1).astype(bool)
    if not held.any(axis=0).all():
        return Decision(Partition.NONE)  # a task no set within the limit serves
    column, task = np.nonzero(held)
    rows = np.concatenate([task, n_tasks + agv])
    entries = np.concatenate([column, np.arange(cols)])
    matrix = sp.csc_matrix((np.ones(len(rows)), (rows, entries)), shape=(n_tasks + n_agvs, cols))
    inf = highspy.kHighsInf
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = cols, n_tasks + n_agvs
    lp.col_cost_ = np.zeros(cols)
    lp.col_lower_, lp.col_upper_ = np.zeros(cols), np.ones(cols)
    lp.row_lower_ = np.concatenate([np.ones(n_tasks), np.full(n_agvs, -inf)])
    lp.row_upper_ = np.ones(n_tasks + n_agvs)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.num_col_, lp.a_matrix_.num_row_ = cols, n_tasks + n_agvs
    lp.a_matrix_.start_ = matrix.indptr.astype(np.int32)
    lp.a_matrix_.index_ = matrix.indices.astype(np.int32)
    lp.a_matrix_.value_ = matrix.data.astype(float)
    lp.integrality_ = [highspy.HighsVarType.kInteger] * cols
    with quiet_stdout(True):
        h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("threads", 1)
    h.setOptionValue("time_limit", float(seconds))
    h.setOptionValue("presolve", "off")  # it reduces nothing here and overruns the time limit
    h.passModel(lp)
    if least_total > 0:
        every = np.arange(cols, dtype=np.int32)
        h.addRow(float(least_total), inf, cols, every, sets.cost[chosen].astype(float))
    h.run()
    status = h.getModelStatus()
    if status == highspy.HighsModelStatus.kInfeasible:
        return Decision(Partition.NONE)
    if status == highspy.HighsModelStatus.kOptimal:
        values = np.asarray(h.getSolution().col_value, dtype=float)
        return Decision(Partition.FOUND, tuple(int(c) for c in chosen[values > 0.5]))
    return Decision(Partition.UNKNOWN)


def least_units(
    arcs: ArcCosts, costs: RouteCosts, time_weight: float, energy_weight: float, total: float
) -> float:
    """``total`` (objective units) as a least sum of the sets' unit costs: exact when the units
    divide every arc's cost, else less the at most ``n + m`` arcs' flooring of a unit each."""
    exact = all(
        np.allclose(costs.unit * ours, theirs)
        for ours, theirs in (
            (costs.start, arcs.start_cost(time_weight, energy_weight)),
            (costs.end, arcs.end_cost(time_weight, energy_weight).T),
        )
    ) and np.allclose(
        (costs.unit * costs.step)[~np.eye(costs.n_tasks, dtype=bool)],
        arcs.inner_cost(time_weight, energy_weight)[~np.eye(costs.n_tasks, dtype=bool)],
    )
    slack = 0 if exact else costs.n_tasks + costs.n_agvs
    return max(0.0, math.ceil(total / costs.unit - 1e-9) - slack)


@dataclass(frozen=True)
class PartitionBound:
    """The largest AGV is at least ``value`` in every scenario and schedule."""

    value: float  # objective units
    proven_optimal: bool  # a scenario fits one unit above: the relaxation's min-max itself
    seconds: float
    steps: int  # limits decided
    columns: int  # task sets of the last limit tried
    witness: tuple[tuple[int, tuple[int, ...]], ...] = ()  # (AGV, its tasks) at the least fit

    def __post_init__(self) -> None:
        if not (math.isfinite(self.value) and self.value >= 0):
            raise ValueError(f"a partition bound must be finite and >= 0, got {self.value}")


def partition_bound(
    arcs: ArcCosts,
    time_weight: float,
    energy_weight: float,
    *,
    lower: float,
    seconds: float,
    total: float = 0.0,
    max_columns: int = MAX_COLUMNS,
) -> PartitionBound | None:
    """Limits above ``lower`` (a known bound) decided upward, each infeasible one raising the
    bound to one unit above it, until a feasible limit closes the bisection or ``seconds`` run
    out; None if no limit was proven infeasible (too many task sets, or no time). ``total``: a
    lower bound on every scenario's summed relaxation cost (the G1 bound for time costs), in
    objective units."""
    started = time.perf_counter()
    deadline = started + seconds
    costs = route_costs(arcs, time_weight, energy_weight, horizon=1.5 * max(lower, 1.0))
    known = max(-1, math.ceil(lower / costs.unit - 1e-9) - 1)  # no scenario fits ``known``
    floor = least_units(arcs, costs, time_weight, energy_weight, total)
    fits: int | None = None
    # the first step 1 % above the known bound (the covering LP's threshold is often that close
    # to the partition's), then doubling; a feasible limit turns the search into a bisection
    stride, steps, columns, certified = max(1, math.ceil(FIRST_STEP * (known + 1))), 0, 0, False
    sets, enumerated = None, -1  # the task sets within ``enumerated`` serve every lower limit
    witness: tuple[tuple[int, tuple[int, ...]], ...] = ()
    while fits is None or fits - known > 1:
        trial = known + stride if fits is None else (known + fits) // 2
        if trial > enumerated:
            sets, enumerated = task_sets(costs, trial, max_columns), trial
        if sets is None:
            break
        columns = int((sets.cost <= trial).sum())
        found = partition_exists(
            sets, costs.n_tasks, costs.n_agvs, trial, deadline - time.perf_counter(), floor
        )
        steps += 1
        if found.verdict is Partition.NONE:
            known, certified, stride = trial, True, stride * 2
        elif found.verdict is Partition.FOUND:
            fits = trial
            witness = tuple((int(sets.agv[c]), tuple(sets.tasks(c))) for c in found.chosen)
        else:
            break
    if not certified:
        return None
    return PartitionBound(
        value=costs.unit * (known + 1),
        proven_optimal=fits is not None and fits - known <= 1,
        seconds=time.perf_counter() - started,
        steps=steps,
        columns=columns,
        witness=witness,
    )
