"""The assignment-free paper model solved for G1, with a horizon argument (tiny instances).

``paper.build(instance, None, ...)`` leaves the assignment ``r`` and the sequences ``S`` free, so
its optimum is the best scenario *and* its routes in one MILP. What makes it solvable at all on
the tiny instance is the horizon: per AGV a deadline that provably holds every schedule worth
having, taken from the capacity relaxation of every scenario.

**Deadlines.** Let ``U`` be the G1 of some valid schedule. Every schedule with ``G1 <= U`` serves
some scenario ``s``; by the containment argument of :mod:`matec.milp.horizon` (on ``s``'s capacity
replays) each AGV ``a`` then finishes by ``D_s(a)``. So ``D(a) = max_s D_s(a)`` over the scenarios
whose bound is at most ``U`` holds every schedule with ``G1 <= U``, and the model's optimum is the
optimum over all horizons. The valid inequalities of ``paper.build(strengthen=True)`` make the LP
relaxation tight enough to prove it (without them HiGHS does not close the tiny instance's gap in
300 s; with them it takes about 40 s).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

from matec.instance import Instance
from matec.milp import horizon as hz
from matec.milp.formulation import SolverSettings
from matec.objectives import Objectives
from matec.relaxation.enumerate import enumerate_scenarios
from matec.scenario import Scenario
from matec.schedule import Schedule, validate_schedule


@dataclass
class FreeResult:
    """The best scenario and its schedule, as the free-assignment model found them."""

    status: str  # "optimal" (proven within the deadlines, which hold every better schedule),
    # "time_limit" (a solver limit: the schedule is feasible, not proven) or "error"
    objectives: Objectives | None
    schedule: Schedule | None
    scenario: str | None
    deadlines: dict[str, int]
    certificate: str
    stats: dict[str, Any] = field(default_factory=dict)


def free_deadlines(instance: Instance, upper: float) -> dict[str, int]:
    """Per AGV the latest finish of any schedule with ``G1 <= upper`` (see the module docstring)."""
    out = {a.id: 0 for a in instance.agvs}
    for scenario in enumerate_scenarios(instance, method="direct"):
        needed = hz.containment_deadlines(hz.HorizonBounds.of(instance, scenario), {"G1": 1.0},
                                          upper)
        hb_times = hz.HorizonBounds.of(instance, scenario, "mdtsp").times
        if needed is None or any(needed[a] < hb_times[a] for a in needed):
            continue  # the scenario's bound is above upper: none of its schedules qualifies
        for agv, deadline in needed.items():
            out[agv] = max(out[agv], deadline)
    return out


def _scenario_of(schedule: Schedule, instance: Instance) -> str:
    """The key of the scenario a schedule serves."""
    tasks = {r.id: tuple(r.tasks) for r in schedule.agvs}
    return Scenario.from_lists(instance, [tasks.get(a.id, ()) for a in instance.agvs]).key


def solve_free_assignment(instance: Instance, start: Schedule, *,
                          settings: SolverSettings | None = None) -> FreeResult:
    """Minimise G1 over every assignment, sequence and route (the paper model, free mode).

    ``start``: any valid schedule (e.g. of the planner, or a fixed scenario's optimum); its G1 is
    the ``U`` of the deadlines and it is the MIP start. The returned schedule is validated and its
    objectives are the validator's.
    """
    import pyomo.environ as pyo

    from matec.milp import paper
    from matec.milp.solvers import SolverSession

    settings = settings or SolverSettings(time_limit=300)
    started = time.perf_counter()
    report = validate_schedule(start, instance)
    if not report.ok:
        raise ValueError(f"the start schedule is invalid: {report.violations[0]}")
    upper = report.objectives.G1
    deadlines = free_deadlines(instance, upper)
    built = paper.build(instance, None, max(deadlines.values()), deadlines=deadlines,
                        strengthen=True)
    model = built.model
    model.g1 = pyo.Objective(expr=sum(built.finish.values()))
    build_seconds = time.perf_counter() - started
    paper.encode_schedule(model.paper_builder, start)
    session = SolverSession(model, settings)
    session.set_start([(v, v.value) for v in model.component_data_objects(pyo.Var)
                       if v.value is not None])
    outcome = session.solve()
    stats = {"variables": model.nvariables(), "constraints": model.nconstraints(),
             "build_seconds": build_seconds, "solve_seconds": outcome.seconds,
             "total_seconds": time.perf_counter() - started}
    if outcome.status not in ("optimal", "feasible"):
        return FreeResult("time_limit" if outcome.status == "limit" else "error", None, None,
                          None, deadlines, f"no schedule: {outcome.message}", stats)
    schedule = built.extract()
    checked = validate_schedule(schedule, instance)
    if not checked.ok or abs(checked.objectives.G1 - outcome.objective) > 1e-6:
        return FreeResult("error", None, None, None, deadlines,
                          f"extracted schedule invalid or off the MILP value: {checked.summary()}",
                          stats)
    schedule.objectives = checked.objectives
    proven = outcome.status == "optimal"
    certificate = (
        f"optimal G1 = {checked.objectives.G1:g} over every assignment: every schedule with "
        f"G1 <= {upper:g} (the start) finishes each AGV by its deadline {deadlines}"
        if proven else f"best found G1 = {checked.objectives.G1:g}, not proven "
        f"(gap bound {outcome.bound})")
    return FreeResult("optimal" if proven else "time_limit", checked.objectives, schedule,
                      _scenario_of(schedule, instance), deadlines, certificate, stats)
