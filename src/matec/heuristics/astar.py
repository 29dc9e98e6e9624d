"""Modified space-time A* for one leg (the paper's Algorithms 2 and 3).

Nodes are ``(cell, t)``; ``g = t - start``; ``h`` is the exact shortest-path distance to the
destination (:meth:`matec.travel.TravelGraph.distances_from`, admissible and consistent) or the
Manhattan distance. Successors are the four moves and waiting; a successor that collides with the
reservation table (vertex or swap conflict, a parked or waiting AGV) is not expanded.

In-aisle rule (Algorithm 3, "Collision Resolve"): when the forward move inside a 1-wide aisle
meets an *oncoming* AGV, the searching AGV backs out along the way it came (its ``camefrom``
chain) until it is out of the aisle or the oncoming AGV no longer follows; the back-out node is
added at ``time of the collision + added_time`` (= the chain node's own time + 2 x added_time).
If the retreat runs into a third AGV, that is the paper's deadlock; the search records the wait
``2 x added_time`` so that the caller can replan after waiting and keep the faster route.
Every back-out step is checked against the reservation table, so routes stay conflict-free.
See docs/heuristics.md for how Algorithms 2-3 are read.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from matec.aisles import find_aisles
from matec.errors import MatecInputError
from matec.grid import UNREACHABLE, Cell
from matec.heuristics.reservation import ReservationTable
from matec.instance import Instance, Workstation
from matec.travel import TravelGraph

HEURISTICS = ("exact", "manhattan")


class Space:
    """Integer-indexed cells of one instance: neighbours, aisles, distance maps (cached)."""

    def __init__(self, instance: Instance) -> None:
        grid = self._grid = instance.grid
        self.width, self.height = grid.width, grid.height
        self.n_cells = self.width * self.height
        self.cells: tuple[Cell, ...] = tuple(
            (i % self.width, i // self.width) for i in range(self.n_cells)
        )
        self.travel: TravelGraph = _SpaceTravelGraph(instance, self)
        self.free = grid.free_flat
        self.neighbours = grid.neighbour_table
        self.aisle = [-1] * self.n_cells
        for number, aisle in enumerate(find_aisles(grid)):
            for cell in aisle.cells:
                self.aisle[self.index(cell)] = number
        self._dist: dict[int, list[int]] = {}
        self._downhill: dict[int, list[tuple[int, ...]]] = {}
        self._shortest: dict[tuple[int, int], tuple[int, ...]] = {}
        self.steps: list[tuple[tuple[int, int], ...]] = [
            tuple((v, int(v != c)) for v in (c, *self.neighbours[c]) if v == c or self.free[v])
            for c in range(self.n_cells)
        ]
        self._entered: dict[tuple[int, ...], list[tuple[tuple[int, int], ...]]] = {}
        self.ascending = [tuple(sorted(n)) for n in self.neighbours]
        self.lane = [
            tuple(
                v
                for v in self.neighbours[c]
                if self.aisle[c] >= 0 and self.aisle[v] == self.aisle[c]
            )
            for c in range(self.n_cells)
        ]

    def index(self, cell: Cell) -> int:
        """Integer index of ``(x, y)``."""
        return cell[1] * self.width + cell[0]

    def cell(self, index: int) -> Cell:
        """``(x, y)`` of an integer index."""
        return (index % self.width, index // self.width)

    def distances_to(self, dest: int) -> list[int]:
        """Exact movement-rule distances of every cell to ``dest`` (-1: unreachable)."""
        dist = self._dist.get(dest)
        if dist is None:
            dist = self._grid.distances_flat(self.cell(dest))
            self._dist[dest] = dist
        return dist

    def downhill(self, dest: int) -> list[tuple[int, ...]]:
        """Per cell, the neighbours one step closer to ``dest`` that a leg to ``dest`` may enter
        (free floor or ``dest`` itself), lowest index first (cached)."""
        down = self._downhill.get(dest)
        if down is None:
            dist, free = self.distances_to(dest), self.free
            down = self._downhill[dest] = [
                tuple(
                    v
                    for v in self.ascending[c]
                    if dist[v] == dist[c] - 1 and (free[v] or v == dest)
                )
                for c in range(self.n_cells)
            ]
        return down

    def shortest_path(self, origin: int, dest: int) -> tuple[int, ...]:
        """The cells of one shortest path (each step to the first neighbour one step closer, in
        neighbour order), origin and destination included (cached)."""
        path = self._shortest.get((origin, dest))
        if path is None:
            dist, nbrs, free = self.distances_to(dest), self.neighbours, self.free
            cells = [origin]
            while cells[-1] != dest:
                here = cells[-1]
                cells.append(
                    next(
                        n
                        for n in nbrs[here]
                        if dist[n] == dist[here] - 1 and (free[n] or n == dest)
                    )
                )
            path = self._shortest[(origin, dest)] = tuple(cells)
        return path

    def successors(self, *entrances: int) -> list[tuple[tuple[int, int], ...]]:
        """Per cell, ``(cell, 1 for a move / 0 for the wait)`` of every successor a leg may take:
        the wait first, then the neighbours that are free floor or one of ``entrances``."""
        succ = self._entered.get(entrances)
        if succ is not None:
            return succ
        if len(self._entered) >= 1024:
            self._entered.clear()
        if all(self.free[cell] for cell in entrances):
            succ = self._entered[entrances] = self.steps
            return succ
        succ = self._entered[entrances] = list(self.steps)
        free, nbrs = self.free, self.neighbours
        for cell in entrances:
            if free[cell]:
                continue
            for n in nbrs[cell]:
                succ[n] = tuple(
                    (v, int(v != n)) for v in (n, *nbrs[n]) if v == n or free[v] or v in entrances
                )
        return succ

    def manhattan_to(self, dest: int) -> list[int]:
        """Manhattan distances to ``dest``, -1 where the exact map says unreachable."""
        dx, dy = self.cell(dest)
        exact = self.distances_to(dest)
        return [
            -1 if exact[i] < 0 else abs(i % self.width - dx) + abs(i // self.width - dy)
            for i in range(self.n_cells)
        ]


class _SpaceTravelGraph(TravelGraph):
    """The instance's travel graph, answering from the space's cached maps (one BFS per cell)."""

    def __init__(self, instance: Instance, space: Space) -> None:
        super().__init__(instance)
        self._space = space
        self._nearest: dict[Cell, Workstation] = {}

    def nearest_workstation(self, pod: Cell) -> Workstation:
        """The workstation with the shortest round trip from the pod (remembered per pod)."""
        station = self._nearest.get(pod)
        if station is None:
            station = self._nearest[pod] = super().nearest_workstation(pod)
        return station

    def distances_from(self, cell: Cell) -> np.ndarray:
        """Distance array ``[y, x]`` from a cell (same values as the grid's BFS)."""
        space = self._space
        flat = space.distances_to(space.index(cell))
        return np.asarray(flat, dtype=np.int64).reshape(space.height, space.width)

    def distance(self, a: Cell, b: Cell) -> int:
        """Shortest number of moves from ``a`` to ``b`` (raises if unreachable)."""
        space = self._space
        d = space.distances_to(space.index(a))[space.index(b)]
        if d == UNREACHABLE:
            raise MatecInputError("instance", f"cell {list(b)} is unreachable from {list(a)}")
        return d


class LegRequest(NamedTuple):
    """One leg to route: ``agv`` leaves ``origin`` at ``start`` and dwells ``dwell`` s at ``dest``.

    ``park``: the AGV stays at ``dest`` for ever after arriving (end of its route).
    """

    agv: int
    origin: int
    dest: int
    start: int
    dwell: int
    park: bool = False


@dataclass(frozen=True)
class SearchLimits:
    """When the search gives up: seconds of delay beyond the shortest path, node expansions."""

    max_delay: int = 400
    max_expansions: int = 60_000
    heuristic: str = "exact"
    aisle_rule: bool = True


@dataclass
class SearchStats:
    """What one search did."""

    expansions: int = 0
    backouts: int = 0
    deadlock_wait: int = 0  # 2 x added_time of the deepest deadlock met (0: none)


@dataclass
class LegPath:
    """A routed leg: ``cells[i]`` is the AGV's cell at second ``start + i``."""

    request: LegRequest
    cells: list[int]
    stats: SearchStats = field(default_factory=SearchStats)

    @property
    def start(self) -> int:
        """Second the AGV leaves (is still at) the origin."""
        return self.request.start

    @property
    def arrival(self) -> int:
        """Second the AGV reaches the destination."""
        return self.request.start + len(self.cells) - 1

    @property
    def end(self) -> int:
        """Last second of the dwell at the destination."""
        return self.arrival + self.request.dwell


def _goal_ok(table: ReservationTable, req: LegRequest, t: int) -> bool:
    if req.dwell and not table.window_free(req.dest, t + 1, t + req.dwell, req.agv):
        return False
    return not req.park or table.free_from(req.dest, t, req.agv)


def _latest_arrival(table: ReservationTable, req: LegRequest) -> int:
    """Last arrival second whose dwell ends before another AGV's open-ended block at ``dest``."""
    entries = table.blocks.get(req.dest)
    if not entries:
        return 2**62 - req.dwell - 1
    starts = [s for s, agv in entries if agv != req.agv]
    return min(starts, default=2**62) - req.dwell - 1


def _earliest_park(table: ReservationTable, req: LegRequest) -> int | None:
    """First second from which ``dest`` is free for ever (None: never, another AGV parks there)."""
    if any(agv != req.agv for _, agv in table.blocks.get(req.dest, ())):
        return None
    return table.last_visit(req.dest, req.agv) + 1


def find_path(
    space: Space, table: ReservationTable, req: LegRequest, limits: SearchLimits | None = None
) -> LegPath | None:
    """Earliest-arrival conflict-free route of one leg, or None within the limits."""
    limits = limits or SearchLimits()
    me, origin, dest, t0 = req.agv, req.origin, req.dest, req.start
    h = space.distances_to(dest) if limits.heuristic == "exact" else space.manhattan_to(dest)
    if h[origin] < 0:
        return None
    # Arrival window at the destination: a lower bound ``not_before`` (earliest free dwell, or
    # free for ever when parking) sharpens h to max(h, not_before - t), still consistent.
    not_before = table.earliest_window(dest, t0 + h[origin], req.dwell, me)
    if req.park:
        earliest = _earliest_park(table, req)
        if earliest is None:
            return None
        not_before = max(not_before, earliest)
    latest = _latest_arrival(table, req)
    if not_before > latest:
        return None  # the destination is taken for good before the AGV can get there
    max_t = min(max(t0 + h[origin], not_before) + limits.max_delay, latest)
    if (
        limits.heuristic == "exact"
        and not_before == t0 + h[origin]
        and h[origin] <= limits.max_expansions
    ):
        cells = _descend(space, table, req, h, limits.aisle_rule)
        if cells is not None:
            return LegPath(req, cells, SearchStats(expansions=len(cells) - 1))
    return _search(space, table, req, h, not_before, max_t, limits)


def _search(
    space: Space,
    table: ReservationTable,
    req: LegRequest,
    h: list[int],
    not_before: int,
    max_t: int,
    limits: SearchLimits,
) -> LegPath | None:
    """The full space-time A* of :func:`find_path` (arrivals at ``dest`` from ``not_before``)."""
    nc = space.n_cells
    me, origin, dest, t0 = req.agv, req.origin, req.dest, req.start
    aisle = space.aisle
    timed, blocks = table.timed, table.blocks
    stats = SearchStats()
    # keys (f + ST, moves + h, -t, node), packed into one integer (see _HeapCode): same order
    # as f, then fewest moves (wait rather than wander), then latest, then lowest node; a node
    # (cell, t) is known by its code's last part, ``(top - t) * nc + cell`` (_HeapCode.node)
    code = _HeapCode(nc, max_t)
    heap = [code.pack(max(t0 + h[origin], not_before), h[origin], t0, origin)]
    moves_span, top, nodes = code.moves_span, code.span - 1, code.span * nc
    start_key = code.node(t0, origin)
    parent: dict[int, int] = {start_key: -1}
    # fewest moves to a node (tie-break: wait rather than wander); ``-1 - moves`` once expanded
    moves: dict[int, int] = {start_key: 0}
    macro: dict[int, list[int]] = {}

    succ = space.successors(dest, origin)
    pop, push = heapq.heappop, heapq.heappush
    moves_get, timed_get = moves.get, timed.get
    aisle_rule, max_expansions = limits.aisle_rule, limits.max_expansions
    expansions = 0
    while heap:
        key = pop(heap) % nodes
        late, c = divmod(key, nc)
        here_moves = moves[key]
        if here_moves < 0:
            continue  # expanded already
        moves[key] = -1 - here_moves
        t = top - late
        if c == dest and t >= not_before and _goal_ok(table, req, t):
            stats.expansions = expansions
            return LegPath(req, _reconstruct(parent, macro, key, nc), stats)
        expansions += 1
        if expansions > max_expansions:
            return None
        nt = t + 1
        if nt > max_t:
            continue
        base = nt * nc
        node_base = key - c - nc  # the node of (cell 0, nt)
        # the AGV at ``c`` next second: it swaps with us if it is at ``v`` now
        swapper = timed.get(base + c)
        if swapper == me:
            swapper = None
        for v, step in succ[c]:
            hv = h[v]
            if hv < 0:
                continue
            nkey = node_base + v
            n_moves = here_moves + step
            known = moves_get(nkey)
            if known is not None and known <= n_moves:
                continue  # reached as cheaply already, or expanded
            other = timed_get(base + v)
            if other is None or other == me:
                other = None
                if v in blocks:
                    for s, agv in blocks[v]:
                        if agv != me and nt >= s:
                            other = agv
                            break
                if other is None:
                    if swapper is None or not step or timed_get(base - nc + v) != swapper:
                        parent[nkey] = key
                        moves[nkey] = n_moves
                        if macro:
                            macro.pop(nkey, None)  # reached better by a plain step than a back-out
                        f = nt + hv
                        if f < not_before:
                            f = not_before
                        push(heap, (f * moves_span + n_moves + hv) * nodes + nkey)
                        continue
                    other = swapper
            if (
                aisle_rule
                and step
                and aisle[c] >= 0
                and aisle[v] == aisle[c]
                and _oncoming(timed, nc, other, c, v, t)
            ):
                _back_out(
                    space,
                    table,
                    req,
                    parent,
                    moves,
                    macro,
                    heap,
                    stats,
                    key,
                    here_moves,
                    other,
                    h,
                    not_before,
                    code,
                )
    return None


def _blocker(table: ReservationTable, nc: int, me: int, c: int, v: int, t: int) -> int | None:
    """The AGV that keeps ``me`` from stepping ``c -> v`` during ``t -> t+1`` (None: nobody).

    The same test, in the same order, as the successor check of :func:`find_path`.
    """
    timed = table.timed
    nt = t + 1
    other = timed.get(nt * nc + v)
    if other == me:
        other = None
    if other is None and v in table.blocks:
        for s, agv in table.blocks[v]:
            if agv != me and nt >= s:
                return agv
    if other is None and v != c:
        mover = timed.get(t * nc + v)
        if mover is not None and mover != me and timed.get(nt * nc + c) == mover:
            return mover
    return other


def _descend(
    space: Space, table: ReservationTable, req: LegRequest, h: list[int], aisle_rule: bool
) -> list[int] | None:
    """The route :func:`find_path` finds when it never has to wait or detour, or None.

    With the exact heuristic and no wait forced at the destination, the A* pops the deepest
    shortest-path node first, the lowest cell index among equals: it walks down the distance map,
    each second to the lowest-index free neighbour one step closer. This follows that walk and
    gives up (None: run the full search) as soon as the A* would do anything else: no free step
    down, an in-aisle back-out, or a destination not free for the dwell on arrival.
    """
    nc, me, dest, origin = space.n_cells, req.agv, req.dest, req.origin
    timed, blocks = table.timed, table.blocks
    free, lane, down = space.free, space.lane, space.downhill(dest)
    c, t = origin, req.start
    cells = [c]
    while c != dest:
        nt = t + 1
        base = nt * nc
        # another AGV at ``c`` next second: it swaps with us if it is where we step to now
        swapper = timed.get(base + c)
        if swapper == me:
            swapper = None
        # an oncoming AGV in the aisle (see _oncoming) is at ``c`` one or two seconds from now
        if aisle_rule and lane[c] and (swapper is not None or timed.get(base + nc + c, me) != me):
            for v in lane[c]:
                if h[v] < 0 or not (free[v] or v in (dest, origin)):
                    continue
                other = _blocker(table, nc, me, c, v, t)
                if other is not None and _oncoming(timed, nc, other, c, v, t):
                    return None  # the A* would add a back-out node
        for v in down[c]:
            other = timed.get(base + v)
            if other is not None and other != me:
                continue
            if v in blocks and any(agv != me and nt >= s for s, agv in blocks[v]):
                continue
            if swapper is None or timed.get(base - nc + v) != swapper:
                break
        else:
            return None
        cells.append(v)
        c, t = v, nt
    return cells if _goal_ok(table, req, t) else None


class _HeapCode:
    """The A*'s priority ``(f, moves + h, -t, t * n_cells + cell)`` as one integer, same order.

    ``t`` stays below ``span`` (a back-out node lies at most ``t - start + 1`` seconds after an
    expanded node, and expanded nodes lie before ``max_t``), ``moves + h`` below ``moves_span``
    and ``cell`` below ``n_cells``, so comparing codes compares the tuples.
    """

    def __init__(self, n_cells: int, max_t: int) -> None:
        self.n_cells = n_cells
        self.span = 2 * max_t + 4
        self.moves_span = self.span + n_cells + 1

    def node(self, t: int, cell: int) -> int:
        """The last part of a code, which tells the node ``(cell, t)``."""
        return (self.span - 1 - t) * self.n_cells + cell

    def pack(self, f: int, moves_h: int, t: int, cell: int) -> int:
        """The code of a node ``(cell, t)`` with priority ``f`` and ``moves + h``."""
        late = self.span - 1 - t
        return ((f * self.moves_span + moves_h) * self.span + late) * self.n_cells + cell


def _oncoming(timed: dict[int, int], nc: int, other: int, c: int, v: int, t: int) -> bool:
    """Is ``other`` (in the way at ``v``) heading towards ``c`` — a head-on meeting in the aisle?"""
    if timed.get(t * nc + v) == other and timed.get((t + 1) * nc + c) == other:
        return True  # swap
    return timed.get((t + 1) * nc + v) == other and timed.get((t + 2) * nc + c) == other


def _back_out(
    space: Space,
    table: ReservationTable,
    req: LegRequest,
    parent: dict[int, int],
    moves: dict[int, int],
    macro: dict[int, list[int]],
    heap: list,
    stats: SearchStats,
    key: int,
    key_moves: int,
    oncoming: int,
    h: list[int],
    not_before: int,
    code: _HeapCode,
) -> None:
    """Algorithm 3: retreat along ``camefrom`` while ``oncoming`` pushes; add the back-out node."""
    nc, aisle, me = space.n_cells, space.aisle, req.agv
    top = code.span - 1
    late, here = divmod(key, nc)
    t = top - late
    lane = aisle[here]
    chain_key = key
    steps: list[int] = []
    added_time = 0
    while True:
        previous = parent.get(chain_key, -1)
        if previous < 0:
            return  # back at the leg's start: nothing left to retreat along
        added_time += 1
        back = previous % nc
        when = t + added_time
        other = table.owner(back, when, me)
        if other is None and back != here:
            other = table.swap_owner(here, back, when - 1, me)
        if other is not None:
            if other != oncoming:  # a second AGV behind: deadlock, wait and replan instead
                stats.deadlock_wait = max(stats.deadlock_wait, 2 * added_time)
            return
        steps.append(code.node(when, back))
        if aisle[back] != lane or table.owner(back, when + 1, me) != oncoming:
            break  # out of the aisle, or the oncoming AGV no longer pushes: resolved
        chain_key, here = previous, back
    node = steps[-1]
    if node in parent:
        return
    parent[node] = key
    moves[node] = key_moves + len(steps)
    macro[node] = steps[:-1]
    stats.backouts += 1
    hv = h[node % nc]
    heapq.heappush(heap, code.pack(max(when + hv, not_before), moves[node] + hv, when, node % nc))


def _reconstruct(
    parent: dict[int, int], macro: dict[int, list[int]], key: int, nc: int
) -> list[int]:
    cells: list[int] = []
    append = cells.append
    if not macro:  # no back-outs: plain parent links
        while key >= 0:
            append(key % nc)
            key = parent[key]
        cells.reverse()
        return cells
    while key >= 0:
        append(key % nc)
        for step in reversed(macro.get(key, ())):
            append(step % nc)
        key = parent[key]
    cells.reverse()
    return cells
