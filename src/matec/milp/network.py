"""Per-AGV time-expanded networks layered by leg, pruned by reachability (no Pyomo here).

For one AGV and its task sequence the route is a chain of *layers*, one per leg (PROBLEM.md,
:mod:`matec.travel`): ``to_pod(k)`` -> lift dwell -> ``to_station(k, w)`` -> station dwell ->
``back_to_pod(k, w)`` -> release dwell -> ... -> ``to_depot`` (or an ``end`` layer that is just the
last pod, without return_to_depot). The station legs exist once per workstation ``w`` (parallel
sub-layers), so the choice of workstation is free per task and exact: the validator only allows the
chosen workstation during its two legs, which is what a sub-layer's cell set says.

A layer's cells are the free cells plus its origin and destination (the service cells of the leg);
static blocks (depots of idle AGVs, occupied for the whole schedule) are removed. A node is
``(layer, cell, t)``; it exists only when ``t`` lies in the cell's window
``[entry_earliest + d(origin, cell), exit_latest - d(cell, destination)]`` computed from the
AGV's start at ``t = 0`` and its deadline (latest finish). Arcs: wait, move (one step to a
neighbour in the layer), dwell (the service at the destination, into the next layer), finish
(only from the last layer's end cell; the AGV then stays parked there until the horizon).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from matec.grid import STEPS, Cell, CellKind
from matec.instance import Instance

WAIT, MOVE, DWELL, FINISH = 0, 1, 2, 3
EVENT_OF_LAYER = {"to_pod": "lift", "to_station": "station", "back_to_pod": "release"}


@dataclass(frozen=True)
class Layer:
    """One leg of the route: where it runs, its load status and the dwell that ends it."""

    kind: str  # to_pod | to_station | back_to_pod | to_depot | end
    task: str | None
    station: str | None
    origin: Cell
    destination: Cell
    loaded: bool
    dwell: int  # service seconds at the destination before the successors (0: to_depot, end)
    successors: tuple[int, ...] = ()  # layer indices entered after the dwell; () = finish here


@dataclass(slots=True)
class Arc:
    """One arc of an AGV's network."""

    tail: int
    head: int  # node id, or -1 for a finish arc
    kind: int  # WAIT | MOVE | DWELL | FINISH
    cell: Cell  # cell at t
    to: Cell  # cell at t + duration
    t: int
    duration: int
    energy: float
    event: tuple[str, str, str | None] | None = None  # (kind, task, station) of a dwell arc


@dataclass
class AGVNetwork:
    """The pruned time-expanded network of one AGV."""

    agv: str
    tasks: tuple[str, ...]
    deadline: int
    layers: list[Layer]
    nodes: dict[tuple[int, Cell, int], int] = field(default_factory=dict)
    arcs: list[Arc] = field(default_factory=list)
    source: int = -1
    out_arcs: list[list[int]] = field(default_factory=list)
    in_arcs: list[list[int]] = field(default_factory=list)
    unreachable: str | None = None  # why no route exists at all (structural), if so
    _time_order: list[int] | None = field(default=None, repr=False, compare=False)
    _node_times: list[int] | None = field(default=None, repr=False, compare=False)
    _arc_arrays: ArcArrays | None = field(default=None, repr=False, compare=False)

    @property
    def end_cell(self) -> Cell:
        """Where the AGV finishes (and stays parked)."""
        return self.layers[-1].destination

    def time_order(self) -> list[int]:
        """Node ids sorted by time (computed once; the network is complete when asked)."""
        if self._time_order is None:
            times = self.node_times()
            self._time_order = sorted(range(len(self.nodes)), key=times.__getitem__)
        return self._time_order

    def node_times(self) -> list[int]:
        """The second of each node id (computed once, like :meth:`time_order`)."""
        if self._node_times is None:
            self._node_times = [0] * len(self.nodes)
            for (_, _, t), n in self.nodes.items():
                self._node_times[n] = t
        return self._node_times

    def arc_arrays(self) -> ArcArrays:
        """The arcs as arrays for prioritized planning (computed once; the network is complete
        when asked)."""
        if self._arc_arrays is None:
            self._arc_arrays = ArcArrays.of(self.arcs)
        return self._arc_arrays


@dataclass(frozen=True)
class ArcArrays:
    """A network's arcs as arrays, its cells numbered ``0 ..`` (``cell_ids``).

    Per arc: tail and head node (-1: finish), kind, start second, the cell it leaves and the
    one it goes to. Per second ``s`` an arc occupies after its start (``t + 1 .. t +
    duration``, on the cell it goes to): the arc's index (``index``), that cell and ``s``.
    ``moves``: the move arcs. ``order``: the arcs by start second (then index), the seconds
    beginning at ``steps``. ``horizon``: the last second any arc speaks of."""

    cell_ids: dict[Cell, int]
    tail: np.ndarray
    head: np.ndarray
    kind: np.ndarray
    start: np.ndarray
    origin: np.ndarray
    target: np.ndarray
    index: np.ndarray
    cells: np.ndarray
    seconds: np.ndarray
    moves: np.ndarray
    order: np.ndarray
    steps: np.ndarray
    horizon: int

    @classmethod
    def of(cls, arcs: list[Arc]) -> ArcArrays:
        """The arrays of a network's arcs."""
        table = np.array(
            [(a.tail, a.head, a.kind, a.t, a.duration, *a.cell, *a.to) for a in arcs],
            dtype=np.int64,
        ).reshape(-1, 9)
        tail, head, kind, start, duration, cx, cy, tx, ty = table.T
        side = int(table[:, 5:].max(initial=0)) + 1
        codes, dense = np.unique(
            np.concatenate([cx * side + cy, tx * side + ty]), return_inverse=True
        )
        origin, target = dense[: len(arcs)], dense[len(arcs) :]
        index = np.repeat(np.arange(len(arcs), dtype=np.int64), duration)
        first = np.cumsum(duration) - duration  # each arc's first entry
        seconds = start[index] + 1 + np.arange(len(index), dtype=np.int64) - first[index]
        order = np.argsort(start, kind="stable")
        return cls(
            {(c // side, c % side): i for i, c in enumerate(codes.tolist())},
            tail,
            head,
            kind,
            start,
            origin,
            target,
            index,
            target[index],
            seconds,
            np.flatnonzero(kind == MOVE),
            order,
            np.flatnonzero(np.diff(start[order], prepend=-1, append=-1)),
            int(max(seconds.max(initial=0), start.max(initial=0) + 1)),
        )


def layers_of(instance: Instance, agv_id: str, tasks: tuple[str, ...]) -> list[Layer]:
    """The layer chain of an AGV's route, one station sub-layer pair per workstation."""
    p = instance.parameters
    here = instance.agv(agv_id).start
    layers: list[Layer] = []
    pending: list[int] = []  # layers whose successor is the next to_pod / final layer

    def link(to_index: int) -> None:
        for i in pending:
            old = layers[i]
            layers[i] = Layer(
                old.kind,
                old.task,
                old.station,
                old.origin,
                old.destination,
                old.loaded,
                old.dwell,
                (*old.successors, to_index),
            )

    for task_id in tasks:
        pod = instance.task(task_id).pod
        link(len(layers))
        to_pod = len(layers)
        layers.append(Layer("to_pod", task_id, None, here, pod, False, p.lift_time))
        pending = []
        for w in instance.workstations:
            go = len(layers)
            layers.append(
                Layer("to_station", task_id, w.id, pod, w.cell, True, p.station_time, (go + 1,))
            )
            layers.append(Layer("back_to_pod", task_id, w.id, w.cell, pod, True, p.release_time))
            pending.append(go + 1)
        old = layers[to_pod]
        layers[to_pod] = Layer(
            old.kind,
            old.task,
            None,
            old.origin,
            old.destination,
            False,
            old.dwell,
            tuple(range(to_pod + 1, len(layers), 2)),
        )
        here = pod
    link(len(layers))
    if p.return_to_depot:
        layers.append(Layer("to_depot", None, None, here, instance.agv(agv_id).start, False, 0))
    else:
        layers.append(Layer("end", None, None, here, here, False, 0))
    return layers


def _layer_mask(instance: Instance, layer: Layer, blocked: frozenset[Cell]) -> np.ndarray:
    """Cells an AGV may occupy during the leg: free cells, origin, destination, minus blocks."""
    grid = instance.grid
    mask = grid.free_mask.copy()
    for c in blocked:
        mask[c[1], c[0]] = False
    if layer.kind == "end":
        mask[:] = False
    for c in (layer.origin, layer.destination):
        mask[c[1], c[0]] = True
    return mask


def _bfs(instance: Instance, mask: np.ndarray, source: Cell) -> np.ndarray:
    """Step distances within ``mask`` from ``source`` (-1 where unreachable; read-only).

    The on-grid neighbours depend on the grid's shape alone, so the mask and the source
    determine the result: it is computed once per (shape, mask, source)."""
    return _masked_distances(mask.shape, np.ascontiguousarray(mask, dtype=bool).tobytes(), source)


@lru_cache(maxsize=4096)
def _masked_distances(shape: tuple[int, ...], mask_bytes: bytes, source: Cell) -> np.ndarray:
    """Breadth-first step distances on a grid of ``shape`` inside the mask (see :func:`_bfs`)."""
    height, width = shape
    mask = np.frombuffer(mask_bytes, dtype=bool).reshape(shape).tolist()
    dist = [[-1] * width for _ in range(height)]
    dist[source[1]][source[0]] = 0
    queue: deque[Cell] = deque([source])
    while queue:
        x, y = queue.popleft()
        d = dist[y][x] + 1
        for nx, ny in ((x + dx, y + dy) for dx, dy in STEPS):
            if 0 <= nx < width and 0 <= ny < height and mask[ny][nx] and dist[ny][nx] < 0:
                dist[ny][nx] = d
                queue.append((nx, ny))
    out = np.array(dist, dtype=np.int64)
    out.flags.writeable = False
    return out


def _energy_rate(instance: Instance, loaded: bool) -> float:
    p = instance.parameters
    return p.energy_loaded if loaded else p.energy_unloaded


def _dwell_energy(instance: Instance, layer: Layer) -> float:
    """Energy of the dwell ending ``layer``: lift unloaded, station and release loaded."""
    p = instance.parameters
    if p.energy_model == "per_metre":
        return 0.0
    return _energy_rate(instance, layer.kind != "to_pod") * layer.dwell


def span_of(d_from: np.ndarray, layer: Layer) -> int:
    """Shortest duration of a layer's leg inside its cells (-1: not travellable)."""
    return int(d_from[layer.destination[1], layer.destination[0]])


def _loaded_trips(layers: list[Layer], d_from: list[np.ndarray]) -> dict[tuple[str, str], int]:
    """Per (task, workstation) whose two loaded legs can be travelled: the shortest round trip
    pod -> workstation -> pod inside the legs' cells."""
    spans: dict[tuple[str, str], list[int]] = {}
    for i, layer in enumerate(layers):
        if layer.loaded and layer.task is not None and layer.station is not None:
            spans.setdefault((layer.task, layer.station), []).append(span_of(d_from[i], layer))
    return {key: sum(legs) for key, legs in spans.items() if min(legs) >= 0}


def loaded_excess(layers: list[Layer], d_from: list[np.ndarray]) -> dict[int, int]:
    """Per loaded layer (to_station / back_to_pod of task ``k`` at workstation ``w``): how many
    loaded seconds choosing ``w`` costs beyond the task's best workstation,
    ``R(k, w) - min_w' R(k, w')`` with ``R`` the shortest loaded round trip pod -> w -> pod."""
    trips = _loaded_trips(layers, d_from)
    best: dict[str, int] = {}
    for (task, _), r in trips.items():
        best[task] = min(best.get(task, r), r)
    out = {}
    for i, lay in enumerate(layers):
        if lay.loaded and lay.task is not None and lay.station is not None:
            trip = trips.get((lay.task, lay.station))
            if trip is not None:
                out[i] = trip - best[lay.task]
    return out


def least_loaded_seconds(
    instance: Instance, agv_id: str, tasks: tuple[str, ...], blocked: frozenset[Cell]
) -> int:
    """Least loaded (moving or waiting) seconds of any route of the AGV: per task the shortest
    round trip pod -> workstation -> pod over the workstations, inside the legs' cells."""
    layers = layers_of(instance, agv_id, tasks)
    d_from = [_bfs(instance, _layer_mask(instance, lay, blocked), lay.origin) for lay in layers]
    best: dict[str, int] = {}
    for (task, _), r in _loaded_trips(layers, d_from).items():
        best[task] = min(best.get(task, r), r)
    return sum(best.values())


def _prune_loaded(
    instance: Instance,
    layers: list[Layer],
    masks: list[np.ndarray],
    d_from: list[np.ndarray],
    d_to: list[np.ndarray],
    loaded_slack: int,
) -> dict[int, int]:
    """Restrict each loaded layer to the cells of walks at most its slack longer than its
    shortest leg (the slack is ``loaded_slack`` less the layer's workstation excess; a
    negative one removes the layer); returns the slack per loaded layer."""
    excess = loaded_excess(layers, d_from)
    slack = {i: loaded_slack - e for i, e in excess.items()}
    for i, s in slack.items():
        layer = layers[i]
        if s < 0:
            masks[i][:] = False
        else:
            detour = d_from[i] + d_to[i] - span_of(d_from[i], layer)
            masks[i] &= (d_from[i] >= 0) & (d_to[i] >= 0) & (detour <= s)
        d_from[i] = _bfs(instance, masks[i], layer.origin)
        d_to[i] = _bfs(instance, masks[i], layer.destination)
        if s < 0:
            d_from[i] = d_from[i].copy()
            d_from[i][layer.destination[1], layer.destination[0]] = -1
    return slack


def build_network(
    instance: Instance,
    agv_id: str,
    tasks: tuple[str, ...],
    deadline: int,
    blocked: frozenset[Cell] = frozenset(),
    loaded_slack: int | None = None,
) -> AGVNetwork:
    """The pruned time-expanded network of one AGV that must finish by ``deadline``.

    ``loaded_slack`` (optional): the AGV spends at most this many loaded seconds beyond its
    least (:func:`least_loaded_seconds`); loaded layers then keep only the cells, moves and
    waits of walks within their slack (models/staged.md, *loaded slack*).
    """
    layers = layers_of(instance, agv_id, tasks)
    net = AGVNetwork(agv_id, tasks, deadline, layers)
    masks = [_layer_mask(instance, layer, blocked) for layer in layers]
    d_from = [_bfs(instance, m, layer.origin) for m, layer in zip(masks, layers, strict=True)]
    d_to = [_bfs(instance, m, layer.destination) for m, layer in zip(masks, layers, strict=True)]
    slack = (
        _prune_loaded(instance, layers, masks, d_from, d_to, loaded_slack)
        if loaded_slack is not None
        else {}
    )
    big = 10**9
    entry_e = [big] * len(layers)
    entry_e[0] = 0
    for i, layer in enumerate(layers):
        span = int(d_from[i][layer.destination[1], layer.destination[0]])
        if entry_e[i] >= big or span < 0:
            continue
        for s in layer.successors:
            entry_e[s] = min(entry_e[s], entry_e[i] + span + layer.dwell)
    exit_l = [-big] * len(layers)
    exit_l[-1] = deadline
    for i in range(len(layers) - 2, -1, -1):
        layer = layers[i]
        for s in layer.successors:
            span = int(d_from[s][layers[s].destination[1], layers[s].destination[0]])
            if span >= 0 and exit_l[s] > -big:
                exit_l[i] = max(exit_l[i], exit_l[s] - span - layer.dwell)
    last = layers[-1]
    final_span = int(d_from[-1][last.destination[1], last.destination[0]])
    if entry_e[-1] >= big or final_span < 0:
        net.unreachable = _explain_unreachable(instance, agv_id, layers, d_from, entry_e, blocked)
        return net
    windows = _add_nodes(net, instance, masks, d_from, d_to, entry_e, exit_l)
    _add_arcs(net, instance, masks, windows, _walk_limits(layers, d_from, d_to, slack))
    return net


def _walk_limits(
    layers: list[Layer], d_from: list[np.ndarray], d_to: list[np.ndarray], slack: dict[int, int]
) -> dict[int, tuple[np.ndarray, np.ndarray, int]]:
    """Per slack-limited layer: (distances from its origin, to its destination, longest walk)."""
    return {
        i: (d_from[i], d_to[i], span_of(d_from[i], layers[i]) + s)
        for i, s in slack.items()
        if s >= 0
    }


def _explain_unreachable(
    instance: Instance,
    agv_id: str,
    layers: list[Layer],
    d_from: list[np.ndarray],
    entry_e: list[int],
    blocked: frozenset[Cell],
) -> str:
    """A sentence naming the first leg that cannot be travelled at all."""
    for i, layer in enumerate(layers):
        if entry_e[i] >= 10**9:
            continue
        if d_from[i][layer.destination[1], layer.destination[0]] < 0:
            if layer.kind == "to_station":
                continue  # another workstation may still work; reported below if none does
            what = {
                "to_pod": f"pod of task {layer.task}",
                "back_to_pod": f"pod of task {layer.task}",
                "to_depot": "its depot",
                "end": "its last pod",
            }[layer.kind]
            return (
                f"AGV {agv_id} cannot reach the {what} at {list(layer.destination)} from "
                f"{list(layer.origin)}: the only access is through cell(s) "
                f"{sorted(map(list, blocked))} occupied by idle AGVs for the whole schedule"
            )
    return (
        f"AGV {agv_id} cannot reach any workstation from its pods: access is blocked by cell(s) "
        f"{sorted(map(list, blocked))} occupied by idle AGVs for the whole schedule"
    )


#: the nodes of one layer and cell: (layer, cell, first second, last second, first node id)
Window = tuple[int, Cell, int, int, int]


def _add_nodes(
    net: AGVNetwork,
    instance: Instance,
    masks: list[np.ndarray],
    d_from: list[np.ndarray],
    d_to: list[np.ndarray],
    entry_e: list[int],
    exit_l: list[int],
) -> list[Window]:
    """Create every node whose time window is non-empty; returns the windows in node order
    (each window's seconds are consecutive node ids)."""
    windows = []
    for i in range(len(net.layers)):
        if entry_e[i] >= 10**9 or exit_l[i] < 0:
            continue
        ys, xs = np.nonzero(masks[i] & (d_from[i] >= 0) & (d_to[i] >= 0))
        lo = entry_e[i] + d_from[i][ys, xs]
        hi = exit_l[i] - d_to[i][ys, xs]
        for x, y, a, b in zip(xs.tolist(), ys.tolist(), lo.tolist(), hi.tolist(), strict=True):
            if a <= b:
                windows.append((i, (x, y), a, b, len(net.nodes)))
            for t in range(a, b + 1):
                net.nodes[(i, (x, y), t)] = len(net.nodes)
    net.source = net.nodes.get((0, instance.agv(net.agv).start, 0), -1)
    return windows


def _add_arcs(
    net: AGVNetwork,
    instance: Instance,
    masks: list[np.ndarray],
    windows: list[Window],
    walks: dict[int, tuple[np.ndarray, np.ndarray, int]] | None = None,
) -> None:
    """Wait, move, dwell and finish arcs between existing nodes (per node: finish, wait, moves,
    dwells, in node order); in a layer of ``walks`` only the waits and moves ``c -> n`` on walks
    no longer than its limit (``d_from(c) + 1 + d_to(n) <= limit``)."""
    walks = walks or {}
    grid = instance.grid
    per_metre = instance.parameters.energy_model == "per_metre"
    nodes = net.nodes
    out_arcs: list[list[int]] = [[] for _ in range(len(nodes))]
    in_arcs: list[list[int]] = [[] for _ in range(len(nodes))]
    arcs = net.arcs
    at = {(i, cell): (a, b, first) for i, cell, a, b, first in windows}
    around: dict[Cell, list[Cell]] = {}  # the grid's neighbours of each cell, asked once
    for i, cell, a, b, first in windows:
        layer = net.layers[i]
        rate = _energy_rate(instance, layer.loaded)
        finish = layer.kind == "end" or (layer.kind == "to_depot" and cell == layer.destination)
        walk = walks.get(i)
        waits = layer.kind != "end" and (walk is None or _on_walk(walk, cell, cell))
        wait_energy = 0.0 if per_metre else rate
        moves = []  # (to, its window) of the neighbours the layer and its walks allow
        if layer.kind != "end":
            if cell not in around:
                around[cell] = list(grid.neighbours(cell))
            for n in around[cell]:
                if (
                    masks[i][n[1], n[0]]
                    and (i, n) in at
                    and (walk is None or _on_walk(walk, cell, n))
                ):
                    moves.append((n, at[(i, n)]))
        dwells = []  # (successor layer, its window at this cell) after the leg's service
        if layer.kind != "end" and cell == layer.destination and layer.kind in EVENT_OF_LAYER:
            event = (
                EVENT_OF_LAYER[layer.kind],
                layer.task or "",
                layer.station if layer.kind == "to_station" else None,
            )
            dwell_energy = _dwell_energy(instance, layer)
            dwells = [at[(s, cell)] for s in layer.successors if (s, cell) in at]
        for t in range(a, b + 1):
            nid = first + t - a
            out = out_arcs[nid]
            if finish:
                out.append(len(arcs))
                arcs.append(Arc(nid, -1, FINISH, cell, cell, t, 0, 0.0))
            if waits and t < b:
                out.append(len(arcs))
                in_arcs[nid + 1].append(len(arcs))
                arcs.append(Arc(nid, nid + 1, WAIT, cell, cell, t, 1, wait_energy))
            for n, (na, nb, nfirst) in moves:
                if na <= t + 1 <= nb:
                    head = nfirst + t + 1 - na
                    out.append(len(arcs))
                    in_arcs[head].append(len(arcs))
                    arcs.append(Arc(nid, head, MOVE, cell, n, t, 1, rate))
            for sa, sb, sfirst in dwells:
                if sa <= t + layer.dwell <= sb:
                    head = sfirst + t + layer.dwell - sa
                    out.append(len(arcs))
                    in_arcs[head].append(len(arcs))
                    arcs.append(
                        Arc(nid, head, DWELL, cell, cell, t, layer.dwell, dwell_energy, event)
                    )
    net.out_arcs, net.in_arcs = out_arcs, in_arcs


def _on_walk(walk: tuple[np.ndarray, np.ndarray, int], cell: Cell, to: Cell) -> bool:
    """True when a step ``cell -> to`` lies on a walk of the layer within its limit."""
    d_from, d_to, limit = walk
    return int(d_from[cell[1], cell[0]]) + 1 + int(d_to[to[1], to[0]]) <= limit


def idle_blocks(instance: Instance, sequences: dict[str, tuple[str, ...]]) -> frozenset[Cell]:
    """Depots of idle AGVs: occupied by them for the whole schedule."""
    return frozenset(instance.agv(a).start for a, seq in sequences.items() if not seq)


def service_cells(instance: Instance) -> set[Cell]:
    """Storage and workstation cells of the grid."""
    grid = instance.grid
    return set(grid.cells(CellKind.STORAGE)) | set(grid.cells(CellKind.WORKSTATION))


def route_minima(net: AGVNetwork) -> tuple[np.ndarray, np.ndarray]:
    """Per arc of ``net``: the least energy and the least finish time of any route (source to a
    finish arc) through it (``inf``: on no route).

    Two passes over the nodes in time order (every arc goes forward in time): the least energy
    to reach each node from the source and the least energy (and earliest finish) from each node
    to a finish arc; an arc's minimum is its tail's, plus its own, plus its head's.
    """
    inf = float("inf")
    n = len(net.nodes)
    to_node = np.full(n, inf)
    if net.source >= 0:
        to_node[net.source] = 0.0
    order = net.time_order()
    arcs = net.arcs
    for node in order:
        here = to_node[node]
        if here == inf:
            continue
        for j in net.out_arcs[node]:
            arc = arcs[j]
            if arc.head >= 0 and here + arc.energy < to_node[arc.head]:
                to_node[arc.head] = here + arc.energy
    energy_after = np.full(n, inf)
    finish_after = np.full(n, inf)
    for node in reversed(order):
        best_e, best_t = inf, inf
        for j in net.out_arcs[node]:
            arc = arcs[j]
            if arc.head < 0:
                e, t = arc.energy, float(arc.t)
            else:
                e, t = arc.energy + energy_after[arc.head], finish_after[arc.head]
            best_e, best_t = min(best_e, e), min(best_t, t)
        energy_after[node], finish_after[node] = best_e, best_t
    tails = np.fromiter((a.tail for a in arcs), dtype=np.int64, count=len(arcs))
    heads = np.fromiter((a.head for a in arcs), dtype=np.int64, count=len(arcs))
    own = np.fromiter((a.energy for a in arcs), dtype=float, count=len(arcs))
    times = np.fromiter((a.t for a in arcs), dtype=float, count=len(arcs))
    finishing = heads < 0
    safe = np.where(finishing, 0, heads)
    energy = to_node[tails] + own + np.where(finishing, 0.0, energy_after[safe])
    finish = np.where(finishing, times, finish_after[safe])
    finish = np.where(np.isinf(to_node[tails]), inf, finish)
    return energy, finish
