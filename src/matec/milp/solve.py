"""Solve one scenario exactly: horizon search, objectives, certificates, validated schedules.

:func:`solve_scenario` (team contract) minimises G1..G4 lexicographically (default order G1, G3,
G2, G4: each level re-solved with the previous ones fixed at their optimum), a weighted sum, or one
objective, on any formulation (:mod:`matec.milp.formulation`). :func:`solve_scenario_front` returns
the exact non-dominated set of one scenario for any subset of G1..G4.

Horizon (see :mod:`matec.milp.horizon` for the maths): the model gets per-AGV deadlines. They come
from a quick prioritized-planning schedule when one is found (its value bounds how late an AGV of an
at-least-as-good schedule can finish), else from the relaxation bound plus a slack that grows in
steps while the model is infeasible. After a solve, the deadlines are checked against the value
found; if they do not contain every schedule that good, they are widened and the model is rebuilt.
"Infeasible" is reported only with a proof: a structural one (an idle AGV blocks the only
access), or — when prioritized planning finds no start on a small scenario — an exhausted
joint-state search (:mod:`matec.search`), whose schedule otherwise becomes the MIP start.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

from matec.errors import MatecInputError
from matec.instance import Instance
from matec.milp import horizon as hz
from matec.milp.formulation import BuiltModel, LinearModel, MilpResult, SolverSettings, get_builder
from matec.milp.solvers import SolveOutcome, SolverSession
from matec.objectives import OBJECTIVE_NAMES, Objectives
from matec.scenario import Scenario
from matec.schedule import Schedule, validate_schedule

LEX_ORDER = ("G1", "G3", "G2", "G4")
#: rebuild the model with the first level's containment deadlines before the later levels
#: (exact; measured by scripts/bench_milp_tuning.py, variant ``noshrink``)
SHRINK_LATER_LEVELS = True
OBJECTIVE_MODES = ("lex", "weighted", *OBJECTIVE_NAMES)


# ----- objective components on a built model ---------------------------------------------------
class ObjectiveTerms:
    """G1..G4 as Pyomo expressions on a BuiltModel (maxima through auxiliary variables)."""

    def __init__(self, built: BuiltModel) -> None:
        import pyomo.environ as pyo

        m = built.model
        self.built = built
        agvs = list(built.finish)
        m.G2_max = pyo.Var(domain=pyo.NonNegativeReals, doc="max running time (aux)")
        m.G4_max = pyo.Var(domain=pyo.NonNegativeReals, doc="max energy (aux)")
        m.g2_max = pyo.Constraint(
            agvs,
            rule=lambda _, a: m.G2_max >= built.finish[a],
            doc="G2 is at least every AGV's running time",
        )
        m.g4_max = pyo.Constraint(
            agvs,
            rule=lambda _, a: m.G4_max >= built.energy[a],
            doc="G4 is at least every AGV's energy",
        )
        self.expr = {
            "G1": pyo.quicksum(built.finish.values()),
            "G2": m.G2_max,
            "G3": pyo.quicksum(built.energy.values()),
            "G4": m.G4_max,
        }
        m.fixed_levels = pyo.ConstraintList(doc="lexicographic levels / epsilon constraints")
        self._objective_count = 0

    def set_objective(self, weights: dict[str, float]) -> None:
        """Replace the active objective by ``sum_i w_i G_i``."""
        import pyomo.environ as pyo

        m = self.built.model
        for obj in list(m.component_objects(pyo.Objective, active=True)):
            obj.deactivate()
        self._objective_count += 1
        expr = pyo.quicksum(w * self.expr[n] for n, w in weights.items() if w)
        m.add_component(f"objective_{self._objective_count}", pyo.Objective(expr=expr))

    def bound_above(self, name: str, value: float) -> Any:
        """Add ``G_name <= value`` (with a small tolerance); returns the constraint."""
        return self.built.model.fixed_levels.add(self.expr[name] <= value + hz.tolerance(value))

    def set_upper(self, name: str, value: float | None) -> None:
        """Changeable bound ``G_name <= value`` (None: none), per AGV for G2 and G4."""
        import pyomo.environ as pyo

        m = self.built.model
        if not hasattr(m, "front_upper"):
            big = 1e12
            m.front_upper = pyo.Param(
                list(OBJECTIVE_NAMES),
                mutable=True,
                initialize=big,
                doc="search-zone bounds of the front",
            )
            agvs = list(self.built.finish)
            m.front_g1 = pyo.Constraint(expr=self.expr["G1"] <= m.front_upper["G1"])
            m.front_g3 = pyo.Constraint(expr=self.expr["G3"] <= m.front_upper["G3"])
            m.front_g2 = pyo.Constraint(
                agvs, rule=lambda _, a: self.built.finish[a] <= m.front_upper["G2"]
            )
            m.front_g4 = pyo.Constraint(
                agvs, rule=lambda _, a: self.built.energy[a] <= m.front_upper["G4"]
            )
        m.front_upper[name] = 1e12 if value is None else value

    def values(self) -> Objectives:
        """G1..G4 from the current variable values (maxima over AGVs, not the aux variables)."""
        import pyomo.environ as pyo

        times = [pyo.value(e) for e in self.built.finish.values()]
        energies = [pyo.value(e) for e in self.built.energy.values()]
        return Objectives.from_agvs(times, energies)


def model_size(model: Any) -> dict[str, int]:
    """Numbers of variables, binaries and constraints of a Pyomo model."""
    import pyomo.environ as pyo

    variables = list(model.component_data_objects(pyo.Var, active=True))
    return {
        "variables": len(variables),
        "binaries": sum(v.is_binary() for v in variables),
        "constraints": sum(1 for _ in model.component_data_objects(pyo.Constraint, active=True)),
    }


# ----- one model at given deadlines: two backends behind one small interface ------------------
class PyomoHandle:
    """A BuiltModel with objective terms and a solver session (HiGHS, CP-SAT or SCIP)."""

    def __init__(self, built: BuiltModel, settings: SolverSettings) -> None:
        self.built = built
        self.terms = ObjectiveTerms(built)
        self.session = SolverSession(built.model, settings)
        self.deadlines, self.horizon = built.deadlines, built.horizon

    def size(self) -> dict[str, Any]:
        return {**model_size(self.built.model), **self.built.stats, "backend": "pyomo"}

    def set_objective(self, weights: dict[str, float]) -> None:
        self.terms.set_objective(weights)

    def bound_above(self, name: str, value: float) -> None:
        self.terms.bound_above(name, value)

    def solve(self) -> SolveOutcome:
        return self.session.solve()

    def values(self) -> Objectives:
        return self.terms.values()

    def set_upper(self, name: str, value: float | None) -> None:
        self.terms.set_upper(name, value)

    def extract(self) -> Schedule:
        return self.built.extract()

    def give_start(self, schedule: Schedule) -> None:
        if self.built.encode is None:
            return
        values = self.built.encode(schedule)
        m = self.built.model
        values += [(m.G2_max, schedule.objectives.G2), (m.G4_max, schedule.objectives.G4)]
        self.session.set_start(values)


class _DirectHandle:
    """A LinearModel solved by highspy directly."""

    def __init__(self, lm: LinearModel, settings: SolverSettings) -> None:
        from matec.milp.solvers import DirectHighs

        self.lm = lm
        self.solver = DirectHighs(lm, settings)
        self._kept: Any = None
        self.deadlines, self.horizon = lm.deadlines, lm.horizon

    def size(self) -> dict[str, Any]:
        return {
            "variables": self.lm.n_cols + 2,
            "binaries": int(self.lm.integer.sum()),
            "constraints": self.lm.n_rows + 2 * len(self.lm.finish),
            **self.lm.stats,
            "backend": "direct",
        }

    def set_objective(self, weights: dict[str, float]) -> None:
        self.solver.set_objective(weights)

    def bound_above(self, name: str, value: float) -> None:
        self.solver.bound_above(name, value)

    def solve(self) -> SolveOutcome:
        return self.solver.solve()

    def values(self) -> Objectives:
        times, energies = self.solver.agv_values()
        return Objectives.from_agvs(times, energies)

    def set_upper(self, name: str, value: float | None) -> None:
        self.solver.set_upper(name, value)

    def cap_finish(self, latest: float) -> None:
        """Forbid finishing after ``latest`` (remembers the current solution first)."""
        if self.solver.x is not None:
            self._kept = self.solver.x.copy()
        self.solver.cap_finish(latest)

    def restore(self) -> None:
        """Back to the last solution that met the cap in force (after an infeasible check)."""
        self.solver.x = self._kept

    def extract(self) -> Schedule:
        return self.lm.extract(self.solver.x)

    def adopt(self, schedule: Schedule) -> None:
        """Make ``schedule`` the current solution and the next solve's start."""
        import numpy as np

        if self.lm.encode is None:
            raise ValueError("no encoder")
        x = self.lm.encode(schedule)
        self.solver.x = np.concatenate([x, [schedule.objectives.G2, schedule.objectives.G4]])
        self.solver.set_start(self.solver.x)

    def give_start(self, schedule: Schedule) -> None:
        if self.lm.encode is None:
            return
        import numpy as np

        x = self.lm.encode(schedule)
        self.solver.set_start(np.concatenate([x, [schedule.objectives.G2, schedule.objectives.G4]]))


def build_handle(
    instance: Instance,
    scenario: Scenario | None,
    formulation: str,
    deadlines: dict[str, int],
    settings: SolverSettings,
) -> tuple[Any, float]:
    """Build on the fastest backend the formulation and solver allow; (handle, seconds)."""
    import importlib

    get_builder(formulation)  # validates the name
    module = importlib.import_module(f"matec.milp.{formulation}")
    horizon = max(deadlines.values(), default=0)
    start = time.perf_counter()
    if (
        settings.solver == "highs"
        and settings.backend == "direct"
        and hasattr(module, "build_matrix")
    ):
        handle: Any = _DirectHandle(
            module.build_matrix(instance, scenario, horizon, deadlines=deadlines), settings
        )
    else:
        handle = PyomoHandle(
            module.build(instance, scenario, horizon, deadlines=deadlines), settings
        )
    return handle, time.perf_counter() - start


# ----- the horizon search ----------------------------------------------------------------------
@dataclass
class _Search:
    """State of the horizon search for one scenario."""

    instance: Instance
    scenario: Scenario
    formulation: str
    settings: SolverSettings
    hb: hz.HorizonBounds
    log: list[str] = field(default_factory=list)
    start: Schedule | None = None
    builds: int = 0
    build_seconds: float = 0.0
    solve_seconds: float = 0.0

    def deadlines_for_slack(self, slack: int) -> dict[str, int]:
        return {a: self.hb.times[a] + slack for a in self.hb.busy()}

    def full(self, deadlines: dict[str, int]) -> dict[str, int]:
        """Deadlines for every AGV (idle ones: 0), capped at bound + max_slack."""
        cap = self.settings.max_slack
        return {
            a: min(deadlines.get(a, 0), self.hb.times[a] + cap) if a in deadlines else 0
            for a in self.hb.times
        }

    def build(self, deadlines: dict[str, int]) -> Any:
        handle, seconds = build_handle(
            self.instance, self.scenario, self.formulation, self.full(deadlines), self.settings
        )
        self.builds += 1
        self.build_seconds += seconds
        return handle

    def solve(self, handle: Any, weights: dict[str, float]) -> SolveOutcome:
        handle.set_objective(weights)
        outcome = handle.solve()
        self.solve_seconds += outcome.seconds
        return outcome


def _quick_start(search: _Search) -> str | None:
    """A start schedule from prioritized planning, else from the joint-state search where the
    scenario is small (:func:`matec.search.joint.probe_scenario`), which also proves that no
    schedule exists; returns that proof, or None."""
    from matec.milp.upper import prioritized_schedule
    from matec.search.joint import SearchStatus, probe_scenario

    s = search.settings
    # a narrow planning network first (cheap), a wider one only when nobody gets through
    for slack in sorted({min(8, s.max_slack), min(14, s.max_slack)}):
        search.start = prioritized_schedule(search.instance, search.scenario, slack)
        if search.start is not None:
            return None
    probe = probe_scenario(search.instance, search.scenario)
    if probe is not None:
        search.log.append(f"joint-state probe: {probe.certificate}")
        if probe.status == SearchStatus.INFEASIBLE:
            return probe.certificate.removeprefix("infeasible at every horizon: ")
        search.start = probe.schedule
    return None


def _infeasible(scenario: Scenario, formulation: str, reason: str, started: float,
                kind: str) -> MilpResult:
    """The result of a scenario proven to have no schedule at any horizon."""
    return MilpResult("infeasible", None, None, None, 0, f"infeasible at every horizon: {reason}",
                      {"total_seconds": time.perf_counter() - started}, {kind: reason},
                      scenario.key, formulation)


def _initial_deadlines(search: _Search, weights: dict[str, float]) -> tuple[dict[str, int], str]:
    """Deadlines from the start schedule (:func:`_quick_start`) if any, else bound + slack."""
    s = search.settings
    schedule = search.start
    if schedule is not None:
        value = hz.weighted(schedule.objectives, weights)
        needed = hz.containment_deadlines(search.hb, weights, value)
        if needed is not None:
            return needed, f"prioritized schedule with value {value:g}"
    return search.deadlines_for_slack(s.slack), f"bound + slack {s.slack}"


def _give_start(search: _Search, handle: Any) -> None:
    """Pass the prioritized schedule as a MIP start when the model can encode it."""
    if search.start is None or not search.settings.mip_start:
        return
    try:
        handle.give_start(search.start)
    except ValueError:
        search.log.append("prioritized schedule lies outside the model; no MIP start")


def _start_at_bound(search: _Search, handle: Any, weights: dict[str, float]) -> Any:
    """A solved outcome without a solve when the planning schedule attains the lower bound of
    the weighted objective (then nothing is better), and the model can take it as its solution."""
    from matec.milp.solvers import SolveOutcome

    if search.start is None or not hasattr(handle, "adopt"):
        return None
    value = hz.weighted(search.start.objectives, weights)
    bound = hz.weighted(search.hb.objectives, weights)
    if value > bound + hz.tolerance(bound):
        return None
    try:
        handle.adopt(search.start)
    except (ValueError, KeyError):
        return None
    search.log.append(f"the planning schedule's value {value:g} attains the bound: no solve")
    return SolveOutcome("optimal", value, bound, 0.0, "start attains the lower bound")


def _first_level(
    search: _Search, weights: dict[str, float]
) -> tuple[Any, SolveOutcome, dict[str, Any]]:
    """Solve the first objective with deadlines grown until they provably contain the optimum."""
    s = search.settings
    deadlines, origin = _initial_deadlines(search, weights)
    search.log.append(f"deadlines from {origin}")
    proof: dict[str, Any] = {"contained": False}
    while True:
        attempt = search.build(deadlines)
        deadlines = attempt.deadlines
        _give_start(search, attempt)
        outcome = _start_at_bound(search, attempt, weights) or search.solve(attempt, weights)
        slack = max((deadlines[a] - search.hb.times[a] for a in search.hb.busy()), default=0)
        search.log.append(
            f"max slack {slack}: {outcome.status}"
            + (f" value {outcome.objective:g}" if outcome.has_solution else "")
        )
        if outcome.status == "infeasible":
            if slack >= s.max_slack:
                proof["reason"] = (
                    f"no schedule with every AGV within {s.max_slack} s of its "
                    "bound (horizon limit; not a proof of infeasibility)"
                )
                return attempt, outcome, proof
            grow = max(s.slack_step, slack)  # geometric: infeasibility proofs are the slow solves
            deadlines = {a: d + grow for a, d in deadlines.items()}
            continue
        if not outcome.has_solution:
            proof["reason"] = f"solver stopped without a schedule ({outcome.message})"
            return attempt, outcome, proof
        value = attempt.values()
        achieved = hz.weighted(value, weights)
        needed = hz.containment_deadlines(search.hb, weights, achieved)
        if needed is None:
            lb = hz.weighted(search.hb.objectives, weights)
            proof["contained"] = achieved <= lb + hz.tolerance(lb)
            proof["reason"] = (
                "value equals the relaxation bound"
                if proof["contained"]
                else "objective does not grow with lateness (per_metre energy: waiting "
                "is free), so no horizon argument exists"
            )
            return attempt, outcome, proof
        proof["needed_deadlines"] = needed
        if hz.covers(deadlines, needed):
            proof["contained"] = True
            proof["reason"] = (
                f"every schedule with objective <= {achieved:g} has each AGV finish by "
                f"its deadline, and the model holds all such schedules"
            )
            return attempt, outcome, proof
        capped = search.full(needed)
        if capped == search.full(deadlines):
            proof["reason"] = f"needed deadlines {needed} exceed max_slack {s.max_slack}"
            return attempt, outcome, proof
        search.log.append(f"widening deadlines to contain value {achieved:g}")
        deadlines = {a: max(deadlines[a], needed[a]) for a in needed}


def _weights_of(objective: str, weights: dict[str, float] | None) -> list[dict[str, float]]:
    """The levels to solve: lex order, one weighted sum, or one objective."""
    if objective == "lex":
        return [hz.unit_weights(n) for n in LEX_ORDER]
    if objective == "weighted":
        if not weights:
            raise MatecInputError(
                "weights", "objective 'weighted' needs weights, e.g. G1=1,G3=0.01"
            )
        for name, w in weights.items():
            if name not in OBJECTIVE_NAMES or w < 0:
                raise MatecInputError("weights", f"{name}={w}: names G1..G4, weights >= 0")
        return [dict(weights)]
    if objective in OBJECTIVE_NAMES:
        return [hz.unit_weights(objective)]
    raise MatecInputError("objective", f"must be one of {list(OBJECTIVE_MODES)}, got {objective!r}")


def _descend_g2(search: _Search, handle: Any, current: float) -> tuple[float, str]:
    """Minimise G2 by feasibility checks ``G2 <= v - 1`` (finish arcs after ``v - 1`` switched
    off), descending from the incumbent until infeasible: exact, and on these models faster
    than minimising the auxiliary maximum."""
    value = current
    while True:
        handle.cap_finish(value - 1)
        outcome = search.solve(handle, {})
        if outcome.status == "infeasible":
            handle.cap_finish(value)
            handle.restore()
            search.log.append(f"G2 <= {value - 1:g} infeasible: G2 = {value:g}")
            return value, "optimal"
        if not outcome.has_solution:
            handle.cap_finish(value)
            handle.restore()
            return value, "feasible"
        value = handle.values().G2


def _shrink_to_level(search: _Search, handle: Any, weights: dict[str, float], value: float) -> Any:
    """A smaller model for the later levels, once the first level's optimum is known.

    Every schedule with ``w.G <= value`` has each AGV finish by
    :func:`~matec.milp.horizon.containment_deadlines` (the same argument as the horizon proof),
    so the model rebuilt with those deadlines still holds every candidate of the later levels.
    It is rebuilt only when some deadline shrinks (direct backend); the first level's solution
    becomes its current solution and start (returns the handle to use).
    """
    needed = hz.containment_deadlines(search.hb, weights, value)
    busy = search.hb.busy()
    if needed is None or all(needed[a] >= handle.deadlines[a] for a in busy):
        return handle
    if not hasattr(handle, "adopt"):
        return handle
    schedule = handle.extract()
    schedule.objectives = handle.values()
    smaller = search.build({a: min(needed[a], handle.deadlines[a]) for a in busy})
    try:
        smaller.adopt(schedule)
    except ValueError:
        return handle
    search.log.append(f"later levels on deadlines {smaller.deadlines} (first level {value:g})")
    return smaller


def level_floor(hb: hz.HorizonBounds, name: str, fixed: dict[str, float]) -> float:
    """A lower bound of objective ``name`` given the values of the levels already fixed.

    G2 >= max(bound, G1 / busy AGVs); G3 >= :func:`~matec.milp.horizon.g3_floor` (each
    second beyond a replay costs at least r); G4 >= max(bound, G3 / busy AGVs). A level whose
    incumbent attains it is optimal without a solve.
    """
    lb = hb.objectives.as_dict()
    busy = max(1, len(hb.busy()))
    floor = lb[name]
    if name == "G2" and "G1" in fixed:
        floor = max(floor, -(-round(fixed["G1"]) // busy))
    if name == "G3" and "G1" in fixed:
        floor = max(floor, hz.g3_floor(hb, fixed["G1"]))
    if name == "G4" and "G3" in fixed:
        floor = max(floor, fixed["G3"] / busy)
    return floor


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


def solve_scenario(
    instance: Instance,
    scenario: Scenario,
    *,
    formulation: str = "staged",
    objective: str = "lex",
    settings: SolverSettings | None = None,
    weights: dict[str, float] | None = None,
) -> MilpResult:
    """Solve one fixed scenario exactly (see the module docstring)."""
    settings = settings or SolverSettings()
    levels = _weights_of(objective, weights)
    started = time.perf_counter()
    reason = structural_infeasibility(instance, scenario)
    if reason:
        return MilpResult(
            "infeasible",
            None,
            None,
            None,
            0,
            f"infeasible at every horizon: {reason}",
            {"total_seconds": time.perf_counter() - started},
            {"structural": reason},
            scenario.key,
            formulation,
        )
    if settings.solver == "search":
        from matec.search.joint import solve_by_search

        return solve_by_search(instance, scenario, objective=objective)
    bounds = hz.HorizonBounds.of(instance, scenario, settings.relaxation)
    search = _Search(instance, scenario, formulation, settings, bounds)
    reason = _quick_start(search)
    if reason:
        return _infeasible(scenario, formulation, reason, started, "search")
    attempt, outcome, proof = _first_level(search, levels[0])
    level_values: list[float] = []
    gaps = [outcome.gap if outcome.status != "optimal" else 0.0]
    statuses = [outcome.status]
    if outcome.has_solution:
        level_values.append(hz.weighted(attempt.values(), levels[0]))
        fixed = {next(iter(levels[0])): level_values[0]}
        if (
            SHRINK_LATER_LEVELS
            and len(levels) > 1
            and outcome.status == "optimal"
            and proof.get("contained")
        ):
            attempt = _shrink_to_level(search, attempt, levels[0], level_values[0])
        for prev, w in zip(levels, levels[1:], strict=False):
            name = next(iter(prev))
            attempt.bound_above(name, level_values[-1])
            current = hz.weighted(attempt.values(), w)
            floor = level_floor(search.hb, next(iter(w)), fixed)
            if current <= floor + hz.tolerance(floor):
                search.log.append(f"{next(iter(w))} = {current:g} attains its bound: level skipped")
                statuses.append("optimal")
                gaps.append(0.0)
                level_values.append(current)
            elif next(iter(w)) == "G2" and hasattr(attempt, "cap_finish"):
                value, status = _descend_g2(search, attempt, current)
                statuses.append(status)
                gaps.append(0.0 if status == "optimal" else None)
                level_values.append(value)
            else:
                nxt = search.solve(attempt, w)
                statuses.append(nxt.status)
                gaps.append(nxt.gap if nxt.status != "optimal" else 0.0)
                if not nxt.has_solution:
                    break
                level_values.append(hz.weighted(attempt.values(), w))
            fixed[next(iter(w))] = level_values[-1]
    return _result(search, attempt, levels, level_values, statuses, gaps, proof, objective, started)


def _result(
    search: _Search,
    attempt: Any,
    levels: list[dict[str, float]],
    level_values: list[float],
    statuses: list[str],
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
        "search": search.log,
    }
    schedule, objs, error = None, None, None
    if level_values:
        schedule = attempt.extract()
        report = validate_schedule(schedule, search.instance)
        milp = attempt.values()
        if not report.ok:
            error = "extracted schedule is invalid: " + "; ".join(map(str, report.violations[:3]))
        elif any(
            abs(a - b) > hz.tolerance(b)
            for a, b in zip(report.objectives.as_tuple(), milp.as_tuple(), strict=True)
        ):
            error = f"MILP objectives {milp} differ from the schedule's {report.objectives}"
        schedule.objectives = objs = report.objectives
        schedule.meta.update({"status": "", "horizon": attempt.horizon})
    complete = len(level_values) == len(levels) and all(s == "optimal" for s in statuses)
    if error:
        status, cert = "error", error
    elif complete and proof.get("contained"):
        status = "optimal"
        order = ", ".join(
            "+".join(f"{w:g}*{n}" if w != 1 else n for n, w in lv.items()) for lv in levels
        )
        cert = (
            f"optimal ({objective}: {order}) and horizon-independent: {proof['reason']}; "
            f"max deadline {attempt.horizon} s"
        )
    elif not level_values:
        status = "time_limit"
        cert = f"no schedule found: {proof.get('reason', 'solver limit')}"
    else:
        status = "time_limit"
        why = (
            proof.get("reason", "")
            if not proof.get("contained")
            else "a solver limit stopped a level"
        )
        cert = f"best schedule found, optimality not proven: {why}"
    if schedule is not None:
        schedule.meta["status"] = status
    gap = None if any(g is None for g in gaps) else max(gaps, default=None)
    return MilpResult(
        status,
        objs,
        schedule,
        gap,
        attempt.horizon,
        cert,
        stats,
        proof,
        search.scenario.key,
        search.formulation,
    )


# ----- the exact non-dominated set of one scenario ----------------------------------------------
def granularity(instance: Instance) -> dict[str, float]:
    """Smallest possible difference of two values of each objective (times: 1 s)."""
    from math import gcd

    p = instance.parameters
    rates = (p.energy_loaded, p.energy_unloaded)
    step = float(gcd(*map(int, rates))) if all(float(r).is_integer() for r in rates) else 1e-3
    return {"G1": 1.0, "G2": 1.0, "G3": step, "G4": step}


def _upper_values(search: _Search, deadlines: dict[str, int]) -> dict[str, float]:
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


def _check_names(objectives: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    names = tuple(dict.fromkeys(objectives))
    if not names or any(n not in OBJECTIVE_NAMES for n in names):
        raise MatecInputError("objectives", f"need a non-empty subset of {list(OBJECTIVE_NAMES)}")
    return names


def _zone_weights(search: _Search, handle: Any, names: tuple[str, ...]) -> dict[str, float]:
    """Weights making ``f1 + sum_i w_i f_i`` lexicographic (f1 first, then a positive sum)."""
    eps = granularity(search.instance)
    upper = _upper_values(search, handle.deadlines)
    lb = search.hb.objectives.as_dict()
    rest = names[1:]
    weights = {names[0]: 1.0}
    for n in rest:
        spread = max(0.0, upper[n] - lb[n]) + eps[n]
        weights[n] = 0.5 * eps[names[0]] / (len(rest) * spread)
    return weights


def front_in_model(
    search: _Search,
    handle: Any,
    names: tuple[str, ...],
    weights: dict[str, float],
    bound_rows: Any = None,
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
            continue
        for n, u in zip(rest, zone, strict=True):
            handle.set_upper(n, None if u == float("inf") else u - eps[n])
        outcome = search.solve(handle, weights)
        if outcome.status == "infeasible":
            continue
        if outcome.status != "optimal":
            return points, f"solver stopped ({outcome.message})"
        values = handle.values()
        points.append((values, handle.extract()))
        z = tuple(values.as_dict()[n] for n in rest)
        search.log.append(f"point {len(points)}: {values.as_dict()}")
        zones.append(zone)
        new = []
        for u in zones:
            if all(zi < ui - 1e-9 for zi, ui in zip(z, u, strict=True)):
                new += [u[:j] + (z[j],) + u[j + 1 :] for j in range(len(rest))]
            else:
                new.append(u)
        zones = [
            u
            for i, u in enumerate(new)
            if not any(
                j != i and all(a <= b for a, b in zip(u, v, strict=True)) and (u != v or j < i)
                for j, v in enumerate(new)
            )
        ]
    for n in rest:
        handle.set_upper(n, None)
    return points, "complete"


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
    (:func:`matec.milp.horizon.uncovered_agvs`), else ``time_limit``. A structurally infeasible
    scenario gives one ``infeasible`` result.
    """
    names = _check_names(objectives)
    settings = settings or SolverSettings()
    started = time.perf_counter()
    reason = structural_infeasibility(instance, scenario)
    if reason:
        return [
            MilpResult(
                "infeasible",
                None,
                None,
                None,
                0,
                f"infeasible at every horizon: {reason}",
                {},
                {"structural": reason},
                scenario.key,
                formulation,
            )
        ]
    if settings.solver == "search":
        raise MatecInputError("solver", "the exact front of a scenario needs a MILP solver "
                              "(highs, cpsat or scip), not the joint-state search")
    bounds = hz.HorizonBounds.of(instance, scenario, settings.relaxation)
    search = _Search(instance, scenario, formulation, settings, bounds)
    reason = _quick_start(search)
    if reason:
        return [_infeasible(scenario, formulation, reason, started, "search")]
    lb = search.hb.objectives.as_dict()
    weights = {n: 1.0 / max(1.0, lb[n]) for n in names}
    deadlines, origin = _initial_deadlines(search, {"G1": 1.0})
    search.log.append(f"deadlines from {origin}")
    while True:
        handle = search.build(deadlines)
        _give_start(search, handle)
        weights = _zone_weights(search, handle, names)
        points, why = front_in_model(search, handle, names, weights,
                                     hz.replay_objectives(search.hb))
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
        late = hz.uncovered_agvs(search.hb, handle.deadlines, objs, names)
        if not late:
            why = "proven"
            break
        needed = {a: hz.front_delay_needed(search.hb, a, objs, names) for a in late}
        if any(v is None for v in needed.values()):
            why = (
                "late schedules are not dominated by any point (per_metre energy: waiting is free)"
            )
            break
        grown = search.full(
            {
                **handle.deadlines,
                **{a: search.hb.times[a] + d for a, d in needed.items() if d is not None},
            }
        )
        if grown == search.full(handle.deadlines):
            why = f"needed deadlines exceed max_slack {settings.max_slack}"
            break
        search.log.append(f"widening deadlines of {late} for the front")
        deadlines = grown
    return _front_results(search, handle, points, names, why, started)


def _front_results(
    search: _Search,
    handle: Any,
    points: list[tuple[Objectives, Schedule]],
    names: tuple[str, ...],
    why: str,
    started: float,
) -> list[MilpResult]:
    stats = {
        **handle.size(),
        "builds": search.builds,
        "build_seconds": search.build_seconds,
        "solve_seconds": search.solve_seconds,
        "total_seconds": time.perf_counter() - started,
        "points": len(points),
    }
    proven = why == "proven"
    out = []
    for values, schedule in sorted(points, key=lambda p: [p[0].as_dict()[n] for n in names]):
        report = validate_schedule(schedule, search.instance)
        status = "optimal" if proven else "time_limit"
        cert = (
            f"one of {len(points)} non-dominated points in ({', '.join(names)}); the set is "
            f"complete at every horizon: every schedule later than the deadlines is weakly "
            f"dominated by one of them"
            if proven
            else f"front not proven complete: {why}"
        )
        if not report.ok:
            status, cert = "error", "extracted schedule is invalid: " + str(report.violations[0])
        elif any(
            abs(a - b) > hz.tolerance(b)
            for a, b in zip(report.objectives.as_tuple(), values.as_tuple(), strict=True)
        ):
            status, cert = "error", f"MILP objectives {values} differ from {report.objectives}"
        schedule.objectives = report.objectives
        schedule.meta.update({"status": status, "horizon": handle.horizon})
        out.append(
            MilpResult(
                status,
                report.objectives,
                schedule,
                0.0,
                handle.horizon,
                cert,
                dict(stats),
                {"deadlines": handle.deadlines, "search": search.log, "objectives": list(names)},
                search.scenario.key,
                search.formulation,
            )
        )
    if not out:
        out.append(
            MilpResult(
                "time_limit",
                None,
                None,
                None,
                handle.horizon,
                f"no point found: {why}",
                stats,
                {"search": search.log},
                search.scenario.key,
                search.formulation,
            )
        )
    return out
