"""Re-planning with the makespan-critical AGV promoted (ours, not the paper's).

The planner (:func:`~matec.heuristics.planner.plan`) plans legs in the order of their start
seconds, so whoever starts a leg first takes the workstation or the aisle, and the AGV with the
longest route waits as often as any other. On the 21x47 sets with 8 and 10 AGVs almost all of the
planner's waits come from that order (the priority rule reorders few conflicts), and the waits
of the AGV that finishes last are the makespan's share of them.

:func:`plan_promoted` plans the scenario once as usual; while the AGV that finishes last has
waited (its planned time exceeds its collision-free time), it is *promoted*: it joins the AGVs
whose legs are planned ``lead`` seconds ahead of their start in the event order
(:attr:`PlannerOptions.promoted`), and the scenario is planned again. Each lead of
:attr:`PromotionSettings.leads` runs its own chain of at most ``rounds`` re-plans. The result is
the plan of least G2 (ties: least G1) among all of them, the first plan included, so it is
never worse in G2 than the plain plan. Every plan is the planner's own (conflict-free by
construction); callers validate the schedule as for any plan.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import cast

from matec.heuristics.planner import PlannerOptions, PlanResult, plan
from matec.instance import Instance
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario


@dataclass(frozen=True)
class PromotionSettings:
    """How many re-plans: one chain of at most ``rounds`` per lead (seconds)."""

    rounds: int = 3
    leads: tuple[int, ...] = (15, 40)

    def __post_init__(self) -> None:
        if self.rounds < 0 or any(lead <= 0 for lead in self.leads):
            raise ValueError("rounds >= 0 and every lead > 0")


def _key(result: PlanResult) -> tuple[float, float]:
    assert result.objectives is not None
    return result.objectives.G2, result.objectives.G1


def plan_promoted(
    instance: Instance,
    scenario: Scenario,
    *,
    rule: str = "energy",
    options: PlannerOptions | None = None,
    settings: PromotionSettings | None = None,
) -> PlanResult:
    """The plan of least (G2, G1) over the plain plan and the promotion chains (module
    docstring); ``stats["promoted"]`` holds how many AGVs the chosen plan promoted."""
    settings = settings or PromotionSettings()
    options = options or PlannerOptions()
    first = plan(instance, scenario, rule=rule, options=options)
    if not first.ok:
        return first
    relaxed = dict(
        zip(
            scenario.agv_ids, (a.time for a in scenario_bound(instance, scenario).agvs), strict=True
        )
    )
    best = first
    for lead in settings.leads:
        current, promoted = first, cast(tuple[str, ...], ())
        for _ in range(settings.rounds):
            assert current.schedule is not None
            finish = {route.id: route.finish for route in current.schedule.agvs}
            critical = max(finish, key=lambda agv: (finish[agv], agv))
            if critical in promoted or finish[critical] <= relaxed[critical]:
                break
            promoted = (*promoted, critical)
            again = plan(
                instance,
                scenario,
                rule=rule,
                options=replace(options, promoted=promoted, lead=lead),
            )
            if not again.ok:
                break
            again.stats["promoted"] = len(promoted)
            again.stats["lead"] = lead
            current = again
            if _key(again) < _key(best):
                best = again
    return best
