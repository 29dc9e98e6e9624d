"""The exact non-dominated set inside one model: the epsilon-constraint zone search.

:func:`front_in_model` needs of its caller only a :class:`ZoneSolver` (the instance, a log and a
timed solve): the fixed-scenario front (:func:`matec.milp.solve.solve_scenario_front`, whose
:class:`~matec.milp.deadlines.DeadlineSearch` is one) and the assignment-free front
(:mod:`matec.milp.free`) share it.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any, Protocol

import numpy as np

from matec.errors import MatecInputError
from matec.instance import Instance
from matec.milp import horizon as hz
from matec.milp import zone_pruning as zp
from matec.milp.deadlines import DeadlineSearch
from matec.milp.handles import Ability, SolveHandle
from matec.milp.solvers import SolveOutcome
from matec.objectives import OBJECTIVE_NAMES, Objectives
from matec.schedule import Schedule
from matec.search.cbs import Budget


class ZoneSolver(Protocol):
    """What the zone search needs of its caller."""

    instance: Instance
    log: list[str]

    def solve(self, handle: SolveHandle, weights: dict[str, float]) -> SolveOutcome:
        """Solve ``handle`` for ``weights`` (and count the seconds)."""

    def others_least(self) -> dict[str, tuple[float, float]]:
        """AGV -> least G1 and G3 of the other AGVs' part of every schedule (may be empty)."""


@dataclass(frozen=True)
class ZoneRecord:
    """What the search concluded about one zone: its bounds and its lex-minimiser (None: empty).

    ``proven``: the conclusion holds at every horizon (closed by the relaxation bounds, or shown
    by :func:`late_rows_harmless` for the model's deadlines), so a larger model may reuse it.
    """

    zone: tuple[float, ...]
    limits: dict[str, float]
    point: Objectives | None = None
    schedule: Schedule | None = None
    proven: bool = False

    def __post_init__(self) -> None:
        if (self.point is None) != (self.schedule is None):
            raise ValueError("a zone's point comes with its schedule")


def granularity(instance: Instance) -> dict[str, float]:
    """Smallest possible difference of two values of each objective (times: 1 s)."""
    from math import gcd

    p = instance.parameters
    rates = (p.energy_loaded, p.energy_unloaded)
    step = float(gcd(*map(int, rates))) if all(float(r).is_integer() for r in rates) else 1e-3
    return {"G1": 1.0, "G2": 1.0, "G3": step, "G4": step}


def upper_values(search: DeadlineSearch, deadlines: dict[str, int]) -> dict[str, float]:
    """Largest value each objective can take inside a model with these deadlines.

    An AGV finishing ``x`` s after its bound has at most ``x`` extra seconds (and metres), each
    costing at most the larger rate, so its energy is at most its bound plus ``max rate * x``.
    """
    p = search.instance.parameters
    rate = max(p.energy_loaded, p.energy_unloaded)
    hb = search.hb
    busy = hb.busy()
    extra = {a: deadlines[a] - hb.times[a] for a in busy}
    return {
        "G1": float(sum(deadlines[a] for a in busy)),
        "G2": float(max((deadlines[a] for a in busy), default=0)),
        "G3": sum(hb.energies[a] + rate * extra[a] for a in busy),
        "G4": max((hb.energies[a] + rate * extra[a] for a in busy), default=0.0),
    }


def check_names(objectives: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """The objectives of a front, each once, in the given order (checked)."""
    names = tuple(dict.fromkeys(objectives))
    if not names or any(n not in OBJECTIVE_NAMES for n in names):
        raise MatecInputError("objectives", f"need a non-empty subset of {list(OBJECTIVE_NAMES)}")
    return names


def zone_weights(
    search: DeadlineSearch, handle: SolveHandle, names: tuple[str, ...]
) -> dict[str, float]:
    """Weights making ``f1 + sum_i w_i f_i`` lexicographic (f1 first, then a positive sum)."""
    eps = granularity(search.instance)
    upper = upper_values(search, handle.deadlines)
    lb = search.hb.objectives.as_dict()
    rest = names[1:]
    weights = {names[0]: 1.0}
    for n in rest:
        spread = max(0.0, upper[n] - lb[n]) + eps[n]
        weights[n] = 0.5 * eps[names[0]] / (len(rest) * spread)
    return weights


#: how :func:`front_in_model` without a model ends at a zone only a model could solve
NEEDS_MODEL = "a zone needs the model"


def front_in_model(
    search: ZoneSolver,
    handle: SolveHandle | None,
    names: tuple[str, ...],
    weights: dict[str, float],
    bound_rows: Any = None,
    records: list[ZoneRecord] | None = None,
    known: dict[tuple[float, ...], ZoneRecord] | None = None,
    start_for: Callable[[dict[str, float]], Schedule | None] | None = None,
    zone_model: Callable[[dict[str, float]], SolveHandle | None] | None = None,
    on_stop: Callable[[dict[str, float], SolveOutcome, SolveHandle], None] | None = None,
    by_search: Callable[[tuple[float, ...], dict[str, float]], ZoneRecord | None] | None = None,
    beside: Callable[[tuple[float, ...], dict[str, float], Budget], ZoneRecord | None]
    | None = None,
) -> tuple[list[tuple[Objectives, Schedule]], str]:
    """All non-dominated points inside one model by search zones (local upper bounds).

    Each zone ``u`` over the objectives after the first is searched by ``lex-min (f1, sum)``
    subject to ``f_i <= u_i - eps_i`` (changeable bounds; G2 as switched-off finish arcs). A point
    found splits every zone it lies strictly inside into one zone per objective; zones inside
    another zone are dropped; an infeasible zone is done. The minimiser of a zone is always
    non-dominated, found points lie outside every remaining zone, and every non-dominated point
    lies in some zone, so the search ends with the complete set.

    ``bound_rows`` (``(C, 4)`` G1..G4 lower-bound vectors, every schedule in the model at least
    one of them: the capacity replays) closes a zone without a solve when every row exceeds one
    of its bounds (:func:`~matec.milp.horizon.zone_is_empty`) — the infeasibility proofs are the
    slow solves of a front.

    ``records`` (if given) receives one :class:`ZoneRecord` per zone searched; a zone found in
    ``known`` (records proven at every horizon, from a smaller model) is taken from there
    without a solve: its minimiser is non-dominated at every horizon, or it holds none.

    ``start_for`` (if given) proposes a valid schedule inside a zone's bounds (or None), given
    to the zone's solve as a MIP start when the model holds it. ``zone_model`` (if given) may
    return a smaller model for a zone's bounds that holds the zone's minimiser in ``handle``
    whenever there is one (deadlines every schedule of the zone meets); the zone is then solved
    there, with the same weights. ``by_search`` (if given) may answer a zone before any solve
    with a record proven at every horizon (:func:`matec.milp.cbs_zones.zone_by_cbs`: a
    non-dominated point of the zone's least ``f1``, or none), or return None. ``beside`` (if
    given) is such a search run beside a zone's solve (:func:`matec.milp.solvers.beside`: a
    core is spare), stopped once the solve has; its record, when it has one first, answers
    the zone and the solve is cancelled.

    Without a model (``handle`` None: the zones ``bound_rows`` and ``by_search`` answer) the
    search ends with :data:`NEEDS_MODEL` at the first zone they leave open.

    A zone whose solve stops at a limit ends the search (``"solver stopped ..."``): the points
    found so far are returned, followed by that zone's incumbent if it has one (a valid schedule,
    not proven non-dominated); ``on_stop`` (if given) receives the zone's bounds, the outcome
    (with the solver's dual bound) and the model it was solved on.
    """
    eps = granularity(search.instance)
    rest = names[1:]
    points: list[tuple[Objectives, Schedule]] = []
    zones: list[tuple[float, ...]] = [tuple(float("inf") for _ in rest)]
    while zones:
        zone = zones.pop()
        limits = {n: u - eps[n] for n, u in zip(rest, zone, strict=True) if u != float("inf")}
        if bound_rows is not None and limits and hz.zone_is_empty(bound_rows, limits):
            search.log.append(f"zone {limits} empty by the relaxation bounds")
            if records is not None:
                records.append(ZoneRecord(zone, limits, proven=True))
            continue
        reused = (known or {}).get(zone)
        if reused is not None:
            search.log.append(f"zone {limits} taken from the smaller model")
        elif by_search is not None:
            reused = by_search(zone, limits)
            if reused is not None and known is not None:
                known[zone] = reused  # proven at every horizon: a widened model reuses it
        if reused is None and handle is None:
            return points, NEEDS_MODEL
        if reused is None:
            assert handle is not None
            target = zone_target(search, handle, rest, limits, zone_model, start_for)
            outcome, reused = solve_beside(search, target, weights, zone, limits, beside)
            if reused is not None:
                search.log.append(f"zone {limits} answered by the search beside its solve")
                if known is not None:
                    known[zone] = reused
            elif outcome.status == "infeasible":
                reused = ZoneRecord(zone, limits)
            elif outcome.status != "optimal":
                if on_stop is not None:
                    on_stop(limits, outcome, target)
                if outcome.has_solution:  # never lose the zone's incumbent (not proven minimal)
                    points.append((target.values(), target.extract()))
                    search.log.append(f"zone {limits} stopped with an incumbent")
                release(handle, rest)
                return points, f"solver stopped ({outcome.message})"
            else:
                reused = ZoneRecord(zone, limits, target.values(), target.extract())
        if records is not None:
            records.append(reused)
        if reused.point is None:
            continue
        values, schedule = reused.point, reused.schedule
        assert schedule is not None
        points.append((values, schedule))
        found = tuple(values.as_dict()[n] for n in rest)
        search.log.append(f"point {len(points)}: {values.as_dict()}")
        zones.append(zone)
        split: list[tuple[float, ...]] = []
        for box in zones:
            if all(zi < ui - 1e-9 for zi, ui in zip(found, box, strict=True)):
                split += [box[:j] + (found[j],) + box[j + 1 :] for j in range(len(rest))]
            else:
                split.append(box)
        zones = [
            box
            for i, box in enumerate(split)
            if not any(
                j != i
                and all(a <= b for a, b in zip(box, other, strict=True))
                and (box != other or j < i)
                for j, other in enumerate(split)
            )
        ]
    if handle is not None:
        release(handle, rest)
    return points, "complete"


def zone_target(
    search: ZoneSolver,
    handle: SolveHandle,
    rest: tuple[str, ...],
    limits: dict[str, float],
    zone_model: Callable[[dict[str, float]], SolveHandle | None] | None,
    start_for: Callable[[dict[str, float]], Schedule | None] | None,
) -> SolveHandle:
    """The model a zone is solved on (``zone_model``'s smaller one, else ``handle``), with the
    zone's bounds on ``rest`` set (None: unbounded), the arcs outside its route caps fixed and
    ``start_for``'s start given."""
    target = (zone_model(limits) if zone_model is not None else None) or handle
    for n in rest:
        target.set_upper(n, limits.get(n))
    if zp.PRUNE_ZONES and Ability.PRUNE_ZONE in target.abilities:
        fixed = target.prune_zone(limits, search.others_least())
        if fixed:
            search.log.append(f"zone {limits}: {fixed} arcs outside its route caps")
    start = start_for(limits) if start_for is not None else None
    if start is not None:
        with contextlib.suppress(ValueError):  # outside the model: no start
            target.give_start(start)
    return target


def solve_beside(
    search: ZoneSolver,
    target: SolveHandle,
    weights: dict[str, float],
    zone: tuple[float, ...],
    limits: dict[str, float],
    beside: Callable[[tuple[float, ...], dict[str, float], Budget], ZoneRecord | None] | None,
) -> tuple[SolveOutcome, ZoneRecord | None]:
    """A zone's solve, and the record of the search ``beside`` it (None: none given, or it
    stopped once the solve had); a record cancels the solve."""
    if beside is None:
        return search.solve(target, weights), None
    from matec.milp.levels import run_beside

    answers, outcome = run_beside(
        lambda budget: beside(zone, limits, budget),
        lambda record: record is not None,
        partial(search.solve, target, weights),
    )
    return outcome, answers[0] if answers else None


def release(handle: SolveHandle, rest: tuple[str, ...]) -> None:
    """Drop the zone bounds of ``rest`` (and the arcs fixed for them) from ``handle``."""
    for n in rest:
        handle.set_upper(n, None)
    if Ability.PRUNE_ZONE in handle.abilities:
        handle.prune_zone({})


def late_rows_harmless(
    rows: np.ndarray,
    record: ZoneRecord,
    points: list[Objectives],
    names: tuple[str, ...],
) -> bool:
    """True when no schedule at least one of ``rows`` (G1..G4 lower-bound vectors, together
    covering a set of schedules outside the model) can change ``record``'s conclusion.

    A row is harmless when it violates one of the zone's bounds (its schedules are not in the
    zone), when it is worse than the zone's minimiser in the first objective (they cannot precede
    it), or when a found point weakly dominates it (they add no new vector: a schedule of the
    model that is at most them lies in the zone and does not precede the minimiser).
    """
    columns = {n: i for i, n in enumerate(OBJECTIVE_NAMES)}
    ok = np.zeros(len(rows), dtype=bool)
    for name, bound in record.limits.items():
        ok |= rows[:, columns[name]] > bound + hz.tolerance(bound)
    if record.point is not None:
        first = record.point.as_dict()[names[0]]
        ok |= rows[:, columns[names[0]]] > first + hz.tolerance(first)
    for p in points:
        values = p.as_dict()
        ok |= np.all(
            [values[n] <= rows[:, columns[n]] + hz.tolerance(values[n]) for n in names], axis=0
        )
    return bool(ok.all())


def record_holds_late(
    hb: hz.HorizonBounds,
    agv: str,
    delta: int,
    records: list[ZoneRecord],
    points: list[Objectives],
    names: tuple[str, ...],
) -> bool:
    """Every unproven record's conclusion survives the schedules with ``agv`` ``delta`` s late."""
    rows = hz.late_rows(hb, agv, delta)
    return all(r.proven or late_rows_harmless(rows, r, points, names) for r in records)


def zone_uncovered_agvs(
    hb: hz.HorizonBounds,
    deadlines: dict[str, int],
    records: list[ZoneRecord],
    points: list[Objectives],
    names: tuple[str, ...],
) -> list[str]:
    """AGVs whose schedules beyond their deadline could change some zone's conclusion."""
    return [
        a
        for a in hb.busy()
        if not record_holds_late(hb, a, deadlines[a] - hb.times[a] + 1, records, points, names)
    ]


def zone_delay_needed(
    hb: hz.HorizonBounds,
    agv: str,
    records: list[ZoneRecord],
    points: list[Objectives],
    names: tuple[str, ...],
) -> int | None:
    """Least ``delta`` with every record surviving ``agv`` finishing ``delta + 1`` s late (None:
    none below the cap). Monotone: the late rows grow with ``delta``."""

    def holds(delta: int) -> bool:
        return record_holds_late(hb, agv, delta + 1, records, points, names)

    if not holds(hz.CAP):
        return None
    lo, hi = -1, hz.CAP
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if holds(mid):
            hi = mid
        else:
            lo = mid
    return hi


def proven_records(
    hb: hz.HorizonBounds,
    deadlines: dict[str, int],
    records: list[ZoneRecord],
    points: list[Objectives],
    names: tuple[str, ...],
) -> dict[tuple[float, ...], ZoneRecord]:
    """The records whose conclusion holds at every horizon (for reuse in a larger model)."""
    out = {}
    for r in records:
        holds = r.proven or all(
            late_rows_harmless(
                hz.late_rows(hb, a, deadlines[a] - hb.times[a] + 1), r, points, names
            )
            for a in hb.busy()
        )
        if holds:
            out[r.zone] = ZoneRecord(r.zone, r.limits, r.point, r.schedule, proven=True)
    return out
