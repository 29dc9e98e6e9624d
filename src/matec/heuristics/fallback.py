"""Never lose a schedule: the planner, then other priority orders, then the exact search.

:func:`plan_with_fallbacks` runs the heuristic planner with the chosen rule; when it finds no
route it tries, in this order, the other priority rules, the ``earliest`` workstation choice,
prioritized planning over a few priority orders on the staged time-expanded networks
(:func:`matec.milp.upper.prioritized_schedule`) and, on small scenarios, the joint-state search
(:func:`matec.search.joint.probe_scenario`), which either finds a schedule or proves that none
exists. The message says which method produced the schedule; a failure is reported as
"infeasible" only with that proof.
"""

from __future__ import annotations

from dataclasses import replace

from matec.heuristics.planner import PlannerOptions, PlanResult, plan, route_energy
from matec.heuristics.priority import RULES
from matec.instance import Instance
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.schedule import Schedule
from matec.validator import validate_schedule

#: slacks (s over each AGV's bound) of the prioritized-planning networks tried in turn
PRIORITIZED_SLACKS = (8, 14, 24)


def plan_with_fallbacks(
    instance: Instance,
    scenario: Scenario,
    *,
    rule: str = "energy",
    options: PlannerOptions | None = None,
) -> PlanResult:
    """A valid schedule for the scenario by the first method that finds one (module docstring)."""
    options = options or PlannerOptions()
    first = plan(instance, scenario, rule=rule, options=options)
    if first.ok:
        return first
    failures = [f"rule {rule}: {first.message}"]
    attempts = [(other, options) for other in RULES if other != rule]
    if options.workstation != "earliest":
        attempts.append((rule, replace(options, workstation="earliest")))
    for other, opts in attempts:
        result = plan(instance, scenario, rule=other, options=opts)
        if result.ok:
            how = f"rule {other}" + (", earliest workstation" if opts is not options else "")
            return replace(result, message=f"{result.message} ({how}, after {failures[0]})")
        failures.append(f"rule {other} / {opts.workstation}: no route")
    from matec.milp.upper import prioritized_schedule

    for slack in PRIORITIZED_SLACKS:
        schedule = prioritized_schedule(instance, scenario, slack)
        if schedule is not None:
            return _fallback(
                instance,
                scenario,
                schedule,
                f"prioritized planning over several priority orders (network slack {slack} s)",
                failures[0],
            )
    from matec.search.joint import SearchStatus, probe_scenario

    probe = probe_scenario(instance, scenario)
    if probe is not None and probe.status == SearchStatus.FEASIBLE and probe.schedule:
        return _fallback(instance, scenario, probe.schedule, "the joint-state search", failures[0])
    if probe is not None and probe.status == SearchStatus.INFEASIBLE:
        proof = probe.certificate.removeprefix("infeasible at every horizon: ")
        return replace(
            first, message=f"no schedule exists at any horizon: {proof}", proven_infeasible=True
        )
    why = probe.certificate if probe is not None else "scenario too large for the search"
    return replace(
        first,
        message=f"{first.message}; other rules, the earliest workstation and "
        f"prioritized planning found no route either; joint-state search: {why} "
        "(this is not a proof that no schedule exists)",
    )


def _fallback(
    instance: Instance, scenario: Scenario, schedule: Schedule, how: str, failure: str
) -> PlanResult:
    """A PlanResult for a schedule found by a fallback method (validated, waste recomputed)."""
    report = validate_schedule(schedule, instance)
    if not report.ok:
        raise AssertionError(f"fallback schedule from {how} is invalid: {report.summary()}")
    schedule = schedule.with_values(
        report.objectives, planner="matec.heuristics.fallback", method=how
    )
    bound = scenario_bound(instance, scenario)
    wasted_time, wasted_energy = {}, {}
    for route, agv_bound in zip(schedule.agvs, bound.agvs, strict=True):
        wasted_time[route.id] = route.finish - agv_bound.time
        wasted_energy[route.id] = route_energy(route, instance) - agv_bound.energy
    return PlanResult(
        schedule,
        report.objectives,
        True,
        f"planned by {how} (the planner: {failure})",
        wasted_time,
        wasted_energy,
        {},
    )
