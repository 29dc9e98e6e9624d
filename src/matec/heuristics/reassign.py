"""Task moves between AGVs, the changed AGVs re-planned against the others' routes (ours).

The re-planning pass (:mod:`matec.heuristics.replan`) keeps every AGV's task sequence, so it
cannot undo an assignment whose AGVs queue at the same workstation or aisle. This search starts
from a complete valid schedule and alternates

1. the re-planning pass on the current schedule (``replan_seconds`` of its budget), and
2. ``moves`` task moves, each changing the sequences of one or two AGVs:

   - *relocate*: a task of the source AGV into another AGV's sequence, at the position of least
     collision-free time (:func:`~matec.assign.repair.route_time`);
   - *swap*: a task of the source and one of another AGV exchanged, each at its best position;
   - *reinsert*: a task of the source moved to its best other position in its own sequence;
   - *eject*: a task of the source to another AGV, which hands one of its own on to a third;

   the source is, for G2, one of the three AGVs that finish last (the last one most often), for
   G1 one drawn by its waits (running time minus collision-free time); among all moves of a drawn
   kind a few of the best scored (:meth:`_MoveSearch.candidates`: for G2 the least estimated
   finish, collision-free time plus the AGV's present waits; for G1 the least collision-free
   change) are tried, and every changed AGV is re-planned whole (:func:`~matec.heuristics.replan.
   route_agv`, every workstation tried, against every other AGV's fixed route; both orders,
   then once more with ``blockers`` of the AGVs in the way of the source's collision-free route
   re-planned after them).

A move is kept when the schedule ranks better (:func:`rank`): for G2 the running times sorted
longest first, compared lexicographically (fewer AGVs at the makespan is progress towards a
lower one), for G1 (G1, G2). Routes of the AGVs a move does not touch are kept, so the target
never gets worse; the search stops at its seconds budget and returns the schedule checked by the
validator (:func:`~matec.validator.validate_schedule`, objectives recomputed; an invalid result
is a bug and raises).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

from matec.heuristics.replan import (
    PassState,
    ReplanPass,
    ReplanSettings,
    legs_of,
    rest_after,
    route_agv,
)
from matec.heuristics.reservation import ReservationTable
from matec.instance import Instance
from matec.objectives import Objectives
from matec.relaxation.bounds import agv_bound
from matec.relaxation.vectorised import RelaxationCosts
from matec.schedule import Schedule
from matec.validator import validate_schedule

MOVE_KINDS = ("relocate", "swap", "reinsert", "eject")
#: how often each kind is drawn
MOVE_WEIGHTS = (0.4, 0.25, 0.15, 0.2)
#: partner AGVs drawn for the swaps of one round
SWAP_PARTNERS = 3


@dataclass(frozen=True)
class MoveSettings:
    """The search's target, budget and neighbourhood sizes."""

    objective: str = "G2"  # G1 | G2
    seconds: float = 60.0  # wall-time budget of the whole search
    replan_seconds: float = 5.0  # re-planning pass before each round of moves
    moves: int = 200  # moves tried per round
    tries: int = 4  # of a drawn kind, the moves of least estimated finish tried
    blockers: int = 1  # AGVs in the way of the source re-planned with a move (a third order)
    kick_after: int = 60  # after this many moves in a row kept nothing, one sideways (0: never)
    seed: int = 0
    replan: ReplanSettings = field(default_factory=ReplanSettings)

    def __post_init__(self) -> None:
        if self.objective not in ("G1", "G2"):
            raise ValueError(f"objective must be G1 or G2, got {self.objective!r}")
        if self.seconds < 0 or self.replan_seconds < 0 or self.moves < 1 or self.tries < 1:
            raise ValueError("seconds >= 0, replan_seconds >= 0, moves >= 1 and tries >= 1")
        if self.blockers < 0 or self.kick_after < 0:
            raise ValueError("blockers >= 0 and kick_after >= 0")


@dataclass
class MoveResult:
    """What :func:`move_search` produced: the validated schedule, before/after, counts."""

    schedule: Schedule
    before: Objectives
    after: Objectives
    moves: int  # task moves tried
    kept: int  # of which kept as improvements
    kicks: int  # of which kept as sideways steps
    replans_kept: int  # re-planning pass improvements kept
    seconds: float


def rank(finishes: Sequence[int], objectives: Objectives, target: str) -> tuple[float, ...]:
    """The order schedules are compared in (module docstring): G2: the running times longest
    first; G1: (G1, G2)."""
    if target == "G2":
        return tuple(float(f) for f in sorted(finishes, reverse=True))
    return (objectives.G1, objectives.G2)


class Links:
    """The relaxation's collision-free times of task sequences, as plain lists (fast to add
    up): the same values as :func:`~matec.assign.repair.route_time`."""

    def __init__(self, costs: RelaxationCosts) -> None:
        self.start = costs.depot_to_task.tolist()
        self.end = costs.task_to_depot.tolist()
        self.between = costs.task_to_task.tolist()
        service = costs.parameters.service_time
        self.fixed = [int(m) + service for m in costs.loaded_metres.tolist()]

    def time(self, agv: int, route: Sequence[int]) -> int:
        """The collision-free running time of ``agv`` serving ``route`` (task indices)."""
        if not route:
            return 0
        between = self.between
        links = sum(between[a][b] for a, b in zip(route, route[1:], strict=False))
        total = self.start[agv][route[0]] + links + self.end[agv][route[-1]]
        return int(total + sum(self.fixed[k] for k in route))

    def best_insertion(
        self, agv: int, route: Sequence[int], task: int, skip: int = -1
    ) -> tuple[int, tuple[int, ...]]:
        """The collision-free time and the route of ``route`` with ``task`` inserted where
        that time is least (``skip``: a position not to use, the task's old one)."""
        base = self.time(agv, route)
        start, end, between = self.start[agv], self.end[agv], self.between
        best_cost, best_at = None, -1
        for at in range(len(route) + 1):
            if at == skip:
                continue
            before = start[task] if at == 0 else between[route[at - 1]][task]
            after = end[task] if at == len(route) else between[task][route[at]]
            if not route:
                old = 0
            elif at == 0:
                old = start[route[0]]
            elif at == len(route):
                old = end[route[-1]]
            else:
                old = between[route[at - 1]][route[at]]
            cost = base + before + after - old + self.fixed[task]
            if best_cost is None or cost < best_cost:
                best_cost, best_at = cost, at
        assert best_cost is not None
        return int(best_cost), (*route[:best_at], task, *route[best_at:])


class _MoveSearch(ReplanPass):
    """The re-planning pass's state and moves, plus task moves between AGVs."""

    def __init__(self, instance: Instance, schedule: Schedule, settings: MoveSettings) -> None:
        replan = replace(
            settings.replan, objective=settings.objective, seed=settings.seed, rounds=10**9
        )
        super().__init__(instance, schedule, replan)
        self.moves_settings = settings
        self.meta = dict(schedule.meta)
        self.costs = RelaxationCosts.from_instance(instance, self.space.travel)
        self.links = Links(self.costs)
        self.task_index = {t: k for k, t in enumerate(self.costs.task_ids)}
        self.idle = instance.parameters.allow_idle_agvs
        self.moved = self.kept = self.replans_kept = self.kicks = self.stale = 0
        self.on_improve: Callable[[Schedule], None] | None = None
        self.best: tuple[tuple[float, ...], Schedule] | None = None

    def improved(self) -> None:
        """Keep the current schedule as the best when it ranks before the best so far (after a
        kick it may not), and hand it to :attr:`on_improve` (if set)."""
        rank_now = self.current_rank()
        if self.best is not None and rank_now >= self.best[0]:
            return
        self.best = (rank_now, self.current_schedule())
        if self.on_improve is not None:
            self.on_improve(self.best[1])

    def current_schedule(self) -> Schedule:
        """The current routes as a schedule, with what the search did in its meta."""
        return self.schedule({**self.meta, "task_moves": self.kept, "replanned": self.accepted})

    # ----- state ----------------------------------------------------------------------------
    def rank_of(self, routes_finish: Sequence[int], objectives: Objectives) -> tuple[float, ...]:
        """:func:`rank` under this search's target."""
        return rank(routes_finish, objectives, self.moves_settings.objective)

    def current_rank(self) -> tuple[float, ...]:
        """The rank of the current state."""
        return self.rank_of([r.finish for r in self.state.routes], self.state.objectives)

    def route_of(self, agv: int) -> tuple[int, ...]:
        """The AGV's task sequence as task indices."""
        return tuple(self.task_index[t] for t in self.tasks[agv])

    def set_tasks(self, agv: int, route: Sequence[int]) -> None:
        """Give ``agv`` the task sequence ``route`` (task indices): its legs, collision-free
        time and route, and the rests after each leg."""
        tasks = tuple(self.costs.task_ids[k] for k in route)
        self.tasks[agv] = tasks
        self.legs[agv] = legs_of(self.instance, self.space, tasks, self.depots[agv])
        self.relaxed[agv] = agv_bound(self.space.travel, self.ids[agv], tasks).time
        empty = ReservationTable(self.space.n_cells)
        ideal = (
            route_agv(
                self.space, empty, agv, self.depots[agv], self.legs[agv], self.settings.limits
            )
            if self.legs[agv]
            else None
        )
        self.ideal[agv] = ideal
        self.rest[agv] = rest_after(ideal, self.legs[agv], self.dwells) if ideal else []

    def move_orders(self, changed: list[int]) -> list[list[int]]:
        """The orders a move's AGVs are re-planned in: every order of ``changed``, then (with
        ``blockers`` > 0) the first order followed by the AGVs in the way of the first changed
        AGV's collision-free route (:func:`~matec.heuristics.replan.blockers`), which are
        re-planned too."""
        orders = [list(order) for order in itertools.permutations(changed)]
        if len(changed) > 2:
            orders = [changed, changed[::-1]]
        extra = self.moves_settings.blockers
        if extra > 0 and self.ideal[changed[0]] is not None:
            found = self.neighbourhoods(changed[0])[-1][1:]
            more = [b for b in found if b not in changed][:extra]
            if more:
                orders.append([*changed, *more])
        return orders

    def target_of(self, objectives: Objectives) -> float:
        """The target objective's value."""
        return objectives.G2 if self.moves_settings.objective == "G2" else objectives.G1

    def try_move(self, changes: dict[int, tuple[int, ...]], kick: bool = False) -> bool:
        """Re-plan the AGVs of ``changes`` with their new sequences (:meth:`move_orders`); keep
        the best result when it ranks better than the current state (``kick``: when its target
        value is not worse, whatever the rest), else restore."""
        self.moved += 1
        saved = {
            a: (self.tasks[a], self.legs[a], self.relaxed[a], self.ideal[a], self.rest[a])
            for a in changes
        }
        for agv, route in changes.items():
            self.set_tasks(agv, route)
        now = self.current_rank()
        best: PassState | None = None
        best_rank = (math.inf,) if kick else now
        for order in self.move_orders(list(changes)):
            new = self.attempt(order)
            if new is None:
                continue
            new_rank = self.rank_of([r.finish for r in new.routes], new.objectives)
            if kick and (
                self.target_of(new.objectives) > self.target_of(self.state.objectives)
                or new_rank == now
            ):
                continue
            if new_rank < best_rank:
                best, best_rank = new, new_rank
        if best is not None:
            self.state = best
            if kick:
                self.kicks += 1
            else:
                self.kept += 1
            self.improved()
            return True
        for agv, (tasks, legs, relaxed, ideal, rest) in saved.items():
            self.tasks[agv], self.legs[agv], self.relaxed[agv] = tasks, legs, relaxed
            self.ideal[agv], self.rest[agv] = ideal, rest
        return False

    # ----- moves ----------------------------------------------------------------------------
    def source(self) -> int:
        """The AGV a move takes work from (module docstring)."""
        finishes = [r.finish for r in self.state.routes]
        busy = [a for a in range(len(finishes)) if self.tasks[a]]
        if self.moves_settings.objective == "G2":
            top = sorted(busy, key=lambda a: (-finishes[a], a))[:3]
            weights = [0.6, 0.25, 0.15][: len(top)]
            return top[int(self.rng.choice(len(top), p=[w / sum(weights) for w in weights]))]
        waits = [finishes[a] - self.relaxed[a] + 1.0 for a in busy]
        return busy[int(self.rng.choice(len(busy), p=[w / sum(waits) for w in waits]))]

    def waits(self, agv: int) -> int:
        """The AGV's running time minus its collision-free time."""
        return self.state.routes[agv].finish - self.relaxed[agv]

    def candidates(self, kind: str, src: int) -> list[tuple[float, dict[int, tuple[int, ...]]]]:
        """Every move of ``kind`` from ``src`` with its score (least first). G2: the largest
        estimated finish of the changed AGVs (collision-free time plus present waits), moves
        whose estimate is not below ``src``'s finish left out. G1: the change of the changed
        AGVs' collision-free total, moves whose collision-free total (no waits at all) is not
        below their present running times left out."""
        g2 = self.moves_settings.objective == "G2"
        links, here = self.links, self.route_of(src)
        limit = self.state.routes[src].finish
        out: list[tuple[float, dict[int, tuple[int, ...]]]] = []

        def add(changes: dict[int, tuple[int, ...]]) -> None:
            relaxed = {a: links.time(a, r) for a, r in changes.items()}
            if g2:
                if max(relaxed.values()) < limit:
                    out.append((float(max(relaxed[a] + self.waits(a) for a in changes)), changes))
                return
            now = sum(self.state.routes[a].finish for a in changes)
            if sum(relaxed.values()) < now:
                out.append((float(sum(relaxed[a] - self.relaxed[a] for a in changes)), changes))

        if kind == "reinsert":
            for i, task in enumerate(here if len(here) > 1 else ()):
                rest = here[:i] + here[i + 1 :]
                _, new = links.best_insertion(src, rest, task, skip=i)
                add({src: new})
            return sorted(out, key=lambda c: c[0])
        others = [b for b in range(len(self.ids)) if b != src]
        if kind in ("swap", "eject"):  # pairs of tasks: a few partner AGVs only
            others = [others[int(k)] for k in self.rng.permutation(len(others))[:SWAP_PARTNERS]]
        for i, task in enumerate(here):
            rest = here[:i] + here[i + 1 :]
            if not rest and not self.idle:
                continue
            for b in others:
                there = self.route_of(b)
                if kind == "relocate":
                    add({src: rest, b: links.best_insertion(b, there, task)[1]})
                    continue
                if kind == "eject":
                    self.ejections(src, rest, b, task, add)
                    continue
                for j, other in enumerate(there):
                    add(
                        {
                            src: links.best_insertion(src, rest, other)[1],
                            b: links.best_insertion(b, there[:j] + there[j + 1 :], task)[1],
                        }
                    )
        return sorted(out, key=lambda c: c[0])

    def ejections(
        self,
        src: int,
        rest: tuple[int, ...],
        b: int,
        given: int,
        add: Callable[[dict[int, tuple[int, ...]]], None],
    ) -> None:
        """The ejection chains through ``b``: ``b`` takes the source's task ``given`` and hands
        one of its own tasks on to a third AGV (a few drawn), each at its best place."""
        there = self.links.best_insertion(b, self.route_of(b), given)[1]
        thirds = [c for c in range(len(self.ids)) if c not in (src, b)]
        thirds = [thirds[int(k)] for k in self.rng.permutation(len(thirds))[:SWAP_PARTNERS]]
        for j, passed in enumerate(there):
            left = there[:j] + there[j + 1 :]
            if passed == given:
                continue
            for c in thirds:
                moved = self.links.best_insertion(c, self.route_of(c), passed)[1]
                add({src: rest, b: left, c: moved})

    def move_round(self, deadline: float) -> None:
        """Up to ``moves`` moves (module docstring), until ``deadline``."""
        settings = self.moves_settings
        tried = 0
        while tried < settings.moves and time.perf_counter() < deadline:
            kind = MOVE_KINDS[int(self.rng.choice(len(MOVE_KINDS), p=MOVE_WEIGHTS))]
            found = self.candidates(kind, self.source())
            pool = found[: 3 * settings.tries]
            if not pool:
                tried += 1
                continue
            picks = sorted(self.rng.permutation(len(pool))[: settings.tries])
            for k in picks:
                tried += 1
                kick = 0 < settings.kick_after <= self.stale
                if self.try_move(pool[int(k)][1], kick=kick):
                    self.stale = 0
                    break
                self.stale += 1
                if time.perf_counter() >= deadline:
                    break

    def search(self) -> None:
        """Alternate re-planning passes and rounds of moves until the budget is spent."""
        settings = self.moves_settings
        deadline = time.perf_counter() + settings.seconds
        while time.perf_counter() < deadline:
            left = deadline - time.perf_counter()
            self.settings = replace(self.settings, seconds=min(settings.replan_seconds, left))
            before = self.accepted
            self.run()
            self.replans_kept += self.accepted - before
            if self.accepted > before:
                self.improved()
            self.move_round(deadline)


def move_search(
    instance: Instance,
    schedule: Schedule,
    settings: MoveSettings | None = None,
    on_improve: Callable[[Schedule], None] | None = None,
) -> MoveResult:
    """The search of the module docstring from a complete valid ``schedule`` (returned as it
    is when nothing improves); ``on_improve`` gets every improved schedule as it is found (not
    validated yet: the caller validates what it keeps)."""
    settings = settings or MoveSettings()
    started = time.perf_counter()
    run = _MoveSearch(instance, schedule, settings)
    run.on_improve = on_improve
    before = run.state.objectives
    run.improved()  # the last state, if it is the best
    run.search()
    assert run.best is not None
    if run.kept == 0 and run.accepted == 0:
        out = schedule.with_values(before) if schedule.objectives is None else schedule
    else:
        out = run.best[1]
        report = validate_schedule(out, instance)
        if not report.ok:
            raise RuntimeError(f"the task-move search made an invalid schedule: {report.summary()}")
        out = out.with_values(report.objectives)
    return MoveResult(
        out,
        before,
        out.values(),
        run.moved,
        run.kept,
        run.kicks,
        run.replans_kept,
        time.perf_counter() - started,
    )
