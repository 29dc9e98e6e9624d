"""Conflict-based search (CBS, Sharon et al. 2015): an exact prover of the (G1, G3) levels of one
fixed scenario, one AGV at a time.

The semantics are those of the joint-state search (:mod:`matec.search.joint`): each busy AGV
follows its automaton (:mod:`matec.search.automaton`: local states, canonical dwells, idle AGVs'
depots removed), one transition per second; two AGVs may not end a second in one cell (vertex
conflict; a finished AGV keeps its final cell for ever) nor swap cells (following is allowed).

**Low level.** For one AGV and a set of *constraints* — vertex ``(c, t)``: not at cell ``c`` at
second ``t`` (for its final cell this includes being parked there after finishing: finishing at
``f`` occupies the cell at every ``t >= f``); edge ``(u, v, t)``: not moving ``u -> v`` from
second ``t`` to ``t + 1``; ``off_from`` ``(c, t0)``: not at ``c`` at any ``t >= t0``; finish
bounds ``finish_after < f <= finish_by`` — :func:`plan_agent` finds a path minimising the AGV's
running time, then (``with_g3``) its energy: a layered search over the seconds, the least energy
of each local state at each second, up to the last second ``L`` any constraint speaks of; the
first second its finished state is reached (and may stay parked) is the least time. After ``L``
only the ``off_from`` cells are to be avoided, for ever, so each state's optimal completion is
an exact backward Dijkstra over the automaton without them.

**High level.** A node holds per-AGV constraints and one constrained optimal path per AGV; its
cost is the sum of the per-AGV packed costs, i.e. ``(G1, G3)`` compared lexicographically (both
are sums of per-AGV terms, and the lexicographic minimum of independent per-AGV choices is the
per-AGV lexicographic minimum). Nodes are expanded best first on a *key*, a proven lower bound
of the cost of every schedule meeting the node's constraints (at least its cost). A conflict-free
node is a valid schedule. Otherwise a conflict splits it into children, each adding constraints
and re-planning the AGVs whose paths break them:

* vertex conflict of moving AGVs ``a, b`` at ``(c, t)``: ``a`` not at ``(c, t)`` / ``b`` not at
  ``(c, t)``;
* swap of ``a: u -> v`` and ``b: v -> u`` from ``t``: edge ``(u, v, t)`` for ``a`` / ``(v, u, t)``
  for ``b``;
* ``a`` enters cell ``c`` at ``t`` where ``b`` is parked (finished at ``f_b <= t``; target
  reasoning, Li et al. 2020): ``b`` finishes after ``t`` / ``b`` finishes by ``t`` and every other
  AGV stays off ``c`` from ``t`` on.

Improvements (ICBS, Boyarski et al. 2015; Felner et al. 2018): the children of up to
:data:`CONFLICTS_TRIED` conflicts are computed (the first of each pair of AGVs first); a child
with the node's cost and fewer conflicts replaces the node's paths (bypass); the split is on the
conflict whose cheapest child rises most in G1 (cardinal first); and the node's key is raised to
:func:`_split_bound` — for every choice of one child per evaluated conflict, the sum over AGVs
of the largest cost of that AGV among the chosen children, least over the choices — before it
is expanded (when that bound exceeds the key, the node goes back into the queue). A child's
key is at least its parent's. Without per-AGV caps (:data:`PAIR_BOUNDS_G3`) the key is raised
first by the conflicting pairs' own searches (the weighted dependency graph, Li et al. 2019,
:func:`_pairs_bound`): two AGVs alone under the node's constraints, a small budgeted
conflict-based search whose least key bounds their joint cost.

**Optimality proof.** (i) Every valid schedule has a canonical one at least as good in G1 and G3
(the exchange argument of :mod:`matec.search.automaton`); the exchanges keep every AGV's cell at
every second, so they keep every vertex and edge constraint satisfied as well. (ii) *Soundness of
the split*: a conflict-free schedule cannot have both ``a`` and ``b`` at ``(c, t)``, nor both
moves of a swap; and either ``b`` finishes after ``t`` or it finishes by ``t``, when it is parked
on ``c`` at every second from ``t`` on, so nobody else may be there. So every conflict-free
canonical schedule satisfying a node's constraints satisfies those of at least one child. By
induction from the root (no constraints), at any time every conflict-free canonical schedule
satisfies the constraints of some open node (or of a conflict-free node already found).
(iii) *Keys are lower bounds*: the low level is exact, so a node's cost is at most the cost of
every schedule satisfying its constraints (each AGV's part of such a
schedule is a constrained path of that AGV, no cheaper than the optimal one). The raised key
too: such a schedule meets one child per evaluated conflict, so each AGV's part costs at least
its optimum under each chosen child's constraints, hence at least the largest of them; summing
over AGVs (packed costs add without carries) and taking the least choice bounds every such
schedule. The pairs' bound too: the parts of two AGVs in such a schedule are a conflict-free
pair of paths under their constraints, so they cost at least the least key of the pair's own
search (a lower bound by this very argument), i.e. ``x_a + x_b >= d_ab`` with ``x`` the AGVs'
costs above their optimal paths'; any set of such inequalities with no AGV in more than ``k``
of them sums to ``k * sum x >= sum d``. A
child's schedules are its parent's, so the parent's key bounds them too. Hence the least key
over the open nodes is a lower bound of the (G1, G3) optimum — also when the search stops at
a budget: its G1 component is a proven lower bound of G1 — and the first conflict-free node
popped is lexicographically optimal. (iv) Every schedule returned goes through the project
validator; its objectives are recomputed from it.
"""

from __future__ import annotations

import functools
import heapq
import itertools
import operator
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from enum import StrEnum
from fractions import Fraction
from math import ceil, floor
from typing import Any

import numpy as np

from matec.instance import Instance
from matec.milp.network import idle_blocks
from matec.objectives import Objectives
from matec.scenario import Scenario
from matec.schedule import AGVRoute, Event, Schedule
from matec.search.automaton import AGVAutomaton, build_automaton, energy_unit
from matec.search.layered import (
    BEYOND,
    DONE,
    UNREACHED,
    advance,
    backtrack,
    best_completion,
    layer_step,
)
from matec.search.meetings import count_meetings
from matec.validator import validate_schedule

#: bits of the energy part of a packed ``(time, energy)`` cost (energies in automaton units)
ENERGY_BITS = 40
ONE_SECOND = 1 << ENERGY_BITS
ENERGY_MASK = ONE_SECOND - 1

# constraints: vertex (cell, t), edge (from cell, to cell, t); cells numbered x + width * y
Vertex = tuple[int, int]
Edge = tuple[int, int, int]


class CBSStatus(StrEnum):
    """How a conflict-based search ended."""

    OPTIMAL = "optimal"  # lexicographic (G1, G3) optimum proven
    INFEASIBLE = "infeasible"  # every node exhausted: no schedule (only without a budget stop)
    LIMIT = "limit"  # stopped at the node or time budget: ``bound`` is a proven lower bound


@dataclass(frozen=True)
class Budget:
    """What stops a search short of its answer: ``nodes`` expanded nodes, ``seconds`` CPU
    seconds of its thread (None: no such limit), or ``stop()`` turning true (e.g. a solver
    beside it has finished)."""

    nodes: int
    seconds: float | None = None
    stop: Callable[[], bool] | None = None


@dataclass(frozen=True)
class CBSResult:
    """The outcome of :func:`cbs_scenario`."""

    status: CBSStatus
    bound_g1: int | None  # least G1 of any valid schedule, proven (None: no open node left)
    # with_g3: the optimum's G3, or at a stop the least G3 of any schedule with G1 <= bound_g1
    # (0: no bound)
    bound_g3: float | None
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
    # the layered low level: per state its predecessors (padded with the dummy state ``n``),
    # the energy part of each arc's cost, the predecessors' cells, and the states per cell
    pred: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int64))
    pred_energy: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int64))
    pred_cell: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int64))
    at_cell: dict[int, np.ndarray] = field(default_factory=dict)
    # the unconstrained layers (least energy per state at second t, the first ``free_count``
    # rows), shared by every constrained search of this AGV up to its first constrained second
    free_energy: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=np.int64))
    free_count: int = 1
    avoided_array: dict[frozenset[int], np.ndarray] = field(default_factory=dict)
    # per set of avoided cells, per state the rest of its completion (:meth:`completion_tail`)
    completion_tails: dict[frozenset[int], dict[int, list[int]]] = field(default_factory=dict)
    # the cells per second of the paths planned last (:meth:`track`)
    tracks: dict[int, tuple[list[int], np.ndarray]] = field(default_factory=dict)
    tracks_size: int = 0  # the seconds of the paths in ``tracks``
    finals: list[int] = field(default_factory=list)  # the finished states
    moves: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)  # :meth:`move_slots`
    # the layers of the last plans, by their constraints (:meth:`keep_layers`)
    kept_layers: dict[Constraints, np.ndarray] = field(default_factory=dict)
    kept_size: int = 0  # the kept layers' int64 entries

    def __post_init__(self) -> None:
        n = len(self.cells)
        width = max((len(r) for r in self.reverse), default=0) or 1
        pred = np.full((n, width), n, dtype=np.int64)
        energy = np.zeros((n, width), dtype=np.int64)
        for s, into in enumerate(self.reverse):
            for k, (p, cost) in enumerate(into):
                if self.to_go[s] >= 0:  # arcs into states that cannot finish are dropped
                    pred[s, k], energy[s, k] = p, cost & ENERGY_MASK
        # slot-major (one row per predecessor slot): the per-second minimum runs along rows
        self.pred = np.ascontiguousarray(pred.T)
        self.pred_energy = np.ascontiguousarray(energy.T)
        cells = np.array([*self.cells, -1], dtype=np.int64)
        self.pred_cell = cells[self.pred]
        by_cell: dict[int, list[int]] = {}
        for s, c in enumerate(self.cells):
            by_cell.setdefault(c, []).append(s)
        self.at_cell = {c: np.array(v, dtype=np.int64) for c, v in by_cell.items()}
        self.cell_array = np.asarray(self.cells, dtype=np.int64)
        self.free_energy = np.full((64, n + 1), UNREACHED, dtype=np.int64)
        self.free_energy[0, 0] = 0
        self.finals = [s for s in range(n) if self.finished[s]]
        self.final_array = np.asarray(self.finals, dtype=np.int64)

    def move_slots(self, move: tuple[int, int]) -> np.ndarray:
        """The flat slots (``slot * states + state``, :mod:`matec.search.layered`) of the arcs
        that are the move ``u -> v`` (cached)."""
        if move not in self.moves:
            u, v = move
            self.moves[move] = np.flatnonzero(
                (self.pred_cell == u) & (self.cell_array == v)[None, :]
            )
        return self.moves[move]

    def free_layers(self, upto: int) -> np.ndarray:
        """The unconstrained layers up to second ``upto`` (extended as needed)."""
        if len(self.free_energy) <= upto:
            grown = np.empty((2 * upto + 2, len(self.cells) + 1), dtype=np.int64)
            grown[: self.free_count] = self.free_energy[: self.free_count]
            self.free_energy = grown
        while self.free_count <= upto:
            t = self.free_count
            free = self.free_energy
            layer_step(free[t - 1], self.pred, self.pred_energy, NO_SLOTS, UNREACHED, free[t])
            self.free_count += 1
        return self.free_energy[: upto + 1]

    def keep_layers(self, cons: Constraints, layers: np.ndarray) -> None:
        """Keep the layers of a plan under ``cons`` for the plans of its children (the
        least recently kept dropped beyond :data:`LAYER_BYTES`, counted as if none were
        shared)."""
        if not REUSE_LAYERS:
            return
        size = len(self.cells) + 1
        old = self.kept_layers.pop(cons, None)
        if old is not None:
            self.kept_size -= len(old) * size
        self.kept_layers[cons] = layers
        self.kept_size += len(layers) * size
        while self.kept_size * 8 > LAYER_BYTES and len(self.kept_layers) > 1:
            self.kept_size -= len(self.kept_layers.pop(next(iter(self.kept_layers)))) * size

    def shared_layers(self, cons: Constraints, parent: Constraints | None) -> np.ndarray | None:
        """The layers a plan under ``cons`` can take from its parent's plan under ``parent``
        (kept by :meth:`keep_layers`): those before the first second the two differ at
        (:func:`first_change`); none when the energy caps differ or nothing is kept."""
        if parent is None or parent.energy_by != cons.energy_by:
            return None
        kept = self.kept_layers.get(parent)
        return None if kept is None else kept[: first_change(parent, cons)]

    def avoiding_array(self, cells: frozenset[int]) -> np.ndarray:
        """:meth:`avoiding` as an int64 array."""
        if cells not in self.avoided_array:
            self.avoided_array[cells] = np.array(self.avoiding(cells), dtype=np.int64)
        return self.avoided_array[cells]

    def completion_tail(self, cells: frozenset[int], state: int) -> list[int]:
        """The states after ``state`` of its exact completion avoiding ``cells``, up to a
        finished state: each the first step whose cost plus its cost-to-go is the state's
        (cached)."""
        tails = self.completion_tails.setdefault(cells, {})
        if state not in tails:
            to_go = self.avoiding(cells)
            tail, here = [], state
            while not self.finished[here]:
                here = next(
                    target
                    for target, _, cost in self.steps[here]
                    if to_go[target] >= 0 and cost + to_go[target] == to_go[here]
                )
                tail.append(here)
            tails[state] = tail
        return tails[state]

    def track(self, path: list[int]) -> np.ndarray:
        """The cells of ``path`` per second, cached by the path's identity (a plan's path is
        never changed once planned; the cache holds the path, so no other object takes its
        identity while it is cached)."""
        kept = self.tracks.get(id(path))
        if kept is None:
            if self.tracks_size > TRACK_ENTRIES:
                self.tracks.clear()
                self.tracks_size = 0
            kept = (path, self.cell_array[path])
            self.tracks[id(path)] = kept
            self.tracks_size += len(path)
        return kept[1]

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
    must satisfy ``finish_after < f <= finish_by``; ``energy_by``: its energy (in automaton
    units) is at most that.
    """

    vertex: frozenset[Vertex] = frozenset()
    edge: frozenset[Edge] = frozenset()
    off_from: frozenset[Vertex] = frozenset()
    finish_after: int = -1
    finish_by: int | None = None
    #: the AGV's energy is at most this many automaton energy units (needs ``finish_by``)
    energy_by: int | None = None

    def last(self) -> int:
        """The last second a vertex, edge or finish constraint speaks of (-1: none)."""
        return max(
            [t for _, t in self.vertex] + [t for _, _, t in self.edge] + [self.finish_after],
            default=-1,
        )

    def allows(self, agent: _Agent, path: list[int], cost: int | None = None) -> bool:
        """True when ``path`` (local states per second, parked after its end) meets them all;
        ``cost``: its packed cost if known (its energy part is then not summed again)."""
        cells = [agent.cells[s] for s in path]
        finish = len(path) - 1
        if finish <= self.finish_after or (self.finish_by is not None and finish > self.finish_by):
            return False
        if self.energy_by is not None:
            energy = path_energy(agent, path) if cost is None else cost & ENERGY_MASK
            if energy > self.energy_by:
                return False
        final = cells[-1]
        for c, t in self.vertex:
            if (cells[t] if t < finish else final) == c:
                return False
        for u, v, t in self.edge:
            if t + 1 <= finish and cells[t] == u and cells[t + 1] == v:
                return False
        return not any(c == final or c in cells[t0:] for c, t0 in self.off_from)


def first_change(old: Constraints, new: Constraints) -> int:
    """The first layer of the low level (:func:`_plans`) that two sets of constraints with the
    same energy cap may give differently: a vertex constraint at ``t`` acts on layer ``t``,
    a move constraint from ``t`` on layer ``t + 1``, an ``off_from`` from ``t0`` on the layers
    from ``t0``; the finish bounds act on no layer. Every layer before it is the same."""
    seconds = [t for _, t in old.vertex ^ new.vertex]
    seconds += [t + 1 for _, _, t in old.edge ^ new.edge]
    seconds += [t0 for _, t0 in old.off_from ^ new.off_from]
    return min(seconds, default=sys.maxsize)


def path_energy(agent: _Agent, path: list[int]) -> int:
    """The energy of a path of local states, in automaton units."""
    return sum(
        next(cost for tgt, _, cost in agent.steps[s] if tgt == nxt) & ENERGY_MASK
        for s, nxt in itertools.pairwise(path)
    )


#: no banned move slots (the unconstrained layers)
NO_SLOTS = np.zeros(0, dtype=np.int64)


def plan_agent(
    agent: _Agent, cons: Constraints, parent: Constraints | None = None
) -> tuple[int, list[int]] | None:
    """The least packed-cost path of one AGV under its constraints (:func:`_plans`), None when
    no path exists; ``parent``: constraints of an earlier plan whose layers may be shared
    (:meth:`_Agent.shared_layers`)."""
    return next(_plans(agent, cons, frontier=False, shared=agent.shared_layers(cons, parent)), None)


def plan_frontier(agent: _Agent, cons: Constraints) -> list[tuple[int, list[int]]]:
    """The frontier of one AGV under its constraints (which need an energy cap): the least-time
    path with energy at most the cap, then the least-time path with energy below that one's,
    and so on until none is left — packed costs of strictly rising time and falling energy.

    One layered search (:func:`_plans`): after a point of energy ``e`` at second ``t`` the cap
    becomes ``e - 1`` for the later layers; energies only grow along a path, so every path
    below the new cap has every prefix below it, and the later layers hold its least
    energies exactly, as a search with that cap from the start would."""
    if cons.energy_by is None:
        raise ValueError("a frontier needs an energy cap")
    return list(_plans(agent, cons, frontier=True))


def _plans(
    agent: _Agent, cons: Constraints, frontier: bool, shared: np.ndarray | None = None
) -> Iterator[tuple[int, list[int]]]:
    """The least packed-cost path of one AGV under its constraints: (packed cost, local state
    per second up to its finish); nothing when no path exists; with ``frontier`` every point of
    :func:`plan_frontier`; ``shared``: the first layers, when known from another plan
    (:meth:`_Agent.shared_layers`; not with ``frontier``, whose cap falls as it goes).

    Layer by layer over the seconds up to the last second ``L`` any constraint speaks of
    (:func:`matec.search.layered.advance`): the least energy (the second part of the packed
    cost; the first, time, is the layer) of being in each local state at second ``t`` under
    the constraints. The first second at which the finished state is reached, parked without
    breaking a constraint later, is the least running time and its energy the least at that
    time. At ``L + 1`` only the ``off_from`` cells remain to be avoided for ever, so the best
    completion of each state is exact (:meth:`_Agent.avoiding`), and the least of
    ``(L + 1, energy) + its completion`` is the optimum (layers by time: a path finishing
    earlier was found before)."""
    rules = _PlanRules.of(agent, cons)
    if rules is None:
        return
    n = len(agent.cells)
    # seconds before the first one a constraint changes are the unconstrained layers
    known = agent.free_layers(max(0, rules.first - 1))
    if shared is not None and len(shared) > len(known) and not frontier:
        known = shared
    known = known[: rules.last + 2]  # no layer after L + 1 is read
    layers = np.empty((rules.last + 2, n + 1), dtype=np.int64)
    layers[: len(known)] = known
    t, check_finals, cap = 0, True, rules.cap
    while True:
        outcome, t, done = advance(
            layers,
            t,
            len(known),
            check_finals,
            agent.pred,
            agent.pred_energy,
            np.array([cap, rules.last, cons.finish_after, rules.finish_by], dtype=np.int64),
            agent.final_array,
            rules.final_free_from,
            frontier,
            *rules.vertex,
            *rules.edge,
            *rules.off,
        )
        if outcome == DONE:
            energy = int(layers[t, done])
            if not frontier:
                agent.keep_layers(cons, layers[: t + 1])
            yield (t << ENERGY_BITS) + energy, _backtrack(agent, layers, t, done, rules)
            if not frontier or cons.energy_by is None or energy == 0:
                return
            cap, check_finals = energy - 1, False  # the next point: below this energy
            continue
        if outcome == BEYOND:  # exact completions from here
            completed = _completion(agent, cons, layers, t, rules, keep=not frontier)
            if completed is not None:
                yield completed
        return


@dataclass(frozen=True)
class _PlanRules:
    """One plan's constraints as :func:`matec.search.layered.advance` takes them: the energy
    cap, the last constrained second, the finish bound, the first second any constraint
    changes, the cells avoided for ever after, per finished state the first second it may
    stay parked from, and per second the banned states and arc slots (compressed rows)."""

    cap: int
    last: int
    finish_by: int
    first: int
    off_cells: frozenset[int]
    final_free_from: np.ndarray
    vertex: tuple[np.ndarray, np.ndarray]
    edge: tuple[np.ndarray, np.ndarray]
    off: tuple[np.ndarray, np.ndarray]

    @classmethod
    def of(cls, agent: _Agent, cons: Constraints) -> _PlanRules | None:
        """The rules of ``cons`` for ``agent``; None when the start itself is banned or the
        AGV cannot finish."""
        vertex_at: dict[int, list[int]] = {}
        banned_until: dict[int, int] = {}  # per cell the last second it is banned at
        for c, t in cons.vertex:
            vertex_at.setdefault(t, []).append(c)
            banned_until[c] = max(t, banned_until.get(c, t))
        edge_at: dict[int, list[tuple[int, int]]] = {}
        for u, v, t in cons.edge:
            edge_at.setdefault(t, []).append((u, v))
        off: dict[int, int] = {}
        for c, t0 in cons.off_from:
            off[c] = min(t0, off.get(c, t0))
        last = max(cons.last(), max(off.values(), default=-1))
        if cons.energy_by is not None:  # layers up to the finish bound: each exact
            if cons.finish_by is None:
                raise ValueError("an energy bound needs a finish bound")
            last = max(last, cons.finish_by)
        if agent.cells[0] in vertex_at.get(0, ()) or agent.to_go[0] < 0:
            return None
        first = min(
            [t for t in vertex_at] + [t + 1 for t in edge_at] + list(off.values()) + [last + 1]
        )
        free_from = [
            UNREACHED if c in off else banned_until.get(c, -1) + 1
            for c in (agent.cells[f] for f in agent.finals)
        ]
        seconds = last + 3
        at_cell = agent.at_cell
        off_states = [(at_cell[c], t0) for c, t0 in off.items() if c in at_cell]
        return cls(
            cap=UNREACHED if cons.energy_by is None else cons.energy_by,
            last=last,
            finish_by=UNREACHED if cons.finish_by is None else cons.finish_by,
            first=first,
            off_cells=frozenset(off),
            final_free_from=np.array(free_from, dtype=np.int64),
            vertex=_by_second(
                [(t, at_cell[c]) for t, cs in vertex_at.items() for c in cs if c in at_cell],
                seconds,
            ),
            edge=_by_second(
                [(t, agent.move_slots(m)) for t, ms in edge_at.items() for m in ms], seconds
            ),
            off=(
                np.concatenate([s for s, _ in off_states]) if off_states else NO_SLOTS,
                np.repeat([t0 for _, t0 in off_states], [len(s) for s, _ in off_states]).astype(
                    np.int64
                ),
            ),
        )


def _by_second(
    entries: list[tuple[int, np.ndarray]], seconds: int
) -> tuple[np.ndarray, np.ndarray]:
    """Arrays per second as compressed rows ``(ptr, values)``: second ``t``'s values are
    ``values[ptr[t]:ptr[t + 1]]`` (``seconds``: more than the last second)."""
    ptr = np.zeros(seconds + 1, dtype=np.int64)
    if not entries:
        return ptr, NO_SLOTS
    entries.sort(key=operator.itemgetter(0))
    for t, values in entries:
        ptr[t + 1] += len(values)
    np.cumsum(ptr, out=ptr)
    return ptr, np.concatenate([values for _, values in entries])


def _completion(
    agent: _Agent, cons: Constraints, layers: np.ndarray, t: int, rules: _PlanRules, keep: bool
) -> tuple[int, list[int]] | None:
    """Past the last constrained second ``t - 1``: the least of each reached state's energy
    plus its exact completion avoiding the ``off_from`` cells (the least total, then the
    least state), and its path; None when none can finish (in time); ``keep``: the layers
    kept for the children's plans (:meth:`_Agent.keep_layers`)."""
    best_total, best_state = best_completion(
        layers[t], agent.avoiding_array(rules.off_cells), t << ENERGY_BITS
    )
    if best_state < 0:
        return None
    if cons.finish_by is not None and (best_total >> ENERGY_BITS) > cons.finish_by:
        return None
    if keep:
        agent.keep_layers(cons, layers[: t + 1])
    path = _backtrack(agent, layers, t, best_state, rules)
    path.extend(agent.completion_tail(rules.off_cells, best_state))
    return best_total, path


def _backtrack(agent: _Agent, layers: np.ndarray, t: int, end: int, rules: _PlanRules) -> list[int]:
    """The states of a least-energy path of the layered search into ``end`` at second ``t``
    (:func:`matec.search.layered.backtrack`)."""
    path = np.empty(t + 1, dtype=np.int64)
    if not backtrack(layers, t, end, agent.pred, agent.pred_energy, *rules.edge, path):
        raise AssertionError("the layered search lost its path")
    return path.tolist()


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


@functools.cache
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The pairs ``a < b`` of ``n`` AGVs, as two index arrays."""
    first, second = np.triu_indices(n, 1)
    return first, second


def _meetings(
    agents: list[_Agent], paths: list[list[int]]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per pair of AGVs ``a < b`` (rows, in :func:`_pairs` order) and second, whether the two
    are on one cell or exchange cells to the next second; and the two AGVs' cells (each AGV
    stays on its last cell after its path)."""
    tracks = _tracks(agents, paths)
    first, second = _pairs(len(agents))
    at_a, at_b = tracks[first], tracks[second]
    same = at_a == at_b
    swap = np.zeros_like(same)
    swap[:, :-1] = (at_a[:, 1:] == at_b[:, :-1]) & (at_b[:, 1:] == at_a[:, :-1])
    return same | swap, at_a, at_b


def _tracks(agents: list[_Agent], paths: list[list[int]]) -> np.ndarray:
    """Per AGV its cell per second, each on its last cell after its path."""
    tracks = np.empty((len(agents), max(len(p) for p in paths)), dtype=np.int64)
    for a, (agent, path) in enumerate(zip(agents, paths, strict=True)):
        cells = agent.track(path)
        tracks[a, : len(cells)] = cells
        tracks[a, len(cells) :] = cells[-1]
    return tracks


def count_conflicts(agents: list[_Agent], paths: list[list[int]]) -> int:
    """The number of :func:`find_conflicts` of the node's paths (without listing them;
    :func:`matec.search.meetings.count_meetings`)."""
    return count_meetings(_tracks(agents, paths))


def find_conflicts(agents: list[_Agent], paths: list[list[int]]) -> list[Conflict]:
    """The conflicts of the node's paths in time order (then by the pair of AGVs).

    A vertex conflict where one AGV is parked (finished, on its final cell) is ``PARKED`` with
    that AGV as ``b``; a swap is two AGVs exchanging cells from ``t`` to ``t + 1``."""
    meet, at_a, at_b = _meetings(agents, paths)
    first, second = _pairs(len(agents))
    rows, seconds = np.nonzero(meet)
    found: list[tuple[int, int, int, Conflict]] = []
    for t, a, b, ca, cb in zip(
        seconds.tolist(),
        first[rows].tolist(),
        second[rows].tolist(),
        at_a[rows, seconds].tolist(),
        at_b[rows, seconds].tolist(),
        strict=True,
    ):
        if ca != cb:
            found.append((t, a, b, (t, SWAP, a, b, ca, cb)))
        elif t >= len(paths[a]) - 1:
            found.append((t, a, b, (t, PARKED, b, a, ca, ca)))
        elif t >= len(paths[b]) - 1:
            found.append((t, a, b, (t, PARKED, a, b, ca, ca)))
        else:
            found.append((t, a, b, (t, VERTEX, a, b, ca, ca)))
    found.sort(key=lambda item: item[:3])
    return [conflict for *_, conflict in found]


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
    """One conflict-based search: the agents, the counters, a cache of low-level results (keyed
    by the agent's identity: a search over some of the agents shares it) and one of the pair
    bounds (:func:`_pair_bound`)."""

    agents: list[_Agent]
    low_level: int = 0
    cache: dict[tuple[int, Constraints], tuple[int, list[int]] | None] = field(default_factory=dict)
    pairs: dict[tuple[int, int, Constraints, Constraints], int | None] = field(default_factory=dict)

    def plan(
        self, who: int, cons: Constraints, parent: Constraints | None = None
    ) -> tuple[int, list[int]] | None:
        """AGV ``who``'s least-cost path under ``cons`` (cached); ``parent``: the constraints
        of the path it replaces, whose layers it may share."""
        key = (id(self.agents[who]), cons)
        if key not in self.cache:
            self.low_level += 1
            if len(self.cache) > CACHE_SIZE:
                self.cache.clear()
            self.cache[key] = plan_agent(self.agents[who], cons, parent)
        return self.cache[key]

    def child(self, node: _Node, cons: list[Constraints]) -> _Node | None:
        """The node with constraints ``cons``, re-planning the AGVs whose path breaks them."""
        paths, costs = list(node.paths), list(node.costs)
        for who, (old, new) in enumerate(zip(node.constraints, cons, strict=True)):
            if old is new or new.allows(self.agents[who], paths[who], costs[who]):
                continue
            found = self.plan(who, new, old)
            if found is None:
                return None
            costs[who], paths[who] = found
        conflicts = count_conflicts(self.agents, paths)
        total = sum(costs)
        return _Node(max(total, node.key), conflicts, 0, total, cons, paths, costs)


#: low-level results kept (cleared when full)
CACHE_SIZE = 200_000
#: paths' cells kept per agent, in seconds of path (:meth:`_Agent.track`; cleared when full:
#: about 40 MB with the paths' lists)
TRACK_ENTRIES = 1_000_000
#: a child's plan starts from its parent's layers up to its new constraint (benchmark variant
#: ``nolayers``: from the unconstrained ones); the last plans' layers kept per agent, up to
#: this many bytes (about 100 plans of the reference case's automata)
REUSE_LAYERS = True
LAYER_BYTES = 32 << 20
#: the searches of the last scenarios (their automata and low-level results), by identity
_SEARCHES: dict[tuple[int, str, bool], tuple[Instance, _Search]] = {}
SEARCHES_KEPT = 2


def _search_of(instance: Instance, scenario: Scenario, with_g3: bool) -> _Search:
    """The automata and low-level cache of one scenario, built once for the successive searches
    of one scenario (a front's zones differ only in their caps). Both depend on nothing
    else: a low-level result is keyed by its AGV and constraints, and the agents' own caches
    (unconstrained layers, costs-to-go avoiding cells) hold for every constraint."""
    key = (id(instance), scenario.key, with_g3)
    kept = _SEARCHES.get(key)
    if kept is not None and kept[0] is instance:
        return kept[1]
    blocked = idle_blocks(instance, dict(scenario.items()))
    busy = [(a, tasks) for a, tasks in scenario.items() if tasks]
    run = _Search([_agent_of(instance, a, t, blocked, with_g3) for a, t in busy])
    while len(_SEARCHES) >= SEARCHES_KEPT:
        del _SEARCHES[next(iter(_SEARCHES))]
    _SEARCHES[key] = (instance, run)
    return run


#: the automata built last, by what an automaton depends on, with the objects they came from
#: and their agents (by ``with_g3``); at most :data:`AUTOMATA_KEPT` (an agent's caches hold
#: layers of its states per second: a few scenarios' worth, as :data:`SEARCHES_KEPT`)
_AUTOMATA: dict[tuple, tuple[tuple[object, ...], AGVAutomaton, dict[bool, _Agent]]] = {}
AUTOMATA_KEPT = 8


def _agent_of(
    instance: Instance, agv: str, tasks: tuple[str, ...], blocked: frozenset, with_g3: bool
) -> _Agent:
    """One AGV's agent, built once for every search with the same automaton: an automaton
    depends only on the grid, the parameters, the workstations, the AGV, its tasks and the
    blocked cells, so the scenario without another AGV (:mod:`matec.milp.subsets`) shares the
    full scenario's (kept with the objects themselves: an identity match is the same data)."""
    parts: tuple[object, ...] = (
        instance.grid,
        instance.parameters,
        instance.workstations,
        instance.agv(agv),
        *(instance.task(k) for k in tasks),
    )
    key = (*(id(x) for x in parts), agv, tuple(tasks), blocked)
    kept = _AUTOMATA.get(key)
    if kept is None or not all(a is b for a, b in zip(kept[0], parts, strict=True)):
        if len(_AUTOMATA) >= AUTOMATA_KEPT:
            _AUTOMATA.clear()
        kept = (parts, build_automaton(instance, agv, tasks, blocked), {})
        _AUTOMATA[key] = kept
    _, auto, agents = kept
    if with_g3 not in agents:
        agents[with_g3] = _agent_tables(auto, instance.grid.width, with_g3)
    return agents[with_g3]


def forget_searches() -> None:
    """Drop the kept searches and agents (automata and low-level results), e.g. so that a
    benchmark's variants each start without the work of the one before."""
    _SEARCHES.clear()
    _AUTOMATA.clear()
    _OPTIMA.clear()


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
    stop_at_g3: float | None = None,
    finish_by: int | None = None,
    energy_by: float | None = None,
    agv_finish_by: dict[str, int] | None = None,
    budget: Budget | None = None,
) -> CBSResult:
    """Conflict-based search for the G1 optimum, or with ``with_g3`` the lexicographic
    (G1, G3) optimum, of one scenario (see the module docstring). Stops at ``max_nodes``
    expanded nodes, ``time_limit`` CPU seconds of this thread (a loaded machine does not stop it
    earlier, nor a solver running beside it) or once ``budget``'s ``stop()`` is true, with
    status ``limit`` and a proven G1 lower bound;
    with ``stop_at_g1`` it stops (status ``limit``) as soon as that bound reaches the given
    value (a known schedule's G1 is then proven optimal); with ``with_g3`` and ``stop_at_g3``
    too, once the lexicographic bound reaches ``(stop_at_g1, stop_at_g3)`` (``bound_g3``: every
    schedule with ``G1 <= stop_at_g1`` has ``G3 >=`` it).

    ``finish_by`` and ``energy_by`` (needs ``with_g3`` and ``finish_by``) restrict the search to
    the schedules in which every AGV finishes by that second and uses at most that energy (J):
    then the optimum and every bound are those over the schedules so restricted (``G2 <=
    finish_by``, ``G4 <= energy_by``). ``agv_finish_by`` tightens the finish bound of the
    AGVs it names (a cap every schedule so restricted meets anyway, e.g. from the energy cap,
    shortens the low level's layers). ``budget`` (if given) stands for ``max_nodes`` and
    ``time_limit``, and adds its ``stop()``.

    A search without caps whose optimum an earlier one proved (:func:`known_optimum`) is
    answered from it at once, with no nodes."""
    uncapped = REUSE_OPTIMA and finish_by is None and energy_by is None and not agv_finish_by
    if uncapped:
        known = known_optimum(instance, scenario, with_g3, stop_at_g1, stop_at_g3)
        if known is not None:
            return known
    stop = None
    if budget is not None:
        max_nodes, time_limit, stop = budget.nodes, budget.seconds, budget.stop
    started, cpu_started = time.perf_counter(), time.thread_time()
    run = _search_of(instance, scenario, with_g3)
    agents = run.agents
    low_level_before = run.low_level
    counts = {"nodes": 0, "generated": 0}
    unit = energy_unit(instance)
    target = None
    if stop_at_g1 is not None:
        target = stop_at_g1 << ENERGY_BITS
        if with_g3 and stop_at_g3 is not None:
            target += ceil(Fraction(str(stop_at_g3)) / unit)

    def result(
        status: CBSStatus,
        bound: int | None,
        why: str,
        last_key: int = 0,
        node: _Node | None = None,
    ) -> CBSResult:
        schedule = objectives = None
        g3 = None
        if status == CBSStatus.LIMIT and with_g3 and bound is not None:
            g3 = float((last_key & ENERGY_MASK) * unit)
        if node is not None:
            schedule = validated_schedule(instance, scenario, agents, node.paths, status)
            objectives = schedule.values()
            g3 = objectives.G3
        return CBSResult(
            status,
            bound,
            g3,
            schedule,
            objectives,
            counts["nodes"],
            counts["generated"],
            run.low_level - low_level_before,
            time.perf_counter() - started,
            why,
        )

    if energy_by is not None and not (with_g3 and finish_by is not None):
        raise ValueError("energy_by needs with_g3 and finish_by")
    energy_units = None if energy_by is None else floor(Fraction(str(energy_by)) / unit)
    busy = [a for a, tasks in scenario.items() if tasks]  # the agents' order
    tighter = agv_finish_by or {}
    root_cons = [
        Constraints(
            finish_by=min(finish_by, tighter.get(a, finish_by)) if finish_by is not None else None,
            energy_by=energy_units,
        )
        for a in busy
    ]
    planned = []
    for who, cons in enumerate(root_cons):
        found = run.plan(who, cons)
        if found is None:
            return result(CBSStatus.INFEASIBLE, None, "an AGV cannot complete its route even alone")
        planned.append(found)
    root = _root(run, root_cons, [p for _, p in planned], [c for c, _ in planned])
    ending, last_key, node = _best_first(
        run,
        root,
        target,
        lambda nodes: out_of_budget(nodes, max_nodes, cpu_started, time_limit, stop),
        counts,
        PAIR_BOUNDS and (not with_g3 or (PAIR_BOUNDS_G3 and finish_by is None)),
    )
    bound = last_key >> ENERGY_BITS
    if ending == _Ending.TARGET:
        proven = f"G1 >= {bound}"
        if with_g3 and stop_at_g3 is not None:
            proven = f"(G1, G3) >= ({bound}, {float((last_key & ENERGY_MASK) * unit):g})"
        return result(CBSStatus.LIMIT, bound, f"{proven} proven", last_key)
    if ending == _Ending.OPTIMAL:
        optimum = result(CBSStatus.OPTIMAL, bound, "conflict-free node of least cost", node=node)
        if uncapped:
            _remember_optimum(instance, scenario, with_g3, optimum)
        return optimum
    if ending == _Ending.BUDGET:  # the G3 part is no bound at other G1 values
        return result(CBSStatus.LIMIT, bound, "budget reached", bound << ENERGY_BITS)
    return result(CBSStatus.INFEASIBLE, None, "every constraint-tree node exhausted")


#: a search without caps is answered from the optimum an earlier one proved (benchmark variant
#: ``noknown``: searched again)
REUSE_OPTIMA = True
#: the optima proven by searches without caps, by instance identity and scenario: per order
#: (``with_g3``) the result (:func:`known_optimum`)
_OPTIMA: dict[tuple[int, str], tuple[Instance, dict[bool, CBSResult]]] = {}
#: ... at most this many scenarios (the oldest dropped)
OPTIMA_KEPT = 1_000


def _remember_optimum(
    instance: Instance, scenario: Scenario, with_g3: bool, found: CBSResult
) -> None:
    """Keep a search's proven optimum for :func:`known_optimum`."""
    key = (id(instance), scenario.key)
    if key not in _OPTIMA and len(_OPTIMA) >= OPTIMA_KEPT:
        _OPTIMA.pop(next(iter(_OPTIMA)))
    kept = _OPTIMA.get(key)
    if kept is None or kept[0] is not instance:
        kept = _OPTIMA[key] = (instance, {})
    kept[1][with_g3] = found


def known_optimum(
    instance: Instance,
    scenario: Scenario,
    with_g3: bool,
    stop_at_g1: int | None,
    stop_at_g3: float | None,
) -> CBSResult | None:
    """What a search without caps finds, where an earlier one proved the optimum: the (G1, G3)
    optimum answers both orders (its G1 is the least), the G1 optimum a G1 search. Below the
    search's stop (``stop_at_g1``, with ``with_g3`` and ``stop_at_g3`` the pair) that optimum
    itself; at or above it status ``limit``, the optimum's (G1, G3) the proven bound (every
    schedule is at least that). None: no such optimum known."""
    kept = _OPTIMA.get((id(instance), scenario.key))
    if kept is None or kept[0] is not instance:
        return None
    found = kept[1].get(True) or (None if with_g3 else kept[1].get(False))
    if found is None or found.objectives is None:
        return None
    why = f"{found.certificate}, proven by an earlier search"
    answer = replace(found, nodes=0, generated=0, low_level=0, seconds=0.0, certificate=why)
    if stop_at_g1 is None:
        return answer
    g1, g3 = round(found.objectives.G1), found.objectives.G3
    unit = energy_unit(instance)
    below = g1 < stop_at_g1
    if with_g3 and stop_at_g3 is not None and g1 == stop_at_g1:
        below = round(Fraction(str(g3)) / unit) < ceil(Fraction(str(stop_at_g3)) / unit)
    if below:
        return answer
    bound_g3 = g3 if with_g3 else None
    proven = f"(G1, G3) >= ({g1}, {g3:g})" if with_g3 else f"G1 >= {g1}"
    return replace(
        answer,
        status=CBSStatus.LIMIT,
        bound_g3=bound_g3,
        schedule=None,
        objectives=None,
        certificate=f"{proven} proven by an earlier search",
    )


class _Ending(StrEnum):
    """How :func:`_best_first` ended."""

    TARGET = "target"  # the least key reached the target
    OPTIMAL = "optimal"  # a conflict-free node of least key
    BUDGET = "budget"  # out of budget
    EXHAUSTED = "exhausted"  # no node left: nothing meets the root's constraints


def _root(run: _Search, cons: list[Constraints], paths: list[list[int]], costs: list[int]) -> _Node:
    """The root node of a search: each AGV's optimal path under its constraints."""
    total = sum(costs)
    return _Node(total, count_conflicts(run.agents, paths), 0, total, cons, paths, costs)


def _best_first(
    run: _Search,
    root: _Node,
    target: int | None,
    spent: Callable[[int], bool],
    counts: dict[str, int],
    pair_bounds: bool,
) -> tuple[_Ending, int, _Node | None]:
    """The best-first search of the constraint tree below ``root`` (module docstring): how it
    ended, the last key popped (a proven lower bound of every schedule meeting the root's
    constraints, except when exhausted) and, when optimal, the conflict-free node. ``spent``:
    true once the expanded nodes (``counts["nodes"]``) exhaust the budget; ``pair_bounds``:
    raise keys by :func:`_pairs_bound`."""
    heap = [root]
    counts["generated"] += 1
    last_key = 0
    while heap:
        node = heapq.heappop(heap)
        last_key = node.key
        if target is not None and node.key >= target:
            return _Ending.TARGET, last_key, None
        if node.splits is None:
            conflicts_here = find_conflicts(run.agents, node.paths)
            if not conflicts_here:
                return _Ending.OPTIMAL, last_key, node
            if spent(counts["nodes"]):
                return _Ending.BUDGET, last_key, None
            if pair_bounds:
                lower = _pairs_bound(run, node, conflicts_here, lambda: spent(counts["nodes"]))
                if lower is None:
                    continue  # two AGVs cannot both meet their constraints
                if lower > node.key:  # a proven better bound: back into the queue
                    node.key = lower
                    heapq.heappush(heap, node)
                    continue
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
        push_children(heap, node, _choose(node), counts)
    return _Ending.EXHAUSTED, last_key, None


#: raise a node's key by the searches of its conflicting pairs of AGVs alone (benchmark
#: variant ``nopairs``), each up to :data:`PAIR_NODES` expanded nodes
PAIR_BOUNDS = True
PAIR_NODES = 16
#: ... also with G3 where no AGV is capped (the G3 level, a front's first zone; variant
#: ``g1pairs``: the G1 search only). Capped searches (a front's zones, the G2 and G4 levels)
#: run without: measured there, the pairs' searches spent their nodes on energy ties for no
#: better bound in the same CPU seconds.
PAIR_BOUNDS_G3 = True


def _pair_bound(run: _Search, node: _Node, a: int, b: int, stop: Callable[[], bool]) -> int | None:
    """A proven lower bound of the packed cost of AGVs ``a`` and ``b`` together in every schedule
    meeting ``node``'s constraints (None: no such pair of paths): the least key of their
    conflict-based search alone under those constraints, stopped after :data:`PAIR_NODES`
    nodes or once ``stop()`` (the search's own budget) is true; cached by the pair and its
    constraints."""
    cons = (node.constraints[a], node.constraints[b])
    key = (a, b, *cons)
    if key not in run.pairs:
        pair = _Search([run.agents[a], run.agents[b]], cache=run.cache)
        root = _root(
            pair, list(cons), [node.paths[a], node.paths[b]], [node.costs[a], node.costs[b]]
        )
        counts = {"nodes": 0, "generated": 0}
        ending, least, _ = _best_first(
            pair, root, None, lambda nodes: nodes >= PAIR_NODES or stop(), counts, False
        )
        run.low_level += pair.low_level
        if len(run.pairs) > CACHE_SIZE:
            run.pairs.clear()
        run.pairs[key] = None if ending == _Ending.EXHAUSTED else least
    return run.pairs[key]


def _pairs_bound(
    run: _Search, node: _Node, conflicts: list[Conflict], stop: Callable[[], bool]
) -> int | None:
    """A proven lower bound of the packed cost of every schedule meeting ``node``'s constraints
    from its conflicting pairs (None: some pair cannot meet them; the weighted dependency graph
    of Li et al. 2019): with ``x_a >= 0`` an AGV's cost above its optimal path's, each pair
    needs ``x_a + x_b >= d_ab`` (its :func:`_pair_bound` above the two paths' costs), so
    ``sum x`` is at least the ``d`` of any set of disjoint pairs and at least ``sum d / k`` over
    all pairs with no AGV in more than ``k`` of them (rounded up: costs are integers)."""
    extra: dict[tuple[int, int], int] = {}
    for a, b in sorted({(min(c[2], c[3]), max(c[2], c[3])) for c in conflicts}):
        least = _pair_bound(run, node, a, b, stop)
        if least is None:
            return None
        if least > node.costs[a] + node.costs[b]:
            extra[(a, b)] = least - node.costs[a] - node.costs[b]
    if not extra:
        return node.cost
    matched: set[int] = set()
    disjoint = 0
    for (a, b), d in sorted(extra.items(), key=lambda item: -item[1]):
        if a not in matched and b not in matched:
            matched |= {a, b}
            disjoint += d
    degree = max(sum(who in pair for pair in extra) for who in range(len(node.costs)))
    return node.cost + max(disjoint, -(-sum(extra.values()) // degree))


def out_of_budget(
    nodes: int,
    max_nodes: int,
    cpu_started: float,
    time_limit: float | None,
    stop: Callable[[], bool] | None,
) -> bool:
    """True once a search has expanded ``max_nodes`` nodes, spent ``time_limit`` CPU seconds of
    its thread since ``cpu_started`` (:func:`time.thread_time`), or ``stop()`` says so."""
    if nodes >= max_nodes:
        return True
    if time_limit is not None and time.thread_time() - cpu_started > time_limit:
        return True
    return stop is not None and stop()


def push_children(heap: list, node: Any, kids: list, counts: dict[str, int]) -> None:
    """Queue the children of an expanded constraint-tree node: each key at least its parent's
    (a child's schedules are the parent's), ties broken by generation order."""
    for kid in kids:
        counts["generated"] += 1
        kid.key = max(kid.key, node.key)
        kid.order = counts["generated"]
        heapq.heappush(heap, kid)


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
    the children so chosen (packed costs: time, then energy); the bound is the least, over the
    choices, of the sum over AGVs of those largest costs (at least the node's key)."""
    agents = range(len(node.costs))
    options = [[[k.costs[i] for i in agents] for k in kids] for _, kids in splits]
    best: int | None = None
    for choice in itertools.product(*options):
        total = sum(max(node.costs[i], *(c[i] for c in choice)) for i in agents)
        if best is None or total < best:
            best = total
            if best <= node.key:
                break
    return max(node.key, best if best is not None else node.key)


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


def validated_schedule(
    instance: Instance,
    scenario: Scenario,
    agents: list[_Agent],
    paths: list[list[int]],
    status: CBSStatus,
) -> Schedule:
    """The schedule of a node's paths, through the project validator (an invalid one is a bug:
    AssertionError), carrying the validator's objectives."""
    schedule = _schedule(instance, scenario, agents, paths)
    report = validate_schedule(schedule, instance)
    if not report.ok:
        raise AssertionError("CBS built an invalid schedule: " + report.summary())
    return schedule.with_values(report.objectives, solver="cbs", status=status.value)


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
