"""Lower bounds on what the other AGVs need, whatever one AGV does (the scenario without it).

Take any valid schedule of a scenario and drop AGV ``a`` from it: what remains is a valid
schedule of the instance without ``a`` and its tasks. The other AGVs' conflicts among themselves,
their services and legs are unchanged, ``a``'s cells only ever constrained them, and each parks
until the last of them finishes, which is no later than before. Hence the exact optimum of each
objective over the other AGVs alone — computed by the same exact solve on the smaller scenario,
proven at every horizon — bounds their part of every schedule of the scenario, however late
``a`` finishes:

* ``sum_{b != a} finish_b >= G1*``, ``max_{b != a} finish_b >= G2*``;
* ``sum_{b != a} energy_b >= G3*``, ``max_{b != a} energy_b >= G4*``.

An objective whose smaller solve is not proven keeps the smaller scenario's relaxation bound
(a valid bound in any case). :func:`matec.milp.horizon.late_rows` combines these with AGV
``a``'s own lateness: a late ``a`` no longer leaves the others free to improve their maxima.

Before any model (after the start schedule, where that leaves some AGV enough slack to
matter), :func:`search_others` gives every AGV its others' G1 by conflict-based search (exact,
or the search's proven bound where its budget stops it; cheap: the automata are those of the
full scenario's searches), and from it a G3 bound: under ``per_second`` each other AGV ``b``
uses at least its bound's energy ``E_b`` plus ``r = min(E_L, E_UL)`` per second beyond its
bound's time ``T_b``, so ``sum_{b != a} energy_b >= sum E_b + r (G1* - sum T_b)``. Every
deadline and zone argument then starts from these.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from matec.errors import MatecInputError
from matec.instance import Instance
from matec.milp.formulation import SolverSettings
from matec.milp.horizon import late_rows
from matec.milp.zones import ZoneRecord, granularity, late_rows_harmless
from matec.objectives import OBJECTIVE_NAMES, Objectives
from matec.scenario import Scenario
from matec.vocabulary import Status

if TYPE_CHECKING:
    from matec.milp.deadlines import DeadlineSearch
    from matec.milp.horizon import HorizonBounds

#: Seconds at most per objective of a smaller scenario (beyond: its relaxation bound is used).
SUBSET_TIME_LIMIT = 20.0


def without_agv(instance: Instance, scenario: Scenario, agv: str) -> tuple[Instance, Scenario]:
    """The instance without ``agv`` and its tasks, and the scenario of the others."""
    dropped = set(scenario.tasks_of(agv))
    smaller = replace(
        instance,
        name=f"{instance.name}-without-{agv}",
        agvs=tuple(a for a in instance.agvs if a.id != agv),
        tasks=tuple(k for k in instance.tasks if k.id not in dropped),
    )
    rest = [tasks for a, tasks in scenario.items() if a != agv]
    return smaller, Scenario.from_lists(smaller, rest)


#: Bound the others' G1 by conflict-based search before the first model (benchmark variant
#: ``noothers``).
OTHERS_BY_SEARCH = True
#: the budget of each such search (CPU seconds, expanded nodes); at a stop its bound is used
OTHERS_SEARCH_SECONDS = 1.0
OTHERS_SEARCH_NODES = 5_000
#: ... only where the start's G1 lets some AGV finish at least this many seconds after its
#: bound (a smaller model is solved faster than the searches start)
OTHERS_MIN_SLACK = 8


def search_others(search: DeadlineSearch) -> None:
    """Give ``search.hb`` every busy AGV's others' G1 bound by conflict-based search, and the G3
    bound it implies (module docstring); only with three or more busy AGVs (with two, the other
    one alone is its relaxation bound), automata small enough for the search, and a start
    (if any) whose G1 leaves some AGV :data:`OTHERS_MIN_SLACK` seconds."""
    from matec.milp.horizon import HorizonBounds, containment_deadlines, unit_weights
    from matec.milp.levels import CBS_MAX_LOCAL
    from matec.search.cbs import CBSStatus, cbs_scenario
    from matec.search.joint import probe_size

    hb = search.hb
    busy = hb.busy()
    if not OTHERS_BY_SEARCH or len(busy) < 3:
        return
    if search.start is not None:
        needed = containment_deadlines(hb, unit_weights("G1"), search.start.values().G1)
        if needed is not None and max(needed[a] - hb.times[a] for a in busy) < OTHERS_MIN_SLACK:
            return
    if probe_size(search.instance, search.scenario) > CBS_MAX_LOCAL:
        return
    rows = dict(hb.others or {})
    for agv in busy:
        try:
            smaller, rest = without_agv(search.instance, search.scenario, agv)
        except MatecInputError:  # the smaller instance is not a valid one: no bound
            continue
        found = cbs_scenario(
            smaller, rest, max_nodes=OTHERS_SEARCH_NODES, time_limit=OTHERS_SEARCH_SECONDS
        )
        if found.bound_g1 is None:
            continue  # no schedule of the others (the solve itself finds out)
        search.others_g1[agv] = (found.bound_g1, found.status == CBSStatus.OPTIMAL)
        small = HorizonBounds.of(smaller, rest, search.settings.relaxation)
        relaxed = small.objectives
        # the MDTSP's per-AGV times and energies (the same with or without the replays)
        g1 = max(found.bound_g1, sum(small.times.values()))
        g3 = sum(small.energies.values()) + small.second_cost * (g1 - sum(small.times.values()))
        row = np.array([g1, relaxed.G2, max(g3, relaxed.G3), relaxed.G4], dtype=np.float64)
        rows[agv] = np.maximum(rows[agv], row) if agv in rows else row
    if not search.others_g1:
        return
    search.hb = replace(hb, others=rows)
    search.log.append(
        "the others' G1 by conflict-based search: "
        + ", ".join(
            f"without {a} {'=' if proven else '>='} {g1}"
            for a, (g1, proven) in search.others_g1.items()
        )
    )


def others_bound(
    instance: Instance,
    scenario: Scenario,
    agv: str,
    names: tuple[str, ...],
    settings: SolverSettings,
    above: dict[str, float] | None = None,
    below: dict[str, list[float]] | None = None,
    g1_optimum: int | None = None,
) -> np.ndarray:
    """``(4,)`` G1..G4 lower bounds of the other AGVs' part of every schedule (see module
    docstring); objectives not in ``names`` keep the smaller scenario's relaxation bound.

    ``above`` (objective -> value): for these it suffices to know whether the others can reach
    ``G_n <= above[n]``; when :func:`unreachable` proves they cannot, the bound is the next value
    above it (no optimum solved). The smaller scenario's planning schedule comes first
    (:func:`planned_objectives`): where it attains the relaxation bound, that is the optimum (no
    solve); where it is at most ``above[n]``, the others reach it (no reachability check).

    ``below`` (objective -> values, for the maxima G2 and G4): when ``above[n]`` is reachable,
    the thresholds at which the caller compares the bound; instead of the optimum, the largest
    of them the others provably cannot reach is found by bisection on :func:`unreachable`
    (``SUBSET_BISECTION``), the bound being the next value above it.

    ``g1_optimum``: the others' G1 optimum when already proven (:func:`search_others`; no
    solve of G1)."""
    from matec.milp.horizon import HorizonBounds, tolerance
    from matec.milp.solve import solve_scenario

    smaller, rest = without_agv(instance, scenario, agv)
    hb = HorizonBounds.of(smaller, rest, settings.relaxation)
    relaxed = hb.objectives.as_dict()
    limit = min(settings.time_limit or SUBSET_TIME_LIMIT, SUBSET_TIME_LIMIT)
    sub_settings = replace(settings, time_limit=limit)
    step = granularity(smaller)
    planned = planned_objectives(smaller, rest) if SUBSET_WITNESS and names else None
    out = []
    for name in OBJECTIVE_NAMES:
        value = float(relaxed[name])
        if name == "G1" and g1_optimum is not None:
            out.append(max(value, float(g1_optimum)))
            continue
        if name in names:
            target = (above or {}).get(name) if SUBSET_FEASIBILITY else None
            if target is not None and value > target:  # the relaxation already says so
                out.append(value)
                continue
            if planned is not None and planned[name] <= value + tolerance(value):
                out.append(value)  # a valid schedule attains the bound: it is the optimum
                continue
            if (
                target is not None
                and not (planned is not None and planned[name] <= target + tolerance(target))
                and unreachable(smaller, rest, hb, name, target, sub_settings)
            ):
                out.append(target + step[name])
                continue
            if SUBSET_BISECTION and target is not None and name in MAXIMA:
                reach = min(target, planned[name]) if planned is not None else target
                levels = sorted({c for c in (below or {}).get(name, []) if value <= c < reach})
                found = largest_unreachable(smaller, rest, hb, name, levels, sub_settings)
                out.append(value if found is None else max(value, found + step[name]))
                continue
            result = solve_scenario(smaller, rest, objective=name, settings=sub_settings)
            if result.status == Status.OPTIMAL and result.objectives is not None:
                value = max(value, float(result.objectives.as_dict()[name]))
        out.append(value)
    return np.array(out)


#: Ask the smaller scenario only whether it reaches the zones' bound (:func:`unreachable`)
#: before solving its optimum (benchmark variant ``nosubsetcheck``).
SUBSET_FEASIBILITY = True
#: For a reachable bound of G2 or G4, bisect on reachability checks at the caller's thresholds
#: instead of solving the optimum (benchmark variant ``nobisect``).
SUBSET_BISECTION = True
#: the objectives a late AGV's row takes as ``max(own, others')`` (thresholds do not move with
#: its lateness), where the bisection gives the same comparisons as the optimum
MAXIMA = ("G2", "G4")


def largest_unreachable(
    instance: Instance,
    scenario: Scenario,
    hb: HorizonBounds,
    name: str,
    levels: list[float],
    settings: SolverSettings,
) -> float | None:
    """The largest of the ascending ``levels`` that :func:`unreachable` proves no schedule
    reaches (None: none proven). Bisection: a schedule with ``G_name <= c`` has it ``<= c'``
    for every ``c' >= c``, so reachability is monotone; a check stopped by a limit counts as
    reachable (only proofs raise the result)."""
    lo, hi = -1, len(levels)  # levels[lo] proven unreachable, levels[hi] not proven
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if unreachable(instance, scenario, hb, name, levels[mid], settings):
            lo = mid
        else:
            hi = mid
    return levels[lo] if lo >= 0 else None


#: Before any solve of the smaller scenario, its planning schedule: one attaining the
#: relaxation bound of an objective is its optimum, one at most the zones' bound shows it
#: reachable (benchmark variant ``nosubsetwitness``).
SUBSET_WITNESS = True


def planned_objectives(instance: Instance, scenario: Scenario) -> dict[str, float] | None:
    """G1..G4 of the scenario's prioritized-planning schedule, validated and recomputed (None:
    planning routes nobody through). A valid schedule: every optimum is at most its values."""
    from matec.milp.upper import prioritized_schedule
    from matec.validator import validate_schedule

    planned = prioritized_schedule(instance, scenario, PLANNING_SLACK)
    if planned is None:
        return None
    report = validate_schedule(planned, instance)
    if not report.ok or report.objectives is None:
        return None
    return {n: float(v) for n, v in report.objectives.as_dict().items()}


#: slack of the planning networks over each AGV's bound (s), as the front's first start
PLANNING_SLACK = 8


def unreachable(
    instance: Instance,
    scenario: Scenario,
    hb: HorizonBounds,
    name: str,
    value: float,
    settings: SolverSettings,
) -> bool:
    """True when no schedule of ``scenario`` has ``G_name <= value`` (proven; False also when a
    limit stopped the check).

    Every such schedule has each AGV finish by the containment deadlines of ``G_name <= value``
    (:func:`~matec.milp.horizon.containment_deadlines`), so the model with them holds it; the
    check is one feasibility solve there, with the bound as a zone of the front (its arcs outside
    the route caps fixed to 0, :mod:`matec.milp.zone_pruning`)."""
    from matec.milp.deadlines import DeadlineSearch
    from matec.milp.handles import Ability
    from matec.milp.horizon import containment_deadlines, unit_weights
    from matec.vocabulary import SolverStatus

    needed = containment_deadlines(hb, unit_weights(name), value)
    if needed is None:
        return False
    search = DeadlineSearch(instance, scenario, "staged", settings, hb)
    if any(d > search.full(needed)[a] for a, d in needed.items()):
        return False  # the model would be cut at max_slack: its infeasibility would prove nothing
    handle = search.build(needed)
    handle.set_upper(name, value)
    if Ability.PRUNE_ZONE in handle.abilities:
        handle.prune_zone({name: value})
    return search.solve(handle, {}).status == SolverStatus.INFEASIBLE


def thresholds(
    records: list[ZoneRecord],
    points: list[Objectives],
    names: tuple[str, ...],
    step: dict[str, float],
) -> dict[str, list[float]]:
    """Per objective of ``names``, the values ``c`` at which the zone certificate compares a
    late row with the others' bound ``b`` as ``b > c``: each zone's limit (the row leaves the
    zone) and each point's value less one step (the point is at most the row)."""
    out: dict[str, list[float]] = {}
    for n in names:
        levels = {r.limits[n] for r in records if n in r.limits}
        levels |= {p.as_dict()[n] - step[n] for p in points}
        out[n] = sorted(levels)
    return out


def add_others_bounds(
    search: DeadlineSearch,
    agvs: list[str],
    deadlines: dict[str, int],
    records: list[ZoneRecord],
    points: list[Objectives],
    names: tuple[str, ...],
) -> bool:
    """Give ``search.hb`` the others' bounds of each AGV in ``agvs`` that lacks them (only with
    three or more busy AGVs: with two, the other one alone is already its relaxation bound);
    True when any was added. Only the objectives that can close a zone a late AGV reaches are
    solved: the bounded ones of those zones, and the first objective where a zone has a
    minimiser."""
    hb = search.hb
    known = dict(hb.others or {})
    todo = [a for a in agvs if a not in search.others_solved]
    if len(hb.busy()) < 3 or not todo:
        return False
    added = False
    for agv in todo:
        search.others_solved.add(agv)
        rows = late_rows(hb, agv, deadlines[agv] - hb.times[agv] + 1)
        open_zones = [r for r in records if not late_rows_harmless(rows, r, points, names)]
        wanted = {n for r in open_zones for n in r.limits}
        above = {n: max(r.limits[n] for r in open_zones if n in r.limits) for n in wanted}
        if any(r.point is not None for r in open_zones):
            wanted.add(names[0])
            above.pop(names[0], None)  # a zone's minimiser needs the optimum of f1
        asked = tuple(n for n in names if n in wanted)
        searched, proven = search.others_g1.get(agv, (None, False))
        try:
            solved = others_bound(
                search.instance,
                search.scenario,
                agv,
                asked,
                search.settings,
                above,
                thresholds(open_zones, points, asked, granularity(search.instance)),
                g1_optimum=searched if proven else None,
            )
        except MatecInputError as error:  # the smaller instance is not a valid one: no bound
            search.log.append(f"no bounds of the others without {agv}: {error}")
            continue
        known[agv] = np.maximum(known[agv], solved) if agv in known else solved
        added = True
        search.log.append(
            f"bounds of the others without {agv}: "
            + ", ".join(f"{n} >= {v:g}" for n, v in zip(OBJECTIVE_NAMES, known[agv], strict=True))
        )
    if not added:
        return False
    search.hb = replace(hb, others=known)
    return True
