"""Makespan-balanced solutions that count the evaluator's waits (the hybrid's G2 side).

The relaxation's makespan seeds balance the collision-free route times, but the planner then
adds waits (collisions, one AGV per workstation) that differ from AGV to AGV, so the slowest
planned AGV is rarely the slowest route. One **wait-balancing round** takes an evaluated
solution, gives every AGV a start offset equal to the waits the evaluator saw (its planned time
minus its relaxation time, :func:`~matec.assign.repair.route_time`) and re-solves all routes
with OR-Tools (:func:`~matec.relaxation.routing.solve_routes`, makespan emphasis, greedy descent
with a solution limit, so the result depends only on the input) from the current routes: work
moves away from the AGVs that wait. The new solution is evaluated and the next round starts
from it (its own waits). Each round costs one evaluation; the hybrid algorithms run the rounds
from their lowest-G2 seed (:func:`balanced_followups`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol, TypeVar

from matec.assign.evaluators import Evaluation
from matec.assign.operators import Sequences
from matec.assign.repair import route_time
from matec.assign.seeding import SeedSettings, objective_weights, relaxation_seeds
from matec.instance import Instance
from matec.relaxation.vectorised import RelaxationCosts

#: (G1, G2, G3, G4) emphasis of the rebalancing (makespan first, total time breaks ties)
EMPHASIS = (0.05, 1.0, 0.0, 0.0)
#: under a time budget, the most of it one round's descent may take
BUDGET_SHARE = 0.05


@dataclass(frozen=True)
class BalanceSettings:
    """How many rounds, and the routing descent's limits per round."""

    rounds: int = 4
    solutions_per_task: int = 4  # a descent stops after this many solutions per task
    time_limit: float = 10.0  # safety limit per round (seconds)

    def __post_init__(self) -> None:
        if self.rounds < 0 or self.solutions_per_task < 1 or not self.time_limit > 0:
            raise ValueError("rounds >= 0, solutions_per_task >= 1 and time_limit > 0")


def rebalanced(
    costs: RelaxationCosts,
    evaluation: Evaluation,
    *,
    allow_idle: bool,
    settings: BalanceSettings | None = None,
) -> Sequences | None:
    """One wait-balancing round from ``evaluation`` (module docstring); None if nothing moves
    or the evaluation has no per-AGV times."""
    from matec.relaxation.routing import solve_routes

    settings = settings or BalanceSettings()
    if not evaluation.ok or len(evaluation.agv_times) != costs.n_agvs:
        return None
    index_of = {task: k for k, task in enumerate(costs.task_ids)}
    routes = [[index_of[t] for t in sequence] for sequence in evaluation.sequences]
    offsets = [
        max(0, round(planned - route_time(costs, agv, route)))
        for agv, (planned, route) in enumerate(zip(evaluation.agv_times, routes, strict=True))
    ]
    found = solve_routes(
        costs,
        objective_weights(costs, EMPHASIS),
        idle=allow_idle,
        descent=True,
        solution_limit=settings.solutions_per_task * costs.n_tasks,
        time_limit=settings.time_limit,
        start=routes,
        time_offsets=offsets,
    )
    sequences = tuple(tuple(costs.task_ids[k] for k in route) for route in found.routes)
    return None if sequences == evaluation.sequences else sequences


def balance_by_waits(
    costs: RelaxationCosts,
    start: Evaluation,
    evaluate: Callable[[Sequences], Evaluation],
    *,
    allow_idle: bool,
    settings: BalanceSettings | None = None,
) -> list[Evaluation]:
    """Up to ``settings.rounds`` rounds, the first from ``start``, each next one from the last
    evaluation; the evaluations made (``evaluate`` may raise when a budget is spent)."""
    settings = settings or BalanceSettings()
    made: list[Evaluation] = []
    current = start
    for _ in range(settings.rounds):
        sequences = rebalanced(costs, current, allow_idle=allow_idle, settings=settings)
        if sequences is None:
            break
        made.append(evaluate(sequences))
        if not made[-1].ok:
            break
        current = made[-1]
    return made


class TimeLimited(Protocol):
    """Settings of a dataclass with a per-solve ``time_limit`` in seconds."""

    @property
    def time_limit(self) -> float: ...


Limited = TypeVar("Limited", bound=TimeLimited)


def within_budget(settings: Limited, budget_seconds: float | None, share: float) -> Limited:
    """``settings`` with each solve's ``time_limit`` at most ``share`` of a time budget (and at
    least 0.1 s); unchanged without a budget."""
    if budget_seconds is None:
        return settings
    limit = max(0.1, min(settings.time_limit, share * budget_seconds))
    return replace(settings, time_limit=limit)  # type: ignore[type-var]  # a dataclass


def balanced_followups(
    costs: RelaxationCosts,
    evaluated: list[Evaluation],
    evaluate: Callable[[Sequences], Evaluation],
    *,
    allow_idle: bool,
    settings: BalanceSettings | None = None,
    budget_seconds: float | None = None,
) -> list[Evaluation]:
    """Wait-balancing rounds from the lowest-G2 solution of ``evaluated`` (none if empty).

    Under a time budget each round's descent gets at most :data:`BUDGET_SHARE` of it.
    """
    start = lowest_makespan(evaluated)
    if start is None:
        return []
    settings = within_budget(settings or BalanceSettings(), budget_seconds, BUDGET_SHARE)
    return balance_by_waits(costs, start, evaluate, allow_idle=allow_idle, settings=settings)


def hybrid_starts(
    instance: Instance,
    seeding: SeedSettings,
    costs: RelaxationCosts | None,
    evaluate: Callable[[Sequences], Evaluation],
    seeds: list[dict[str, Any]],
    *,
    budget_seconds: float | None,
    promoted: Callable[[Sequences], Evaluation] | None = None,
    spent: Callable[[], bool] | None = None,
) -> list[Evaluation]:
    """The hybrid variant's start solutions: every relaxation seed evaluated; with routing seeds
    the makespan chain from the seed of least G2 (:func:`~matec.assign.candidates.makespan_chain`,
    ``seeding.chain``; evaluated by ``promoted``, the promoting planner, when given; under a time
    budget within ``seeding.chain_share`` of it and what the seeds left of theirs), else
    (``chain=False``, the previous starts) the capped min-max solves below the lowest-G2 seed
    (``seeding.capped``, :func:`~matec.assign.minmax.capped_followups`) and the wait-balancing
    rounds from the lowest-G2 of all; each one's origin appended to ``seeds``. ``spent``: True
    once the caller's budget is spent (the chain then starts no further solve)."""
    from matec.assign.candidates import hybrid_chain_settings, makespan_chain
    from matec.assign.minmax import capped_followups

    began = time.perf_counter()
    costs = costs or RelaxationCosts.from_instance(instance)
    idle = instance.parameters.allow_idle_agvs
    starts: list[Evaluation] = []

    def note(weighting: str, method: str, made: Evaluation) -> None:
        """Where a start came from, and when (seconds since the starts began)."""
        seconds = round(time.perf_counter() - began, 1)
        seeds.append(
            {"weighting": weighting, "method": method, "key": made.key, "seconds": seconds}
        )

    for seed in relaxation_seeds(instance, seeding, costs, budget_seconds=budget_seconds):
        starts.append(evaluate(seed.sequences))
        note(seed.weighting, seed.method, starts[-1])
    routed = any(s["method"] == "routing" for s in seeds)
    best = lowest_makespan(starts)
    if routed and seeding.chain and best is not None:
        chain = makespan_chain(
            costs,
            promoted or evaluate,
            allow_idle=idle,
            settings=hybrid_chain_settings(budget_seconds),
            seconds=None
            if budget_seconds is None  # the seeds' share and its own, less the seeds' time
            else (seeding.budget_share + seeding.chain_share) * budget_seconds
            - (time.perf_counter() - began),
            spent=spent,
            start=best.sequences,
        )
        for candidate in chain:
            starts.append(candidate.evaluation)
            note(candidate.label, "chain", starts[-1])
        return starts
    followups: list[tuple[Callable[..., list[Evaluation]], str]] = []
    if seeding.capped and routed:
        followups.append((capped_followups, "capped"))
    followups.append((balanced_followups, "wait_balancing"))
    for follow, method in followups:
        for made in follow(costs, starts, evaluate, allow_idle=idle, budget_seconds=budget_seconds):
            starts.append(made)
            note("makespan", method, made)
    return starts


def lowest_makespan(evaluations: list[Evaluation]) -> Evaluation | None:
    """The evaluated solution with the least G2 (ties: the least G1), None if none is ok."""
    usable = [e for e in evaluations if e.ok]
    return min(usable, key=lambda e: (e.vector()[1], e.vector()[0])) if usable else None
