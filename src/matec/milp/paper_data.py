"""The paper model's sets and parameters: per-AGV space-time networks, pruned, and sequences.

:class:`PaperData` holds what the constraints of :mod:`matec.milp.paper` range over: the
locations, the time grid, each AGV's network of arcs ``(lambda, lambda', s, t)`` that a valid route
can use (pruned by windows per phase of the task sequence, or by depot distances only), and the
sequence pairs of the assignment variables.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from matec.errors import MatecInputError
from matec.grid import Cell, CellKind
from matec.instance import Instance
from matec.relaxation.bounds import agv_bound
from matec.scenario import Scenario
from matec.travel import TravelGraph

DEPOT = "I"  # name of the depot node I^a in the sequence variables S[a, ., .]
UNLOADED, LOADED = 0, 1
PRUNE_LEVELS = ("auto", "sequence", "sequences", "depot", "none")

Arc = tuple[Cell, Cell, int, int]  # (lambda, lambda', s, t)


def cell_name(cell: Cell) -> str:
    """The location label used in variable indices: ``"x_y"``."""
    return f"{cell[0]}_{cell[1]}"


@dataclass
class AgvNetwork:
    """The space-time network of one AGV: the arc set ``P`` restricted to what ``a`` may use."""

    agv: str
    depot: Cell
    tasks: tuple[str, ...]  # K_a: the tasks a may serve (its own in fixed mode, all in free mode)
    cells: frozenset[Cell]  # free cells, workstations and the pods of K_a
    deadline: int
    may_idle: bool
    arcs: list[Arc] = field(default_factory=list)
    park: list[tuple[Cell, int]] = field(default_factory=list)
    lift_times: dict[str, list[int]] = field(default_factory=dict)
    release_times: dict[str, list[int]] = field(default_factory=dict)
    station_times: dict[tuple[str, str], list[int]] = field(default_factory=dict)


def _bfs(cells: frozenset[Cell], source: Cell) -> dict[Cell, int]:
    """Step distances inside ``cells``, every cell passable (a lower bound on any walk)."""
    dist = {source: 0}
    queue = deque([source])
    while queue:
        x, y = queue.popleft()
        for nxt in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if nxt in cells and nxt not in dist:
                dist[nxt] = dist[(x, y)] + 1
                queue.append(nxt)
    return dist


def _min_dist(
    dist_from: dict[Cell, dict[Cell, int]],
    sources: Iterable[Cell],
    cell: Cell,
    extra: dict[Cell, float] | None = None,
) -> float:
    """``min over sources q of dist(q, cell) + extra[q]`` (inf when unreachable)."""
    best = float("inf")
    for q in sources:
        d = dist_from[q].get(cell)
        if d is not None:
            best = min(best, d + (extra or {}).get(q, 0))
    return best


class PaperData:
    """Sets and parameters of the model for one instance, scenario (or None) and horizon."""

    def __init__(
        self,
        instance: Instance,
        scenario: Scenario | None,
        horizon: int,
        deadlines: dict[str, int] | None,
        prune: str,
        scenarios: Iterable[Scenario] | None = None,
    ) -> None:
        if horizon < 0:
            raise MatecInputError("horizon", f"must be >= 0, got {horizon}")
        if scenario is not None:
            scenario.check(instance)
        self.instance = instance
        self.scenario = scenario
        self.fixed = scenario is not None
        self.horizon = horizon
        if prune == "auto":
            prune = "sequence" if scenario is not None else "depot"
        if (
            prune not in PRUNE_LEVELS
            or (prune == "sequence" and scenario is None)
            or (prune == "sequences" and scenario is not None)
        ):
            raise MatecInputError(
                "prune",
                f"must be one of {list(PRUNE_LEVELS)} ('sequence' needs a scenario, "
                f"'sequences' is for the free mode), got {prune!r}",
            )
        self.prune = prune
        p = instance.parameters
        self.tau_l, self.tau_w, self.tau_p = p.lift_time, p.station_time, p.release_time
        self.return_to_depot = p.return_to_depot
        grid = instance.grid
        self.travel = TravelGraph(instance)
        self.pod = {k.id: k.pod for k in instance.tasks}
        self.station = {w.id: w.cell for w in instance.workstations}
        self.station_of_cell = {c: w for w, c in self.station.items()}
        self.task_of_cell = {c: k for k, c in self.pod.items()}
        self.tasks = tuple(k.id for k in instance.tasks)
        self.agvs = tuple(a.id for a in instance.agvs)
        if DEPOT in self.tasks:
            raise MatecInputError("tasks", f"task id {DEPOT!r} is reserved for the depot node")
        self.floor = frozenset(grid.cells(CellKind.FREE)) | frozenset(self.station.values())
        deadlines = deadlines or {}
        self.deadline = {a: min(horizon, deadlines.get(a, horizon)) for a in self.agvs}
        self.sequences = self._open_sequences(scenarios) if prune == "sequences" else {}
        self.nets: dict[str, AgvNetwork] = {}
        for agv in instance.agvs:
            if scenario is not None:
                own = scenario.tasks_of(agv.id)
            elif prune == "sequences":
                own = tuple(k for k in self.tasks if any(k in q for q in self.sequences[agv.id]))
            else:
                own = self.tasks
            may_idle = (not own) if scenario is not None else p.allow_idle_agvs
            deadline = self.deadline[agv.id]
            cells = self.floor | frozenset(self.pod[k] for k in own)
            net = AgvNetwork(agv.id, agv.start, tuple(own), cells, deadline, may_idle)
            self._build_network(net)
            self.nets[agv.id] = net

    # -- sequence data -------------------------------------------------------------------------
    def sequence_pairs(self, agv: str) -> list[tuple[str, str]]:
        """Pairs ``(k1, k2)`` over ``K_a + {I}`` for which ``S[a, k1, k2]`` may be 1."""
        net = self.nets[agv]
        if self.fixed:
            seq = (DEPOT, *net.tasks, DEPOT)
            if not net.tasks:
                return [(DEPOT, DEPOT)]
            return [(seq[i], seq[i + 1]) for i in range(len(seq) - 1)]
        if self.prune == "sequences":
            found = {
                pair
                for q in self.sequences[agv]
                for pair in zip((DEPOT, *q), (*q, DEPOT), strict=True)
            }
            return sorted(found)
        nodes = (DEPOT, *net.tasks)
        pairs = [(k1, k2) for k1 in nodes for k2 in nodes if k1 != k2]
        if net.may_idle:
            pairs.append((DEPOT, DEPOT))
        return pairs

    def _open_sequences(
        self, scenarios: Iterable[Scenario] | None
    ) -> dict[str, set[tuple[str, ...]]]:
        """Per AGV the task sequences it has in some scenario (of ``scenarios``, None: every
        scenario of the instance) whose every sequence fits its AGV's deadline by collision-free
        distances (the free mode's ``"sequences"`` pruning; an idle AGV's sequence is ``()``)."""
        from matec.relaxation.enumerate import enumerate_scenarios

        out: dict[str, set[tuple[str, ...]]] = {a: set() for a in self.agvs}
        fits: dict[tuple[str, tuple[str, ...]], bool] = {}
        if scenarios is None:
            scenarios = enumerate_scenarios(self.instance, method="direct")
        for scenario in scenarios:
            items = list(scenario.items())
            for a, q in items:
                if (a, q) not in fits:
                    fits[(a, q)] = self._sequence_fits(a, q)
            if all(fits[item] for item in items):
                for a, q in items:
                    out[a].add(q)
        return out

    def _sequence_fits(self, agv: str, tasks: tuple[str, ...]) -> bool:
        """True when every service of ``tasks`` has an earliest start no later than its latest
        one at the AGV's deadline (collision-free distances: a necessary condition)."""
        if not tasks:
            return True
        net = self._sequence_net(agv, tasks)
        return all(lo <= hi for lo, hi in self._event_bounds(net).values())

    def _sequence_net(self, agv: str, tasks: tuple[str, ...]) -> AgvNetwork:
        """An arc-less network of ``agv`` serving ``tasks`` (for the per-sequence windows)."""
        start = self.instance.agv(agv).start
        cells = self.floor | frozenset(self.pod[k] for k in tasks)
        return AgvNetwork(agv, start, tasks, cells, self.deadline[agv], not tasks)

    def pod_distance(self, k1: str, k2: str) -> int:
        """Shortest walk between two pods under the movement rule."""
        return self.travel.distance(self.pod[k1], self.pod[k2])

    def station_distance(self, k: str) -> int:
        """Distance from pod(k) to its nearest workstation."""
        return min(self.travel.distance(self.pod[k], c) for c in self.station.values())

    # -- the network -----------------------------------------------------------------------------
    def _finish_lower_bound(self, net: AgvNetwork) -> int:
        """A valid lower bound on the finish time (relaxation bound; 0 if it may be idle)."""
        if self.prune == "none" or net.may_idle:
            return 0
        if self.fixed:
            return agv_bound(self.travel, net.agv, net.tasks).time
        if self.prune == "sequences":
            return min(
                (agv_bound(self.travel, net.agv, q).time for q in self.sequences[net.agv] if q),
                default=0,
            )
        return min(agv_bound(self.travel, net.agv, (k,)).time for k in net.tasks)

    def _build_network(self, net: AgvNetwork) -> None:
        """Arcs, parking states and service start times that can be part of a valid route."""
        T, D = self.horizon, net.deadline
        pods = [self.pod[k] for k in net.tasks]
        if not net.tasks and net.may_idle:
            windows: dict[int, list[tuple[Any, Any]]] = {UNLOADED: [], LOADED: []}
        elif self.prune == "sequence":
            windows = self._sequence_windows(net)
        elif self.prune == "sequences":
            windows = self._union_windows(net.agv)
        elif self.prune == "depot":
            windows = self._depot_windows(net)
        else:
            windows = {s: [(lambda _c: 0, lambda _c: D - 1)] for s in (UNLOADED, LOADED)}
        for c in sorted(net.cells):
            x, y = c
            for c2 in ((x, y), (x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
                if c2 not in net.cells:
                    continue
                for s in (UNLOADED, LOADED):
                    if s == UNLOADED and self.station_of_cell.keys() & {c, c2}:
                        continue  # unloaded AGVs never visit workstations
                    times: set[int] = set()
                    for lo, hi in windows[s]:
                        first, last = lo(c), min(hi(c2), T - 1)
                        if first <= last:
                            times.update(range(max(0, int(first)), int(last) + 1))
                    net.arcs += [(c, c2, s, t) for t in sorted(times)]
        end_cells = [net.depot] if self.return_to_depot or net.may_idle else []
        if not self.return_to_depot:
            end_cells += pods
        first = self._finish_lower_bound(net)
        for c in end_cells:
            net.park += [(c, t) for t in range(first, T + 1)]
        waits = {(c, s, t) for (c, c2, s, t) in net.arcs if c == c2}
        event_windows = self._event_windows(net)

        def starts(cell: Cell, s: int, length: int, key: tuple[str, ...]) -> list[int]:
            times = {
                t
                for lo, hi in event_windows.get(key, [(0, T)])
                for t in range(max(0, lo), min(T, hi) + 1)
            }
            return [
                t
                for t in sorted(times)
                if all((cell, s, t2) in waits for t2 in range(t, t + length))
            ]

        for k in net.tasks:
            net.lift_times[k] = starts(self.pod[k], UNLOADED, self.tau_l, ("lift", k))
            net.release_times[k] = starts(self.pod[k], LOADED, self.tau_p, ("release", k))
            for w, wc in self.station.items():
                net.station_times[(k, w)] = starts(wc, LOADED, self.tau_w, ("station", k, w))

    def _depot_windows(self, net: AgvNetwork) -> dict[int, list[tuple[Any, Any]]]:
        """Per status: an arc c -> c2 at t needs ``t >= early(c)`` and ``t <= late(c2)``, from the
        distances to the depot and the AGV's pods only (valid in both modes)."""
        D = net.deadline
        pods = [self.pod[k] for k in net.tasks]
        dist_from = {c: _bfs(net.cells, c) for c in (net.depot, *pods)}
        inf = float("inf")
        early0 = {c: dist_from[net.depot].get(c, inf) for c in net.cells}
        lift_end = {q: dist_from[net.depot].get(q, inf) + self.tau_l for q in pods}
        early1 = {c: _min_dist(dist_from, pods, c, lift_end) for c in net.cells}
        tail = {
            q: (dist_from[q].get(net.depot, inf) if self.return_to_depot else 0) + self.tau_p
            for q in pods
        }
        ends = [net.depot] if self.return_to_depot else pods
        if net.may_idle and not self.return_to_depot:
            ends = [net.depot, *pods]
        rest0 = {c: _min_dist(dist_from, ends, c) for c in net.cells}
        # a loaded AGV at its pod may be at the very end of the release dwell
        rest1 = {
            c: min(_min_dist(dist_from, pods, c, tail), tail.get(c, inf) - self.tau_p)
            for c in net.cells
        }
        return {
            UNLOADED: [(early0.__getitem__, lambda c: D - 1 - rest0[c])],
            LOADED: [(early1.__getitem__, lambda c: D - 1 - rest1[c])],
        }

    def _event_bounds(self, net: AgvNetwork) -> dict[tuple[str, ...], tuple[int, int]]:
        """Earliest and latest start of every service of a fixed sequence (collision-free
        distances forward from t = 0 and backward from the deadline); station keys carry the
        workstation: ``("station", k, w)``."""
        d = self.travel.distance
        early: dict[tuple[str, ...], int] = {}
        late: dict[tuple[str, ...], int] = {}
        t, here = 0, net.depot
        for k in net.tasks:
            pod = self.pod[k]
            early[("lift", k)] = t = t + d(here, pod)
            for w, wc in self.station.items():
                early[("station", k, w)] = t + self.tau_l + d(pod, wc)
            t = min(
                early[("station", k, w)] + self.tau_w + d(wc, pod) for w, wc in self.station.items()
            )
            early[("release", k)] = t
            t, here = t + self.tau_p, pod
        t = net.deadline - (d(here, net.depot) if self.return_to_depot and net.tasks else 0)
        nxt = None
        for k in reversed(net.tasks):
            pod = self.pod[k]
            if nxt is not None:
                t -= d(pod, self.pod[nxt])
            late[("release", k)] = t = t - self.tau_p
            for w, wc in self.station.items():
                late[("station", k, w)] = t - d(wc, pod) - self.tau_w
            t = (
                max(late[("station", k, w)] - d(self.pod[k], wc) for w, wc in self.station.items())
                - self.tau_l
            )
            late[("lift", k)] = t
            nxt = k
        return {key: (early[key], late[key]) for key in early}

    def _event_windows(self, net: AgvNetwork) -> dict[tuple[str, ...], list[tuple[int, int]]]:
        """Per service key the windows its start lies in (missing key: anywhere): the fixed
        sequence's bounds, or (``"sequences"``) one window per open sequence serving it."""
        if self.prune == "sequence":
            return {key: [b] for key, b in self._event_bounds(net).items()}
        if self.prune != "sequences":
            return {}
        out: dict[tuple[str, ...], list[tuple[int, int]]] = {}
        for k in net.tasks:  # a task no open sequence serves has no start at all
            out[("lift", k)], out[("release", k)] = [], []
            for w in self.station:
                out[("station", k, w)] = []
        for q in sorted(self.sequences[net.agv]):
            for key, b in self._event_bounds(self._sequence_net(net.agv, q)).items():
                out[key].append(b)
        return out

    def _union_windows(self, agv: str) -> dict[int, list[tuple[Any, Any]]]:
        """The windows of every open sequence of ``agv`` together (``"sequences"``)."""
        windows: dict[int, list[tuple[Any, Any]]] = {UNLOADED: [], LOADED: []}
        for q in sorted(self.sequences[agv]):
            if q:
                for s, ws in self._sequence_windows(self._sequence_net(agv, q)).items():
                    windows[s] += ws
        return windows

    def _sequence_windows(self, net: AgvNetwork) -> dict[int, list[tuple[Any, Any]]]:
        """Per status, one window per leg of the fixed sequence (PROBLEM.md's legs, one pair of
        station legs per workstation) and one per service dwell (waits at its cell only).

        An arc ``c -> c2`` in second ``t`` belongs to a leg from ``origin`` (left no earlier than
        ``lo``) to ``target`` (reached by ``hi``) if ``t >= lo + d(origin, c)`` and
        ``t + 1 + d(c2, target) <= hi``, with distances inside the leg's cells.
        """
        b = self._event_bounds(net)
        walk = self.floor - frozenset(self.station.values())
        legs: list[tuple[int, Cell, int, Cell, int, frozenset[Cell]]] = []
        dwells: list[tuple[int, Cell, int, int]] = []  # status, cell, first, last second
        origin, start = net.depot, 0
        for k in net.tasks:
            pod = self.pod[k]
            (lift_lo, lift_hi), (rel_lo, rel_hi) = b[("lift", k)], b[("release", k)]
            legs.append((UNLOADED, origin, start, pod, lift_hi, walk | {origin, pod}))
            dwells.append((UNLOADED, pod, lift_lo, lift_hi + self.tau_l - 1))
            for w, wc in self.station.items():
                st_lo, st_hi = b[("station", k, w)]
                legs.append((LOADED, pod, lift_lo + self.tau_l, wc, st_hi, walk | {pod, wc}))
                dwells.append((LOADED, wc, st_lo, st_hi + self.tau_w - 1))
                legs.append((LOADED, wc, st_lo + self.tau_w, pod, rel_hi, walk | {pod, wc}))
            dwells.append((LOADED, pod, rel_lo, rel_hi + self.tau_p - 1))
            origin, start = pod, rel_lo + self.tau_p
        if self.return_to_depot and net.tasks:
            legs.append((UNLOADED, origin, start, net.depot, net.deadline, walk | {origin}))
        windows: dict[int, list[tuple[Any, Any]]] = {UNLOADED: [], LOADED: []}
        inf = float("inf")
        for s, frm, lo, to, hi, cells in legs:
            d_from, d_to = _bfs(cells, frm), _bfs(cells, to)
            windows[s].append(
                (
                    lambda c, d_from=d_from, lo=lo: lo + d_from.get(c, inf),
                    lambda c, d_to=d_to, hi=hi: hi - 1 - d_to.get(c, inf),
                )
            )
        for s, cell, first, last in dwells:
            windows[s].append(
                (
                    lambda c, cell=cell, first=first: first if c == cell else inf,
                    lambda c, cell=cell, last=last: last if c == cell else -inf,
                )
            )
        return windows
