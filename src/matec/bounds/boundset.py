"""The lower-bound set of an instance: ideal-point bounds and weighted-sum bounds over a grid.

Every value is a lower bound over *all* scenarios and schedules, valid at any size, and records
how it was obtained (:class:`BoundMethod`) and whether the relaxation behind it was solved to
proven optimality or stopped at a time limit with its dual bound (:class:`BoundStatus`). The
proofs are in docs/bounds.md. A heuristic value is never used as a bound.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from matec.bounds.arcs import ArcCosts
from matec.bounds.makespan import (
    average_bound,
    capacity_bound,
    single_task_bound,
    station_windows,
)
from matec.bounds.routing import RoutingBound, RoutingInterrupted, routing_bound
from matec.errors import MatecInputError
from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES
from matec.scenario import Scenario

FORMAT = "matec-bounds/1"
#: largest scenario count for which the bound set also enumerates the scenarios' relaxations
ENUMERATION_LIMIT = 1_000_000
#: most tasks the routing MILP takes (its columns grow with the square: 300 tasks ~ 90,000)
MAX_TASKS = 300
#: default seconds for the routing relaxation (the whole bound set stays near this)
DEFAULT_TIME_LIMIT = 40.0
#: the whole bound set aims at this many times the time limit (the routing relaxation may use
#: the limit once; the route-configuration bounds share the rest)
SET_BUDGET = 1.4
#: shares of the time limit for the route-configuration bounds on G2 and G4; G2 also gets
#: whatever of the set's budget the routing relaxation left, G4 its share of what G2 left
#: (nothing below a second)
CONFIGURATION_SHARES = {"G2": 0.25, "G4": 0.25}
#: weights of the trade-off grids (the share of the second objective)
GRID_STEPS = (0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0)


class BoundStatus(StrEnum):
    """How far the relaxation behind a bound was solved."""

    OPTIMAL = "proven_optimum"  # the relaxation's optimum itself
    TIME_LIMIT = "dual_bound_at_time_limit"  # the solver's dual bound when the time ran out
    INTERRUPTED = "dual_bound_at_interrupt"  # the bound its rounds had proven at Ctrl-C


class BoundMethod(StrEnum):
    """The relaxation or argument a bound comes from (docs/bounds.md has one section each)."""

    ROUTING = "routing_relaxation"  # assignment MILP with cycle and foreign-depot cuts
    ENUMERATION = "scenario_enumeration"  # every scenario's relaxation (capacity where affordable)
    AVERAGE = "average"  # max >= mean
    SINGLE_TASK = "single_task"  # the dearest task's cheapest route
    CAPACITY = "workstation_capacity"  # one AGV at a time per workstation
    CONFIGURATION = "route_configuration"  # covering LP of the AGVs' routes within a limit
    PARTITION = "route_partition"  # set-partitioning MIP of the AGVs' task sets within a limit
    COMBINATION = "ideal_point_combination"  # sum of w_i times the ideal-point bounds


class TradeOff(StrEnum):
    """The weight grids of the weighted-sum bounds."""

    TIME = "G1-G2"
    ENERGY = "G3-G4"
    ALL = "G1-G4"


@dataclass(frozen=True)
class Bound:
    """One lower bound: ``weights · z >= value`` for every achievable ``z``."""

    weights: dict[str, float]  # on G1..G4 (raw objective units)
    value: float
    method: BoundMethod
    status: BoundStatus
    seconds: float = 0.0
    detail: str = ""
    scenario: str = ""  # key of a scenario whose relaxation attains the value, where known

    def __post_init__(self) -> None:
        if set(self.weights) != set(OBJECTIVE_NAMES) or any(
            not (math.isfinite(w) and w >= 0) for w in self.weights.values()
        ):
            raise ValueError(f"weights must be finite and >= 0 on G1..G4, got {self.weights}")
        if not math.isfinite(self.value) or self.value < 0:
            raise ValueError(f"a bound must be finite and >= 0, got {self.value}")
        object.__setattr__(self, "method", BoundMethod(self.method))
        object.__setattr__(self, "status", BoundStatus(self.status))

    def weighted(self, point: Sequence[float]) -> float:
        """``weights · point`` for a G1..G4 point."""
        return float(
            sum(self.weights[g] * float(v) for g, v in zip(OBJECTIVE_NAMES, point, strict=True))
        )

    def as_row(self) -> dict[str, Any]:
        """A flat row for the CSV."""
        return {
            **{f"w_{g}": self.weights[g] for g in OBJECTIVE_NAMES},
            "bound": self.value,
            "method": str(self.method),
            "status": str(self.status),
            "seconds": round(self.seconds, 3),
            "detail": self.detail,
            "scenario": self.scenario,
        }


def unit_weights(objective: str) -> dict[str, float]:
    """Weight 1 on one objective."""
    return {g: float(g == objective) for g in OBJECTIVE_NAMES}


@dataclass(frozen=True)
class WeightedBound:
    """A weighted-sum bound of one grid point: ``shares`` are the weights on normalised G's."""

    trade_off: TradeOff
    shares: dict[str, float]  # on G / scale, summing to 1
    bound: Bound

    def __post_init__(self) -> None:
        object.__setattr__(self, "trade_off", TradeOff(self.trade_off))
        if abs(sum(self.shares.values()) - 1.0) > 1e-9:
            raise ValueError(f"shares must sum to 1, got {self.shares}")


@dataclass(frozen=True)
class BoundSet:
    """Ideal-point bounds per objective and weighted-sum bounds over the grids."""

    instance: str
    ideal: dict[str, Bound]  # G1..G4 -> the best bound on that objective alone
    weighted: tuple[WeightedBound, ...]
    scales: dict[str, float]  # the normalisation of the grids (ideal bounds, 1 where 0)
    candidates: tuple[Bound, ...]  # every single-objective bound computed, best or not
    seconds: float
    settings: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if set(self.ideal) != set(OBJECTIVE_NAMES):
            raise ValueError("an ideal-point bound per objective G1..G4 is needed")
        for g, b in self.ideal.items():
            if b.weights != unit_weights(g):
                raise ValueError(f"the ideal-point bound of {g} must weigh {g} alone")

    @property
    def ideal_point(self) -> np.ndarray:
        """``(4,)`` the ideal-point bound vector."""
        return np.array([self.ideal[g].value for g in OBJECTIVE_NAMES], dtype=float)

    @property
    def proven(self) -> bool:
        """True when every relaxation behind the set was solved to optimality."""
        return all(b.status == BoundStatus.OPTIMAL for b in self.all_bounds())

    def all_bounds(self) -> list[Bound]:
        """Ideal-point bounds first, then the grid's."""
        return [self.ideal[g] for g in OBJECTIVE_NAMES] + [w.bound for w in self.weighted]

    def table(self) -> pd.DataFrame:
        """One row per bound (ideal point and grid)."""
        rows = [
            {
                "kind": "ideal",
                "trade_off": g,
                **{f"share_{h}": float(h == g) for h in OBJECTIVE_NAMES},
                **self.ideal[g].as_row(),
            }
            for g in OBJECTIVE_NAMES
        ]
        rows += [
            {
                "kind": "weighted",
                "trade_off": str(w.trade_off),
                **{f"share_{h}": w.shares.get(h, 0.0) for h in OBJECTIVE_NAMES},
                **w.bound.as_row(),
            }
            for w in self.weighted
        ]
        return pd.DataFrame(rows)

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (``matec-bounds/1``)."""

        def bound(b: Bound) -> dict[str, Any]:
            out = asdict(b)
            out["method"], out["status"] = str(b.method), str(b.status)
            return out

        return {
            "format": FORMAT,
            "instance": self.instance,
            "proven": self.proven,
            "seconds": round(self.seconds, 3),
            "settings": self.settings,
            "scales": self.scales,
            "ideal": {g: bound(self.ideal[g]) for g in OBJECTIVE_NAMES},
            "weighted": [
                {"trade_off": str(w.trade_off), "shares": w.shares, "bound": bound(w.bound)}
                for w in self.weighted
            ],
            "candidates": [bound(b) for b in self.candidates],
        }

    def write(self, out: str | Path) -> list[Path]:
        """``bounds.json`` and ``bounds.csv`` in a folder (created if needed)."""
        from matec.outputs import make_folder

        folder = make_folder(out, "--out")
        paths = [folder / "bounds.json", folder / "bounds.csv"]
        paths[0].write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")
        self.table().to_csv(paths[1], index=False)
        return paths


# ----- the single-objective bounds ---------------------------------------------------------------
def _status(proven: bool) -> BoundStatus:
    return BoundStatus.OPTIMAL if proven else BoundStatus.TIME_LIMIT


class BoundSetInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM) during :func:`lower_bound_set`, with the bounds proven up to then
    (``bounds``: each valid, its status saying how far its relaxation got; none for an
    objective not reached yet). A caller that does not handle it sees a KeyboardInterrupt;
    ``matec bound`` prints them."""

    def __init__(self, bounds: list[Bound]) -> None:
        super().__init__(bounds)
        self.bounds = bounds


def _routing_candidates(
    instance: Instance,
    arcs: ArcCosts,
    time_limit: float,
    on_round: Callable[[int, float], None] | None = None,
) -> list[Bound]:
    """G1 and G3 from one routing solve on the unloaded metres (both are affine in them)."""
    try:
        solved: RoutingBound = routing_bound(
            arcs,
            time_weight=1.0,
            energy_weight=0.0,
            time_limit=time_limit,
            integral=True,
            on_round=on_round,
        )
    except RoutingInterrupted as stop:
        kept = _from_routing(instance, arcs, stop.bound, BoundStatus.INTERRUPTED)
        raise BoundSetInterrupted(kept) from None
    return _from_routing(instance, arcs, solved, _status(solved.proven_optimal))


def _from_routing(
    instance: Instance, arcs: ArcCosts, solved: RoutingBound, status: BoundStatus
) -> list[Bound]:
    """The G1 and G3 bounds of one routing bound on the unloaded metres."""
    p = instance.parameters
    g1 = solved.value
    metres = g1 - float(arcs.task_time.sum())  # the tasks' own seconds are the same always
    detail = f"least unloaded metres {metres:g} ({solved.rounds} MILP rounds, {solved.cuts} cuts)"
    g3 = p.energy_unloaded * metres + float(arcs.task_energy.sum())
    key = ""
    if solved.routes is not None:
        ids, agvs = arcs.costs.task_ids, arcs.costs.agv_ids
        key = Scenario(agvs, tuple(tuple(ids[k] for k in r) for r in solved.routes)).key
    return [
        Bound(unit_weights("G1"), g1, BoundMethod.ROUTING, status, solved.seconds, detail, key),
        Bound(unit_weights("G3"), g3, BoundMethod.ROUTING, status, 0.0, detail, key),
    ]


def _makespan_candidates(
    instance: Instance,
    arcs: ArcCosts,
    totals: dict[str, Bound],
    time_limit: float,
    set_started: float,
    out: list[Bound],
) -> None:
    """G2 and G4 by the average, single-task and capacity arguments (:mod:`.makespan`),
    appended to ``out`` one by one (an interrupt keeps those found)."""
    from matec.relaxation.capacity import StationCosts

    p, m = instance.parameters, arcs.n_agvs
    started = time.perf_counter()
    for total, peak in (("G1", "G2"), ("G3", "G4")):
        source = totals[total]
        value = average_bound(source.value, m, integral=peak == "G2")
        out.append(
            Bound(
                unit_weights(peak),
                value,
                BoundMethod.AVERAGE,
                source.status,
                0.0,
                f"{total} bound / {m} AGVs",
            )
        )
    g2_single = single_task_bound(arcs, 1.0, 0.0)
    g4_single = single_task_bound(arcs, 0.0, 1.0)
    out.append(
        Bound(
            unit_weights("G2"),
            g2_single,
            BoundMethod.SINGLE_TASK,
            BoundStatus.OPTIMAL,
            0.0,
            "dearest task's cheapest route",
        )
    )
    out.append(
        Bound(
            unit_weights("G4"),
            g4_single,
            BoundMethod.SINGLE_TASK,
            BoundStatus.OPTIMAL,
            0.0,
            "dearest task's cheapest route",
        )
    )
    stations = StationCosts.from_instance(instance)
    windows = station_windows(arcs, stations.pod_to_station, stations.station_to_pod)
    g2_cap = capacity_bound(windows, arcs.n_tasks)
    seconds = time.perf_counter() - started
    out.append(
        Bound(
            unit_weights("G2"),
            float(g2_cap),
            BoundMethod.CAPACITY,
            BoundStatus.OPTIMAL,
            seconds,
            f"{arcs.n_tasks} dwells over {len(windows.earliest_start)} workstations",
        )
    )
    if p.energy_model == "per_second":
        rate = min(p.energy_loaded, p.energy_unloaded)
        for b in [b for b in out if b.weights["G2"] == 1.0]:
            out.append(
                Bound(
                    unit_weights("G4"),
                    rate * b.value,
                    b.method,
                    b.status,
                    0.0,
                    f"{rate:g} J/s x the G2 bound ({b.method})",
                )
            )
    for peak, weights in (("G2", (1.0, 0.0)), ("G4", (0.0, 1.0))):
        seconds = CONFIGURATION_SHARES[peak] * time_limit
        left = SET_BUDGET * time_limit - (time.perf_counter() - set_started)
        # G2: the set's budget less the time so far; G4: its share, or what G2 left of it
        seconds = max(seconds, left) if peak == "G2" else min(seconds, left)
        found = _configuration_candidate(arcs, peak, weights, out, seconds)
        if found is not None:
            out.append(found)
        if peak == "G2":  # what is left of the set's budget before G4's share
            left = SET_BUDGET * time_limit - (time.perf_counter() - set_started)
            partition = _partition_candidate(
                arcs, out, totals["G1"].value, left - CONFIGURATION_SHARES["G4"] * time_limit
            )
            if partition is not None:
                out.append(partition)


def _partition_candidate(
    arcs: ArcCosts, known: list[Bound], g1: float, seconds: float
) -> Bound | None:
    """The route-partition bound on G2 above the best of ``known`` (None if none was proven);
    ``g1`` the G1 bound (every scenario's routes sum to at least it)."""
    from matec.bounds.partition import partition_bound

    if seconds < 1.0:
        return None
    lower = max(b.value for b in known if b.weights == unit_weights("G2"))
    try:
        found = partition_bound(arcs, 1.0, 0.0, lower=lower, seconds=seconds, total=g1)
    except ValueError:  # a task of zero cost: the route programme's units do not apply
        return None
    if found is None or found.value <= lower:
        return None
    return Bound(
        unit_weights("G2"),
        found.value,
        BoundMethod.PARTITION,
        _status(found.proven_optimal),
        found.seconds,
        f"set-partitioning MIP of the AGVs' task sets ({found.steps} limits, {found.columns} sets)",
    )


def _configuration_candidate(
    arcs: ArcCosts,
    peak: str,
    weights: tuple[float, float],
    known: list[Bound],
    seconds: float,
) -> Bound | None:
    """The route-configuration bound above the best of ``known`` (None if none was certified)."""
    from matec.bounds.configuration import configuration_bound
    from matec.bounds.partition import MAX_TASKS as PARTITION_TASKS

    if seconds < 1.0:
        return None
    lower = max(b.value for b in known if b.weights == unit_weights(peak))
    # G2 beyond the partition bound's sizes: the time left after the threshold goes to
    # ng-routes (on smaller sets the partition bound and G4 use it). Not the subset-row cuts:
    # their pricing is far slower and lifted none of these sets (docs/experiments.md)
    ng_routes = peak == "G2" and arcs.n_tasks > PARTITION_TASKS
    try:
        found = configuration_bound(
            arcs, *weights, lower=lower, seconds=seconds, ng_routes=ng_routes
        )
    except ValueError:  # a task of zero cost: the route programme does not apply
        return None
    if not found.certified or found.value <= lower:
        return None
    return Bound(
        unit_weights(peak),
        found.value,
        BoundMethod.CONFIGURATION,
        _status(found.proven_optimal),
        found.seconds,
        f"covering LP of the AGVs' routes ({found.steps} limits, {found.columns} columns)",
    )


def _enumerated(instance: Instance) -> tuple[np.ndarray, str] | None:
    """Every scenario's relaxation vector (capacity bounds where affordable); None if too many."""
    from matec.relaxation.capacity import tighten_table
    from matec.relaxation.enumerate import count_for, scenario_table

    if count_for(instance) > ENUMERATION_LIMIT:
        return None
    table = tighten_table(instance, scenario_table(instance), "auto")
    return table[list(OBJECTIVE_NAMES)].to_numpy(dtype=float), str(table.attrs["relaxation"])


# ----- the grid ---------------------------------------------------------------------------------
def weight_grid(steps: Sequence[float] = GRID_STEPS) -> list[tuple[TradeOff, dict[str, float]]]:
    """Shares on normalised objectives: the (G1, G2) and (G3, G4) lines and G1..G4 together."""
    grid: list[tuple[TradeOff, dict[str, float]]] = []
    for trade, (a, b) in ((TradeOff.TIME, ("G1", "G2")), (TradeOff.ENERGY, ("G3", "G4"))):
        for s in steps:
            grid.append((trade, {a: 1.0 - s, b: s}))
    for shares in ((0.25, 0.25, 0.25, 0.25), (0.4, 0.1, 0.4, 0.1), (0.1, 0.4, 0.1, 0.4)):
        grid.append((TradeOff.ALL, dict(zip(OBJECTIVE_NAMES, shares, strict=True))))
    return grid


def _weights(shares: Mapping[str, float], scales: Mapping[str, float]) -> dict[str, float]:
    return {g: shares.get(g, 0.0) / scales[g] for g in OBJECTIVE_NAMES}


def _weighted_bound(
    weights: dict[str, float], ideal: dict[str, Bound], enumerated: tuple[np.ndarray, str] | None
) -> Bound:
    """The better of the ideal-point combination and, if enumerated, the scenarios' minimum."""
    combination = sum(weights[g] * ideal[g].value for g in OBJECTIVE_NAMES)
    status = _status(
        all(ideal[g].status == BoundStatus.OPTIMAL for g in OBJECTIVE_NAMES if weights[g])
    )
    best = Bound(
        weights, combination, BoundMethod.COMBINATION, status, 0.0, "sum of w_i x ideal-point bound"
    )
    if enumerated is not None:
        vectors, relaxation = enumerated
        w = np.array([weights[g] for g in OBJECTIVE_NAMES])
        value = float((vectors @ w).min())
        if value > combination:
            best = Bound(
                weights,
                value,
                BoundMethod.ENUMERATION,
                BoundStatus.OPTIMAL,
                0.0,
                f"least w·z over {len(vectors):,} scenarios ({relaxation} bounds)",
            )
    return best


def lower_bound_set(
    instance: Instance,
    *,
    time_limit: float = DEFAULT_TIME_LIMIT,
    steps: Sequence[float] = GRID_STEPS,
    on_round: Callable[[int, float], None] | None = None,
) -> BoundSet:
    """The lower-bound set of ``instance`` (module docstring; proofs in docs/bounds.md).

    ``on_round(round, G1 bound so far)`` follows the routing relaxation (progress).
    """
    if not (math.isfinite(time_limit) and time_limit > 0):
        raise MatecInputError(
            "--time-limit", f"must be a positive number of seconds, got {time_limit}"
        )
    if len(instance.tasks) > MAX_TASKS:
        raise MatecInputError(
            "tasks",
            f"{len(instance.tasks)} tasks: the bound set's routing "
            f"MILP takes at most {MAX_TASKS} (its size grows with the square)",
        )
    started = time.perf_counter()
    arcs = ArcCosts.from_instance(instance)
    candidates = _routing_candidates(instance, arcs, time_limit, on_round)
    totals = {"G1": candidates[0], "G3": candidates[1]}
    try:
        _makespan_candidates(instance, arcs, totals, time_limit, started, candidates)
        enumerated = _enumerated(instance)
    except KeyboardInterrupt:
        raise BoundSetInterrupted(candidates) from None
    if enumerated is not None:
        vectors, relaxation = enumerated
        for i, g in enumerate(OBJECTIVE_NAMES):
            candidates.append(
                Bound(
                    unit_weights(g),
                    float(vectors[:, i].min()),
                    BoundMethod.ENUMERATION,
                    BoundStatus.OPTIMAL,
                    0.0,
                    f"least {g} over {len(vectors):,} scenarios ({relaxation} bounds)",
                )
            )
    ideal = {
        g: max(
            (b for b in candidates if b.weights == unit_weights(g)),
            key=lambda b: (b.value, b.status == BoundStatus.OPTIMAL),
        )
        for g in OBJECTIVE_NAMES
    }
    scales = {g: ideal[g].value if ideal[g].value > 0 else 1.0 for g in OBJECTIVE_NAMES}
    weighted = tuple(
        WeightedBound(trade, shares, _weighted_bound(_weights(shares, scales), ideal, enumerated))
        for trade, shares in weight_grid(steps)
    )
    return BoundSet(
        instance=instance.name,
        ideal=ideal,
        weighted=weighted,
        scales=scales,
        candidates=tuple(candidates),
        seconds=time.perf_counter() - started,
        settings={"time_limit": time_limit, "enumerated": enumerated is not None},
    )
