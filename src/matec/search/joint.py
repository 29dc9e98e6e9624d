"""Exact joint-state search for one fixed scenario: the oracle the MILPs are checked against.

A *joint state* is one local state per busy AGV (:mod:`matec.search.automaton`); idle AGVs are
parked on their depots for the whole run, so their cells are simply removed from every
automaton. A joint step chooses one transition per unfinished AGV (finished AGVs stay) such
that no two AGVs end the second in one cell (vertex conflict; finished AGVs keep their cell) and
no two swap cells (following is allowed). The rules do not depend on the clock, so the joint
states form a finite graph whose paths from the start state to the one terminal state (every
AGV finished on its final cell) are exactly the canonical schedules of the scenario, one second
per arc.

Objectives along a path. A step costs ``1`` running second for every AGV not finished before it
(sum: **G1**), each AGV's energy of that second (sum: **G3**), and 1 s of the clock (the path
length is the second the last AGV finishes: **G2**). All three are sums of non-negative arc costs,
so a shortest path for the lexicographic cost vector ``(G1, G3, G2)`` (the project's order
:data:`matec.milp.levels.LEX_ORDER`; vectors compared lexicographically, which addition
respects) gives the first three levels at once. **G4** (the largest energy of one AGV) is not a
sum: the last level is a label search over the optimal paths of the first three (below).

Correctness.

1. *Completeness of the states*: every valid schedule has a canonical one that is at least as
   good in G1..G4 (the exchange argument in :mod:`matec.search.automaton`), and canonical
   schedules are exactly the start-terminal paths; so the optimum over paths is the optimum.
2. *A\\* on levels 1-3*: the heuristic of a joint state is, per component, ``sum_a T_a``,
   ``sum_a E_a`` and ``max_a T_a``, where ``T_a`` / ``E_a`` are the exact remaining seconds /
   energy of AGV ``a`` alone in its automaton (others ignored: a relaxation). Each is a lower
   bound on that component of every completion (componentwise lower bounds imply a
   lexicographic one), and consistent: one step lowers ``T_a`` by at most the 1 s it costs and
   ``E_a`` by at most the energy it costs, so ``max_a T_a`` drops by at most 1. With a consistent
   heuristic, A* with a closed set settles each state at its optimal cost, and the terminal is
   popped at the optimum.
3. *Infeasibility*: the joint graph is finite (at most the product of the automaton sizes); when
   the queue runs empty without reaching the terminal, every reachable state was expanded and no
   schedule exists — a proof, at every horizon.
4. *G4*: after the terminal, A* keeps expanding every state whose key equals the optimum
   ``OPT``, so every state on an optimal path (its key is at most ``OPT`` by consistency) is
   expanded, and every arc ``p -> c`` with ``g(p) + cost = g(c)`` is recorded. The optimal paths
   are exactly the start-terminal paths over such *tight* arcs through states that reach the
   terminal by tight arcs (a DAG: every arc costs 1 s of G2). On it a best-first label search
   keeps per state the Pareto-minimal vectors of per-AGV energies so far (a dominated vector
   cannot lead to a smaller maximum, as future energies add to each component alike), ordered by
   ``max_a (energy_a + E_a)``, which never decreases along an arc (``E_a`` consistent); the first
   terminal label popped has the least maximum, the G4 optimum among lex-optimal schedules.

Single objectives G1, G2, G3 reorder the cost vector (G2 first: ``(G2, G1, G3)``, and so on);
G4 alone runs the label search on the whole joint graph (every start-terminal path).

Size guard: the number of joint states is at most the product of the automaton sizes; the search
refuses to start (:class:`~matec.errors.MatecInputError` naming that number) when it exceeds
``max_states``, so an accepted search always ends the first three levels with a proof. The G4
labels count against the same budget; should they exceed it (not seen on the generated cases),
the result is ``limit``, never a claim.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from matec.errors import MatecInputError
from matec.instance import Instance
from matec.milp.network import idle_blocks
from matec.objectives import Objectives
from matec.scenario import Scenario
from matec.schedule import AGVRoute, Event, Schedule
from matec.search.automaton import AGVAutomaton, build_automaton
from matec.validator import validate_schedule

DEFAULT_MAX_STATES = 2_000_000


class SearchStatus(StrEnum):
    """How a search ended."""

    OPTIMAL = "optimal"  # every level proven optimal
    FEASIBLE = "feasible"  # a valid schedule, no optimality claimed (the quick probe)
    INFEASIBLE = "infeasible"  # search space exhausted: no schedule at any horizon
    LIMIT = "limit"  # stopped at the state budget (only in budgeted mode): no proof


class SearchObjective(StrEnum):
    """What the search minimises."""

    LEX = "lex"
    G1 = "G1"
    G2 = "G2"
    G3 = "G3"
    G4 = "G4"


#: component order of the additive cost vector per objective (indices into (G1, G3, G2))
_ORDER = {
    SearchObjective.LEX: (0, 1, 2),
    SearchObjective.G1: (0, 1, 2),
    SearchObjective.G3: (1, 0, 2),
    SearchObjective.G2: (2, 0, 1),
}


@dataclass(frozen=True)
class SearchResult:
    """The outcome of a joint-state search (a proof either way, unless ``status`` is limit)."""

    status: SearchStatus
    objectives: Objectives | None
    schedule: Schedule | None
    certificate: str
    states: int  # joint states stored
    labels: int  # labels of the G4 search
    state_bound: int  # product of the automaton sizes (upper bound on joint states)
    seconds: float
    level_values: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status == SearchStatus.OPTIMAL and (
            self.schedule is None or self.objectives is None
        ):
            raise ValueError("an optimal search result needs its schedule and objectives")
        if self.status == SearchStatus.FEASIBLE and self.schedule is None:
            raise ValueError("a feasible search result needs its schedule")
        if self.status in (SearchStatus.INFEASIBLE, SearchStatus.LIMIT) and self.schedule:
            raise ValueError("an infeasible or stopped search has no schedule")


@dataclass
class _Joint:
    """The joint-state graph of one scenario: a state is a tuple of local state ids."""

    instance: Instance
    scenario: Scenario
    automata: list[AGVAutomaton]
    energy_unit: Any
    bound: int = 0
    cells: list[list[int]] = field(default_factory=list)  # per AGV: cell number of each state
    options: list[list[tuple[tuple[int, int, int], ...]]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.bound = math.prod(a.size for a in self.automata)
        width = self.instance.grid.width
        for auto in self.automata:
            cells = [x + width * y for x, y in (auto.cell(i) for i in range(auto.size))]
            options: list[tuple[tuple[int, int, int], ...]] = []
            for i in range(auto.size):
                if auto.finished(i):
                    options.append(((i, cells[i], 0),))
                else:
                    options.append(
                        tuple(
                            (s.target, cells[s.target], s.energy)
                            for s in auto.steps[i]
                            if auto.time_to_go[s.target] is not None
                        )
                    )
            self.cells.append(cells)
            self.options.append(options)

    def successors(self, ids: tuple[int, ...]) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
        """``(next ids, per-AGV energy)`` of every conflict-free joint step."""
        if len(ids) == 2:
            return self._two(ids)
        if len(ids) == 3:
            return self._three(ids)
        return self._any(ids)

    def _two(self, ids: tuple[int, ...]) -> list:
        i, j = ids
        ca, cb = self.cells[0][i], self.cells[1][j]
        ob = self.options[1][j]
        out = []
        for ta, xa, ea in self.options[0][i]:
            swap_a = xa == cb
            for tb, xb, eb in ob:
                if xa == xb or (swap_a and xb == ca):
                    continue
                out.append(((ta, tb), (ea, eb)))
        return out

    def _three(self, ids: tuple[int, ...]) -> list:
        i, j, k = ids
        ca, cb, cc = self.cells[0][i], self.cells[1][j], self.cells[2][k]
        ob, oc = self.options[1][j], self.options[2][k]
        out = []
        for ta, xa, ea in self.options[0][i]:
            for tb, xb, eb in ob:
                if xa == xb or (xa == cb and xb == ca):
                    continue
                for tc, xc, ec in oc:
                    if xc in (xa, xb) or (xc == ca and xa == cc) or (xc == cb and xb == cc):
                        continue
                    out.append(((ta, tb, tc), (ea, eb, ec)))
        return out

    def _any(self, ids: tuple[int, ...]) -> list:
        here = [cells[i] for cells, i in zip(self.cells, ids, strict=True)]
        partial: list[tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...]]] = [((), (), ())]
        for a, i in enumerate(ids):
            grown = []
            for done, tos, energies in partial:
                for target, to, energy in self.options[a][i]:
                    if to in tos or (
                        to != here[a] and any(to == here[b] and tos[b] == here[a] for b in range(a))
                    ):
                        continue  # vertex or swap conflict
                    grown.append((done + (target,), tos + (to,), energies + (energy,)))
            partial = grown
        return [(done, energies) for done, _, energies in partial]


def _check_objective(objective: str) -> SearchObjective:
    try:
        return SearchObjective(objective)
    except ValueError:
        raise MatecInputError(
            "objective",
            f"the search solver minimises one of {[o.value for o in SearchObjective]}"
            f", got {objective!r}",
        ) from None


#: automata are built only when their size bounds, summed over the AGVs, stay below this
MAX_LOCAL_STATES = 1_000_000


def build_joint(instance: Instance, scenario: Scenario) -> _Joint:
    """The automata of the busy AGVs of a scenario (idle depots blocked); refuses, naming the
    size, when :func:`~matec.search.automaton.local_bound` says they would be too large."""
    from matec.search.automaton import energy_unit

    scenario.check(instance)
    local = probe_size(instance, scenario)
    if local > MAX_LOCAL_STATES:
        raise MatecInputError(
            "max_states",
            f"the per-AGV automata of {scenario.key} may have up to {local:,} "
            f"states together (more than {MAX_LOCAL_STATES:,}): too large for the joint-state "
            "search; use a MILP solver",
        )
    sequences = dict(scenario.items())
    blocked = idle_blocks(instance, sequences)
    automata = [
        build_automaton(instance, agv, tasks, blocked) for agv, tasks in scenario.items() if tasks
    ]
    return _Joint(instance, scenario, automata, energy_unit(instance))


def state_bound(instance: Instance, scenario: Scenario) -> int:
    """Upper bound on the joint states of a scenario's search (product of automaton sizes)."""
    return build_joint(instance, scenario).bound


def search_scenario(
    instance: Instance,
    scenario: Scenario,
    *,
    objective: str = "lex",
    max_states: int = DEFAULT_MAX_STATES,
    budgeted: bool = False,
) -> SearchResult:
    """Solve one scenario exactly by joint-state search (see the module docstring).

    Refuses (MatecInputError naming the size) when the joint space may exceed ``max_states``;
    with ``budgeted=True`` it starts anyway and stops at ``max_states`` stored states with
    status ``limit`` (no proof) — the MILP layer's quick pre-check.
    """
    goal = _check_objective(objective)
    if max_states < 1:
        raise MatecInputError("max_states", f"must be at least 1, got {max_states}")
    started = time.perf_counter()
    joint = build_joint(instance, scenario)
    if joint.bound > max_states and not budgeted:
        raise MatecInputError(
            "max_states",
            f"the joint-state search of {scenario.key} may visit up to "
            f"{joint.bound:,} states (product of per-AGV automaton sizes "
            f"{' x '.join(str(a.size) for a in joint.automata)}), more than the limit "
            f"{max_states:,}; raise --max-states or use a MILP solver",
        )
    run = _Run(joint, goal, max_states)
    return run.solve(started)


@dataclass
class _Run:
    joint: _Joint
    goal: SearchObjective
    max_states: int
    labels: int = 0

    def _result(
        self,
        status: SearchStatus,
        started: float,
        certificate: str,
        schedule: Schedule | None = None,
        states: int = 0,
        levels: dict[str, float] | None = None,
    ) -> SearchResult:
        objectives = None
        if schedule is not None:
            report = validate_schedule(schedule, self.joint.instance)
            if not report.ok:
                raise AssertionError(
                    "joint-state search built an invalid schedule: " + report.summary()
                )
            objectives = report.objectives
            schedule = schedule.with_values(objectives, solver="search", status=status.value)
        return SearchResult(
            status=status,
            objectives=objectives,
            schedule=schedule,
            certificate=certificate,
            states=states,
            labels=self.labels,
            state_bound=self.joint.bound,
            seconds=time.perf_counter() - started,
            level_values=levels or {},
        )

    def solve(self, started: float) -> SearchResult:
        joint = self.joint
        dead = [a.agv for a in joint.automata if not a.can_finish]
        if dead:
            return self._result(
                SearchStatus.INFEASIBLE,
                started,
                f"infeasible at every horizon: AGV {dead[0]} cannot complete its "
                "route under the movement rule even alone",
            )
        start_ids = tuple(0 for _ in joint.automata)
        if not joint.automata:
            return self._result(
                SearchStatus.OPTIMAL,
                started,
                "optimal: every AGV is idle",
                self._schedule([start_ids]),
                1,
            )
        if self.goal == SearchObjective.G4:
            return self._min_max_energy(started, None)
        found = self._astar(start_ids)
        if found is None:
            return self._result(
                SearchStatus.LIMIT,
                started,
                f"no proof: state budget of {self.max_states:,} joint states "
                f"reached (the joint space has up to {joint.bound:,})",
                states=self.max_states,
            )
        terminal, g, parents = found
        if terminal is None:
            return self._result(
                SearchStatus.INFEASIBLE,
                started,
                f"infeasible at every horizon: the joint-state search exhausted "
                f"all {len(g):,} reachable joint states without reaching the end "
                "(every AGV finished)",
                states=len(g),
            )
        levels = self._levels(g[terminal])
        if self.goal != SearchObjective.LEX:
            path = self._path(parents, terminal)
            return self._result(
                SearchStatus.OPTIMAL,
                started,
                f"optimal ({self.goal.value}): A* over {len(g):,} joint states "
                "with exact single-AGV costs-to-go",
                self._schedule(path),
                len(g),
                levels,
            )
        return self._min_max_energy(started, (terminal, g, parents, levels))

    # ----- levels 1-3: A* on the packed cost vector --------------------------------------------
    def _width(self) -> int:
        """Bits per packed cost component. A settled state's cost is that of a simple path (a
        cycle costs at least 1 s of G2) plus one step, so no path is longer than the joint
        states, and no heuristic larger than one AGV's automaton: every component stays below
        ``2 ** width`` and the packed sums never carry into the next component."""
        automata = self.joint.automata
        rate = max((s.energy for a in automata for steps in a.steps for s in steps), default=1)
        longest = self.joint.bound + max(a.size for a in automata) + 1
        return (max(rate, 1) * len(automata) * longest).bit_length() + 2

    def _shifts(self) -> list[int]:
        """Bit shift of each of (G1, G3, G2) in the packed key (first component highest)."""
        order = _ORDER[self.goal]
        width = self._width()
        shifts = [0, 0, 0]
        for rank, comp in enumerate(order):
            shifts[comp] = width * (len(order) - 1 - rank)
        return shifts

    def _levels(self, packed: int) -> dict[str, float]:
        s1, s3, s2 = self._shifts()
        mask = (1 << self._width()) - 1
        unit = self.joint.energy_unit
        g1, g3, g2 = (packed >> s1) & mask, (packed >> s3) & mask, (packed >> s2) & mask
        return {"G1": float(g1), "G3": float(g3 * unit), "G2": float(g2)}

    def _astar(self, start: tuple[int, ...]) -> tuple[Any, dict, dict] | None:
        """A* on levels 1-3; (terminal or None if exhausted, g, tight parents), None at the
        state budget."""
        automata = self.joint.automata
        successors = self.joint.successors
        s1, s3, s2 = self._shifts()
        one_second = 1 << s2
        collect = self.goal == SearchObjective.LEX
        h_sum = [
            [
                (t << s1) + (e << s3) if t is not None and e is not None else 0
                for t, e in zip(a.time_to_go, a.energy_to_go, strict=True)
            ]
            for a in automata
        ]
        times = [[t or 0 for t in a.time_to_go] for a in automata]
        running_of = [[0 if a.finished(i) else 1 for i in range(a.size)] for a in automata]
        pairs = list(zip(h_sum, times, strict=True))

        def heuristic(ids: tuple[int, ...]) -> int:
            total, longest = 0, 0
            for (h, t), i in zip(pairs, ids, strict=True):
                total += h[i]
                if t[i] > longest:
                    longest = t[i]
            return total + (longest << s2)

        g: dict[tuple[int, ...], int] = {start: 0}
        parents: dict[tuple[int, ...], Any] = {start: None}
        closed: set[tuple[int, ...]] = set()
        heap = [(heuristic(start), start)]
        terminal, best = None, None
        max_states = self.max_states
        while heap:
            f, state = heapq.heappop(heap)
            if best is not None and f > best:
                break
            if state in closed:
                continue
            closed.add(state)
            running = sum(r[i] for r, i in zip(running_of, state, strict=True))
            if not running:
                terminal, best = state, f
                if not collect:
                    break
                continue
            base = g[state] + (running << s1) + one_second
            for child, energies in successors(state):
                cost = base + (sum(energies) << s3)
                old = g.get(child)
                if old is None or cost < old:
                    if old is None and len(g) >= max_states:
                        return None
                    g[child] = cost
                    parents[child] = state
                    heapq.heappush(heap, (cost + heuristic(child), child))
                elif cost == old and collect:
                    known = parents[child]
                    if isinstance(known, list):
                        if state not in known:
                            known.append(state)
                    elif known != state:
                        parents[child] = [known, state]
        return terminal, g, parents

    def _path(self, parents: dict, terminal: tuple[int, ...]) -> list[tuple[int, ...]]:
        path = [terminal]
        while True:
            p = parents[path[-1]]
            if p is None:
                break
            path.append(p[0] if isinstance(p, list) else p)
        return list(reversed(path))

    # ----- level 4 (and G4 alone): labels of per-AGV energies ----------------------------------
    def _min_max_energy(self, started: float, lex: tuple | None) -> SearchResult:
        joint = self.joint
        automata = joint.automata
        to_go = [[e or 0 for e in a.energy_to_go] for a in automata]
        finished = [[a.finished(i) for i in range(a.size)] for a in automata]
        start = tuple(0 for _ in automata)
        if lex is not None:
            terminal, g, parents, levels = lex
            children = _tight_children(parents, terminal)
            states = len(g)

            def successors(ids: tuple[int, ...]) -> Iterator[tuple]:
                for child in children.get(ids, ()):
                    yield child, _step_energies(automata, ids, child)
        else:
            levels, states = {}, 0
            successors = joint.successors  # type: ignore[assignment]

        labels: dict[tuple[int, ...], list[tuple[int, ...]]] = {start: [start]}
        back: dict[tuple, tuple | None] = {(start, start): None}
        times = [[t or 0 for t in a.time_to_go] for a in automata]
        # ties of the priority broken towards labels closer to the end (any order is exact)
        heap: list[tuple[int, int, tuple[int, ...], tuple[int, ...]]] = [(0, 0, start, start)]
        self.labels = 1
        while heap:
            prio, _, state, vec = heapq.heappop(heap)
            if all(f[i] for f, i in zip(finished, state, strict=True)):
                path = [(state, vec)]
                step = back[path[-1]]
                while step is not None:
                    path.append(step)
                    step = back[step]
                levels = {**levels, "G4": float(max(vec) * joint.energy_unit)}
                what = (
                    "lex G1, G3, G2, G4: A* over "
                    f"{states:,} joint states, then {self.labels:,} energy labels on the "
                    "optimal paths"
                    if lex is not None
                    else f"G4: {self.labels:,} energy labels over the joint states"
                )
                return self._result(
                    SearchStatus.OPTIMAL,
                    started,
                    f"optimal ({what})",
                    self._schedule([s for s, _ in reversed(path)]),
                    max(states, len(labels)),
                    levels,
                )
            if vec not in labels[state]:
                continue  # dominated after it was queued
            for child, energies in successors(state):
                new = tuple(v + e for v, e in zip(vec, energies, strict=True))
                known = labels.setdefault(child, [])
                if any(all(k <= n for k, n in zip(old, new, strict=True)) for old in known):
                    continue
                known[:] = [
                    old for old in known if not all(n <= k for n, k in zip(new, old, strict=True))
                ]
                known.append(new)
                back[(child, new)] = (state, vec)
                self.labels += 1
                if self.labels > self.max_states:
                    return self._result(
                        SearchStatus.LIMIT,
                        started,
                        f"no proof: label budget of {self.max_states:,} reached in the G4 search",
                        states=states,
                    )
                bound = max(v + t[i] for v, t, i in zip(new, to_go, child, strict=True))
                rest = sum(t[i] for t, i in zip(times, child, strict=True))
                heapq.heappush(heap, (max(bound, prio), rest, child, new))
        if lex is not None:
            raise AssertionError("the optimal paths of the first levels lost the terminal")
        return self._result(
            SearchStatus.INFEASIBLE,
            started,
            "infeasible at every horizon: the joint-state search exhausted "
            f"all reachable joint states ({len(labels):,}) without reaching the "
            "end",
            states=len(labels),
        )

    # ----- the schedule ------------------------------------------------------------------------
    def _schedule(self, path: list[tuple[int, ...]]) -> Schedule:
        joint = self.joint
        instance, scenario = joint.instance, joint.scenario
        busy = {a.agv: j for j, a in enumerate(joint.automata)}
        routes = []
        for agv_id, tasks in scenario.items():
            if agv_id not in busy:
                routes.append(AGVRoute(agv_id, (), [instance.agv(agv_id).start], []))
                continue
            j = busy[agv_id]
            auto = joint.automata[j]
            finish = next(t for t, ids in enumerate(path) if auto.finished(ids[j]))
            positions = [auto.cell(ids[j]) for ids in path[: finish + 1]]
            events = []
            for t in range(finish):
                a, b = path[t][j], path[t + 1][j]
                step = next(s for s in auto.steps[a] if s.target == b)
                if step.event is not None:
                    events.append(Event(t, *step.event))
            routes.append(AGVRoute(agv_id, tasks, positions, events))
        return Schedule(instance.name, routes, meta={"scenario": scenario.key})


def _step_energies(
    automata: list[AGVAutomaton], ids: tuple[int, ...], nxt: tuple[int, ...]
) -> tuple[int, ...]:
    out = []
    for auto, a, b in zip(automata, ids, nxt, strict=True):
        if auto.finished(a):
            out.append(0)
        else:
            out.append(next(s.energy for s in auto.steps[a] if s.target == b))
    return tuple(out)


def _tight_children(parents: dict[Any, Any], terminal: Any) -> dict[Any, list[Any]]:
    """Forward arcs of the optimal-path DAG: tight arcs into states that reach the terminal."""
    children: dict[Any, list[Any]] = {}
    seen = {terminal}
    stack = [terminal]
    while stack:
        state = stack.pop()
        known = parents[state]
        for p in known if isinstance(known, list) else [] if known is None else [known]:
            children.setdefault(p, []).append(state)
            if p not in seen:
                seen.add(p)
                stack.append(p)
    return children


# ----- the quick probe and the MILP-style result -------------------------------------------------
#: the probe builds automata only when their size bounds summed over the AGVs stay below this
PROBE_MAX_LOCAL = 40_000
PROBE_MAX_STATES = 100_000


def probe_size(instance: Instance, scenario: Scenario) -> int:
    """Upper bound on the automata's total size (built without building them)."""
    from matec.search.automaton import local_bound

    return sum(local_bound(instance, tasks) for _, tasks in scenario.items() if tasks)


def probe_scenario(
    instance: Instance, scenario: Scenario, *, max_states: int = PROBE_MAX_STATES
) -> SearchResult | None:
    """A good valid schedule or a proof that none exists, by joint-state search.

    First the exact A* for G1 of :func:`search_scenario` within ``max_states`` (its schedule has
    the least G1, the best start a MILP can get); if that budget is spent, a weighted A*
    (running seconds so far plus twice the single-AGV remaining seconds, each state kept at its
    first visit) within another ``max_states``. Status ``feasible`` with a schedule (no
    optimality claimed), ``infeasible`` when every reachable joint state was expanded (a proof,
    as in :func:`search_scenario`), ``limit`` when both budgets are spent. None when the
    instance is too large to build the automata quickly (:data:`PROBE_MAX_LOCAL`).
    """
    if probe_size(instance, scenario) > PROBE_MAX_LOCAL:
        return None
    started = time.perf_counter()
    joint = build_joint(instance, scenario)
    run = _Run(joint, SearchObjective.G1, max_states)
    dead = [a.agv for a in joint.automata if not a.can_finish]
    if dead:
        return run._result(
            SearchStatus.INFEASIBLE,
            started,
            f"infeasible at every horizon: AGV {dead[0]} cannot complete its route "
            "under the movement rule even alone",
        )
    start = tuple(0 for _ in joint.automata)
    exact = run._astar(start)
    if exact is not None:
        terminal, g, found = exact
        if terminal is None:
            return run._result(
                SearchStatus.INFEASIBLE,
                started,
                "infeasible at every horizon: the joint-state search exhausted "
                f"all {len(g):,} reachable joint states without reaching the end "
                "(every AGV finished)",
                states=len(g),
            )
        return run._result(
            SearchStatus.FEASIBLE,
            started,
            f"a G1-optimal schedule from A* over {len(g):,} joint states",
            run._schedule(run._path(found, terminal)),
            len(g),
        )
    times = [[t or 0 for t in a.time_to_go] for a in joint.automata]
    parents: dict[tuple[int, ...], Any] = {start: None}
    spent = {start: 0}
    heap = [(2 * sum(t[0] for t in times), start)]
    while heap:
        _, state = heapq.heappop(heap)
        remaining = [t[i] for t, i in zip(times, state, strict=True)]
        if not any(remaining):
            return run._result(
                SearchStatus.FEASIBLE,
                started,
                f"a valid schedule from a weighted A* over joint states ({len(parents):,} states)",
                run._schedule(run._path(parents, state)),
                len(parents),
            )
        cost = spent[state] + sum(1 for r in remaining if r)
        for child, _ in joint.successors(state):
            if child in parents:
                continue
            if len(parents) >= max_states:
                return run._result(
                    SearchStatus.LIMIT,
                    started,
                    f"no proof: probe budget of {max_states:,} joint states reached",
                    states=max_states,
                )
            parents[child] = state
            spent[child] = cost
            rest = sum(t[i] for t, i in zip(times, child, strict=True))
            heapq.heappush(heap, (cost + 2 * rest, child))
    return run._result(
        SearchStatus.INFEASIBLE,
        started,
        "infeasible at every horizon: the joint-state search exhausted all "
        f"{len(parents):,} reachable joint states without reaching the end "
        "(every AGV finished)",
        states=len(parents),
    )


def solve_by_search(
    instance: Instance,
    scenario: Scenario,
    *,
    objective: str = "lex",
    max_states: int = DEFAULT_MAX_STATES,
) -> Any:
    """:func:`search_scenario` as a :class:`~matec.milp.formulation.MilpResult` (solver
    ``search``): the same statuses and certificate fields as the MILP solve layer."""
    from matec.milp.formulation import MilpResult
    from matec.vocabulary import Status

    result = search_scenario(instance, scenario, objective=objective, max_states=max_states)
    status = {SearchStatus.OPTIMAL: Status.OPTIMAL, SearchStatus.INFEASIBLE: Status.INFEASIBLE}.get(
        result.status, Status.TIME_LIMIT
    )
    horizon = result.schedule.values().G2 if result.schedule else 0
    stats = {
        "solver": "search",
        "states": result.states,
        "labels": result.labels,
        "state_bound": result.state_bound,
        "total_seconds": result.seconds,
    }
    proof = {"search": result.certificate, "level_values": result.level_values}
    return MilpResult(
        status=status,
        objectives=result.objectives,
        schedule=result.schedule,
        gap=0.0 if status == "optimal" else None,
        horizon=int(horizon),
        certificate=result.certificate,
        stats=stats,
        proof=proof,
        scenario=scenario.key,
        formulation="search",
    )
