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

import numpy as np

from matec.instance import Instance
from matec.milp import horizon as hz
from matec.milp.checked import check_schedule
from matec.milp.formulation import SolverSettings, load_schedule
from matec.milp.handles import SolveHandle
from matec.milp.solvers import SolveOutcome
from matec.milp.zones import front_in_model, granularity
from matec.objectives import Objectives
from matec.relaxation.capacity import StationCosts
from matec.relaxation.enumerate import enumerate_scenarios
from matec.scenario import Scenario
from matec.schedule import Schedule
from matec.validator import validate_schedule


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
    costs = StationCosts.from_instance(instance)
    for scenario in enumerate_scenarios(instance, method="direct"):
        bounds = hz.HorizonBounds.of(instance, scenario, costs=costs)
        lowest = bounds.objectives.G1
        if lowest > upper + hz.tolerance(upper):
            continue  # the scenario's bound is above upper: none of its schedules qualifies
        needed = hz.containment_deadlines(bounds, {"G1": 1.0}, upper)
        for agv, deadline in (needed or {}).items():
            out[agv] = max(out[agv], deadline)
    return out


def all_replays(instance: Instance) -> np.ndarray:
    """G1..G4 of the capacity replays of every scenario: every schedule is at least one row."""
    costs = StationCosts.from_instance(instance)
    rows = [
        hz.replay_objectives(hz.HorizonBounds.of(instance, scenario, costs=costs))
        for scenario in enumerate_scenarios(instance, method="direct")
    ]
    return np.concatenate(rows) if rows else np.zeros((0, 4))


def _scenario_of(schedule: Schedule, instance: Instance) -> str:
    """The key of the scenario a schedule serves."""
    tasks = {r.id: tuple(r.tasks) for r in schedule.agvs}
    return Scenario.from_lists(instance, [tasks.get(a.id, ()) for a in instance.agvs]).key


def _free_handle(
    instance: Instance, deadlines: dict[str, int], start: Schedule | None, settings: SolverSettings
) -> tuple[Any, float]:
    """The free paper model with its valid inequalities at these deadlines, G1..G4 terms on top,
    ``start`` as the MIP start; returns the handle and the build seconds."""
    import pyomo.environ as pyo

    from matec.milp import paper
    from matec.milp.handles import PyomoHandle

    started = time.perf_counter()
    built = paper.build(
        instance, None, max(deadlines.values()), deadlines=deadlines, strengthen=True
    )
    handle = PyomoHandle(built, settings)
    if start is not None:
        model = built.model
        load_schedule(built, start)
        model.G2_max.set_value(start.values().G2)
        model.G4_max.set_value(start.values().G4)
        handle.session.set_start(
            [(v, v.value) for v in model.component_data_objects(pyo.Var) if v.value is not None]
        )
    return handle, time.perf_counter() - started


def solve_free_assignment(
    instance: Instance, start: Schedule, *, settings: SolverSettings | None = None
) -> FreeResult:
    """Minimise G1 over every assignment, sequence and route (the paper model, free mode).

    ``start``: any valid schedule (e.g. of the planner, or a fixed scenario's optimum); its G1 is
    the ``U`` of the deadlines and it is the MIP start. The returned schedule is validated and its
    objectives are the validator's.
    """
    settings = settings or SolverSettings(time_limit=300)
    started = time.perf_counter()
    report = validate_schedule(start, instance)
    if not report.ok:
        raise ValueError(f"the start schedule is invalid: {report.violations[0]}")
    start = start.with_values(report.objectives)
    upper = report.objectives.G1
    deadlines = free_deadlines(instance, upper)
    handle, build_seconds = _free_handle(instance, deadlines, start, settings)
    handle.set_objective({"G1": 1.0})
    outcome = handle.solve()
    stats = {
        **handle.size(),
        "build_seconds": build_seconds,
        "solve_seconds": outcome.seconds,
        "total_seconds": time.perf_counter() - started,
    }
    if outcome.status not in ("optimal", "feasible"):
        return FreeResult(
            "time_limit" if outcome.status == "limit" else "error",
            None,
            None,
            None,
            deadlines,
            f"no schedule: {outcome.message}",
            stats,
        )
    checked = check_schedule(handle.extract(), instance, handle.values())
    if checked.objectives is None:
        return FreeResult(
            "error",
            None,
            None,
            None,
            deadlines,
            f"extracted schedule invalid or off the MILP value: {checked.error}",
            stats,
        )
    schedule = checked.schedule
    proven = outcome.status == "optimal"
    certificate = (
        f"optimal G1 = {checked.objectives.G1:g} over every assignment: every schedule with "
        f"G1 <= {upper:g} (the start) finishes each AGV by its deadline {deadlines}"
        if proven
        else f"best found G1 = {checked.objectives.G1:g}, not proven (gap bound {outcome.bound})"
    )
    return FreeResult(
        "optimal" if proven else "time_limit",
        checked.objectives,
        schedule,
        _scenario_of(schedule, instance),
        deadlines,
        certificate,
        stats,
    )


# ----- the exact non-dominated set over every assignment ---------------------------------------
@dataclass
class FreePoint:
    """One non-dominated point of the assignment-free model, with its validated schedule."""

    objectives: Objectives
    schedule: Schedule
    scenario: str


@dataclass
class FreeFront:
    """The non-dominated set of every schedule inside the deadlines (all assignments)."""

    points: list[FreePoint]
    complete: bool  # every search zone was closed (optimal or infeasible)
    deadlines: dict[str, int]
    message: str
    log: list[str] = field(default_factory=list)
    stats: dict[str, Any] = field(default_factory=dict)


@dataclass
class FreeZoneSolver:
    """The :class:`~matec.milp.zones.ZoneSolver` of the free model: a log and timed solves."""

    instance: Instance
    log: list[str] = field(default_factory=list)
    solve_seconds: float = 0.0

    def solve(self, handle: SolveHandle, weights: dict[str, float]) -> SolveOutcome:
        """Solve ``handle`` for ``weights`` (timed)."""
        handle.set_objective(weights)
        outcome = handle.solve()
        self.solve_seconds += outcome.seconds
        return outcome


def _zone_weights(
    instance: Instance, deadlines: dict[str, int], names: tuple[str, ...]
) -> dict[str, float]:
    """Weights making ``f1 + sum_i w_i f_i`` lexicographic: the rest together stays below one
    step of ``f1`` over the whole model (0 <= f_i <= its largest value at these deadlines)."""
    eps = granularity(instance)
    p = instance.parameters
    rate = max(p.energy_loaded, p.energy_unloaded)
    total, longest = float(sum(deadlines.values())), float(max(deadlines.values()))
    upper = {"G1": total, "G2": longest, "G3": rate * total, "G4": rate * longest}
    rest = names[1:]
    weights = {names[0]: 1.0}
    for n in rest:
        weights[n] = 0.5 * eps[names[0]] / (len(rest) * (upper[n] + eps[n]))
    return weights


def solve_free_front(
    instance: Instance,
    deadlines: dict[str, int],
    *,
    objectives: tuple[str, ...] = ("G1", "G2", "G3", "G4"),
    start: Schedule | None = None,
    settings: SolverSettings | None = None,
) -> FreeFront:
    """The exact non-dominated set of all schedules (every assignment) that finish each AGV by
    ``deadlines``, by the search zones of the epsilon-constraint method on the free paper model.

    The deadlines are the caller's argument: they must contain a schedule of every vector the
    caller wants found. The refinement's ``--per-scenario-front`` proves, scenario by scenario,
    that every schedule later than that scenario's deadlines is weakly dominated by a point found
    inside them, so the latest of those deadlines per AGV contain a representative of every vector
    of the whole problem's front (``tests/test_milp_paper.py``).
    """
    settings = settings or SolverSettings(time_limit=600)
    names = tuple(objectives)
    started = time.perf_counter()
    handle, build_seconds = _free_handle(instance, deadlines, start, settings)
    search = FreeZoneSolver(instance)
    found, why = front_in_model(
        search, handle, names, _zone_weights(instance, deadlines, names), all_replays(instance)
    )
    points = []
    for values, schedule in found:
        checked = check_schedule(schedule, instance, values)
        if checked.objectives is None:
            why = f"extracted schedule invalid or off the MILP values: {checked.error}"
            break
        points.append(
            FreePoint(
                checked.objectives, checked.schedule, _scenario_of(checked.schedule, instance)
            )
        )
    stats = {
        **handle.size(),
        "build_seconds": build_seconds,
        "solve_seconds": search.solve_seconds,
        "total_seconds": time.perf_counter() - started,
    }
    return FreeFront(points, why == "complete", dict(deadlines), why, search.log, stats)
