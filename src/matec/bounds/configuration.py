"""The route-configuration bound on the largest AGV: G2 (time costs) or G4 (energy costs).

A scenario gives every AGV ``i`` one route ``start_i -> k_1 -> ... -> k_c -> end_i``; its
relaxation cost (:mod:`matec.bounds.arcs`) is at most ``T`` for every AGV exactly when the
scenario's largest relaxation value is at most ``T``. Call a **2-cycle-free q-route** of AGV
``i`` any such walk in which tasks may repeat (each visit at its full cost) but never as
``l, q, l``; every route visits its tasks once, so it is one.

For prices ``pi_k`` in ``[0, 1]`` let ``v_i(T)`` be the largest ``sum of pi`` over the visits of
such a walk of ``i`` of cost at most ``T`` (0 for the empty route). If some scenario kept every
AGV within ``T``, its routes would visit every task, so ``sum_k pi_k <= sum_i pi(route_i) <=
sum_i v_i(T)``. Hence ``sum_k pi_k > sum_i v_i(T)`` **certifies** that every scenario has an
AGV above ``T``: ``G2 >= T + 1`` (whole seconds), and so for every smaller ``T'`` the prices
beat (``v_i`` grows with the limit). ``v_i`` is computed exactly by dynamic programming over
(task, cost so far), two entries per state with different predecessors; the prices come from
the dual of the covering LP of column generation (tasks covered at least once, at most one
column per AGV), so the bound is that LP's threshold. Bisection over ``T`` finds the largest
certified value; every certificate is checked by the exact dynamic programme, never read
from the solver.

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
from matec.bounds.layout import Layout, layout_from_states
from matec.bounds.ngroutes import Neighbourhoods, States, plain_states
from matec.bounds.subsetrow import CutLayout, SubsetRow, cut_layout, separate

#: most cost units the dynamic programme spans (the unit of G4 is chosen to stay below)
MAX_UNITS = 2000
#: a certificate needs ``sum pi - sum v`` above this (the prices are in [0, 1])
CERTIFICATE_MARGIN = 1e-7
#: predecessors per task in the fast (incomplete) pricing that generates most columns
NEAR_PREDECESSORS = 12
#: the fast pricing takes the AGVs in this many groups, one group per round
FAST_GROUPS = 3
#: the last exact round starts when this many times the longest round so far is left
HARVEST_MARGIN = 1.5
#: columns per AGV and pricing round (the best walks ending at distinct tasks)
COLUMNS_PER_AGV = 10
#: entries (times x nodes x predecessors) the programme computes at once
BLOCK_ENTRIES = 400000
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

    def restricted(self, tasks: np.ndarray) -> RouteCosts:
        """The costs among ``tasks`` only (task indices; walks then index into ``tasks``)."""
        return RouteCosts(
            self.start[:, tasks], self.step[np.ix_(tasks, tasks)], self.end[:, tasks], self.unit
        )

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
    """The 2-cycle-free q-route of ``agv`` with cost ``<= limit`` and the largest sum of visit
    prices (:func:`fleet_routes`); 0 and an empty walk when no task fits."""
    found = fleet_routes(costs, [agv], prices, limit, predecessors, count=1).routes[0]
    return found[0] if found else (0.0, [])


@dataclass(frozen=True)
class Pricing:
    """What one run of the route programme found for some AGVs at a limit."""

    routes: list[list[tuple[float, list[int]]]]  # per AGV: (value, walk), best first
    values: np.ndarray  # (AGVs, limit + 1): the best value within every limit T' <= limit


def fleet_routes(
    costs: RouteCosts,
    agvs: Sequence[int],
    prices: np.ndarray,
    limit: int,
    predecessors: np.ndarray | None = None,
    count: int = 1,
    states: States | None = None,
    layout: Layout | None = None,
) -> Pricing:
    """Per AGV of ``agvs``: up to ``count`` 2-cycle-free q-routes of cost ``<= limit`` and
    positive value, with distinct last tasks, best first; and the best value (0 for staying
    home) within every smaller limit too, read off the same programme.

    Dynamic programme over ``best[s, t, (a, x)]`` (``s`` = 0, 1): the two largest values of
    walks of AGV ``a`` in state ``x`` (a task ``l`` served last, and with ``states`` of
    :mod:`.ngroutes` a memory) at cost exactly ``t`` whose tasks before ``l`` differ
    (``before``; -1 the start). A walk extended from ``q`` to ``l`` takes the best entry of its
    source state unless that one came from ``l`` itself, then the second: no walk contains
    ``l, q, l`` (and with ``states``, every walk is an ng-route). With ``predecessors`` ((n, K)
    task indices) only those tasks may precede ``l``: a fast, incomplete pricing (never used
    for a certificate). All AGVs run in one programme (one node per AGV and state). A
    ``layout`` (:mod:`.layout`) replaces ``states`` and ``predecessors``: its slots' penalties
    are taken off the values (subset-row cuts, :mod:`.subsetrow`).
    """
    n, fleet = costs.n_tasks, len(agvs)
    if limit < 0 or n == 0 or fleet == 0:
        return Pricing([[] for _ in agvs], np.zeros((fleet, max(0, limit + 1))))
    if layout is None:
        layout = layout_from_states(plain_states(n) if states is None else states, n, predecessors)
    best, before, entry, via, source, shift = _programme(costs, agvs, prices, limit, layout)
    size = layout.count
    task = np.tile(layout.task, fleet)  # (nodes,) the task of a node
    shown = np.nonzero(layout.readout)[0]  # the states read off, by task
    width = len(shown)
    full = (np.arange(fleet)[:, None] * size + shown[None, :]).ravel()  # (a, state read off)
    # within T': a walk that served l by T' - end(l); row 0 (time -1) is the padding
    within = np.maximum.accumulate(best[0][:, full], axis=0)
    last_task = layout.task[shown]
    ending = np.arange(limit + 1)[:, None] - costs.end[list(agvs)][:, last_task].ravel()[None, :]
    ending += 1
    ends = within[np.maximum(ending, 0), np.arange(fleet * width)[None, :]]
    values = np.maximum(ends.reshape(limit + 1, fleet, width).max(axis=2).T, 0.0)
    last_row = ends[-1]
    out: list[list[tuple[float, list[int]]]] = []
    for a in range(fleet):
        found: list[tuple[float, list[int]]] = []
        seen: set[int] = set()
        for last in a * width + np.argsort(-last_row[a * width : (a + 1) * width], kind="stable"):
            if last_row[last] <= 0 or len(found) >= count:
                break
            if int(task[full[last]]) in seen:
                continue
            node, s = int(full[last]), 0
            seen.add(int(task[node]))
            t = int(np.argmax(best[0, : ending[-1, last] + 1, node]))
            walk = [int(task[node])]
            while before[s, t, node] >= 0:
                slot = int(via[s, t, node])
                step, came = int(shift[node, slot]), int(source[node, slot])
                t, node, s = t - step, came, int(entry[s, t, node])
                walk.append(int(task[node]))
            found.append((float(last_row[last]), walk[::-1]))
        out.append(found)
    return Pricing(out, values)


def priced_routes(
    costs: RouteCosts,
    agvs: Sequence[int],
    prices: np.ndarray,
    limit: int,
    tasks: np.ndarray,
    predecessors: np.ndarray | None = None,
    memory: Neighbourhoods | None = None,
) -> Pricing:
    """:func:`fleet_routes` over ``tasks`` only (task indices; ``predecessors`` index into
    them), :data:`COLUMNS_PER_AGV` walks per AGV, the walks in the indices of all tasks; with
    ``memory``, over its ng-routes among ``tasks``."""
    if len(tasks) == 0:
        return Pricing([[] for _ in agvs], np.zeros((len(agvs), max(0, limit + 1))))
    some = costs.restricted(tasks)
    states = None if memory is None or memory.empty else memory.states(tasks)
    found = fleet_routes(some, agvs, prices[tasks], limit, predecessors, COLUMNS_PER_AGV, states)
    routes = [[(v, [int(tasks[k]) for k in walk]) for v, walk in r] for r in found.routes]
    return Pricing(routes, found.values)


def shortcuts(costs: RouteCosts) -> bool:
    """Whether leaving a task out of a route never makes it dearer: the triangle inequality
    ``start(i, l) <= start(i, j) + step(j, l)``, ``step(k, l) <= step(k, j) + step(j, l)``
    and ``end(i, k) <= step(k, j) + end(i, j)`` for all distinct tasks ``j, k, l``."""
    n = costs.n_tasks
    if n < 2:
        return True
    far = np.iinfo(np.int64).max // 4
    step = np.where(np.eye(n, dtype=bool), far, costs.step.astype(np.int64))
    through = step[:, :, None] + step[None, :, :]  # (k, j, l): k -> j -> l
    through[np.arange(n), np.arange(n), :] = far  # j == k
    through[:, np.arange(n), np.arange(n)] = far  # j == l
    start = costs.start.astype(np.int64)
    end = costs.end.astype(np.int64)
    return bool(
        np.all((step <= through.min(axis=1)) | np.eye(n, dtype=bool))
        and np.all(start <= (start[:, :, None] + step[None]).min(axis=1))
        and np.all(end <= (step[None] + end[:, None, :]).min(axis=2))
    )


def _programme(
    costs: RouteCosts,
    agvs: Sequence[int],
    prices: np.ndarray,
    limit: int,
    layout: Layout,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``best``, ``before``, ``entry`` and ``via`` (the slot extended) of :func:`fleet_routes`,
    each ``(2, limit + 2, nodes)``, time ``t`` at row ``t + 1`` (row 0 is unreached padding);
    and the nodes' slots' source nodes and steps."""
    fleet, size = len(agvs), layout.count
    slots = layout.pred  # (S, K) the tasks that may precede each state's task
    width = slots.shape[1]
    allowed = np.tile(layout.allowed, (fleet, 1))  # (nodes, K)
    # a move the memory forbids (or a task after itself) reads any earlier cost: its gain
    # below keeps it unreached; the shortest allowed step stays the block length
    step_in = costs.step[slots, layout.task[:, None]]
    shortest = int(step_in[layout.allowed].min(initial=limit + 1))
    shift = np.tile(np.where(layout.allowed, step_in, shortest), (fleet, 1))
    offset = np.repeat(np.arange(fleet) * size, size)[:, None]
    source = np.tile(layout.source, (fleet, 1)) + offset  # the source nodes
    task = np.tile(layout.task, fleet)  # (nodes,) the task of a node
    # row 0 of the time axis is a padding of unreached entries (time -1 and earlier); the
    # arrays are flat, entry (s, t, node) at s * plane + (t + 1) * nodes + node
    nodes = fleet * size
    plane = (limit + 2) * nodes
    best = np.full(2 * plane, _UNREACHED)
    before = np.full(2 * plane, -2, dtype=np.int16)  # a task (at most MAX_TASKS), -1, -2
    entry = np.zeros(2 * plane, dtype=np.int8)  # which entry of ``before`` was extended
    via = np.zeros(2 * plane, dtype=np.int32)  # which slot was extended
    first = costs.start[list(agvs)][:, layout.task].ravel()
    fits = np.nonzero((first <= limit) & np.tile(layout.start, fleet))[0]
    best[(first[fits] + 1) * nodes + fits] = prices[task[fits]]
    before[(first[fits] + 1) * nodes + fits] = -1
    # a block's sources all lie before the block; blocks of at most BLOCK_ENTRIES entries
    # (larger ones run slower, out of the cache)
    block = max(1, min(int(shift.min()), BLOCK_ENTRIES // (nodes * (width + 1))))
    origin = np.append(np.tile(slots, (fleet, 1)), np.full((nodes, 1), -1), axis=1)
    # a move the memory forbids gains minus infinity (its value stays unreached)
    penalty = np.tile(layout.penalty, (fleet, 1))
    gain = np.where(allowed, prices[task][:, None] - penalty, _UNREACHED)
    begin = int(first[fits].min()) if len(fits) else limit + 1
    # entry 0 of each predecessor for the times t0 .. t0 + block - 1, less (t0 + 1) * nodes
    # (valid once every source row is >= 0, i.e. from t0 >= max shift - 1)
    offsets = (np.arange(block)[:, None, None] - shift[None]) * nodes + source[None]
    unclipped = int(shift.max()) - 1
    rows, cols = np.arange(block)[:, None], np.arange(nodes)[None, :]
    values = np.empty((block, nodes, width + 1))
    for t0 in range(begin, limit + 1, block):
        t1 = min(limit + 1, t0 + block)
        steps = t1 - t0
        if t0 >= unclipped:
            flat = offsets[:steps] + (t0 + 1) * nodes
        else:
            at = np.maximum(np.arange(t0, t1)[:, None, None] - shift[None, :, :], -1) + 1
            flat = at * nodes + source[None]  # (b, nodes, K) entry 0 of each predecessor
        side = before.take(flat) == task[None, :, None]  # its best came from l: take its second
        flat += side * plane
        here = slice((t0 + 1) * nodes, (t1 + 1) * nodes)
        vals = values[:steps]
        np.add(best.take(flat), gain[None], out=vals[:, :, :width])
        vals[:, :, width] = best[here].reshape(steps, nodes)  # the walk that starts with l
        r = rows[:steps]
        for s in range(2):
            pick = vals.argmax(axis=2)  # (b, nodes)
            value = vals[r, cols, pick]
            reached = value > _UNREACHED / 2
            at_s = slice(s * plane + here.start, s * plane + here.stop)
            best[at_s] = np.where(reached, value, _UNREACHED).ravel()
            before[at_s] = np.where(reached, origin[cols, pick], -2).ravel()
            via[at_s] = pick.ravel()
            from_second = side[r, cols, np.minimum(pick, width - 1)] & (pick < width)
            entry[at_s] = from_second.ravel()
            if s == 0:
                vals[r, cols, pick] = _UNREACHED
                if not layout.distinct:  # the second entry: another predecessor task
                    same = origin[None, :, :width] == origin[cols, pick][:, :, None]
                    vals[:, :, :width][same] = _UNREACHED
    shape = (2, limit + 2, nodes)
    return (
        best.reshape(shape),
        before.reshape(shape),
        entry.reshape(shape),
        via.reshape(shape),
        source,
        shift,
    )


class Verdict(StrEnum):
    """What column generation says about a limit ``T``."""

    ABOVE = "certified"  # every scenario has an AGV above T (a checked certificate)
    FITS = "lp_feasible"  # the covering LP fits within T: no certificate exists at T
    UNKNOWN = "time_limit"  # the time ran out first


@dataclass
class _Master:
    """The covering LP: tasks covered >= 1 (or by an artificial at cost 1), <= 1 column per AGV.

    One LP for the whole bisection: columns dearer than the current limit are bounded to 0
    (:meth:`restrict`), so every column found stays for the later limits.
    """

    costs: RouteCosts

    def __post_init__(self) -> None:
        import highspy

        from matec.milp.solvers import quiet_stdout

        m, n = self.costs.n_agvs, self.costs.n_tasks
        with quiet_stdout(True):
            h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("threads", 1)
        h.setOptionValue("simplex_strategy", 4)  # primal: new columns keep the basis feasible
        inf, none = highspy.kHighsInf, np.array([], dtype=np.int32)
        h.addRows(n, np.ones(n), np.full(n, inf), 0, none, none, np.array([]))
        h.addRows(m, np.full(m, -inf), np.ones(m), 0, none, none, np.array([]))
        for k in range(n):
            h.addCol(1.0, 0.0, inf, 1, np.array([k], dtype=np.int32), np.array([1.0]))
        self.h, self.inf = h, inf
        self.shortcuts = shortcuts(self.costs)
        self.exact_seconds = 0.0  # the longest exact round so far (an AGV's time x AGVs)
        self.walks: dict[tuple[int, tuple[int, ...]], int] = {}  # (AGV, walk) -> cost
        self.keys: list[tuple[int, tuple[int, ...]]] = []  # the walks in column order
        self.usable: list[bool] = []  # False: not an ng-route of the current memory
        self.memory = Neighbourhoods(n)  # grows only once ``growing`` is set
        self.growing = False
        self.cuts: list[SubsetRow] = []  # subset-row cuts, added only once ``cutting`` is set
        self.cutting = False
        self.sigma = np.zeros(0)  # the cuts' prices of the last solve (>= 0)
        self.layouts: dict[tuple, CutLayout] = {}
        self.prices_now: np.ndarray | None = None
        self.limit = -1

    @property
    def columns(self) -> int:
        """Route columns found so far."""
        return len(self.walks)

    def restrict(self, limit: int) -> None:
        """Only the columns of cost ``<= limit`` may be used; single tasks that fit are added."""
        self.limit = limit
        costs = np.fromiter(self.walks.values(), dtype=np.int64, count=len(self.walks))
        if len(costs):
            index = np.arange(self.costs.n_tasks, self.costs.n_tasks + len(costs), dtype=np.int32)
            upper = np.where((costs <= limit) & np.array(self.usable), self.inf, 0.0)
            self.h.changeColsBounds(len(index), index, np.zeros(len(index)), upper)
        for agv in range(self.costs.n_agvs):
            for k in range(self.costs.n_tasks):
                self.add(agv, (k,))

    def add(self, agv: int, walk: Sequence[int]) -> bool:
        """A column of the visits of ``walk`` and AGV ``agv``'s row, if new and within the
        limit; whether it was added."""
        key = (agv, tuple(walk))
        cost = self.costs.walk_cost(agv, walk)
        if key in self.walks or cost > self.limit or not self.memory.feasible(walk):
            return False
        n = self.costs.n_tasks
        visits = np.bincount(np.asarray(walk, dtype=np.int64), minlength=n).astype(float)
        rows = np.nonzero(visits)[0]
        index = np.append(rows, n + agv).astype(np.int32)
        entries = np.append(visits[rows], 1.0)
        if self.cuts:
            row = n + self.costs.n_agvs
            charged = [(row + c, cut.coefficient(walk)) for c, cut in enumerate(self.cuts)]
            charged = [(r, v) for r, v in charged if v]
            index = np.append(index, [r for r, _ in charged]).astype(np.int32)
            entries = np.append(entries, [float(v) for _, v in charged])
        self.h.addCol(0.0, 0.0, self.inf, len(index), index, entries)
        self.walks[key] = cost
        self.keys.append(key)
        self.usable.append(True)
        return True

    def grow(self) -> bool:
        """With ``growing``: the memory grown by the cycles of the columns the last solve
        uses, and the columns that are no longer ng-routes bounded to 0; whether it grew."""
        if not self.growing:
            return False
        n = self.costs.n_tasks
        used = np.asarray(self.h.getSolution().col_value, dtype=float)[n:]
        grew, states = False, self.memory.state_count()
        for column in np.nonzero(used > 1e-9)[0]:
            walk = self.keys[int(column)][1]
            if len(set(walk)) < len(walk):
                grew |= self.memory.grow(walk)
        if grew:
            dropped = [j for j, (_, w) in enumerate(self.keys) if not self.memory.feasible(w)]
            for j in dropped:
                self.usable[j] = False
            index = np.array(dropped, dtype=np.int32) + n
            self.h.changeColsBounds(len(index), index, np.zeros(len(index)), np.zeros(len(index)))
            # the rounds' time grows with the states
            self.exact_seconds *= self.memory.state_count() / states
        return grew

    def version(self) -> tuple[int, int]:
        """What the LP's relaxation depends on: the memory's states and the cuts."""
        return self.memory.state_count(), len(self.cuts)

    def separate(self) -> bool:
        """With ``cutting``: the subset-row cuts the last solve violates added as rows
        (:mod:`.subsetrow`); whether any was."""
        if not self.cutting:
            return False
        n = self.costs.n_tasks
        used = np.asarray(self.h.getSolution().col_value, dtype=float)[n:]
        walks = [walk for _, walk in self.keys]
        found = separate(walks, used, n, self.cuts)
        for cut in found:
            index, values = [], []
            for j, walk in enumerate(walks):
                coefficient = cut.coefficient(walk)
                if coefficient:
                    index.append(n + j)
                    values.append(float(coefficient))
            self.h.addRow(
                -self.inf, 1.0, len(index), np.array(index, dtype=np.int32), np.array(values)
            )
            self.cuts.append(cut)
        if found:
            self.sigma = np.zeros(len(self.cuts))
            self.exact_seconds *= 1.0 + len(found) / max(1, n)  # more states
        return bool(found)

    def prices(self) -> tuple[np.ndarray, np.ndarray]:
        """Solve; ``(task prices in [0, 1], AGV row prices >= 0)`` from the duals, and the
        cuts' prices (>= 0) in ``sigma``."""
        self.h.run()
        duals = np.asarray(self.h.getSolution().row_dual, dtype=float)
        n, m = self.costs.n_tasks, self.costs.n_agvs
        self.sigma = np.maximum(0.0, -duals[n + m :])
        self.prices_now = np.clip(duals[:n], 0.0, 1.0)
        return self.prices_now, np.maximum(0.0, -duals[n : n + m])

    def total(self, prices: np.ndarray) -> float:
        """The certificate's left side: the task prices less the cuts' prices."""
        return float(prices.sum()) - float(self.sigma.sum())

    def exact_tasks(self, prices: np.ndarray) -> np.ndarray:
        """The tasks an exact pricing needs: those of positive price when the costs satisfy
        the triangle inequality and no cut has a price (docs/bounds.md), else all."""
        if self.shortcuts and not np.any(self.sigma > 0):
            return np.nonzero(prices > 0)[0]
        return np.arange(len(prices))

    def pricing(
        self,
        agvs: Sequence[int],
        prices: np.ndarray,
        tasks: np.ndarray,
        predecessors: np.ndarray | None = None,
    ) -> Pricing:
        """:func:`priced_routes` within the limit over ``tasks``, with the cuts of positive
        price charged (their parities in the states, :func:`.subsetrow.cut_layout`)."""
        active = [c for c in np.nonzero(self.sigma > 0)[0] if c < len(self.cuts)]
        if not active:
            return priced_routes(
                self.costs, agvs, prices, self.limit, tasks, predecessors, self.memory
            )
        index = {int(t): i for i, t in enumerate(tasks)}
        local = [(c, self.cuts[c].restricted(index)) for c in active]
        kept = [(c, cut) for c, cut in local if cut is not None]
        key = (
            tuple(tasks.tolist()),
            tuple(int(c) for c, _ in kept),
            self.memory.state_count(),
            predecessors is None,
        )
        if key not in self.layouts:
            if len(self.layouts) > 16:
                self.layouts.clear()
            states = plain_states(len(tasks)) if self.memory.empty else self.memory.states(tasks)
            cuts = [cut for _, cut in kept]
            self.layouts[key] = cut_layout(states, len(tasks), cuts, predecessors)
        layout = self.layouts[key].priced(self.sigma[[c for c, _ in kept]])
        some = self.costs.restricted(tasks)
        found = fleet_routes(
            some, agvs, prices[tasks], self.limit, count=COLUMNS_PER_AGV, layout=layout
        )
        routes = [[(v, [int(tasks[k]) for k in walk]) for v, walk in r] for r in found.routes]
        return Pricing(routes, found.values)

    def reduced(self, walk: Sequence[int], prices: np.ndarray) -> float:
        """The walk's prices less its cuts' charges."""
        value = float(prices[list(walk)].sum())
        for c in np.nonzero(self.sigma > 0)[0]:
            value -= float(self.sigma[c]) * self.cuts[c].coefficient(walk)
        return value

    def covered(self) -> bool:
        """Whether the last solve covered every task with route columns (no artificial)."""
        return float(self.h.getInfo().objective_function_value) <= CERTIFICATE_MARGIN

    def offer(self, walks: Sequence[tuple[float, list[int]]], agv_prices: np.ndarray) -> int:
        """Each walk as a column of every AGV for which it fits and prices positive; how many
        columns were added (a walk found for one AGV often serves its neighbours too)."""
        added = 0
        for value, walk in walks:
            if self.cuts and self.prices_now is not None:
                value = min(value, self.reduced(walk, self.prices_now))
            for agv in range(self.costs.n_agvs):
                if value > agv_prices[agv] + 1e-9:
                    added += self.add(agv, walk)
        return added


@dataclass(frozen=True)
class Outcome:
    """A limit's verdict and the largest limit certified on the way (-1: none)."""

    verdict: Verdict
    certified: int


def verdict(master: _Master, deadline: float) -> Outcome:
    """Column generation for the covering LP within ``master.limit`` (module docstring).

    Fast rounds price a third of the AGVs at a time, only the tasks of positive price, each
    over its nearest predecessors among them (a heuristic: it only finds columns); when they
    find nothing, an exact round prices every AGV. Each exact round's values within
    every smaller limit ``T'`` are a certificate for the largest ``T'`` at which the prices
    beat them: ``certified``. A last exact round is kept for the time limit: when only
    the time for it is left, it prices every AGV with the latest prices (the certificate a
    column generation cut short still gives).
    """
    costs, limit = master.costs, master.limit
    m = costs.n_agvs
    group = max(1, math.ceil(m / FAST_GROUPS))
    turn, certified = 0, -1
    while True:
        prices, agv_prices = master.prices()
        if master.covered():  # a fractional cover within the limit: no certificate exists
            # ... unless it repeats tasks the memory may forbid, or violates cuts
            if master.grow() or master.separate():
                continue
            return Outcome(Verdict.FITS, certified)
        if not master.exact_seconds:  # the pace of an exact round: one AGV's, measured
            started = time.perf_counter()
            exact = master.exact_tasks(prices)
            found = master.pricing([turn], prices, exact)
            master.exact_seconds = m * (time.perf_counter() - started)
            master.offer(found.routes[0], agv_prices)
        if master.growing or master.cutting:  # no last round: the first one's certificate stands
            if time.perf_counter() >= deadline:
                return Outcome(Verdict.UNKNOWN, certified)
        elif time.perf_counter() + HARVEST_MARGIN * master.exact_seconds >= deadline:  # the last
            _, within = _exact_round(master, prices, agv_prices, turn, math.inf, early=False)
            return Outcome(Verdict.UNKNOWN, max(certified, _certified(master, prices, within)))
        added = 0
        priced = np.nonzero(prices > 1e-9)[0]
        if len(priced) > NEAR_PREDECESSORS:
            among = costs.restricted(priced)
            near = np.argsort(among.step, axis=0)[:NEAR_PREDECESSORS].T  # (l, K) cheapest into l
            # with a memory, fewer AGVs at a time: a call of about the plain programme's size
            states = master.memory.state_count() / costs.n_tasks
            group = max(1, min(group, round(math.ceil(m / FAST_GROUPS) / states)))
            for _ in range(0, m, group):
                agvs = [(turn + j) % m for j in range(group)]
                turn = (turn + group) % m
                found = master.pricing(agvs, prices, priced, near)
                for routes in found.routes:
                    added += master.offer(routes, agv_prices)
                late = (master.growing or master.cutting) and time.perf_counter() >= deadline
                if added or late:
                    break
        if added:
            continue
        added, within = _exact_round(master, prices, agv_prices, turn, deadline, early=True)
        certified = max(certified, _certified(master, prices, within))
        if certified >= limit:
            return Outcome(Verdict.ABOVE, certified)
        if not added and within is not None:
            if master.grow() or master.separate():
                continue
            return Outcome(Verdict.FITS, certified)
        if within is None and not added:  # the time ran out within the round
            return Outcome(Verdict.UNKNOWN, certified)


def _certified(master: _Master, prices: np.ndarray, within: np.ndarray | None) -> int:
    """The largest limit whose certificate the prices (and the cuts' prices) give (-1: none;
    ``within`` None: the round did not price every AGV)."""
    if within is None:
        return -1
    beaten = np.nonzero(master.total(prices) - within > CERTIFICATE_MARGIN)[0]
    return int(beaten[-1]) if len(beaten) else -1


def _exact_round(
    master: _Master,
    prices: np.ndarray,
    agv_prices: np.ndarray,
    turn: int,
    deadline: float,
    early: bool,
) -> tuple[int, np.ndarray | None]:
    """An exact pricing round from AGV ``turn`` on: the columns it added and the sum over
    AGVs of the best value within every limit ``T' <= master.limit`` (None when it stopped
    before pricing every AGV: at ``deadline``, or with ``early``, once the AGVs priced so
    far have given columns and leave no room for a certificate at the limit; every AGV's
    value is at least its row price, since its LP columns fit).

    With the triangle inequality, the tasks of price <= 0 are left out of the programme: it
    still bounds every route's value (docs/bounds.md)."""
    limit, m = master.limit, master.costs.n_agvs
    tasks = master.exact_tasks(prices)
    within = np.zeros(limit + 1)
    total, rest, added = master.total(prices), float(agv_prices.sum()), 0
    for agv in [(turn + j) % m for j in range(m)]:
        if time.perf_counter() >= deadline:
            return added, None
        started = time.perf_counter()
        found = master.pricing([agv], prices, tasks)
        master.exact_seconds = max(master.exact_seconds, m * (time.perf_counter() - started))
        within += found.values[0]
        rest -= agv_prices[agv]
        added += master.offer(found.routes[0], agv_prices)
        if early and added and total - within[-1] - rest <= CERTIFICATE_MARGIN:
            return added, None
    return added, within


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
    ng_routes: bool = False,
    subset_rows: bool = False,
) -> ConfigurationBound:
    """The bisection of the module docstring, starting above ``lower`` (a known bound).

    Within ``seconds``; when the time runs out the largest certified value is returned
    (``proven_optimal`` False). ``certified`` False: nothing above ``lower`` was certified.
    With ``ng_routes``, once the bisection over 2-cycle-free q-routes has closed, a second one
    from its threshold upward prices 2-cycle-free ng-routes whose memory grows where the LP's
    columns repeat tasks (:mod:`.ngroutes`); ``proven_optimal`` then says whether that one
    closed too. With ``subset_rows``, once that has closed, a third bisection adds the
    subset-row cuts (:mod:`.subsetrow`) the LP violates wherever it fits, the pricing charging
    their prices.
    """
    started = time.perf_counter()
    deadline = started + seconds
    costs = route_costs(arcs, time_weight, energy_weight, horizon=1.5 * max(lower, 1.0))
    # ``known``: G >= unit (known + 1) is established
    known = max(-1, math.ceil(lower / costs.unit - 1e-9) - 1)
    master = _Master(costs)
    search = _bisection(master, known, max(2, known // 50), deadline)
    # the ng bisection only with time for two plain exact rounds (its rounds cost more)
    for further in ("ng", "cuts"):
        wanted = ng_routes if further == "ng" else subset_rows
        if not (wanted and search.closed):
            continue
        if time.perf_counter() + 2 * master.exact_seconds >= deadline:
            break
        master.growing |= further == "ng"
        master.cutting |= further == "cuts"
        more = _bisection(master, search.known, 1, deadline)
        steps = search.steps + more.steps
        # no lift: the threshold so far stands, proven
        search = (
            _Search(more.known, more.closed, steps, True)
            if more.known > search.known
            else (_Search(search.known, search.closed, steps, search.certified))
        )
    return ConfigurationBound(
        value=max(0.0, costs.unit * (search.known + 1)),
        certified=search.certified,
        proven_optimal=search.closed,
        seconds=time.perf_counter() - started,
        steps=search.steps,
        columns=master.columns,
    )


@dataclass(frozen=True)
class _Search:
    """Where a bisection ended: ``G >= unit (known + 1)``; ``closed``: the LP fits at
    ``known + 1``; ``certified``: it raised ``known``."""

    known: int
    closed: bool
    steps: int
    certified: bool


def _bisection(master: _Master, known: int, stride: int, deadline: float) -> _Search:
    """Limits from ``known + stride`` upward (the stride doubling while certified), a
    bisection once one fits. A fit found before the memory last grew is tried again at the
    end: the search closes only when the LP over the final memory's routes fits there."""
    fits: int | None = None  # the LP fits in that many units
    fitted = (0, 0)  # the LP's version (memory, cuts) when it did
    steps, certified = 0, False
    while time.perf_counter() < deadline:
        if fits is not None and fits - known <= 1:
            if fitted == master.version():
                break
            trial = fits
        else:
            trial = known + stride if fits is None else (known + fits) // 2
        master.restrict(trial)
        found = verdict(master, deadline)
        steps += 1
        if found.certified > known:
            known, certified = found.certified, True
        if fits is not None and known >= fits:  # the fit no longer holds: search upward
            fits, stride = None, 1
        if found.verdict is Verdict.ABOVE:
            stride *= 2
        elif found.verdict is Verdict.FITS:
            fits, fitted = trial, master.version()
        else:
            break
    closed = fits is not None and fits - known <= 1 and fitted == master.version()
    return _Search(known, closed, steps, certified)
