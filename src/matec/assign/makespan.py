"""The hybrid variant's makespan phase: the lowest-G2 solutions re-planned with the critical AGV
promoted, then a makespan descent (ours, not the paper's).

The search scores scenarios with the plain planner; on the 21x47 sets with 8 and 10 AGVs its
waits are 30-70 % of the G2 gap, and most of them fall on whichever AGV starts a leg later, the
makespan-critical one included. Re-planning with the critical AGV promoted
(:func:`~matec.heuristics.promotion.plan_promoted`) takes several plans per scenario, too many for
every evaluation, so the hybrid keeps :attr:`MakespanSettings.share` of its budget for a last
phase on instances beyond the exact polish's size, planner evaluator only:

1. the ``candidates`` archive members of least G2 are evaluated again by the promoting planner
   (a second cached evaluator, each call one evaluation of the same budget, into the same
   archive);
2. from the best of them, a **makespan descent**: the AGV that finishes last and one partner (the
   one that finishes first, then the next, ...) get their tasks re-routed by ``repair_balance``'s
   routing (:class:`~matec.assign.repair.RoutingRepair`: the larger of the two times, each with
   the waits the evaluator saw), the result is evaluated by the promoting planner and kept when
   its (G2, G1) is smaller; after ``patience`` partners in a row without a gain it stops.

Steps 1 and 2 repeat with the next archive members not yet re-planned (the descent's own
points excluded) until the budget is spent or every member has been re-planned. Then, with
:attr:`MakespanSettings.replan` (``replan=True``; off by default, it cost G2 at 90 s), a
further :attr:`~matec.assign.replanning.FrontReplan.share` of the budget, kept after the
phase's own, goes to re-planning the front's ends without the planner's waits
(:mod:`matec.assign.replanning`). Every point
is a validated schedule, as for any evaluation; ``run.json`` lists what the phase did under
``stats.makespan``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from matec.assign.evaluators import CachedEvaluator, Evaluation, PlannerEvaluator
from matec.assign.front import BudgetSpent, SearchRun
from matec.assign.operators import Sequences
from matec.assign.polish import ExactPolish, PolishSettings
from matec.assign.repair import BALANCE, RoutingRepair
from matec.assign.replanning import FrontReplan, replan_front
from matec.assign.variants import Variant
from matec.heuristics.promotion import PromotionSettings
from matec.instance import Instance
from matec.relaxation.vectorised import RelaxationCosts


@dataclass(frozen=True)
class MakespanSettings:
    """The phase's share of the budget, how many archive members it re-plans, the descent's
    patience and the promotion's re-plans."""

    share: float = 0.2
    candidates: int = 2
    patience: int = 3
    promotion: PromotionSettings = field(
        default_factory=lambda: PromotionSettings(rounds=2, leads=(20, 40))
    )
    min_tasks: int = 11  # beyond the exact polish's instances
    replan: FrontReplan | None = None  # the re-planning step (off: see docs/assignment.md)

    def __post_init__(self) -> None:
        if not 0 < self.share < 1 or self.candidates < 1 or self.patience < 1:
            raise ValueError("share in (0, 1), candidates >= 1 and patience >= 1")
        if self.replan is not None and self.share + self.replan.share >= 1:
            raise ValueError("the phase's and the re-planning step's shares must add up below 1")

    def applies(self, instance: Instance, evaluator: CachedEvaluator) -> bool:
        """A planner evaluator on an instance of at least ``min_tasks`` tasks."""
        return (
            isinstance(evaluator.inner, PlannerEvaluator) and len(instance.tasks) >= self.min_tasks
        )


def makespan_settings(
    instance: Instance,
    evaluator: CachedEvaluator,
    variant: Variant,
    *,
    promote: bool,
    polish: bool,
    replan: bool = False,
) -> MakespanSettings | None:
    """The phase's settings when a run has it (hybrid, ``promote``, no exact polish, a planner
    evaluator, a large enough instance), else None; ``replan``: with the re-planning step."""
    settings = MakespanSettings(replan=FrontReplan() if replan else None)
    wanted = promote and variant is Variant.HYBRID and not polish
    return settings if wanted and settings.applies(instance, evaluator) else None


@dataclass(frozen=True)
class VariantParts:
    """What a run of NSGA-II or ALNS takes from its variant: the exact polish (where it
    applies), the relaxation costs (hybrid) and the makespan phase (:func:`makespan_settings`)."""

    polisher: ExactPolish | None
    costs: RelaxationCosts | None
    makespan: MakespanSettings | None
    promoting: CachedEvaluator | None = None  # the phase's promoting planner (with it)


def variant_parts(
    instance: Instance,
    evaluator: CachedEvaluator,
    variant: Variant,
    polish: PolishSettings,
    *,
    promote: bool,
    replan: bool,
) -> VariantParts:
    """The polish, relaxation costs and makespan phase of a run of ``variant``."""
    polisher = (
        ExactPolish(instance, polish) if polish.applies(instance, evaluator, variant) else None
    )
    costs = RelaxationCosts.from_instance(instance) if variant is Variant.HYBRID else None
    makespan = makespan_settings(
        instance, evaluator, variant, promote=promote, polish=polisher is not None, replan=replan
    )
    return VariantParts(
        polisher, costs, makespan, promoting_evaluator(instance, evaluator, makespan)
    )


def promoting_evaluator(
    instance: Instance, evaluator: CachedEvaluator, settings: MakespanSettings | None
) -> CachedEvaluator | None:
    """The planner of ``evaluator`` with the critical AGV promoted (``settings.promotion``),
    cached; None without the phase."""
    if settings is None:
        return None
    inner = evaluator.inner
    assert isinstance(inner, PlannerEvaluator)
    return CachedEvaluator(PlannerEvaluator(instance, rule=inner.rule, promote=settings.promotion))


def reserve_share(polisher: Any, makespan: MakespanSettings | None) -> float:
    """The share of the budget kept for the last phase: the exact polish's, or this phase's
    and its re-planning step's."""
    if polisher is not None:
        return float(polisher.settings.share)
    if makespan is None:
        return 0.0
    return makespan.share + (makespan.replan.share if makespan.replan else 0.0)


def makespan_key(evaluation: Evaluation) -> tuple[float, float]:
    """(G2, G1) of an evaluation (inf when it failed)."""
    g = evaluation.vector()
    return float(g[1]), float(g[0])


def makespan_descent(
    costs: RelaxationCosts,
    start: Evaluation,
    evaluate: Callable[[Sequences], Evaluation],
    *,
    allow_idle: bool,
    patience: int = 3,
    made: list[Evaluation] | None = None,
) -> list[Evaluation]:
    """The makespan descent from ``start`` (module docstring, step 2); the evaluations made,
    appended to ``made`` if given (so they are known when ``evaluate`` raises). Ends after
    ``patience`` failed partners in a row."""
    repair = RoutingRepair(costs, "balance", BALANCE, allow_idle)
    made = [] if made is None else made
    current, failures = start, 0
    tried: set[Sequences] = {start.sequences}
    while failures < patience and current.ok and len(current.agv_times) == costs.n_agvs:
        times = current.agv_times
        order = sorted(range(costs.n_agvs), key=lambda a: (times[a], a))
        slowest, partners = order[-1], order[:-1]
        if failures >= len(partners):
            break
        sequences = repair.reroute(current.sequences, times, (slowest, partners[failures]))
        if sequences is None or sequences in tried:
            failures += 1
            continue
        tried.add(sequences)
        made.append(evaluate(sequences))
        if made[-1].ok and makespan_key(made[-1]) < makespan_key(current):
            current, failures = made[-1], 0
        else:
            failures += 1
    return made


def makespan_phase(
    instance: Instance,
    costs: RelaxationCosts | None,
    evaluator: CachedEvaluator,
    search: SearchRun,
    settings: MakespanSettings | None,
    promoting: CachedEvaluator | None = None,
) -> dict[str, Any] | None:
    """Release the reserve and run the phase (module docstring) in the rest of ``search``'s
    budget; its statistics (None without ``settings`` or ``costs``: no phase). ``promoting``:
    the promoting planner to use (:func:`promoting_evaluator`, shared with the starts)."""
    if settings is None or costs is None:
        return None
    search.release_reserve(keep=settings.replan.share if settings.replan else 0.0)
    promoting = promoting or promoting_evaluator(instance, evaluator, settings)
    assert promoting is not None
    evaluate = search.evaluate_by(promoting)

    replanned: list[dict[str, Any]] = []
    descent: list[Evaluation] = []
    seen: set[Sequences] = set()
    try:
        while True:
            ranked = sorted(search.archive.items(), key=makespan_key)
            members = [m for m in ranked if m.sequences not in seen][: settings.candidates]
            if not members:
                break
            again = []
            for member in members:
                seen.add(member.sequences)
                again.append(evaluate(member.sequences))
                replanned.append(
                    {"key": member.key, "G2": makespan_key(member)[0], "again": again[-1]}
                )
            makespan_descent(
                costs,
                min(again, key=makespan_key),
                evaluate,
                allow_idle=instance.parameters.allow_idle_agvs,
                patience=settings.patience,
                made=descent,
            )
            seen.update(e.sequences for e in descent)
    except BudgetSpent:
        pass
    ok = [e for e in promoting.cache.values() if e.ok]
    replanned_front = replan_front(instance, search, settings.replan) if settings.replan else None
    return {
        "replan": replanned_front,
        "replanned": [
            {"key": r["key"], "G2": r["G2"], "promoted_G2": makespan_key(r["again"])[0]}
            for r in replanned
        ],
        "descent_evaluations": len(descent),
        "best_G2": min(makespan_key(e)[0] for e in ok) if ok else None,
    }
