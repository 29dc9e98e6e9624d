"""Route every AGV through its whole task sequence: the heuristic planner.

Legs (:mod:`matec.travel`) are planned one at a time in the order of their start seconds (an event
queue), each with the space-time A* of :mod:`matec.heuristics.astar` against a reservation table of
everything planned so far. An AGV whose next leg is not planned yet holds its cell (depot, pod or
workstation) as an open-ended block, so nothing planned earlier can run into it later; finished
AGVs keep their cell for ever.

When a leg cannot follow its shortest path because it meets the legs in progress of other AGVs,
the AGVs involved form a :class:`~matec.heuristics.priority.Conflict`; the priority rule picks an
order and the involved legs are re-planned in that order. Every committed step is checked against
the table, so the schedule written is conflict-free by construction (and the tests run the
validator on it). A leg without a route within the search limits ends the run with ``ok=False``.

The run's state (queue, reservations, conflict resolution, the lift-late pass and the two deadlock
recoveries) is still one class, :class:`_Run`, over about 450 lines; splitting the recoveries out
as plug-ins like the priority rules is the next step, kept apart from the speed work that had to
leave every schedule unchanged.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field, replace
from functools import lru_cache

from matec.heuristics.astar import LegPath, LegRequest, SearchLimits, Space, find_path
from matec.heuristics.priority import Conflict, OrderCost, get_rule
from matec.heuristics.reservation import Entries, ReservationTable
from matec.instance import Instance
from matec.objectives import Objectives
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.schedule import AGVRoute, Event, Schedule

EVENT_OF_LEG = {"to_pod": "lift", "to_station": "station", "back_to_pod": "release"}


@dataclass(frozen=True)
class PlannerOptions:
    """Knobs of the planner."""

    workstation: str = "nearest"  # nearest | earliest (earliest arrival + way back to the pod)
    max_group: int = 4  # at most this many AGVs per conflict (the paper saw at most 4)
    lift_late: bool = True  # wait unloaded before the lift instead of loaded after it
    # ours, not the paper's: these AGVs' legs are planned ``lead`` seconds ahead of their start
    # in the event order, so they take workstations and aisles before the others (see promote)
    promoted: tuple[str, ...] = ()
    lead: int = 0
    limits: SearchLimits = field(default_factory=SearchLimits)


@dataclass
class PlanResult:
    """What :func:`plan` produced; ``schedule`` is None unless ``ok``."""

    schedule: Schedule | None
    objectives: Objectives | None
    ok: bool
    message: str
    wasted_time: dict[str, int] = field(default_factory=dict)
    wasted_energy: dict[str, float] = field(default_factory=dict)
    stats: dict[str, int] = field(default_factory=dict)
    proven_infeasible: bool = False  # True only with a proof that no schedule exists


@dataclass(frozen=True)
class _LegSpec:
    kind: str
    task: str | None  # None only on the way back to the depot
    loaded: bool
    dwell: int
    park: bool
    # (cell, workstation) of every destination to try; a back_to_pod leg takes the workstation
    # of the leg before it
    dests: tuple[tuple[int, str | None], ...] = ()

    @property
    def task_id(self) -> str:
        """The task of a leg that serves one."""
        if self.task is None:
            raise ValueError(f"a {self.kind} leg serves no task")
        return self.task


@dataclass
class _Planned:
    path: LegPath
    station: str | None
    # remembered: the table entries of the leg, and its token after each token (see _commit)
    entries: Entries | None = field(default=None, compare=False, repr=False)
    tokens: dict[int, int] | None = field(default=None, compare=False, repr=False)


@lru_cache(maxsize=8)
def space_of(instance: Instance) -> Space:
    """The :class:`Space` of an instance (kept for the few most recent instances)."""
    return Space(instance)


def plan(
    instance: Instance,
    scenario: Scenario,
    *,
    rule: str = "energy",
    options: PlannerOptions | None = None,
) -> PlanResult:
    """Collision-free timed routes for a scenario (planning order decided by the priority rule)."""
    scenario.check(instance)
    run = _Run(instance, scenario, rule, options or PlannerOptions(), space_of(instance))
    return run.result()


class _Run:
    """One planning run: reservation table, committed legs, event queue."""

    def __init__(
        self,
        instance: Instance,
        scenario: Scenario,
        rule: str,
        options: PlannerOptions,
        space: Space,
    ) -> None:
        self.instance, self.scenario, self.options, self.space = instance, scenario, options, space
        self.rule = get_rule(rule)
        self.params = instance.parameters
        self.ids = [a.id for a in instance.agvs]
        self.depot = [space.index(a.start) for a in instance.agvs]
        self.tasks = [scenario.tasks_of(agv) for agv in self.ids]
        self.specs = [self._specs(a, seq) for a, seq in enumerate(self.tasks)]
        self.rest = [self._rest(a) for a in range(len(self.ids))]
        self.lead = [options.lead if agv in options.promoted else 0 for agv in self.ids]
        self.legs: list[list[_Planned]] = [[] for _ in self.ids]
        # the committed legs of every AGV as a chain of tokens (one per sequence of legs), and
        # the routes found per state of the table (see route)
        self.tokens: list[list[int]] = [[-1 - a] for a in range(len(self.ids))]
        self.top = [chain[-1] for chain in self.tokens]
        self.leg_tokens: dict[tuple, int] = {}
        # the route and the search statistics it added (searches, expansions, backouts, deadlocks)
        self.routes: dict[tuple, tuple[_Planned | None, int, int, int, int]] = {}
        self.table = ReservationTable(space.n_cells, self._park_cells())
        self.version = [0] * len(self.ids)
        self.queue: list[tuple[int, int, int, int, int]] = []  # order, tie, agv, version, start
        self.deferred = 0
        self.unparked = [0] * len(self.ids)
        self.stats = {
            "legs": 0,
            "searches": 0,
            "expansions": 0,
            "conflicts": 0,
            "reorders": 0,
            "backouts": 0,
            "deadlocks": 0,
        }
        for a, depot in enumerate(self.depot):
            self.table.reserve(depot, 0, a)
            self.table.block(depot, 0, a)
            if self.specs[a]:
                heapq.heappush(self.queue, (-self.lead[a], a, a, 0, 0))

    # ----- leg specs and requests --------------------------------------------------------------
    def _specs(self, a: int, tasks: tuple[str, ...]) -> list[_LegSpec]:
        p, inst, space = self.params, self.instance, self.space
        specs: list[_LegSpec] = []
        for task in tasks:
            pod = inst.task(task).pod
            at_pod = ((space.index(pod), None),)
            if self.options.workstation == "nearest":
                ws = space.travel.nearest_workstation(pod)
                stations: tuple[tuple[int, str | None], ...] = ((space.index(ws.cell), ws.id),)
            else:
                stations = tuple((space.index(w.cell), w.id) for w in inst.workstations)
            specs += [
                _LegSpec("to_pod", task, False, p.lift_time, False, at_pod),
                _LegSpec("to_station", task, True, p.station_time, False, stations),
                _LegSpec("back_to_pod", task, True, p.release_time, False, at_pod),
            ]
        if tasks and p.return_to_depot:
            specs.append(_LegSpec("to_depot", None, False, 0, True, ((self.depot[a], None),)))
        elif tasks:
            specs[-1] = replace(specs[-1], park=True)
        return specs

    def _rest(self, a: int) -> list[int]:
        """``rest[k]``: collision-free seconds of AGV ``a``'s legs from leg ``k`` on (shortest
        paths to the first destination of each leg, plus dwells); ``rest[len(legs)]`` is 0."""
        seconds, cell = [], self.depot[a]
        for spec in self.specs[a]:
            dest = spec.dests[0][0]
            seconds.append(self.space.distances_to(dest)[cell] + spec.dwell)
            cell = dest
        rest = [0] * (len(seconds) + 1)
        for k in range(len(seconds) - 1, -1, -1):
            rest[k] = rest[k + 1] + seconds[k]
        return rest

    def _projected_finish(self, b: int) -> int:
        """Last committed second of ``b`` plus the collision-free rest of its legs."""
        legs = self.legs[b]
        return (legs[-1].path.end if legs else 0) + self.rest[b][len(legs)]

    def _park_cells(self) -> set[int]:
        """The destinations of the legs that end in parking (every AGV's last leg)."""
        return {specs[-1].dests[0][0] for specs in self.specs if specs}

    def _origin(self, a: int, k: int) -> int:
        return self.depot[a] if k == 0 else self.legs[a][k - 1].path.request.dest

    def _destinations(self, a: int, k: int) -> tuple[tuple[int, str | None], ...]:
        spec = self.specs[a][k]
        if spec.kind == "back_to_pod":
            return ((spec.dests[0][0], self.legs[a][k - 1].station),)
        return spec.dests

    def route(self, a: int, k: int, start: int) -> _Planned | None:
        """A* for leg ``k`` of AGV ``a`` from ``start`` (best workstation if there is a choice).

        Remembered per state of the reservation table (:meth:`_table_state`): the same leg from
        the same second against the same table is the same route. A repeat adds the search
        statistics of the first time again, so the statistics count searches as if run.
        """
        shared = self.table.shared
        key = (a, k, start, self._table_state() if shared else tuple(self.top))
        known = self.routes.get(key)
        stats = self.stats
        if known is not None:
            planned, searches, expansions, backouts, deadlocks = known
            stats["searches"] += searches
            stats["expansions"] += expansions
            stats["backouts"] += backouts
            stats["deadlocks"] += deadlocks
            return planned
        searches, expansions = stats["searches"], stats["expansions"]
        backouts, deadlocks = stats["backouts"], stats["deadlocks"]
        planned = self._route(a, k, start)
        self.routes[key] = (
            planned,
            stats["searches"] - searches,
            stats["expansions"] - expansions,
            stats["backouts"] - backouts,
            stats["deadlocks"] - deadlocks,
        )
        return planned

    def _table_state(self) -> tuple:
        """What the reservation table holds, as a key: every AGV's committed legs (a token per
        sequence of legs, :meth:`_commit`) and the order of the blocks sharing a cell."""
        tokens = tuple(self.top)
        shared = self.table.shared
        if not shared:
            return tokens
        blocks = self.table.blocks
        return tokens, tuple((cell, tuple(blocks[cell])) for cell in sorted(shared))

    def _route(self, a: int, k: int, start: int) -> _Planned | None:
        spec, origin = self.specs[a][k], self._origin(a, k)
        dests = self._destinations(a, k)
        if len(dests) == 1:
            dest, station = dests[0]
            path = self._search(LegRequest(a, origin, dest, start, spec.dwell, spec.park))
            return None if path is None else _Planned(path, station)
        best: tuple[int, _Planned] | None = None
        for dest, station in dests:
            path = self._search(LegRequest(a, origin, dest, start, spec.dwell, spec.park))
            if path is None:
                continue
            score = path.arrival
            if spec.kind == "to_station":
                score += self.space.distances_to(origin)[dest]  # the way back to the pod
            if best is None or score < best[0]:
                best = (score, _Planned(path, station))
        return None if best is None else best[1]

    def _search(self, req: LegRequest) -> LegPath | None:
        limits = self.options.limits
        path = find_path(self.space, self.table, req, limits)
        stats = self.stats
        stats["searches"] += 1
        if path is None:
            return None
        stats["expansions"] += path.stats.expansions
        stats["backouts"] += path.stats.backouts
        if path.stats.deadlock_wait:
            self.stats["deadlocks"] += 1
            wait = path.stats.deadlock_wait
            if self.table.window_free(req.origin, req.start + 1, req.start + wait, req.agv):
                later = LegRequest(
                    req.agv, req.origin, req.dest, req.start + wait, req.dwell, req.park
                )
                retry = find_path(self.space, self.table, later, limits)
                self._count(retry)
                if retry is not None and retry.arrival < path.arrival:
                    path = LegPath(req, [req.origin] * wait + retry.cells, retry.stats)
        return path

    def _count(self, path: LegPath | None) -> None:
        self.stats["searches"] += 1
        if path is not None:
            self.stats["expansions"] += path.stats.expansions
            self.stats["backouts"] += path.stats.backouts

    # ----- committing legs to the reservation table --------------------------------------------
    def _commit(self, planned: _Planned, trial: bool = False) -> None:
        """Reserve a leg; unless on ``trial`` (withdrawn again before the queue moves on), the
        AGV's next leg joins the queue."""
        path, table = planned.path, self.table
        req = path.request
        a = req.agv
        if planned.entries is None:
            planned.entries = table.entries_of(req.start, path.cells + [req.dest] * req.dwell)
        table.reserve_entries(a, planned.entries)
        table.unblock(req.origin, a)
        table.block(req.dest, path.end, a)
        self.legs[a].append(planned)
        chain = self.tokens[a]
        if planned.tokens is None:
            planned.tokens = {}
        token = planned.tokens.get(chain[-1])
        if token is None:
            leg = (chain[-1], planned.station, path.request.start, path.request.dwell, *path.cells)
            token = self.leg_tokens.get(leg)
            if token is None:
                token = self.leg_tokens[leg] = len(self.leg_tokens)
            planned.tokens[chain[-1]] = token
        chain.append(token)
        self.top[a] = token
        self.stats["legs"] += 1
        self.version[a] += 1
        if not trial and len(self.legs[a]) < len(self.specs[a]):
            end = planned.path.end
            heapq.heappush(self.queue, (end - self.lead[a], a, a, self.version[a], end))

    def _withdraw(self, a: int) -> _Planned:
        planned = self.legs[a].pop()
        chain = self.tokens[a]
        chain.pop()
        self.top[a] = chain[-1]
        req, table = planned.path.request, self.table
        assert planned.entries is not None  # set when committed
        table.release_entries(a, planned.entries)
        table.unblock(req.dest, a)
        table.block(req.origin, req.start, a)
        self.stats["legs"] -= 1
        self.version[a] += 1
        return planned

    # ----- conflicts ---------------------------------------------------------------------------
    def _conflict(self, a: int, planned: _Planned, start: int) -> Conflict | None:
        """Other AGVs whose legs in progress block ``a``'s shortest route (None if none)."""
        req, table = planned.path.request, self.table
        cells = [*self.space.shortest_path(req.origin, req.dest), *[req.dest] * req.dwell]
        first: dict[int, tuple[int, int]] = {}
        for i in range(1, len(cells)):
            t = start + i
            other = table.owner(cells[i], t, a)
            if other is None:
                other = table.swap_owner(cells[i - 1], cells[i], t - 1, a)
            if other is None or other in first or not self._in_progress(other, t):
                continue
            first[other] = (t, cells[i])
        if not first:
            return None
        involved = sorted(first, key=lambda b: first[b][0])[: self.options.max_group - 1]
        arrival = {self.ids[a]: min(first[b][0] for b in involved)}
        for b in involved:
            arrival[self.ids[b]] = self._arrival_at(b, first[b][1])
        ids = (self.ids[a], *(self.ids[b] for b in involved))
        k = len(self.legs[a])
        remaining = {self.ids[a]: self.rest[a][k + 1]}
        remaining |= {self.ids[b]: self.rest[b][len(self.legs[b])] for b in involved}
        horizon = max(
            (
                self._projected_finish(c)
                for c in range(len(self.ids))
                if c != a and c not in involved
            ),
            default=0,
        )
        rank = {agv: self.ids.index(agv) for agv in ids}
        return Conflict(ids, arrival, rank, remaining, horizon)

    def _in_progress(self, b: int, t: int) -> bool:
        """Does ``b``'s presence at second ``t`` come from its last (re-plannable) leg?"""
        return bool(self.legs[b]) and t >= self.legs[b][-1].path.start

    def _arrival_at(self, b: int, cell: int) -> int:
        path = self.legs[b][-1].path
        return path.start + path.cells.index(cell) if cell in path.cells else path.arrival

    def _leg_waste(self, planned: _Planned, k: int) -> tuple[int, float]:
        """Seconds and energy lost by leg ``k`` against its shortest path (same destination)."""
        path, p = planned.path, self.params
        req = path.request
        shortest = self.space.distances_to(req.dest)[req.origin]
        seconds = path.arrival - req.start - shortest
        loaded = self.specs[req.agv][k].loaded
        rate = p.energy_loaded if loaded else p.energy_unloaded
        if p.energy_model == "per_second":
            return seconds, rate * seconds
        moves = sum(1 for u, v in zip(path.cells, path.cells[1:], strict=False) if u != v)
        return seconds, rate * (moves - shortest)

    def _try_order(
        self,
        order: tuple[int, ...],
        start: dict[int, int],
        withdrawn: dict[int, _Planned],
    ) -> tuple[OrderCost, list[_Planned]]:
        """Route the involved legs in ``order`` (others' legs already withdrawn), then undo."""
        done: list[_Planned] = []
        energy, seconds = 0.0, 0
        last = len(order) - 1
        for i, m in enumerate(order):
            k = len(self.legs[m])
            planned = self.route(m, k, start[m])
            if planned is None:
                break
            if i < last:  # the last leg is routed against nothing it could change
                self._commit(planned, trial=True)
            done.append(planned)
            lost_s, lost_e = self._leg_waste(planned, k)
            seconds, energy = seconds + lost_s, energy + lost_e
        for planned in reversed(done[: min(len(done), last)]):
            self._withdraw(planned.path.request.agv)
        if len(done) < len(order):
            return OrderCost.infeasible(), []
        ends = {self.ids[p.path.request.agv]: p.path.end for p in done}
        return OrderCost(energy, seconds, ends), done

    def _resolve(self, a: int, planned: _Planned, start: int, conflict: Conflict) -> bool:
        """Apply the rule's order to the conflict; True when ``a``'s leg is committed."""
        self.stats["conflicts"] += 1
        index = {agv: i for i, agv in enumerate(self.ids)}
        others = [index[agv] for agv in conflict.agvs[1:]]
        withdrawn = {b: self._withdraw(b) for b in others}
        starts = {b: withdrawn[b].path.start for b in others} | {a: start}
        tried: dict[tuple[int, ...], tuple[OrderCost, list[_Planned]]] = {}

        def evaluate(order_ids: tuple[str, ...]) -> OrderCost:
            order = tuple(index[x] for x in order_ids)
            if order not in tried:
                tried[order] = self._try_order(order, starts, withdrawn)
            return tried[order][0]

        chosen = tuple(index[x] for x in self.rule(conflict, evaluate))
        cost, plans = tried.get(chosen) or self._try_order(chosen, starts, withdrawn)
        if not plans:  # the chosen order failed: keep the legs as they were
            for b in others:
                self._commit(withdrawn[b])
            self._commit(planned)
            return True
        if chosen[-1] != a or any(
            withdrawn[b].path.cells != p.path.cells
            for b, p in zip(chosen, plans, strict=False)
            if b != a
        ):
            self.stats["reorders"] += 1
        for p in plans:
            self._commit(p)
        return True

    # ----- the run -----------------------------------------------------------------------------
    def result(self) -> PlanResult:
        """Plan every leg, then build the schedule and the per-AGV waste."""
        while self.queue:
            order, _, a, version, start = heapq.heappop(self.queue)
            if version != self.version[a]:
                continue
            k = len(self.legs[a])
            planned = self.route(a, k, start)
            if planned is None:
                if (
                    self._defer(a, order, start, holders_only=True)
                    or self._unpark(a, k, order, start)
                    or self._defer(a, order, start)
                ):
                    continue
                return self._failure(a, k, start)
            self.deferred = 0
            req = planned.path.request
            shortest = self.space.distances_to(req.dest)[req.origin]
            conflict = None
            if planned.path.arrival > start + shortest and self.options.max_group > 1:
                conflict = self._conflict(a, planned, start)
            if conflict is None:
                self._commit(planned)
            else:
                self._resolve(a, planned, start, conflict)
            if self.options.lift_late and self.specs[a][k].kind == "to_station":
                self._lift_later(a)
        return self._success()

    def _lift_later(self, a: int) -> None:
        """Move the waiting of a loaded ``to_station`` leg before the lift, if the AGV still
        reaches the workstation as early: it then waits unloaded (200 J/s, not 500 J/s) on its
        own pod cell, which no other AGV ever enters. Running times do not change."""
        station_leg, pod_leg = self.legs[a][-1], self.legs[a][-2]
        req = station_leg.path.request
        wait = station_leg.path.arrival - req.start - self.space.distances_to(req.dest)[req.origin]
        if wait <= 0:
            return
        self._withdraw(a)
        self._withdraw(a)
        path = pod_leg.path
        for shift in sorted({wait, wait - 1, wait - 2, wait // 2} - {0}, reverse=True):
            if shift <= 0:
                continue
            later = _Planned(
                LegPath(path.request, path.cells + [path.request.dest] * shift, path.stats), None
            )
            self._commit(later)
            moved = self.route(a, len(self.legs[a]), later.path.end)
            if moved is not None and moved.path.arrival <= station_leg.path.arrival:
                self._commit(moved)
                self.stats["lift_later_s"] = self.stats.get("lift_later_s", 0) + shift
                return
            self._withdraw(a)
        self._commit(pod_leg)
        self._commit(station_leg)

    def _unpark(self, a: int, k: int, order: int, start: int) -> bool:
        """Make way when parked or waiting AGVs cut ``a`` off from its destination.

        A breadth-first search from the origin treats other AGVs' blocks on free cells as walls.
        If the destination is cut off, finished AGVs among the walls return later instead (their
        last leg is withdrawn, they wait at their last pod, at most 3 times per AGV), and ``a``
        is planned again after the pending legs of waiting ones. False when nobody is in the way.
        """
        origin = self._origin(a, k)
        dests = {dest for dest, _ in self._destinations(a, k)}
        free, nbrs = self.space.free, self.space.neighbours
        walls = {
            cell: agv
            for cell, entries in self.table.blocks.items()
            for _, agv in entries
            if agv != a and free[cell]
        }
        if not walls:
            return False
        seen, frontier, touched = {origin}, [origin], set()
        while frontier:
            reached = []
            for cell in frontier:
                if cell != origin and not free[cell]:
                    continue
                for n in nbrs[cell]:
                    if n in walls:
                        touched.add(walls[n])
                    elif n not in seen and (free[n] or n in dests):
                        seen.add(n)
                        reached.append(n)
            frontier = reached
        if dests & seen:
            return False  # a way exists: the failure has another cause
        movable = [b for b in touched if self._finished(b) and self.unparked[b] < 3]
        live = {e[2]: e for e in self.queue if e[3] == self.version[e[2]]}
        pending = [live[b] for b in touched if b in live]
        if not movable and not pending:
            return False
        if pending and self.deferred <= 4 * len(self.ids) + len(live):
            self._plan_first(min(pending), a, order, start)
            return True
        if not movable:
            return False
        for b in movable:
            self.unparked[b] += 1
            self.stats["unparked"] = self.stats.get("unparked", 0) + 1
            self._withdraw(b)
        heapq.heappush(self.queue, (order, a, a, self.version[a], start))
        for b in movable:
            leg = self.legs[b][-1].path
            heapq.heappush(
                self.queue, (max(order, leg.end), len(self.ids) + b, b, self.version[b], leg.end)
            )
        return True

    def _finished(self, b: int) -> bool:
        return bool(self.specs[b]) and len(self.legs[b]) == len(self.specs[b])

    def _defer(self, a: int, order: int, start: int, holders_only: bool = False) -> bool:
        """Plan the pending leg of the AGV holding ``a``'s destination first (an AGV waiting at a
        workstation frees it once its next leg is planned), then ``a``'s leg again; without such
        a holder (and not ``holders_only``) retry after the last pending leg. False when nothing
        is pending or deferring keeps failing."""
        live = {e[2]: e for e in self.queue if e[3] == self.version[e[2]]}
        if not live or self.deferred > 4 * len(self.ids) + len(live):
            return False
        k = len(self.legs[a])
        holders = {
            agv
            for dest, _ in self._destinations(a, k)
            for _, agv in self.table.blocks.get(dest, ())
            if agv != a
        }
        pending = [live[b] for b in holders if b in live]
        if not pending and holders_only:
            return False
        if pending:
            self._plan_first(min(pending), a, order, start)
            return True
        self.deferred += 1
        self.stats["deferrals"] = self.stats.get("deferrals", 0) + 1
        nxt = max(live.values())
        heapq.heappush(self.queue, (max(order, nxt[0]), nxt[1] + 1, a, self.version[a], start))
        return True

    def _plan_first(
        self, entry: tuple[int, int, int, int, int], a: int, order: int, start: int
    ) -> None:
        """Plan the pending leg ``entry`` (of the AGV in ``a``'s way) right now, then ``a``'s
        leg again: ``a`` keeps its place in the queue instead of waiting for that leg's turn."""
        self.deferred += 1
        self.stats["deferrals"] = self.stats.get("deferrals", 0) + 1
        _, _, b, version, b_start = entry
        heapq.heappush(self.queue, (order, -1, b, version, b_start))
        heapq.heappush(
            self.queue, (order, len(self.ids) + self.deferred, a, self.version[a], start)
        )

    def _failure(self, a: int, k: int, start: int) -> PlanResult:
        spec = self.specs[a][k]
        origin = self.space.cell(self._origin(a, k))
        what = f"{spec.kind} leg of task {spec.task}" if spec.task else "return to depot"
        message = (
            f"no conflict-free route for AGV {self.ids[a]}: {what} from {list(origin)} at "
            f"t={start} within the search limits (max_delay="
            f"{self.options.limits.max_delay} s, max_expansions="
            f"{self.options.limits.max_expansions}); no schedule written"
        )
        return PlanResult(None, None, False, message, stats=dict(self.stats))

    def _success(self) -> PlanResult:
        routes = [self._agv_route(a) for a in range(len(self.ids))]
        schedule = Schedule(
            self.instance.name,
            routes,
            meta={
                "planner": "matec.heuristics",
                "rule": self.rule.name,
                "scenario": self.scenario.key,
            },
        )
        energies = [route_energy(route, self.instance) for route in routes]
        schedule.objectives = Objectives.from_agvs([r.finish for r in routes], energies)
        bound = scenario_bound(self.instance, self.scenario, self.space.travel)
        wasted_time: dict[str, int] = {}
        wasted_energy: dict[str, float] = {}
        for route, energy, agv_bound in zip(routes, energies, bound.agvs, strict=True):
            wasted_time[route.id] = route.finish - agv_bound.time
            wasted_energy[route.id] = energy - agv_bound.energy
        return PlanResult(
            schedule,
            schedule.objectives,
            True,
            f"planned {sum(map(len, self.legs))} legs with rule {self.rule.name}",
            wasted_time,
            wasted_energy,
            dict(self.stats),
        )

    def _agv_route(self, a: int) -> AGVRoute:
        cell = self.space.cells
        positions = [cell[self.depot[a]]]
        events: list[Event] = []
        for spec, planned in zip(self.specs[a], self.legs[a], strict=True):
            path = planned.path
            positions += [cell[c] for c in path.cells[1:]]
            if spec.kind in EVENT_OF_LEG:
                events.append(
                    Event(
                        path.arrival,
                        EVENT_OF_LEG[spec.kind],
                        spec.task_id,
                        planned.station if spec.kind == "to_station" else None,
                    )
                )
            positions += [cell[path.request.dest]] * path.request.dwell
        return AGVRoute(self.ids[a], self.tasks[a], positions, events)


def route_energy(route: AGVRoute, instance: Instance) -> float:
    """Energy of one route, as :func:`matec.schedule.agv_energy` computes it, in O(events).

    ``agv_energy`` scans every second; this sums the loaded intervals ``[lift end, release end)``
    instead (the tests check both agree on every schedule the planner writes).
    """
    p = instance.parameters
    lifts = {e.task: e.t + p.lift_time for e in route.events if e.kind == "lift"}
    intervals = [
        (lifts[e.task], e.t + p.release_time)
        for e in route.events
        if e.kind == "release" and e.task in lifts
    ]
    if p.energy_model == "per_second":
        loaded = sum(max(0, min(b, route.finish) - max(a, 0)) for a, b in intervals)
        return float(p.energy_loaded * loaded + p.energy_unloaded * (route.finish - loaded))
    total = 0.0
    positions = route.positions
    for s in range(route.finish):
        if positions[s] != positions[s + 1]:
            loaded = any(a <= s < b for a, b in intervals)
            total += p.energy_loaded if loaded else p.energy_unloaded
    return total
