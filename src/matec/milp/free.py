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
relaxation tight enough to prove it (models/paper.md, "Sizes and speed").

**Front.** :func:`solve_free_front` runs the zone search of :mod:`matec.milp.zones` and solves
each zone on the free model at the zone's own deadlines and scenarios (:func:`zone_deadlines`:
the same containment argument, on the zone's bounds and the first objective of the best known
schedule inside it), on the network pruned to the sequences of those scenarios
(``prune="sequences"``, proof in models/paper.md, "A leaner free model").
"""

from __future__ import annotations

import time
from collections.abc import Sequence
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
from matec.objectives import OBJECTIVE_NAMES, Objectives
from matec.relaxation.capacity import StationCosts
from matec.relaxation.enumerate import enumerate_scenarios
from matec.scenario import Scenario
from matec.schedule import Schedule
from matec.validator import validate_schedule

#: The free model's network: ``"sequences"`` (per AGV the union of its scenarios' sequence
#: networks, models/paper.md) or ``"depot"`` (the paper's status network pruned by depot
#: distances); the benchmark switches it to compare.
FREE_PRUNE = "sequences"
#: Solve each zone of the front on the free model at the zone's own deadlines and scenarios
#: (:func:`zone_deadlines`); off: every zone on the one model at the caller's deadlines.
ZONE_MODELS = True
#: Add a prioritized-planning schedule of each scenario that could hold a new vector to the known
#: schedules (:func:`planned_starts`): MIP starts and witnesses of the zones.
PLANNED_STARTS = True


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


@dataclass(frozen=True)
class ScenarioBound:
    """One scenario of the instance with its horizon bounds (capacity replays)."""

    scenario: Scenario
    hb: hz.HorizonBounds


def scenario_bounds(instance: Instance) -> list[ScenarioBound]:
    """Every scenario of the instance with its capacity relaxation's horizon bounds."""
    costs = StationCosts.from_instance(instance)
    return [
        ScenarioBound(scenario, hz.HorizonBounds.of(instance, scenario, costs=costs))
        for scenario in enumerate_scenarios(instance, method="direct")
    ]


def zone_deadlines(
    bounds: list[ScenarioBound], deadlines: dict[str, int], limits: dict[str, float]
) -> tuple[dict[str, int], list[Scenario]] | None:
    """Deadlines and scenarios holding every schedule inside ``deadlines`` with ``G_n <=
    limits[n]`` for all ``n`` (None: no scenario's replays meet the limits).

    Such a schedule serves a scenario ``s`` whose replays meet the limits (every schedule of
    ``s`` is at least one replay), and by containment on ``s`` (:mod:`matec.milp.horizon`) each
    of its AGVs finishes by ``min_n D_s(a; G_n <= limits[n])``; the maximum over those scenarios,
    capped by ``deadlines``, holds it.
    """
    caps = dict.fromkeys(deadlines, 0)
    kept = []
    for sb in bounds:
        if limits and hz.zone_is_empty(hz.replay_objectives(sb.hb), limits):
            continue
        own = {a: deadlines[a] for a in sb.hb.busy()}
        for name, value in limits.items():
            needed = hz.containment_deadlines(sb.hb, hz.unit_weights(name), value)
            for a, d in (needed or {}).items():
                own[a] = min(own[a], d)
        if any(own[a] < sb.hb.times[a] for a in own):
            continue  # some AGV of s cannot finish by its deadline: no schedule of s is inside
        kept.append(sb.scenario)
        for a, d in own.items():
            caps[a] = max(caps[a], d)
    return (caps, kept) if kept else None


def free_deadlines(instance: Instance, upper: float) -> dict[str, int]:
    """Per AGV the latest finish of any schedule with ``G1 <= upper`` (see the module docstring)."""
    found = zone_deadlines(
        scenario_bounds(instance), dict.fromkeys(instance.agv_index, hz.CAP), {"G1": upper}
    )
    return found[0] if found else dict.fromkeys(instance.agv_index, 0)


def _scenario_of(schedule: Schedule, instance: Instance) -> str:
    """The key of the scenario a schedule serves."""
    tasks = {r.id: tuple(r.tasks) for r in schedule.agvs}
    return Scenario.from_lists(instance, [tasks.get(a.id, ()) for a in instance.agvs]).key


def _free_handle(
    instance: Instance,
    deadlines: dict[str, int],
    start: Schedule | None,
    settings: SolverSettings,
    scenarios: list[Scenario] | None = None,
) -> tuple[Any, float]:
    """The free paper model with its valid inequalities at these deadlines (pruned by the
    sequences of ``scenarios``, None: all), G1..G4 terms on top, ``start`` as the MIP start;
    returns the handle and the build seconds."""
    import pyomo.environ as pyo

    from matec.milp import paper
    from matec.milp.handles import PyomoHandle

    started = time.perf_counter()
    built = paper.build(
        instance,
        None,
        max(deadlines.values()),
        deadlines=deadlines,
        strengthen=True,
        prune=FREE_PRUNE,
        scenarios=scenarios,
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
    found = zone_deadlines(
        scenario_bounds(instance), dict.fromkeys(instance.agv_index, hz.CAP), {"G1": upper}
    )
    assert found is not None  # the start's own scenario meets G1 <= upper
    deadlines, scenarios = found
    handle, build_seconds = _free_handle(instance, deadlines, start, settings, scenarios)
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


def _inside(schedule: Schedule, deadlines: dict[str, int], limits: dict[str, float]) -> bool:
    """True when ``schedule`` finishes every AGV by its deadline and meets every zone bound."""
    values = schedule.values().as_dict()
    return all(r.finish <= deadlines[r.id] for r in schedule.agvs) and all(
        values[n] <= u + hz.tolerance(u) for n, u in limits.items()
    )


@dataclass
class FreeZoneSolver:
    """The :class:`~matec.milp.zones.ZoneSolver` of the free model: timed solves, a log, and the
    valid schedules known so far (the caller's starts and every zone's solution), which are the
    zones' MIP starts and bound the zone models (:meth:`zone_model`)."""

    instance: Instance
    deadlines: dict[str, int]
    settings: SolverSettings
    weights: dict[str, float]
    names: tuple[str, ...]
    bounds: list[ScenarioBound]
    pool: list[Schedule] = field(default_factory=list)
    log: list[str] = field(default_factory=list)
    solve_seconds: float = 0.0
    build_seconds: float = 0.0
    zones: list[dict[str, Any]] = field(default_factory=list)
    _models: dict[Any, SolveHandle] = field(default_factory=dict)
    _zone: dict[str, Any] = field(default_factory=dict)

    def others_least(self) -> dict[str, tuple[float, float]]:
        """No bounds of the other AGVs' part (the free model has no fixed scenario)."""
        return {}

    def solve(self, handle: SolveHandle, weights: dict[str, float]) -> SolveOutcome:
        """Solve ``handle`` for ``weights`` (timed); an optimal solution joins the pool."""
        handle.set_objective(weights)
        outcome = handle.solve()
        self.solve_seconds += outcome.seconds
        self.zones.append(
            {**self._zone, "status": str(outcome.status), "seconds": round(outcome.seconds, 2)}
        )
        if outcome.status == "optimal":
            checked = check_schedule(handle.extract(), self.instance, handle.values())
            if checked.objectives is not None:
                self.pool.append(checked.schedule)
        return outcome

    def best_start(self, limits: dict[str, float]) -> Schedule | None:
        """The known schedule of least weighted value inside the deadlines and ``limits``."""
        inside = [s for s in self.pool if _inside(s, self.deadlines, limits)]
        return min(inside, key=lambda s: hz.weighted(s.values(), self.weights), default=None)

    def model(self, deadlines: dict[str, int], scenarios: list[Scenario] | None) -> SolveHandle:
        """The free model at these deadlines over these scenarios (None: all), built once."""
        key = (tuple(sorted(deadlines.items())), scenarios and tuple(s.key for s in scenarios))
        if key not in self._models:
            handle, seconds = _free_handle(self.instance, deadlines, None, self.settings, scenarios)
            self.build_seconds += seconds
            self._models[key] = handle
        handle = self._models[key]
        size = handle.size()
        self._zone = {"deadlines": deadlines, **size}
        return handle

    def zone_model(self, limits: dict[str, float]) -> SolveHandle:
        """The free model for one zone: deadlines and scenarios that every schedule of the zone
        meets, or at least the zone's minimiser (:func:`zone_deadlines`, with the first
        objective of the best known schedule inside the zone); cached by deadlines and
        scenarios. No scenario fits: the model at the caller's deadlines."""
        start = self.best_start(limits)
        first = {} if start is None else {self.names[0]: start.values().as_dict()[self.names[0]]}
        found = zone_deadlines(self.bounds, self.deadlines, {**limits, **first})
        deadlines, scenarios = found or (dict(self.deadlines), None)
        handle = self.model(deadlines, scenarios)
        self._zone["limits"] = dict(limits)
        self.log.append(
            f"zone {limits} on deadlines {deadlines} "
            f"({'all' if scenarios is None else len(scenarios)} scenarios, "
            f"{self._zone['variables']} variables)"
        )
        return handle


def _covered(rows: np.ndarray, known: list[Schedule], names: tuple[str, ...]) -> bool:
    """True when every row (G1..G4 lower-bound vectors) is weakly dominated in ``names`` by a
    known schedule: the schedules those rows cover hold no vector the known ones lack."""
    columns = [OBJECTIVE_NAMES.index(n) for n in names]
    covered = np.zeros(len(rows), dtype=bool)
    for schedule in known:
        values = schedule.values().as_tuple()
        covered |= np.all(
            [values[c] <= rows[:, c] + hz.tolerance(values[c]) for c in columns], axis=0
        )
    return bool(covered.all())


def planned_starts(
    instance: Instance,
    bounds: list[ScenarioBound],
    known: list[Schedule],
    names: tuple[str, ...],
    settings: SolverSettings,
) -> list[Schedule]:
    """A prioritized-planning schedule (improved, :func:`matec.milp.deadlines.quick_start`) of
    every scenario whose relaxation rows are not all weakly dominated by a known schedule (the
    others can only repeat known vectors); validated, with their objectives. A heuristic: feasible
    schedules, never bounds."""
    from matec.milp.deadlines import DeadlineSearch, quick_start

    out: list[Schedule] = []
    for sb in bounds:
        if _covered(hz.replay_objectives(sb.hb), known + out, names):
            continue
        search = DeadlineSearch(instance, sb.scenario, "staged", settings, sb.hb)
        if quick_start(search) is not None or search.start is None:
            continue
        report = validate_schedule(search.start, instance)
        if report.ok:
            out.append(search.start.with_values(report.objectives))
    return out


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
    starts: Sequence[Schedule] = (),
    settings: SolverSettings | None = None,
) -> FreeFront:
    """The exact non-dominated set of all schedules (every assignment) that finish each AGV by
    ``deadlines``, by the search zones of the epsilon-constraint method on the free paper model.

    The deadlines are the caller's argument: they must contain a schedule of every vector the
    caller wants found. The refinement's ``--per-scenario-front`` proves, scenario by scenario,
    that every schedule later than that scenario's deadlines is weakly dominated by a point found
    inside them, so the latest of those deadlines per AGV contain a representative of every vector
    of the whole problem's front (``tests/test_milp_paper.py``).

    Each zone is solved on the free model at the zone's own deadlines and scenarios
    (:func:`zone_deadlines`: the zone's bounds and the first objective of the best known schedule
    inside it), pruned by sequences, with that schedule as the MIP start. ``starts``: valid
    schedules (checked here) that seed the known ones; they change the speed, never the answer.
    """
    settings = settings or SolverSettings(time_limit=600)
    names = tuple(objectives)
    started = time.perf_counter()
    bounds = scenario_bounds(instance)
    weights = _zone_weights(instance, deadlines, names)
    search = FreeZoneSolver(instance, dict(deadlines), settings, weights, names, bounds)
    for schedule in starts:
        report = validate_schedule(schedule, instance)
        if not report.ok:
            raise ValueError(f"a start schedule is invalid: {report.violations[0]}")
        search.pool.append(schedule.with_values(report.objectives))
    if PLANNED_STARTS:
        search.pool += planned_starts(instance, bounds, search.pool, names, settings)
    rows = np.concatenate([hz.replay_objectives(sb.hb) for sb in bounds])
    # the first zone's model (asked for again by the search: cached)
    handle = search.zone_model({}) if ZONE_MODELS else search.model(dict(deadlines), None)
    found, why = front_in_model(
        search,
        handle,
        names,
        weights,
        rows,
        start_for=search.best_start,
        zone_model=search.zone_model if ZONE_MODELS else None,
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
        "zones": search.zones,
        "models": len(search._models),
        "known": len(search.pool),
        "build_seconds": search.build_seconds,
        "solve_seconds": search.solve_seconds,
        "total_seconds": time.perf_counter() - started,
    }
    return FreeFront(points, why == "complete", dict(deadlines), why, search.log, stats)
