"""Feasible schedules spread over the trade-offs of a scenario (witnesses for the front's zones).

The epsilon-constraint front (:func:`matec.milp.solve.solve_scenario_front`) starts from the model
whose deadlines contain every schedule as good as the start in the first objective; a zone that
holds only schedules with some AGV later than that looks empty in it, and the zone certificate can
then ask for very long deadlines (a late AGV that raises no bound of the zone). A *witness* — a
valid schedule inside the zone — shows that the zone is not empty; the model only needs to hold
the schedules at most as good as the witness in the first objective, because the zone's
minimiser precedes it (:func:`witness_deadlines`). Witnesses also serve as MIP starts of the
zone solves (:func:`best_in_zone`).

The pool comes from prioritized planning in every priority order with a few holds of the first
AGV; its non-dominated members are improved (:mod:`matec.milp.improve`, single-AGV moves) with
each later objective first in turn, and the non-dominated ones of all these are kept. Nothing
here is a bound: witnesses are feasible schedules.
"""

from __future__ import annotations

from itertools import permutations

from matec.milp import horizon as hz
from matec.milp.deadlines import DeadlineSearch
from matec.milp.improve import improve_schedule
from matec.milp.network import build_network, idle_blocks
from matec.milp.upper import _plan_order
from matec.milp.zones import ZoneRecord
from matec.objectives import OBJECTIVE_NAMES, Objectives
from matec.schedule import Schedule
from matec.validator import validate_schedule

#: Slack of the planning networks over each AGV's bound (s) and holds of the first AGV (s).
POOL_SLACK = 14
#: (8 s: on `A1:K4,K5|A2:K3,K2|A3:K1` holding A3 8 s lets A1 through first, (229, 86, 86900,
#: 35600), the one witness of the zone G2 <= 90 the other holds miss; benchmark variant
#: ``holds04`` keeps the former 0 and 4 s)
POOL_HOLDS = (0, 4, 8)
#: Scenarios with more busy AGVs than this get no pool (the orders grow factorially).
POOL_MAX_AGVS = 4
#: Rounds of single-AGV improvement per pool member and objective put first.
POOL_ROUNDS = 3

Witness = tuple[Objectives, Schedule]


def _dominates(p: Objectives, q: Objectives, names: tuple[str, ...]) -> bool:
    a, b = p.as_dict(), q.as_dict()
    return all(a[n] <= b[n] for n in names) and any(a[n] < b[n] for n in names)


def witness_pool(search: DeadlineSearch, names: tuple[str, ...]) -> list[Witness]:
    """Valid schedules of the scenario, non-dominated among themselves in ``names``."""
    instance, scenario, hb = search.instance, search.scenario, search.hb
    busy = hb.busy()
    if len(busy) < 2 or len(busy) > POOL_MAX_AGVS or len(names) < 2:
        return []
    blocked = idle_blocks(instance, dict(scenario.items()))
    limit = search.full({a: hb.times[a] + POOL_SLACK for a in busy})
    nets = {
        a: build_network(instance, a, tasks, limit[a], blocked)
        for a, tasks in scenario.items()
        if tasks
    }
    if any(net.unreachable or net.source < 0 for net in nets.values()):
        return []
    found: list[Witness] = []
    if search.start is not None:
        found.append((search.start.values(), search.start))
    for hold in POOL_HOLDS:
        for order in permutations(busy):
            planned = _plan_order(instance, scenario, nets, order, blocked, hold)
            if planned is None:
                continue
            report = validate_schedule(planned, instance)
            if not report.ok:
                continue
            found.append((report.objectives, planned.with_values(report.objectives)))
    found = _non_dominated(found, names)
    pool = list(found)
    for first in names[1:]:
        order_keys = (first, *[n for n in OBJECTIVE_NAMES if n != first])

        def key(o: Objectives, keys: tuple[str, ...] = order_keys) -> tuple[float, ...]:
            return tuple(round(o.as_dict()[n], 6) for n in keys)

        for _, schedule in found:
            better = improve_schedule(
                instance, scenario, schedule, nets, blocked, key, pairs=False, rounds=POOL_ROUNDS
            )
            pool.append((better.values(), better))
    return _non_dominated(pool, names)


def _non_dominated(pool: list[Witness], names: tuple[str, ...]) -> list[Witness]:
    """The members no other member dominates in ``names``, one per vector."""
    kept: list[Witness] = []
    for values, schedule in pool:
        if any(_dominates(v, values, names) for v, _ in pool):
            continue
        if any(all(v.as_dict()[n] == values.as_dict()[n] for n in names) for v, _ in kept):
            continue
        kept.append((values, schedule))
    return kept


def inside(values: Objectives, limits: dict[str, float]) -> bool:
    """True when ``values`` meets every bound ``G_n <= limits[n]``."""
    d = values.as_dict()
    return all(d[n] <= u + hz.tolerance(u) for n, u in limits.items())


def best_in_zone(
    pool: list[Witness], limits: dict[str, float], *, weights: dict[str, float]
) -> Schedule | None:
    """The pool's schedule of least weighted value inside the zone (None: none inside)."""
    candidates = [(hz.weighted(v, weights), s) for v, s in pool if inside(v, limits)]
    return min(candidates, key=lambda c: c[0])[1] if candidates else None


def witnessed(records: list[ZoneRecord], pool: list[Witness]) -> dict[int, Witness]:
    """Record index -> a witness, for each record the model found empty (unproven) although a
    pool schedule lies in its zone (the one least in the first objective)."""
    out = {}
    for i, r in enumerate(records):
        if r.proven or r.point is not None:
            continue
        inside_zone = [w for w in pool if inside(w[0], r.limits)]
        if inside_zone:
            out[i] = min(inside_zone, key=lambda w: tuple(w[0].as_dict().values()))
    return out


def witness_deadlines(
    search: DeadlineSearch, witnesses: list[Witness], first: str
) -> dict[str, int]:
    """Deadlines holding every schedule at most as good in ``first`` as some witness (its
    zone's minimiser precedes the witness, and a later-than-these schedule is worse than it);
    the witnesses' own finishing times when the first objective gives no such bound."""
    out: dict[str, int] = {}
    for values, schedule in witnesses:
        needed = hz.containment_deadlines(
            search.hb, hz.unit_weights(first), values.as_dict()[first]
        )
        if needed is None:
            needed = {a: schedule.route(a).finish for a in search.hb.busy()}
        for a, d in needed.items():
            out[a] = max(out.get(a, 0), d)
    return out
