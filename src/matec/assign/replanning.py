"""The hybrid variant's last step: the ends of the front re-planned to remove waits (ours).

Every evaluation plans its scenario once (or a few times, promoted); the planner's waits stay in
the front. This step takes the archive members of least G2 and least G1
(:attr:`FrontReplan.per_objective` each, distinct scenarios, G2 first) and runs the re-planning
pass (:func:`~matec.heuristics.replan.replan`) on their schedules with that objective as its
target; each result is validated again (:func:`~matec.assign.evaluators.validated_evaluation`)
and enters the archive like any evaluation (the same scenario, a better schedule), counted as
one evaluation of the budget. It runs in :attr:`FrontReplan.share` of the budget kept by the
makespan phase (:mod:`matec.assign.makespan`): under a time budget each pass gets an equal part
of what is left (at most :attr:`FrontReplan.seconds`); under an evaluation budget a pass is
:attr:`FrontReplan.rounds` re-plans, so a seeded run stays reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from matec.assign.evaluators import Evaluation, RelaxationEvaluator, validated_evaluation
from matec.assign.front import BudgetSpent, SearchRun
from matec.heuristics.replan import ReplanSettings, replan
from matec.instance import Instance
from matec.scenario import Scenario


@dataclass(frozen=True)
class FrontReplan:
    """The step's share of the budget, how many members per objective, and each pass's size."""

    share: float = 0.1
    per_objective: int = 2
    rounds: int = 60  # re-plans per pass under an evaluation budget
    seconds: float = 15.0  # at most per pass under a time budget

    def __post_init__(self) -> None:
        if not 0 < self.share < 1 or self.per_objective < 1 or self.rounds < 1:
            raise ValueError("share in (0, 1), per_objective >= 1 and rounds >= 1")


def members_to_replan(search: SearchRun, per_objective: int) -> list[tuple[str, Evaluation]]:
    """(target, member) pairs: the members of least (G2, G1), then of least (G1, G2), each
    with a schedule, distinct scenarios."""
    out: list[tuple[str, Evaluation]] = []
    seen: set[str] = set()
    for target, first in (("G2", 1), ("G1", 0)):
        ranked = sorted(
            (e for e in search.archive.items() if e.schedule is not None),
            key=lambda e: (e.vector()[first], e.vector()[1 - first]),
        )
        chosen = [e for e in ranked if e.key not in seen][:per_objective]
        seen.update(e.key for e in chosen)
        out += [(target, e) for e in chosen]
    return out


def replan_front(instance: Instance, search: SearchRun, settings: FrontReplan) -> dict[str, Any]:
    """Release the rest of the budget and re-plan the front's ends (module docstring); what
    each pass did."""
    search.release_reserve()
    relaxation = RelaxationEvaluator(instance)
    agvs = tuple(a.id for a in instance.agvs)
    pairs = members_to_replan(search, settings.per_objective)
    passes: list[dict[str, Any]] = []
    try:
        for i, (target, member) in enumerate(pairs):
            assert member.schedule is not None
            left = search.remaining_seconds()
            seconds = (
                float("inf") if left is None else min(settings.seconds, left / (len(pairs) - i))
            )
            pass_settings = ReplanSettings(
                objective=target,
                seconds=seconds,
                rounds=settings.rounds if left is None else 10**9,
            )
            schedule = member.schedule

            def evaluate(scenario: Scenario, schedule: Any = schedule, how: Any = pass_settings):
                done = replan(instance, schedule, how)
                message = f"re-planned ({done.accepted} of {done.replans} re-plans kept)"
                return validated_evaluation(
                    instance, scenario, done.schedule, message, "planned", relaxation
                )

            found = search.evaluate_with(evaluate, Scenario(agvs, member.sequences))
            passes.append(
                {
                    "key": member.key,
                    "target": target,
                    "before": [float(member.vector()[0]), float(member.vector()[1])],
                    "after": [float(found.vector()[0]), float(found.vector()[1])],
                }
            )
    except BudgetSpent:
        pass
    return {"passes": passes}
