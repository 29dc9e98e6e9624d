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

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from matec.errors import MatecInputError
from matec.instance import Instance
from matec.objectives import Objectives
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.schedule import Schedule
from matec.travel import TravelGraph

EVALUATORS = ("relaxation", "planner", "milp")


@dataclass(frozen=True)
class Evaluation:
    """What an evaluator says about one scenario."""

    key: str
    sequences: tuple[tuple[str, ...], ...]
    objectives: Objectives | None
    agv_times: tuple[float, ...]
    schedule: Schedule | None = None
    message: str = ""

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
        return Evaluation(scenario.key, scenario.sequences, bound.objectives,
                          tuple(float(a.time) for a in bound.agvs))

    def agv_times(self, scenario: Scenario) -> tuple[float, ...]:
        """The relaxation's running time of every AGV."""
        bound = scenario_bound(self.instance, scenario, self.travel)
        return tuple(float(a.time) for a in bound.agvs)


def _times_of(schedule: Schedule, scenario: Scenario) -> tuple[float, ...]:
    return tuple(float(schedule.route(agv).finish) for agv in scenario.agv_ids)


class PlannerEvaluator:
    """The heuristic planner (A* plus a priority rule)."""

    name = "planner"

    def __init__(self, instance: Instance, *, rule: str = "energy") -> None:
        from matec.heuristics.planner import plan

        self._plan = plan
        self.instance = instance
        self.rule = rule
        self._relaxation = RelaxationEvaluator(instance)

    def __call__(self, scenario: Scenario) -> Evaluation:
        result = self._plan(self.instance, scenario, rule=self.rule)
        if not result.ok or result.schedule is None or result.objectives is None:
            return Evaluation(scenario.key, scenario.sequences, None,
                              self._relaxation.agv_times(scenario), None, result.message)
        return Evaluation(scenario.key, scenario.sequences, result.objectives,
                          _times_of(result.schedule, scenario), result.schedule, result.message)


class MilpEvaluator:
    """The exact MILP of one scenario, lexicographic G1..G4 (small instances only)."""

    name = "milp"

    def __init__(self, instance: Instance, *, settings: Any = None) -> None:
        from matec.milp.solve import solve_scenario

        self._solve = solve_scenario
        self.instance = instance
        self.settings = settings
        self._relaxation = RelaxationEvaluator(instance)

    def __call__(self, scenario: Scenario) -> Evaluation:
        result = self._solve(self.instance, scenario, objective="lex", settings=self.settings)
        if result.status != "optimal" or result.objectives is None:
            return Evaluation(scenario.key, scenario.sequences, None,
                              self._relaxation.agv_times(scenario), None,
                              f"MILP status {result.status}")
        times = (_times_of(result.schedule, scenario) if result.schedule is not None
                 else self._relaxation.agv_times(scenario))
        return Evaluation(scenario.key, scenario.sequences, result.objectives, times,
                          result.schedule, result.status)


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


def make_evaluator(name: str, instance: Instance, **options: Any) -> CachedEvaluator:
    """A cached evaluator by name (``relaxation``, ``planner`` or ``milp``)."""
    factories = {"relaxation": RelaxationEvaluator, "planner": PlannerEvaluator,
                 "milp": MilpEvaluator}
    if name not in factories:
        raise MatecInputError("evaluator", f"must be one of {', '.join(EVALUATORS)}, got {name!r}")
    try:
        inner = factories[name](instance, **options)
    except ModuleNotFoundError as exc:
        raise MatecInputError("evaluator", f"{name!r} is not available in this build ({exc.name} "
                              "is missing)") from None
    return CachedEvaluator(inner)
