"""Solve one scenario exactly: the lexicographic optimum, or the exact front of the scenario.

:func:`solve_scenario` (team contract) minimises G1..G4 lexicographically (default order G1, G3,
G2, G4: each level re-solved with the previous ones fixed at their optimum,
:mod:`matec.milp.levels`), a weighted sum, or one objective, on any formulation
(:mod:`matec.milp.formulation`). :func:`solve_scenario_front` returns the exact non-dominated set of
one scenario for any subset of G1..G4 (:mod:`matec.milp.zones`).

Horizon (see :mod:`matec.milp.horizon` for the maths, :mod:`matec.milp.deadlines` for the search):
the model gets per-AGV deadlines; after a solve they are checked against the value found, and if
they do not contain every schedule that good, they are widened and the model is rebuilt.
"Infeasible" is reported only with a proof: a structural one (an idle AGV blocks the only
access), or — when prioritized planning finds no start on a small scenario — an exhausted
joint-state search (:mod:`matec.search`), whose schedule otherwise becomes the MIP start.
``SolverSettings.solver = "search"`` solves by that search alone (no MILP).
Every schedule returned went through :func:`matec.milp.checked.check_schedule`.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, replace
from functools import partial
from typing import Any

from matec.errors import MatecInputError
from matec.instance import Instance
from matec.milp import cbs_zones
from matec.milp import horizon as hz
from matec.milp import levels as lx
from matec.milp.cbs_zones import zone_by_cbs
from matec.milp.certify import ClosedBy, certifiable, close_by_search, search_settings
from matec.milp.checked import check_schedule
from matec.milp.deadlines import DeadlineSearch, give_start, initial_deadlines, quick_start
from matec.milp.formulation import MilpResult, SolverSettings
from matec.milp.handles import Ability, SolveHandle
from matec.milp.solvers import SolveOutcome
from matec.milp.staged import ModelTooLarge
from matec.milp.subsets import add_others_bounds, search_others
from matec.milp.witnesses import (
    Witness,
    best_in_zone,
    witness_deadlines,
    witness_pool,
    witnessed,
)
from matec.milp.zones import (
    ZoneRecord,
    check_names,
    front_in_model,
    proven_records,
    zone_delay_needed,
    zone_uncovered_agvs,
    zone_weights,
)
from matec.objectives import OBJECTIVE_NAMES, Objectives
from matec.scenario import Scenario
from matec.schedule import Schedule
from matec.vocabulary import SolverStatus, Status

#: Front certificate per zone (:func:`matec.milp.zones.zone_uncovered_agvs`) rather than per
#: point (:func:`matec.milp.horizon.uncovered_agvs`); the benchmark switches it off to compare.
ZONE_CERTIFICATE = True
#: A widened model takes the zones proven at every horizon from the smaller one without a solve.
REUSE_ZONES = True
#: Before widening for a late AGV, bound the others' part by the scenario without it
#: (:mod:`matec.milp.subsets`); the benchmark switches it off to compare.
SUBSET_BOUNDS = True
#: Feasible schedules over the trade-offs (:mod:`matec.milp.witnesses`): MIP starts of the zones,
#: and the deadlines of a zone the model finds empty but a witness shows is not.
WITNESSES = True
#: Solve a zone on a smaller model when its bounds imply shorter deadlines (:func:`zone_model`),
#: when they shrink by at least this many seconds in total (and a quarter of the slack).
ZONE_MODELS = True
ZONE_MODEL_MIN_SHRINK = 4
#: The points of a model join the witnesses of the next, widened one: each is a valid schedule
#: inside the zones it lies in, so a zone re-solved there starts from it and runs on the
#: deadlines of its first objective (:func:`zone_model`); the benchmark switches it off.
POINT_WITNESSES = True


def structural_infeasibility(instance: Instance, scenario: Scenario) -> str | None:
    """A reason why no valid schedule exists at any horizon, when one is found structurally."""
    from matec.milp.network import build_network, idle_blocks

    blocked = idle_blocks(instance, dict(scenario.items()))
    if not blocked:
        return None
    for agv_id, tasks in scenario.items():
        if tasks:
            net = build_network(instance, agv_id, tasks, -1, blocked)
            if net.unreachable:
                return net.unreachable
    return None


def _infeasible(
    scenario: Scenario, formulation: str, reason: str, seconds: float, proof: str = "structural"
) -> MilpResult:
    """The result of a scenario proven to have no valid schedule at any horizon."""
    return MilpResult(
        status=Status.INFEASIBLE,
        objectives=None,
        schedule=None,
        gap=None,
        horizon=0,
        certificate=f"infeasible at every horizon: {reason}",
        stats={"total_seconds": seconds},
        proof={proof: reason},
        scenario=scenario.key,
        formulation=formulation,
    )


#: why an interrupted solve is not proven (:class:`MilpInterrupted`)
INTERRUPTED = "interrupted (Ctrl-C or SIGTERM)"


class MilpInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM) during :func:`solve_scenario` or :func:`solve_scenario_front`,
    with what was found up to then (``results``: the start or planner's schedule of a
    lexicographic solve; a front's zone points and start schedule, non-dominated), each
    validated, ``time_limit`` with the relaxation's bound and a gap. A caller that does not
    handle it sees a KeyboardInterrupt; ``matec milp`` reports and writes them."""

    def __init__(self, results: list[MilpResult]) -> None:
        super().__init__(results)  # as its args: a worker process can send it back pickled
        self.results = results


def solve_scenario(
    instance: Instance,
    scenario: Scenario,
    *,
    formulation: str = "staged",
    objective: str = "lex",
    settings: SolverSettings | None = None,
    weights: dict[str, float] | None = None,
) -> MilpResult:
    """Solve one fixed scenario exactly (see the module docstring); Ctrl-C raises
    :class:`MilpInterrupted` with the start schedule where there is one."""
    settings = settings or SolverSettings()
    levels = lx.level_weights(objective, weights)
    started = time.perf_counter()
    reason = structural_infeasibility(instance, scenario)
    if reason:
        return _infeasible(scenario, formulation, reason, time.perf_counter() - started)
    if settings.solver == "search":
        from matec.search.joint import solve_by_search

        return solve_by_search(instance, scenario, objective=objective)
    bounds = hz.HorizonBounds.of(instance, scenario, settings.relaxation)
    certify = certifiable(instance, scenario, objective, settings)
    run_settings = search_settings(settings) if certify else settings
    search = DeadlineSearch(instance, scenario, formulation, run_settings, bounds)
    # conflict-based search on the G1 and G3 levels of a lexicographic solve: not for the MILP
    # alone, nor where the joint-state search closes a stalled MILP anyway (the stronger one on
    # such tiny crowded cases), nor for single objectives (the front's bounds of the scenario
    # without one AGV solve many small ones, where the search's start-up is measured to lose)
    search.try_cbs = objective == "lex" and settings.search_after is not None and not certify
    try:
        return _solve_by_levels(search, levels, objective, settings, certify, started)
    except KeyboardInterrupt:
        kept = incumbent_only(search, levels, started, INTERRUPTED)
        if kept is None:
            raise
        raise MilpInterrupted([kept]) from None


def _solve_by_levels(
    search: DeadlineSearch,
    levels: list[dict[str, float]],
    objective: str,
    settings: SolverSettings,
    certify: bool,
    started: float,
) -> MilpResult:
    """:func:`solve_scenario` from the start schedule on: level after level, then the
    search's certificate where ``certify`` (``settings``: the caller's, before
    :func:`~matec.milp.certify.search_settings`)."""
    instance, scenario, formulation = search.instance, search.scenario, search.formulation
    reason = quick_start(search, levels)
    if reason:
        return _infeasible(scenario, formulation, reason, time.perf_counter() - started, "search")
    search_others(search)
    try:
        attempt, outcome, proof = lx.first_level(search, levels[0], alone=len(levels) == 1)
    except ModelTooLarge as error:
        return without_model(search, levels, error, started)
    record_first_level_bound(search, attempt, levels[0], outcome, proof)
    # with the search's certificate at hand, stop at the first level the MILP has not proven,
    # and start no new level once search_after seconds are spent in all
    stalled = certify and (outcome.status != SolverStatus.OPTIMAL or not proof.get("contained"))
    level_values: list[float] = []
    gaps = [first_level_gap(search, attempt, levels[0], outcome, proof)]
    statuses = [outcome.status]
    if outcome.has_solution and not stalled:
        level_values.append(hz.weighted(attempt.values(), levels[0]))
        fixed = {next(iter(levels[0])): level_values[0]}
        first_proven = outcome.status == SolverStatus.OPTIMAL and bool(proof.get("contained"))
        if lx.SHRINK_LATER_LEVELS and len(levels) > 1 and first_proven:
            attempt = lx.shrink_to_level(search, attempt, levels[0], level_values[0])
        for prev, w in zip(levels, levels[1:], strict=False):
            if certify and (
                statuses[-1] != SolverStatus.OPTIMAL
                or time.perf_counter() - started > float(settings.search_after or 0)
            ):
                break  # the search closes the result (a lex result needs every level)
            name = next(iter(prev))
            attempt.bound_above(name, level_values[-1])
            if name == "G3" and first_proven and all(st == SolverStatus.OPTIMAL for st in statuses):
                attempt = lx.shrink_loaded(search, attempt, fixed)
            current = hz.weighted(attempt.values(), w)
            proven = first_proven and all(st == SolverStatus.OPTIMAL for st in statuses)
            floor = lx.later_level_floor(search, next(iter(w)), fixed, proven)
            capped = Ability.CAP_FINISH in attempt.abilities
            g2_milp = partial(lx.descend_g2, search, attempt, current) if capped else None
            tail: tuple[Schedule | None, tuple[float, SolverStatus] | None] = (None, None)
            if current <= floor + hz.tolerance(floor):
                search.log.append(f"{next(iter(w))} = {current:g} attains its bound: level skipped")
                statuses.append(SolverStatus.OPTIMAL)
                gaps.append(0.0)
                level_values.append(current)
            elif (
                proven
                and levels[-2:] == [{"G2": 1.0}, {"G4": 1.0}]
                and w is levels[-2]
                and (tail := lx.close_tail_by_cbs(search, attempt, fixed, proof, g2_milp))[0]
                is not None
            ):
                by_search = tail[0].values()
                for value in (by_search.G2, by_search.G4):
                    statuses.append(SolverStatus.OPTIMAL)
                    gaps.append(0.0)
                    level_values.append(value)
                break
            elif next(iter(w)) == "G2" and g2_milp is not None:
                value, status = tail[1] or g2_milp()
                statuses.append(status)
                # stopped early: the level's floor is still a proven lower bound of G2
                gaps.append(
                    0.0 if status == SolverStatus.OPTIMAL else (value - floor) / max(1.0, value)
                )
                level_values.append(value)
            else:
                nxt = (
                    next(iter(w)) == "G3"
                    and first_proven
                    and lx.close_g3_by_cbs(search, attempt, fixed, current, proof)
                ) or search.solve(attempt, w)
                statuses.append(nxt.status)
                if not nxt.has_solution:
                    gaps.append(nxt.gap)
                    break
                level_values.append(hz.weighted(attempt.values(), w))
                gaps.append(later_level_gap(nxt, level_values[-1], floor))
            fixed[next(iter(w))] = level_values[-1]
    elif outcome.has_solution:
        level_values.append(hz.weighted(attempt.values(), levels[0]))
    result = _result(
        search, attempt, levels, level_values, statuses, gaps, proof, objective, started
    )
    result = keep_planned(search, levels, result)
    if result.status == Status.OPTIMAL:
        closed = any(result.proof.get(k, {}).get("closed") for k in ("cbs", "cbs_g3", "cbs_tail"))
        result.proof["closed_by"] = ClosedBy.CBS if closed else ClosedBy.MILP
    elif certify and result.status == Status.TIME_LIMIT:
        return close_by_search(instance, scenario, objective, result, started)
    return result


def keep_planned(
    search: DeadlineSearch,
    levels: list[dict[str, float]],
    result: MilpResult,
    incumbent: Schedule | None = None,
    why: str | None = None,
) -> MilpResult:
    """Never lose a validated schedule found beside the MILP (default the heuristic planner's,
    :attr:`DeadlineSearch.planned`): a solve stopped by a limit that found no schedule, or one
    worse in the lexicographic order of ``levels``, answers with it; its gap is to the first
    level's proven lower bound (the relaxation's, raised to the first level's dual bound where
    recorded). ``why``: the certificate's reason (default: what the MILP found)."""
    schedule = incumbent or search.planned
    if schedule is None or result.status != Status.TIME_LIMIT or schedule.objectives is None:
        return result

    def key(o: Objectives) -> tuple[float, ...]:
        return tuple(round(hz.weighted(o, w), 6) for w in levels)

    if result.objectives is not None and key(result.objectives) <= key(schedule.objectives):
        return result
    first = levels[0]
    value = hz.weighted(schedule.objectives, first)
    recorded = result.proof.get("first_level_bound", {}).get(next(iter(first)))
    bound = max(hz.weighted(search.hb.objectives, first), recorded if recorded is not None else 0)
    found = "a worse one" if result.schedule is not None else "none"
    source = "planner" if schedule is search.planned else "start"
    return replace(
        result,
        objectives=schedule.objectives,
        schedule=schedule.with_values(schedule.objectives, status=Status.TIME_LIMIT),
        gap=max(0.0, value - bound) / max(1.0, abs(value)),
        certificate=f"best schedule found is the {INCUMBENT_SOURCES[source]} "
        f"({why or f'the MILP found {found} within its limits'}), optimality not proven",
        proof={**result.proof, "incumbent": source},
    )


#: who found a schedule that answers for the MILP (``proof["incumbent"]``)
INCUMBENT_SOURCES = {
    "planner": "heuristic planner's",
    "start": "start schedule's (prioritized planning on the staged networks)",
}


def without_model(
    search: DeadlineSearch, levels: list[dict[str, float]], error: ModelTooLarge, started: float
) -> MilpResult:
    """The answer when the scenario's model would not fit in memory (:func:`incumbent_only`);
    the error itself when there is no schedule."""
    kept = incumbent_only(search, levels, started, f"no MILP: {error.reason}")
    if kept is None:
        raise error
    return kept


def incumbent_only(
    search: DeadlineSearch, levels: list[dict[str, float]], started: float, why: str
) -> MilpResult | None:
    """The start or the heuristic planner's schedule as the answer, ``time_limit``, with its
    gap to the relaxation bound and ``why`` in its certificate (None: neither exists)."""
    incumbent = search.start or search.planned
    if incumbent is None:
        return None
    empty = MilpResult(
        status=Status.TIME_LIMIT,
        objectives=None,
        schedule=None,
        gap=None,
        horizon=int(incumbent.values().G2),
        certificate="",
        stats={"builds": search.builds, "total_seconds": time.perf_counter() - started},
        proof={"bound": search.hb.objectives.as_dict(), "search": search.log},
        scenario=search.scenario.key,
        formulation=search.formulation,
    )
    return keep_planned(search, levels, empty, incumbent, why)


def record_first_level_bound(
    search: DeadlineSearch,
    attempt: SolveHandle,
    weights: dict[str, float],
    outcome: SolveOutcome,
    proof: dict[str, Any],
) -> None:
    """Write the first level's proven lower bound into ``proof["first_level_bound"]``.

    When the model contains every schedule at least as good as its incumbent
    (``proof["contained"]``), no schedule beats the solver's dual bound: a better one would be in
    the model. The bound is the larger of that dual bound and the relaxation bound, kept only for
    a single objective whose solver value is the incumbent's recomputed value (so the two are on
    the same scale); a time-limit result then still says how far its schedule may be from the
    optimum of that level. A G1 bound of the conflict-based search (``proof["cbs"]``, proven at
    every horizon) raises it."""
    cbs = proof.get("cbs", {}).get("G1_bound")
    if cbs is not None and weights == {"G1": 1.0}:
        relaxed = hz.weighted(search.hb.objectives, weights)
        proof["first_level_bound"] = {"G1": max(float(cbs), relaxed)}
    if len(weights) != 1 or not proof.get("contained") or not outcome.has_solution:
        return
    if outcome.bound is None or outcome.objective is None:
        return
    value = hz.weighted(attempt.values(), weights)
    if abs(outcome.objective - value) > hz.tolerance(value):
        return
    relaxed = hz.weighted(search.hb.objectives, weights)
    name = next(iter(weights))
    known = proof.get("first_level_bound", {}).get(name, relaxed)
    proof["first_level_bound"] = {name: max(float(outcome.bound), relaxed, known)}


def first_level_gap(
    search: DeadlineSearch,
    attempt: SolveHandle,
    weights: dict[str, float],
    outcome: SolveOutcome,
    proof: dict[str, Any],
) -> float | None:
    """The first level's gap against a proven lower bound: 0 when solved to optimality; else the
    gap to the larger of the relaxation bound and ``proof["first_level_bound"]``, or the
    solver's own gap where smaller and valid (its model holds every better schedule). A model
    cut off by deadlines has a dual bound for the schedules inside it only."""
    if outcome.status == SolverStatus.OPTIMAL:
        return 0.0
    if not outcome.has_solution:
        return outcome.gap
    value = hz.weighted(attempt.values(), weights)
    bound = hz.weighted(search.hb.objectives, weights)
    proven = proof.get("first_level_bound", {}).get(next(iter(weights)))
    if proven is not None:
        bound = max(bound, proven)
    gap = max(0.0, value - bound) / max(1.0, abs(value))
    if proof.get("contained") and outcome.gap is not None:
        gap = min(gap, outcome.gap)
    return gap


def later_level_gap(outcome: SolveOutcome, value: float, floor: float) -> float | None:
    """A later level's gap: 0 when solved to optimality; else the smaller of the solver's gap and
    the gap to the level's floor (:func:`~matec.milp.levels.level_floor`, a proven lower bound of
    the level's objective given the levels before), so a level stopped before its dual bound
    rose above 0 still reports how far it may be from that level's optimum."""
    if outcome.status == SolverStatus.OPTIMAL:
        return 0.0
    to_floor = max(0.0, value - floor) / max(1.0, abs(value))
    return to_floor if outcome.gap is None else min(outcome.gap, to_floor)


def _result(
    search: DeadlineSearch,
    attempt: SolveHandle,
    levels: list[dict[str, float]],
    level_values: list[float],
    statuses: list[SolverStatus],
    gaps: list[float | None],
    proof: dict[str, Any],
    objective: str,
    started: float,
) -> MilpResult:
    stats = {
        **attempt.size(),
        "builds": search.builds,
        "build_seconds": search.build_seconds,
        "solve_seconds": search.solve_seconds,
        "total_seconds": time.perf_counter() - started,
        "solver": search.settings.solver,
        "levels": len(level_values),
    }
    proof = {
        **proof,
        "deadlines": attempt.deadlines,
        "bound": search.hb.objectives.as_dict(),
        "level_values": level_values,
        "level_statuses": statuses,
        "level_gaps": gaps,
        "search": search.log,
    }
    checked = (
        check_schedule(
            attempt.extract(), search.instance, attempt.values(), horizon=attempt.horizon
        )
        if level_values
        else None
    )
    error = checked.error if checked is not None else None
    complete = len(level_values) == len(levels) and all(s == SolverStatus.OPTIMAL for s in statuses)
    if error:
        status, cert = Status.ERROR, error
    elif complete and proof.get("contained"):
        status = Status.OPTIMAL
        order = ", ".join(
            "+".join(f"{w:g}*{n}" if w != 1 else n for n, w in lv.items()) for lv in levels
        )
        cert = (
            f"optimal ({objective}: {order}) and horizon-independent: {proof['reason']}; "
            f"max deadline {attempt.horizon} s"
        )
    elif not level_values:
        status = Status.TIME_LIMIT
        cert = f"no schedule found: {proof.get('reason', 'solver limit')}"
    else:
        status = Status.TIME_LIMIT
        why = (
            proof.get("reason", "")
            if not proof.get("contained")
            else "a solver limit stopped a level"
        )
        cert = f"best schedule found, optimality not proven: {why}"
    schedule = None
    if checked is not None and checked.objectives is not None:
        schedule = checked.schedule.with_values(checked.objectives, status=status)
    known = [g for g in gaps if g is not None]
    gap = max(known, default=None) if len(known) == len(gaps) else None
    return MilpResult(
        status=status,
        objectives=schedule.objectives if schedule is not None else None,
        schedule=schedule,
        gap=gap,
        horizon=attempt.horizon,
        certificate=cert,
        stats=stats,
        proof=proof,
        scenario=search.scenario.key,
        formulation=search.formulation,
    )


def solve_scenario_front(
    instance: Instance,
    scenario: Scenario,
    *,
    objectives: tuple[str, ...] = OBJECTIVE_NAMES,
    settings: SolverSettings | None = None,
    formulation: str = "staged",
) -> list[MilpResult]:
    """The exact non-dominated set of one scenario in the chosen objectives (team contract).

    Each returned result carries one non-dominated point with its validated schedule, sorted by
    the objectives. Its status is ``optimal`` when the set is proven complete at every horizon
    (:func:`matec.milp.zones.zone_uncovered_agvs`), else ``time_limit``. A structurally infeasible
    scenario gives one ``infeasible`` result. Ctrl-C raises :class:`MilpInterrupted` with the
    points found so far.
    """
    names = check_names(objectives)
    settings = settings or SolverSettings()
    started = time.perf_counter()
    reason = structural_infeasibility(instance, scenario)
    if reason:
        return [_infeasible(scenario, formulation, reason, time.perf_counter() - started)]
    if settings.solver == "search":
        raise MatecInputError(
            "solver",
            "the exact front of a scenario needs a MILP solver "
            "(highs, cpsat or scip), not the joint-state search",
        )
    bounds = hz.HorizonBounds.of(instance, scenario, settings.relaxation)
    search = DeadlineSearch(instance, scenario, formulation, settings, bounds)
    searched: list[list[ZoneRecord]] = []  # every zone search's records, as they come
    try:
        return _front_by_zones(search, names, settings, started, searched)
    except KeyboardInterrupt:
        points = [
            (r.point, r.schedule)
            for rs in searched
            for r in rs
            if r.point is not None and r.schedule is not None
        ]
        why = f"{INTERRUPTED} after {sum(map(len, searched))} zone(s)"
        raise MilpInterrupted(_front_results(search, None, points, names, why, started)) from None


def _front_by_zones(
    search: DeadlineSearch,
    names: tuple[str, ...],
    settings: SolverSettings,
    started: float,
    searched: list[list[ZoneRecord]],
) -> list[MilpResult]:
    """:func:`solve_scenario_front`'s zone searches, model after model, each search's records
    appended to ``searched`` before it starts (so an interrupt finds the points so far)."""
    known: dict[tuple[float, ...], ZoneRecord] = {}
    tried: set[tuple[float, ...]] = set()  # zones the conflict-based search tried
    beside_zones = cbs_zones.CBS_ZONES and names == LEX_POINT_NAMES and lx.beside_applies(search)
    if cbs_zones.CBS_ZONES and names == LEX_POINT_NAMES:
        searched.append([])
        found, why = front_in_model(
            search,
            None,
            names,
            {},
            hz.replay_objectives(search.hb),
            searched[-1],
            known=known,
            by_search=partial(zone_by_search, search, tried),
        )
        if why == "complete" and found:  # every zone answered at every horizon: no model
            return _front_results(search, None, found, names, "proven", started)
    reason = quick_start(search)
    if reason:
        seconds = time.perf_counter() - started
        return [_infeasible(search.scenario, search.formulation, reason, seconds, "search")]
    search_others(search)
    deadlines, origin = initial_deadlines(search, {"G1": 1.0})
    search.log.append(f"deadlines from {origin}")
    pool: list[Witness] = []  # computed once some AGV is late (cheap scenarios never need it)
    pooled = False
    unbounded = tuple(float("inf") for _ in names[1:])
    first = lex_first_zone(search, names) if LEX_FIRST_ZONE and unbounded not in known else None
    if first is not None:
        known[first.zone] = first
        searched.append([first])
    stops: list[ZoneStop] = []
    tried.add(unbounded)  # tried by the search above, or by lex_first_zone's solve, or cheap
    while True:
        handle = search.build(deadlines)
        give_start(search, handle)
        weights = zone_weights(search, handle, names)
        records: list[ZoneRecord] = []
        searched.append(records)
        points, why = front_in_model(
            search,
            handle,
            names,
            weights,
            hz.replay_objectives(search.hb),
            records,
            known if REUSE_ZONES else None,
            partial(best_in_zone, pool, weights=weights) if pool else None,
            partial(zone_model, search, handle, names, pool) if ZONE_MODELS else None,
            partial(record_stop, stops, weights),
            partial(zone_by_search, search, tried) if names == LEX_POINT_NAMES else None,
            partial(zone_by_cbs, search) if beside_zones else None,
        )
        if POINT_WITNESSES and why == "complete":  # the next model's zones start from them
            pool += point_witnesses(search.instance, points, pool)
        if not points and why == "complete":
            if (
                max(
                    d - search.hb.times[a]
                    for a, d in handle.deadlines.items()
                    if a in search.hb.busy()
                )
                >= settings.max_slack
            ):
                why = "no schedule within max_slack (horizon limit)"
                break
            deadlines = {a: d + settings.slack_step for a, d in handle.deadlines.items()}
            continue
        if why != "complete":
            break
        objs = [p for p, _ in points]
        if ZONE_CERTIFICATE:
            late = zone_uncovered_agvs(search.hb, handle.deadlines, records, objs, names)
        else:
            late = hz.uncovered_agvs(search.hb, handle.deadlines, objs, names)
        if late and WITNESSES and not pooled:
            pool, pooled = witness_pool(search, names) + pool, True
            search.log.append(f"{len(pool)} witness schedule(s) over the trade-offs")
        seen: dict[int, Witness] = witnessed(records, pool) if ZONE_CERTIFICATE and late else {}
        rest = [r for i, r in enumerate(records) if i not in seen]
        if late and ZONE_CERTIFICATE and SUBSET_BOUNDS:
            # zones without a witness: bound the others' part for the AGVs that reach them
            unexplained = zone_uncovered_agvs(search.hb, handle.deadlines, rest, objs, names)
            if unexplained and add_others_bounds(
                search, unexplained, handle.deadlines, rest, objs, names
            ):
                late = zone_uncovered_agvs(search.hb, handle.deadlines, records, objs, names)
        if not late:
            why = "proven"
            break
        if ZONE_CERTIFICATE:
            needed = {a: zone_delay_needed(search.hb, a, rest, objs, names) for a in late}
            known.update(proven_records(search.hb, handle.deadlines, records, objs, names))
        else:
            needed = {a: hz.front_delay_needed(search.hb, a, objs, names) for a in late}
        if any(v is None for v in needed.values()):
            why = (
                "late schedules are not dominated by any point (per_metre energy: waiting is free)"
            )
            break
        grown = search.full(
            {
                **handle.deadlines,
                **{
                    a: max(handle.deadlines[a], search.hb.times[a] + d)
                    for a, d in needed.items()
                    if d is not None
                },
            }
        )
        if seen:  # zones empty in the model that a witness shows are not: hold their minimisers
            held = witness_deadlines(search, list(seen.values()), names[0])
            grown = search.full({a: max(d, held.get(a, 0)) for a, d in grown.items()})
            search.log.append(f"witnesses in {len(seen)} zone(s) empty in the model")
        if grown == search.full(handle.deadlines):
            why = f"needed deadlines exceed max_slack {settings.max_slack}"
            break
        search.log.append(f"widening deadlines of {late} for the front")
        deadlines = grown
    return _front_results(search, handle, points, names, why, started, stops)


#: The front's first zone (no bounds) from the lexicographic solve where the start is above
#: the G1 bound (:func:`lex_first_zone`; benchmark variant ``nolexfirst``).
LEX_FIRST_ZONE = True


def lex_first_zone(search: DeadlineSearch, names: tuple[str, ...]) -> ZoneRecord | None:
    """The first zone's conclusion from the proven lexicographic optimum (G1, G3, G2, G4), or
    None (other objectives, the start attains the G1 bound — the zone is cheap — or the
    lexicographic solve is not proven).

    The optimum has the least G1 of every schedule and is non-dominated in G1..G4 at every
    horizon (a schedule weakly better in all four would be lexicographically at least as
    good). The zone search needs of the first zone only such a point (it splits the zone at
    any non-dominated point, and the certificate's conclusion — a non-dominated point of
    least f1 — holds at every horizon), so the record is proven and no zone solve runs. (The
    conflict-based search's lexicographic optimum, :func:`matec.milp.cbs_zones.zone_by_cbs`
    without caps, is tried before: this runs only where it stopped.)"""
    if names != LEX_POINT_NAMES or search.start is None:
        return None
    if search.hb.objectives.G1 + hz.tolerance(search.hb.objectives.G1) >= search.start.values().G1:
        return None
    zone = tuple(float("inf") for _ in names[1:])
    limit = min(search.settings.time_limit or LEX_FIRST_SECONDS, LEX_FIRST_SECONDS)
    result = solve_scenario(
        search.instance,
        search.scenario,
        formulation=search.formulation,
        objective="lex",
        settings=replace(search.settings, time_limit=limit),
    )
    if result.status != Status.OPTIMAL or result.objectives is None or result.schedule is None:
        search.log.append(f"first zone: the lexicographic solve ended {result.status}")
        return None
    search.log.append(f"first zone from the lexicographic optimum {result.objectives.as_dict()}")
    return ZoneRecord(zone, {}, result.objectives, result.schedule, proven=True)


def zone_by_search(
    search: DeadlineSearch,
    tried: set[tuple[float, ...]],
    zone: tuple[float, ...],
    limits: dict[str, float],
) -> ZoneRecord | None:
    """A zone's record from conflict-based search (:func:`matec.milp.cbs_zones.zone_by_cbs`),
    tried once per zone: one the search left to the MILP is not tried again before a solve in
    a widened model (the search is independent of the model; beside a solve it may be)."""
    if zone in tried:
        return None
    tried.add(zone)
    return zone_by_cbs(search, zone, limits)


#: Seconds at most per solver call of that lexicographic solve (beyond: the zone is solved)
LEX_FIRST_SECONDS = 20.0
#: the objectives, in the front's order, in which the lexicographic optimum is non-dominated
LEX_POINT_NAMES = OBJECTIVE_NAMES


def point_witnesses(
    instance: Instance, points: list[tuple[Objectives, Schedule]], pool: list[Witness]
) -> list[Witness]:
    """The points not yet in ``pool`` as witnesses: validated schedules carrying their
    recomputed objectives (an invalid one is left out; the result check reports it)."""
    out: list[Witness] = []
    known = {w[0].as_tuple() for w in pool}
    for _, schedule in points:
        checked = check_schedule(schedule, instance)
        if checked.objectives is None or checked.objectives.as_tuple() in known:
            continue
        known.add(checked.objectives.as_tuple())
        out.append((checked.objectives, checked.schedule))
    return out


@dataclass(frozen=True)
class ZoneStop:
    """A zone of the front whose solve a limit stopped: its bounds, the outcome (dual bound),
    the model it ran on and the zone objective's weights."""

    limits: dict[str, float]
    outcome: SolveOutcome
    model: SolveHandle
    weights: dict[str, float]


def record_stop(
    stops: list[ZoneStop],
    weights: dict[str, float],
    limits: dict[str, float],
    outcome: SolveOutcome,
    model: SolveHandle,
) -> None:
    """Keep a stopped zone's solve (``on_stop`` of :func:`~matec.milp.zones.front_in_model`)."""
    stops.append(ZoneStop(limits, outcome, model, weights))


def front_first_bound(
    search: DeadlineSearch,
    names: tuple[str, ...],
    points: list[tuple[Objectives, Schedule]],
    stops: list[ZoneStop],
    deadlines: dict[str, int],
) -> float:
    """A proven lower bound of the front's first objective ``f1`` over every schedule.

    The first zone (no bounds) is always searched first. Solved, its minimiser ``q`` has the
    least ``f1`` inside the model; stopped on a model with dual bound ``D`` of
    ``f1 + sum_i w_i f_i``, every schedule inside has ``f1 >= D - sum_i w_i u_i`` (``u_i`` the
    largest value of ``f_i`` in that model, :func:`~matec.milp.zones.upper_values`). Every
    schedule outside the model (``deadlines``: those of the model the points come from, or of
    the stopped solve's) has some AGV ``a`` at least ``D_a - T_a + 1`` s late, hence
    ``f1 >= min_a L_f1(a, D_a - T_a + 1)`` (:func:`~matec.milp.horizon.delayed_value`). The
    bound is the least of the two, at least the relaxation's, rounded up to ``f1``'s step.
    """
    from math import ceil

    from matec.milp.zones import granularity, upper_values

    first = names[0]
    unit = hz.unit_weights(first)
    relaxed = float(search.hb.objectives.as_dict()[first])
    stopped_first = next((st for st in stops if not st.limits), None)
    if stopped_first is not None:
        deadlines = stopped_first.model.deadlines
        if stopped_first.outcome.bound is None:
            return relaxed
        upper = upper_values(search, deadlines)
        inside = stopped_first.outcome.bound - sum(
            w * upper[n] for n, w in stopped_first.weights.items() if n != first
        )
    elif points:
        inside = float(points[0][0].as_dict()[first])
    else:
        return relaxed
    busy = search.hb.busy()
    if not deadlines or any(a not in deadlines for a in busy):
        return relaxed
    outside = min(
        (hz.delayed_value(search.hb, a, deadlines[a] - search.hb.times[a] + 1, unit) for a in busy),
        default=inside,
    )
    step = granularity(search.instance)[first]
    bound = max(relaxed, min(inside, outside))
    return step * ceil(bound / step - 1e-6)


def non_dominated_points(
    points: list[tuple[Objectives, Schedule]], names: tuple[str, ...]
) -> list[tuple[Objectives, Schedule]]:
    """The points no other point weakly dominates in ``names`` (the first of equal vectors)."""

    def key(values: Objectives) -> tuple[float, ...]:
        return tuple(values.as_dict()[n] for n in names)

    kept: list[tuple[Objectives, Schedule]] = []
    for i, (values, schedule) in enumerate(points):
        mine = key(values)
        beaten = any(
            all(a <= b for a, b in zip(key(other), mine, strict=True))
            and (key(other) != mine or j < i)
            for j, (other, _) in enumerate(points)
            if j != i
        )
        if not beaten:
            kept.append((values, schedule))
    return kept


def front_gap(values: list[Objectives], bound: dict[str, float], names: tuple[str, ...]) -> float:
    """The gap of an unproven front: over its objectives, the largest relative distance
    ``(min_p p_n - LB_n) / min_p p_n`` between the best value found and its proven lower bound
    (how far the found ideal point may be from the true one)."""
    gaps = []
    for n in names:
        best = min(v.as_dict()[n] for v in values)
        gaps.append(max(0.0, best - bound[n]) / max(1.0, abs(best)))
    return max(gaps)


def zone_model(
    search: DeadlineSearch,
    handle: SolveHandle,
    names: tuple[str, ...],
    pool: list[Witness],
    limits: dict[str, float],
) -> SolveHandle | None:
    """A smaller model for one zone of the front: every schedule of the zone has each AGV finish
    by the containment deadlines of each bound ``G_n <= limits[n]``, and the zone's minimiser,
    when a witness of the zone lies in ``handle``'s model, by those of the witness's first
    objective (the minimiser precedes it). None when the deadlines shrink too little to pay
    for a build."""
    busy = search.hb.busy()
    caps = {a: handle.deadlines[a] for a in busy}
    bounds = [(hz.unit_weights(n), u) for n, u in limits.items()]
    witness = best_in_zone(pool, limits, weights=hz.unit_weights(names[0]))
    if witness is not None and all(witness.route(a).finish <= caps[a] for a in busy):
        bounds.append((hz.unit_weights(names[0]), witness.values().as_dict()[names[0]]))
    for weights, value in bounds:
        needed = hz.containment_deadlines(search.hb, weights, value)
        if needed is not None:
            caps = {a: min(d, needed[a]) for a, d in caps.items()}
    slack = sum(handle.deadlines[a] - search.hb.times[a] for a in busy)
    shrink = sum(handle.deadlines[a] - caps[a] for a in busy)
    if shrink < max(ZONE_MODEL_MIN_SHRINK, slack / 4):
        return None
    small = search.build(caps)
    search.log.append(f"zone {limits} on deadlines {small.deadlines}")
    if witness is not None:
        with contextlib.suppress(ValueError):
            small.give_start(witness)
    return small


def _front_results(
    search: DeadlineSearch,
    handle: SolveHandle | None,
    points: list[tuple[Objectives, Schedule]],
    names: tuple[str, ...],
    why: str,
    started: float,
    stops: list[ZoneStop] | None = None,
) -> list[MilpResult]:
    """The front's results (``handle`` None: proven without a model, every zone answered at
    every horizon; its horizon and deadlines are then the points' own finishes)."""
    if handle is None:
        deadlines = {a: 0 for a in search.hb.times}
        for _, schedule in points:
            for route in schedule.agvs:
                deadlines[route.id] = max(deadlines.get(route.id, 0), route.finish)
        horizon, size = max(deadlines.values(), default=0), {}
    else:
        deadlines, horizon, size = handle.deadlines, handle.horizon, handle.size()
    stats = {
        **size,
        "builds": search.builds,
        "build_seconds": search.build_seconds,
        "solve_seconds": search.solve_seconds,
        "total_seconds": time.perf_counter() - started,
        "points": len(points),
    }
    proven = why == "proven"
    bound: dict[str, float] = {}
    if not proven:  # never lose the start schedule; every result says how far it may be
        bound = search.hb.objectives.as_dict()
        if not why.startswith(INTERRUPTED):  # its points need not hold the first zone's
            bound[names[0]] = front_first_bound(search, names, points, stops or [], deadlines)
        if search.start is not None:
            points = [*points, (search.start.values(), search.start)]
        points = non_dominated_points(points, names)
        if search.start is not None and any(sch is search.start for _, sch in points):
            search.log.append("the start schedule kept as a point of the unproven front")
    gap = front_gap([v for v, _ in points], bound, names) if points and not proven else None
    out = []
    for values, schedule in sorted(points, key=lambda p: [p[0].as_dict()[n] for n in names]):
        status = Status.OPTIMAL if proven else Status.TIME_LIMIT
        cert = (
            f"one of {len(points)} non-dominated points in ({', '.join(names)}); the set is "
            f"complete at every horizon: every schedule later than the deadlines is weakly "
            f"dominated by one of them"
            if proven
            else f"front not proven complete: {why}"
        )
        checked = check_schedule(schedule, search.instance, values, horizon=horizon)
        if checked.error is not None:
            status, cert = Status.ERROR, checked.error
        kept = None
        if checked.objectives is not None:
            kept = checked.schedule.with_values(checked.objectives, status=status)
        out.append(
            MilpResult(
                status=status,
                objectives=checked.objectives,
                schedule=kept,
                gap=(0.0 if proven else gap) if checked.ok else None,
                horizon=horizon,
                certificate=cert,
                stats=dict(stats),
                proof={
                    "deadlines": deadlines,
                    "search": search.log,
                    "objectives": list(names),
                    **(
                        {"bound": bound, "first_level_bound": {names[0]: bound[names[0]]}}
                        if bound
                        else {}
                    ),
                },
                scenario=search.scenario.key,
                formulation=search.formulation,
            )
        )
    if not out:
        out.append(
            MilpResult(
                status=Status.TIME_LIMIT,
                objectives=None,
                schedule=None,
                gap=None,
                horizon=horizon,
                certificate=f"no point found: {why}",
                stats=stats,
                proof={"search": search.log, **({"bound": bound} if bound else {})},
                scenario=search.scenario.key,
                formulation=search.formulation,
            )
        )
    return out
