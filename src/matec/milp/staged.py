"""The ``staged`` formulation: one pruned, leg-layered time-expanded network per AGV.

Mathematics, names and the completeness argument: ``models/staged.md``. In short: binary flow
``x[i]`` on the arcs of each AGV's network (:mod:`matec.milp.network`), one unit from the AGV's
start at ``t = 0`` to one finish arc; the load status is a property of the layer, so the energy is a
linear cost on the arcs and no big-M is needed. Conflicts couple the AGVs:

* ``vertex[c, t]``: at most one AGV occupies cell ``c`` at second ``t`` (an AGV occupies the cell
  of every arc leaving a node at ``(c, t)``, the cell of a dwell arc during its inner seconds, and
  its final cell at every second after its finish arc until the horizon);
* ``swap[e, t]``: at most one move over the undirected edge ``e`` during second ``t`` (two AGVs
  crossing it in opposite directions is the head-on conflict; same-direction use is already a
  vertex conflict).

Scenario-free (assignment) mode is not offered here: that is the ``paper`` formulation's job.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from functools import cache, partial
from typing import Any

from matec.errors import MatecInputError
from matec.grid import Cell
from matec.instance import Instance
from matec.machine import available_bytes
from matec.milp.formulation import BuiltModel, LinearModel
from matec.milp.network import (
    DWELL,
    FINISH,
    MOVE,
    WAIT,
    AGVNetwork,
    build_network,
    idle_blocks,
    route_minima,
)
from matec.scenario import Scenario
from matec.schedule import AGVRoute, Event, Schedule


class InfeasibleScenario(Exception):
    """No valid schedule exists at any horizon (a structural reason, in the message)."""


class ModelTooLarge(MatecInputError):
    """The model of a scenario would need more memory than the machine has available."""


#: peak bytes per network arc of a staged model built and solved (measured with `/usr/bin/time`
#: on `matec milp --time-limit 5`: 1.55 KB per arc on a 36-task scenario's 0.90M arcs, 1.65 KB on
#: a 100-task one's 2.55M; models/staged.md), rounded up
BYTES_PER_ARC = 1800


def check_model_memory(arcs: int, built: int, busy: int, available: int | None) -> None:
    """Refuse a model whose networks, projected from the ``built`` of ``busy`` AGV networks
    holding ``arcs`` arcs, would need more than the ``available`` bytes."""
    if available is None or built == 0:
        return
    projected = arcs * busy // built
    needed = projected * BYTES_PER_ARC
    if needed > available:
        raise ModelTooLarge(
            "scenario",
            f"its MILP would have about {projected:,} arcs and need about {needed / 1e9:.1f} GB, "
            f"more than the {available / 1e9:.1f} GB available to this solve (fewer "
            "tasks per AGV, fewer workers, or `matec plan` for a valid schedule)",
        )


def build_networks(
    instance: Instance,
    scenario: Scenario,
    deadlines: dict[str, int],
    loaded_slack: int | None = None,
) -> tuple[list[AGVNetwork], frozenset[Cell]]:
    """Networks of the AGVs with tasks, and the cells blocked by idle AGVs (``loaded_slack``:
    see :func:`~matec.milp.network.build_network`).

    Raises:
        InfeasibleScenario: when some leg cannot be travelled at all (blocked by idle AGVs).
        ModelTooLarge: when the networks built so far project a model beyond the memory
            available (:func:`check_model_memory`).
    """
    sequences = dict(scenario.items())
    blocked = idle_blocks(instance, sequences)
    busy = sum(1 for tasks in sequences.values() if tasks)
    available = available_bytes()
    nets: list[AGVNetwork] = []
    for agv_id, tasks in scenario.items():
        if not tasks:
            continue
        net = build_network(instance, agv_id, tasks, deadlines[agv_id], blocked, loaded_slack)
        if net.unreachable:
            raise InfeasibleScenario(net.unreachable)
        nets.append(net)
        check_model_memory(sum(len(n.arcs) for n in nets), len(nets), busy, available)
    return nets, blocked


def _occupancy(
    nets: list[AGVNetwork], offsets: list[int], horizon: int
) -> dict[tuple[Cell, int], dict[int, list[int]]]:
    """(cell, t) -> AGV number -> global arc indices that put the AGV there at t."""
    occ: dict[tuple[Cell, int], dict[int, list[int]]] = defaultdict(lambda: defaultdict(list))
    for a, (net, off) in enumerate(zip(nets, offsets, strict=True)):
        for j, arc in enumerate(net.arcs):
            occ[(arc.cell, arc.t)][a].append(off + j)
            if arc.kind == DWELL:
                for s in range(arc.t + 1, arc.t + arc.duration):
                    occ[(arc.cell, s)][a].append(off + j)
            elif arc.kind == FINISH:
                for s in range(arc.t + 1, horizon + 1):
                    occ[(arc.cell, s)][a].append(off + j)
    return occ


def _swaps(nets: list[AGVNetwork], offsets: list[int]) -> dict[tuple[Cell, Cell, int], list[int]]:
    """Undirected edge and second -> move arcs over it, kept only where a head-on is possible."""
    by_edge: dict[tuple[Cell, Cell, int], dict[int, set[bool]]] = defaultdict(
        lambda: defaultdict(set)
    )
    arcs_of: dict[tuple[Cell, Cell, int], list[int]] = defaultdict(list)
    for a, (net, off) in enumerate(zip(nets, offsets, strict=True)):
        for j, arc in enumerate(net.arcs):
            if arc.kind == MOVE:
                u, v = arc.cell, arc.to
                key = (min(u, v), max(u, v), arc.t)
                by_edge[key][a].add(u < v)
                arcs_of[key].append(off + j)
    keep = {}
    for key, dirs in by_edge.items():
        agvs = list(dirs)
        if any(
            d1 != d2
            for i, a in enumerate(agvs)
            for b in agvs[i + 1 :]
            for d1 in dirs[a]
            for d2 in dirs[b]
        ):
            keep[key] = arcs_of[key]
    return keep


#: Swap rows strengthened by the arcs that stay on an end cell (see :func:`_swaps_with_stays`).
#: Off: valid and tighter, but slower in scripts/bench_milp_tuning.py (models/staged.md).
MERGED_SWAPS = False


def _swaps_with_stays(
    swaps: dict[tuple[Cell, Cell, int], list[int]],
    occ: dict[tuple[Cell, int], dict[int, list[int]]],
    nets: list[AGVNetwork],
    offsets: list[int],
) -> list[list[int]]:
    """Per swap ``{u, v}`` at ``t`` and end cell ``c``: the two moves plus every arc that keeps an
    AGV on ``c`` at ``t`` and ``t + 1`` (a wait, a dwell, a parked finish).

    A clique: such an arc meets the move out of ``c`` at ``t`` and the move into ``c`` at
    ``t + 1``, so it dominates the plain swap row.
    """
    waits: dict[tuple[Cell, int], list[int]] = defaultdict(list)
    for net, off in zip(nets, offsets, strict=True):
        for j, arc in enumerate(net.arcs):
            if arc.kind == WAIT:
                waits[(arc.cell, arc.t)].append(off + j)
    rows = []
    for (u, v, t), moves in swaps.items():
        for cell in (u, v):
            now = {i for ids in occ.get((cell, t), {}).values() for i in ids}
            nxt = {i for ids in occ.get((cell, t + 1), {}).values() for i in ids}
            rows.append(moves + sorted((now & nxt) | set(waits.get((cell, t), ()))))
    return rows


@dataclass
class StagedRows:
    """The staged model as lists: AGV networks, column offsets and the constraint rows."""

    scenario: Scenario
    nets: list[AGVNetwork]
    offsets: list[int]
    n_cols: int
    horizon: int
    deadlines: dict[str, int]
    flow: list[tuple[list[int], list[float], float]]  # (columns, coefficients, rhs) equalities
    vertex: list[list[int]]  # sum <= 1
    swap: list[list[int]]  # sum <= 1

    def finish_terms(self) -> dict[str, tuple[list[int], list[float]]]:
        """AGV -> columns and coefficients (finish times) of its finish arcs."""
        out = {}
        for net, off in zip(self.nets, self.offsets, strict=True):
            cols = [(off + j, float(a.t)) for j, a in enumerate(net.arcs) if a.kind == FINISH]
            out[net.agv] = ([c for c, _ in cols], [v for _, v in cols])
        return out

    def energy_terms(self) -> dict[str, tuple[list[int], list[float]]]:
        """AGV -> columns and coefficients (J) of its energy."""
        out = {}
        for net, off in zip(self.nets, self.offsets, strict=True):
            cols = [(off + j, a.energy) for j, a in enumerate(net.arcs) if a.energy]
            out[net.agv] = ([c for c, _ in cols], [v for _, v in cols])
        return out

    def stats(self) -> dict[str, int]:
        return {
            "nodes": sum(len(n.nodes) for n in self.nets),
            "arcs": self.n_cols,
            "vertex_rows": len(self.vertex),
            "swap_rows": len(self.swap),
        }


def assemble(
    instance: Instance,
    scenario: Scenario | None,
    horizon: int,
    deadlines: dict[str, int] | None,
    options: dict[str, Any],
) -> StagedRows:
    """Networks and rows of the staged model (shared by the Pyomo and the matrix builders)."""
    if scenario is None:
        raise MatecInputError(
            "formulation", "staged needs a fixed scenario; use paper for free assignment"
        )
    loaded_slack = options.pop("loaded_slack", None)
    if options:
        raise MatecInputError("options", f"unknown staged options {sorted(options)}")
    deadlines = {a.id: min(horizon, (deadlines or {}).get(a.id, horizon)) for a in instance.agvs}
    nets, _ = build_networks(instance, scenario, deadlines, loaded_slack)
    offsets, total = [], 0
    for net in nets:
        offsets.append(total)
        total += len(net.arcs)
    flow = []
    for net, off in zip(nets, offsets, strict=True):
        for n in range(len(net.nodes)):
            cols = [off + j for j in net.out_arcs[n]] + [off + j for j in net.in_arcs[n]]
            coefs = [1.0] * len(net.out_arcs[n]) + [-1.0] * len(net.in_arcs[n])
            flow.append((cols, coefs, 1.0 if n == net.source else 0.0))
    occ = _occupancy(nets, offsets, horizon)
    vertex = [[i for ids in agvs.values() for i in ids] for agvs in occ.values() if len(agvs) > 1]
    swaps = _swaps(nets, offsets)
    swap = _swaps_with_stays(swaps, occ, nets, offsets) if MERGED_SWAPS else list(swaps.values())
    return StagedRows(scenario, nets, offsets, total, horizon, deadlines, flow, vertex, swap)


def build(
    instance: Instance,
    scenario: Scenario | None,
    horizon: int,
    *,
    deadlines: dict[str, int] | None = None,
    **options: Any,
) -> BuiltModel:
    """The staged model of a fixed scenario as a Pyomo model (see models/staged.md).

    Raises:
        MatecInputError: without a scenario (use the ``paper`` formulation for free assignment).
        InfeasibleScenario: when a leg is structurally impossible (idle AGVs block the access).
    """
    import pyomo.environ as pyo
    from pyomo.core.expr.numeric_expr import LinearExpression, MonomialTermExpression

    rows = assemble(instance, scenario, horizon, deadlines, options)
    assert scenario is not None
    m = pyo.ConcreteModel(name=f"staged[{scenario.key}]")
    m.ARCS = pyo.RangeSet(0, rows.n_cols - 1) if rows.n_cols else pyo.Set(initialize=[])
    m.x = pyo.Var(m.ARCS, domain=pyo.Binary, doc="1 when the AGV uses the arc")
    xs = [m.x[i] for i in range(rows.n_cols)]

    def linear(cols: list[int], coefs: list[float] | None = None) -> Any:
        if coefs is None:
            return LinearExpression([xs[i] for i in cols])
        return LinearExpression(
            [MonomialTermExpression((c, xs[i])) for i, c in zip(cols, coefs, strict=True)]
        )

    def family(name: str, count: int, rule: Any, doc: str) -> None:
        index = pyo.RangeSet(0, count - 1) if count else pyo.Set(initialize=[])
        m.add_component(name.upper(), index)
        m.add_component(name, pyo.Constraint(index, rule=rule, doc=doc))

    family(
        "flow",
        len(rows.flow),
        lambda _, r: linear(*rows.flow[r][:2]) == rows.flow[r][2],
        "flow balance: out minus in is 1 at the AGV's start node, 0 elsewhere",
    )
    family(
        "vertex",
        len(rows.vertex),
        lambda _, r: linear(rows.vertex[r]) <= 1,
        "vertex conflict: at most one AGV per cell and second",
    )
    family(
        "swap",
        len(rows.swap),
        lambda _, r: linear(rows.swap[r]) <= 1,
        "swap conflict: no two AGVs cross an edge in opposite directions in one second",
    )
    finish: dict[str, Any] = {a: linear(c, v) for a, (c, v) in rows.finish_terms().items()}
    energy: dict[str, Any] = {a: linear(c, v) for a, (c, v) in rows.energy_terms().items()}
    for agv_id, tasks in scenario.items():
        if not tasks:
            finish[agv_id] = energy[agv_id] = 0

    def read() -> Schedule:
        values = m.x.extract_values()
        return extract(instance, rows, [values.get(i) or 0.0 for i in range(rows.n_cols)])

    def start(schedule: Schedule) -> list[tuple[Any, float]]:
        return list(zip(xs, encode(schedule, rows), strict=True))

    return BuiltModel(
        m, finish, energy, read, horizon, rows.deadlines, "staged", rows.stats(), start
    )


def build_matrix(
    instance: Instance,
    scenario: Scenario | None,
    horizon: int,
    *,
    deadlines: dict[str, int] | None = None,
    **options: Any,
) -> LinearModel:
    """The same staged model as sparse arrays for the direct HiGHS path."""
    import numpy as np

    rows = assemble(instance, scenario, horizon, deadlines, options)
    assert scenario is not None
    all_rows = (
        [(c, v) for c, v, _ in rows.flow]
        + [(c, None) for c in rows.vertex]
        + [(c, None) for c in rows.swap]
    )
    lengths = np.array([len(c) for c, _ in all_rows], dtype=np.int64)
    start = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32)
    index = np.fromiter((i for c, _ in all_rows for i in c), dtype=np.int32, count=int(start[-1]))
    value = np.ones(int(start[-1]))
    k = 0
    for c, v in all_rows:
        if v is not None:
            value[k : k + len(c)] = v
        k += len(c)
    rhs = np.array([r for _, _, r in rows.flow])
    n_le = len(rows.vertex) + len(rows.swap)
    lower = np.concatenate([rhs, np.full(n_le, -np.inf)])
    upper = np.concatenate([rhs, np.ones(n_le)])
    finish = {
        a: (np.array(c, dtype=np.int32), np.array(v)) for a, (c, v) in rows.finish_terms().items()
    }
    energy = {
        a: (np.array(c, dtype=np.int32), np.array(v)) for a, (c, v) in rows.energy_terms().items()
    }
    empty = (np.zeros(0, dtype=np.int32), np.zeros(0))
    for agv_id, tasks in scenario.items():
        if not tasks:
            finish[agv_id] = energy[agv_id] = empty
    n = rows.n_cols
    return LinearModel(
        np.zeros(n),
        np.ones(n),
        np.ones(n, dtype=bool),
        start,
        index,
        value,
        lower,
        upper,
        finish,
        energy,
        lambda values: extract(instance, rows, values),
        horizon,
        rows.deadlines,
        "staged",
        rows.stats(),
        lambda schedule: np.array(encode(schedule, rows)),
        cache(partial(column_minima, rows)),
    )


def column_minima(rows: StagedRows) -> dict[str, tuple[Any, Any, Any]]:
    """Per AGV its columns with the least energy and finish time of a route through each
    (:func:`matec.milp.network.route_minima`)."""
    import numpy as np

    return {
        net.agv: (np.arange(off, off + len(net.arcs), dtype=np.int32), *route_minima(net))
        for net, off in zip(rows.nets, rows.offsets, strict=True)
    }


def extract(instance: Instance, rows: StagedRows, value: Any) -> Schedule:
    """Follow each AGV's unit of flow from its source to its finish arc."""
    scenario = rows.scenario
    by_agv = {net.agv: (net, off) for net, off in zip(rows.nets, rows.offsets, strict=True)}
    routes = []
    for agv_id, tasks in scenario.items():
        start = instance.agv(agv_id).start
        if not tasks:
            routes.append(AGVRoute(agv_id, (), [start], []))
            continue
        net, off = by_agv[agv_id]
        positions, events = [start], []
        node = net.source
        while True:
            chosen = [j for j in net.out_arcs[node] if value[off + j] > 0.5]
            if len(chosen) != 1:
                raise RuntimeError(
                    f"staged extract: AGV {agv_id} has {len(chosen)} arcs out of a node"
                )
            arc = net.arcs[chosen[0]]
            if arc.kind == FINISH:
                break
            if arc.event is not None:
                kind, task, station = arc.event
                events.append(Event(arc.t, kind, task, station))
            positions.extend([arc.to] * arc.duration)
            node = arc.head
        routes.append(AGVRoute(agv_id, tasks, positions, events))
    return Schedule(
        instance.name, routes, None, {"formulation": "staged", "scenario": scenario.key}
    )


def encode(schedule: Schedule, rows: StagedRows) -> list[float]:
    """Arc values of a valid schedule (all arcs; 0 off its routes).

    Raises:
        ValueError: when a route leaves the model (e.g. finishes after its deadline).
    """
    values = [0.0] * rows.n_cols
    for net, off in zip(rows.nets, rows.offsets, strict=True):
        for j in _route_arcs(net, schedule.route(net.agv)):
            values[off + j] = 1.0
    return values


def _route_arcs(net: AGVNetwork, route: AGVRoute) -> list[int]:
    """The arcs of the network that trace a route (positions and events)."""
    events = {e.t: e for e in route.events}
    layer_of = {n: i for (i, _, _), n in net.nodes.items()}
    node, t, out = net.source, 0, []
    while True:
        if node < 0:
            raise ValueError(f"route of {net.agv} leaves the model at t={t}")
        arcs = [net.arcs[j] for j in net.out_arcs[node]]
        if t == route.finish and t not in events:
            pick = [j for j in net.out_arcs[node] if net.arcs[j].kind == FINISH]
        elif t in events:
            e = events[t]
            pick = [
                j
                for j, a in zip(net.out_arcs[node], arcs, strict=True)
                if a.event is not None
                and a.event[:2] == (e.kind, e.task)
                and (e.kind != "station" or a.event[2] == e.station)
                and net.arcs[j].head >= 0
                and _next_layer_ok(net, j, route, layer_of)
            ]
        else:
            nxt = route.positions[t + 1]
            pick = [
                j
                for j, a in zip(net.out_arcs[node], arcs, strict=True)
                if a.kind in (MOVE, WAIT) and a.to == nxt
            ]
        if not pick:
            raise ValueError(f"route of {net.agv} leaves the model at t={t}")
        j = pick[0]
        out.append(j)
        arc = net.arcs[j]
        if arc.kind == FINISH:
            return out
        node, t = arc.head, t + arc.duration


def _next_layer_ok(net: AGVNetwork, j: int, route: AGVRoute, layer_of: dict[int, int]) -> bool:
    """For a lift dwell: the successor layer must use the workstation of the next station event."""
    arc = net.arcs[j]
    if arc.event is None or arc.event[0] != "lift":
        return True
    station = next(
        (e.station for e in route.events if e.kind == "station" and e.task == arc.event[1]), None
    )
    return net.layers[layer_of[arc.head]].station == station
