"""Scenario evaluators behind one small Protocol, chosen by name, with a cache.

``relaxation``
    The collision-free MDTSP lower bound (:func:`matec.relaxation.bounds.scenario_bound`); fast,
    no schedule.
``planner``
    The heuristic planner (:func:`matec.heuristics.planner.plan`, space-time A* with a priority
    rule; the paper's choice); gives a schedule.
``milp``
    The exact MILP of one scenario (:func:`matec.milp.solve.solve_scenario`, lexicographic
    objective); gives a schedule; for small instances only.

An evaluator maps a :class:`~matec.scenario.Scenario` to an :class:`Evaluation`: G1..G4 (``None``
when the scenario could not be planned), per-AGV running times (for the guided operators; the
relaxation's when the evaluator has no schedule) and the schedule where there is one.
:class:`CachedEvaluator` remembers evaluations by scenario key.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from matec.assign.evaluator_kinds import EvaluatorKind
from matec.errors import MatecInputError
from matec.instance import Instance
from matec.objectives import Objectives
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.schedule import Schedule
from matec.travel import TravelGraph

if TYPE_CHECKING:
    from matec.heuristics.promotion import PromotionSettings

EVALUATORS = tuple(EvaluatorKind)


@dataclass(frozen=True)
class Evaluation:
    """What an evaluator says about one scenario."""

    key: str
    sequences: tuple[tuple[str, ...], ...]
    objectives: Objectives | None
    agv_times: tuple[float, ...]
    schedule: Schedule | None = None
    message: str = ""
    status: str = ""  # "bound", "planned", "optimal" or "time_limit" (MILP not proven)

    @property
    def ok(self) -> bool:
        """True when the scenario got objective values."""
        return self.objectives is not None

    def vector(self) -> np.ndarray:
        """(G1, G2, G3, G4); +inf everywhere when the evaluation failed."""
        if self.objectives is None:
            return np.full(4, np.inf)
        return np.asarray(self.objectives.as_tuple(), dtype=float)


class Evaluator(Protocol):
    """Anything that evaluates a scenario."""

    name: str

    def __call__(self, scenario: Scenario) -> Evaluation:
        """G1..G4, per-AGV times and (if any) a schedule of the scenario."""
        ...


class RelaxationEvaluator:
    """Lower bounds from the collision-free relaxation (no schedule)."""

    name = "relaxation"

    def __init__(self, instance: Instance) -> None:
        self.instance = instance
        self.travel = TravelGraph(instance)

    def __call__(self, scenario: Scenario) -> Evaluation:
        bound = scenario_bound(self.instance, scenario, self.travel)
        return Evaluation(
            scenario.key,
            scenario.sequences,
            bound.objectives,
            tuple(float(a.time) for a in bound.agvs),
            status="bound",
        )

    def agv_times(self, scenario: Scenario) -> tuple[float, ...]:
        """The relaxation's running time of every AGV."""
        bound = scenario_bound(self.instance, scenario, self.travel)
        return tuple(float(a.time) for a in bound.agvs)

    def unscheduled(self, scenario: Scenario, message: str, status: str = "") -> Evaluation:
        """A scenario without objective values (no schedule): the relaxation's AGV times and
        the reason."""
        return Evaluation(
            scenario.key, scenario.sequences, None, self.agv_times(scenario), None, message, status
        )


def _times_of(schedule: Schedule, scenario: Scenario) -> tuple[float, ...]:
    return tuple(float(schedule.route(agv).finish) for agv in scenario.agv_ids)


class PlannerEvaluator:
    """The heuristic planner (A* plus a priority rule); with ``promote`` settings the plan of
    least G2 after re-planning with the critical AGV promoted
    (:func:`~matec.heuristics.promotion.plan_promoted`, several plans per scenario)."""

    name = "planner"

    def __init__(
        self, instance: Instance, *, rule: str = "energy", promote: PromotionSettings | None = None
    ) -> None:
        self.instance = instance
        self.rule = rule
        self.promote = promote
        self._relaxation = RelaxationEvaluator(instance)

    def _plan(self, scenario: Scenario) -> Any:
        from matec.heuristics.planner import plan
        from matec.heuristics.promotion import plan_promoted

        if self.promote is None:
            return plan(self.instance, scenario, rule=self.rule)
        return plan_promoted(self.instance, scenario, rule=self.rule, settings=self.promote)

    def __call__(self, scenario: Scenario) -> Evaluation:
        result = self._plan(scenario)
        if not result.ok or result.schedule is None or result.objectives is None:
            return self._relaxation.unscheduled(scenario, result.message)
        return validated_evaluation(
            self.instance, scenario, result.schedule, result.message, "planned", self._relaxation
        )


class MilpEvaluator:
    """The fixed-scenario MILP, lexicographic G1, G3, G2, G4 (small instances only).

    The planner's validated schedule is the incumbent: when a solver time limit stops the MILP
    before its proof, the better of the planner's schedule and the MILP's own incumbent is kept
    (status ``time_limit``, never "infeasible"); a proven optimum has status ``optimal``.
    """

    name = "milp"

    def __init__(self, instance: Instance, *, settings: Any = None, rule: str = "energy") -> None:
        from matec.milp.solve import solve_scenario

        self._solve = solve_scenario
        self.instance = instance
        self.settings = settings
        self._planner = PlannerEvaluator(instance, rule=rule)
        self._relaxation = RelaxationEvaluator(instance)

    def __call__(self, scenario: Scenario) -> Evaluation:
        planned = self._planner(scenario)
        result = self._solve(self.instance, scenario, objective="lex", settings=self.settings)
        if result.status == "optimal" and result.schedule is not None:
            return validated_evaluation(
                self.instance,
                scenario,
                result.schedule,
                "MILP optimal",
                "optimal",
                self._relaxation,
            )
        if result.status == "infeasible":
            return self._relaxation.unscheduled(scenario, "MILP: infeasible", "infeasible")
        candidates = [planned] if planned.ok else []
        if result.schedule is not None:
            candidates.append(
                validated_evaluation(
                    self.instance, scenario, result.schedule, "", "time_limit", self._relaxation
                )
            )
        candidates = [c for c in candidates if c.ok]
        if not candidates:
            return self._relaxation.unscheduled(
                scenario,
                f"MILP {result.status} without a schedule; {planned.message}",
                "time_limit",
            )
        best = min(candidates, key=lambda c: _lex(c.objectives))
        source = "the planner's" if best is planned else "the MILP's incumbent"
        return replace(
            best,
            status="time_limit",
            message=f"MILP {result.status} (not proven): {source} schedule kept",
        )


def _lex(objectives: Objectives | None) -> tuple[float, ...]:
    """The MILP evaluator's lexicographic order: G1, G3, G2, G4."""
    assert objectives is not None
    return (objectives.G1, objectives.G3, objectives.G2, objectives.G4)


def validated_evaluation(
    instance: Instance,
    scenario: Scenario,
    schedule: Schedule,
    message: str,
    status: str,
    relaxation: RelaxationEvaluator,
) -> Evaluation:
    """An evaluation of a schedule that passed the validator, objectives recomputed from it."""
    from matec.validator import validate_schedule

    report = validate_schedule(schedule, instance)
    if not report.ok:
        return Evaluation(
            scenario.key,
            scenario.sequences,
            None,
            relaxation.agv_times(scenario),
            None,
            f"invalid schedule: {report.violations[0]}",
            "invalid",
        )
    schedule.objectives = report.objectives
    return Evaluation(
        scenario.key,
        scenario.sequences,
        report.objectives,
        _times_of(schedule, scenario),
        schedule,
        message,
        status,
    )


@dataclass
class CachedEvaluator:
    """An evaluator that remembers results by scenario key.

    ``requests`` counts every call (cache hits included) and is what an evaluation budget counts;
    ``distinct`` counts the scenarios really evaluated.
    """

    inner: Evaluator
    cache: dict[str, Evaluation] = field(default_factory=dict)
    requests: int = 0

    @property
    def name(self) -> str:
        """The inner evaluator's name."""
        return self.inner.name

    @property
    def distinct(self) -> int:
        """Scenarios evaluated by the inner evaluator."""
        return len(self.cache)

    def __call__(self, scenario: Scenario) -> Evaluation:
        self.requests += 1
        key = scenario.key
        hit = self.cache.get(key)
        if hit is None:
            hit = self.cache[key] = self.inner(scenario)
        return hit

    def count_foreign(self, evaluation: Evaluation) -> Evaluation:
        """Count an evaluation another evaluator made on this one's behalf (a search phase with
        its own planner, same budget): one request, so ``requests`` stays the search's count."""
        self.requests += 1
        return evaluation


def make_evaluator(name: str, instance: Instance, **options: Any) -> CachedEvaluator:
    """A cached evaluator by name (``relaxation``, ``planner`` or ``milp``)."""
    factories = {
        "relaxation": RelaxationEvaluator,
        "planner": PlannerEvaluator,
        "milp": MilpEvaluator,
    }
    if name not in factories:
        raise MatecInputError("evaluator", f"must be one of {', '.join(EVALUATORS)}, got {name!r}")
    try:
        inner = factories[name](instance, **options)
    except ModuleNotFoundError as exc:
        raise MatecInputError(
            "evaluator", f"{name!r} is not available in this build ({exc.name} is missing)"
        ) from None
    return CachedEvaluator(inner)
