"""Exact polish: the search's scenarios solved by the MILP where that is affordable (hybrid).

The planner scores a scenario by one collision-free route of it, which can be worse than the
scenario's optimum (waits where the MILP finds a better order of passing). On instances with at
most :data:`~matec.assign.evaluator_kinds.MILP_EVALUATOR_MAX_TASKS` tasks the hybrid variant keeps
a share of its budget (:attr:`PolishSettings.share`) for a last phase: every scenario the search
evaluated with the planner is a candidate, and

1. a candidate whose relaxation lower bound (:func:`~matec.relaxation.bounds.scenario_bound`) is
   weakly dominated by a point of the archive is **skipped**: every schedule of the scenario is at
   least its bound in every objective, so none can add a point to the archive;
2. among the others, the one whose bound lies farthest outside the archive's dominated region
   (:func:`outside_margin`) is solved by the fixed-scenario MILP, lexicographic G1, G3, G2, G4
   (:class:`~matec.assign.evaluators.MilpEvaluator`: a validated schedule, objectives recomputed by
   the validator; at a solver time limit the better of the planner's and the MILP's schedule, status
   ``time_limit``); the evaluation costs one unit of the budget like any other and goes into the
   archive;
3. the candidates are pruned again against the grown archive, until none is left or the budget is
   spent.

With an evaluation budget the phase has ``share x budget`` evaluations; a reserve it does not need
is left unspent (reported). With a time budget it has that share of the time and each solver
call's limit is the remaining time split over the four levels (at most
:attr:`PolishSettings.time_limit`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from matec.assign.evaluator_kinds import MILP_EVALUATOR_MAX_TASKS, EvaluatorKind
from matec.assign.evaluators import CachedEvaluator, MilpEvaluator
from matec.assign.front import Budget, BudgetSpent, SearchRun
from matec.assign.variants import Variant
from matec.instance import Instance
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.travel import TravelGraph

#: Seconds below which a time budget's polish phase starts no further MILP solve.
MIN_SOLVE_SECONDS = 1.0


@dataclass(frozen=True)
class PolishSettings:
    """When and how much the exact polish may spend."""

    share: float = 0.1  # of the budget kept for the polish phase
    max_tasks: int = MILP_EVALUATOR_MAX_TASKS  # larger instances are not polished
    time_limit: float = 10.0  # seconds per solver call (each of the four lexicographic levels)
    enabled: bool = True

    def __post_init__(self) -> None:
        if not 0 < self.share < 1:
            raise ValueError(f"share must lie in (0, 1), got {self.share!r}")
        if self.max_tasks < 0 or not self.time_limit > 0:
            raise ValueError("max_tasks must be >= 0 and time_limit positive")

    def work(self, budget: Budget, scenarios: int) -> str:
        """The polish phase's worst case as a sentence (the four levels at their time limit):
        its share of the budget, at most one solve per scenario of the instance."""
        if budget.kind == "seconds":
            return f"the last {self.share * budget.amount:g} s of the {budget.amount:g} s budget"
        solves = min(round(self.share * budget.amount), scenarios)
        worst = solves * 4 * self.time_limit
        return (
            f"up to {solves} MILP solves x 4 levels x {self.time_limit:g} s "
            f"(worst case {worst / 60:.0f} min; seconds each on small cases)"
        )

    def applies(self, instance: Instance, evaluator: CachedEvaluator, variant: Variant) -> bool:
        """True when this run polishes: the hybrid variant, enabled, a planner evaluator, few
        enough tasks."""
        return (
            variant is Variant.HYBRID
            and self.enabled
            and evaluator.name == EvaluatorKind.PLANNER
            and len(instance.tasks) <= self.max_tasks
        )


def outside_margin(bound: np.ndarray, archive: np.ndarray) -> float:
    """How far a lower-bound vector lies outside the region the archive weakly dominates.

    The additive epsilon ``min_a max_i (a_i - bound_i) / bound_i``: positive when no archive point
    is ``<=`` the bound in every objective (a schedule of the scenario could still add a point),
    zero or negative when one is (it cannot). Larger = more room for a new point.
    """
    if not len(archive):
        return float("inf")
    relative = (archive - bound) / np.maximum(np.abs(bound), 1.0)
    return float(relative.max(axis=1).min())


class ExactPolish:
    """The polish phase of one run (module docstring)."""

    def __init__(self, instance: Instance, settings: PolishSettings | None = None) -> None:
        self.instance = instance
        self.settings = settings or PolishSettings()
        self._travel = TravelGraph(instance)
        self._bounds: dict[str, np.ndarray] = {}

    def bound(self, key: str) -> np.ndarray:
        """The relaxation's (G1, G2, G3, G4) lower bound of a scenario (cached)."""
        if key not in self._bounds:
            scenario = Scenario.from_key(self.instance, key)
            objectives = scenario_bound(self.instance, scenario, self._travel).objectives
            self._bounds[key] = np.asarray(objectives.as_tuple(), dtype=float)
        return self._bounds[key]

    def candidates(self, keys: list[str], archive: np.ndarray) -> list[tuple[float, str]]:
        """(margin, key) of the scenarios whose bound is not weakly dominated, best first."""
        scored = [(outside_margin(self.bound(k), archive), k) for k in keys]
        return sorted(((m, k) for m, k in scored if m > 0), key=lambda mk: (-mk[0], mk[1]))

    def run(self, search: SearchRun, planned: CachedEvaluator) -> dict[str, Any]:
        """Polish the scenarios ``planned`` evaluated, inside the search's remaining budget."""
        from matec.milp.formulation import SolverSettings

        search.release_reserve()
        pending = list(planned.cache)
        solved: list[dict[str, Any]] = []
        skipped = 0
        while True:
            ranked = self.candidates(pending, search.archive.points())
            skipped += len(pending) - len(ranked)
            pending = [k for _, k in ranked]
            if not pending or self._out_of_time(search):
                break
            key = pending.pop(0)
            evaluator = MilpEvaluator(
                self.instance, settings=SolverSettings(time_limit=self._solve_limit(search))
            )
            try:
                evaluation = search.evaluate_with(evaluator, Scenario.from_key(self.instance, key))
            except BudgetSpent:
                pending.insert(0, key)
                break
            solved.append(
                {
                    "key": key,
                    "status": evaluation.status,
                    "vector": evaluation.vector().tolist() if evaluation.ok else None,
                    "added": search.last_added,
                    "after": search.spent,
                }
            )
        return {
            "solved": solved,
            "pruned": skipped,
            "left": len(pending),
            "unspent": search.unspent(),
        }

    def _solve_limit(self, search: SearchRun) -> float:
        remaining = search.remaining_seconds()
        if remaining is None:
            return self.settings.time_limit
        return max(MIN_SOLVE_SECONDS, min(self.settings.time_limit, remaining / 4))

    @staticmethod
    def _out_of_time(search: SearchRun) -> bool:
        remaining = search.remaining_seconds()
        return remaining is not None and remaining < MIN_SOLVE_SECONDS
