"""The makespan (G2) candidate chain: one pipeline for ``scripts/bench_bounds.py``'s best known
values and the hybrid variant's starts (ours, not the paper's).

From the routing relaxation of a makespan-led scalarisation (``G1 + 30 G2`` by default, OR-Tools
guided local search, :func:`~matec.relaxation.routing.solve_routes`):

1. the **start**: that solution (or one the caller gives: the hybrid's seed of least G2),
   evaluated;
2. (``balance_start``) **wait-balancing rounds** (:func:`~matec.assign.balancing.balance_by_waits`)
   from it, each on the waits of the evaluator's last plan;
3. the **capped min-max solves** (:func:`~matec.assign.minmax.bisect_makespan`: every AGV's
   time capped, total time minimised, the cap bisected from the start's relaxation makespan
   down toward ``lower``), every feasible one evaluated;
4. wait-balancing rounds from the capped solve of least evaluated (G2, G1) (``from_all``: from
   the least of every evaluation of the chain so far, the start included).

The evaluator decides what the waits are: the callers pass the planner with the critical AGV
promoted (:func:`~matec.heuristics.promotion.plan_promoted`), whose waits are the ones a
promoted plan of the next solution will see. Every step is an :class:`Evaluation` (a validated
schedule, like any evaluation) with its label; the chain is a generator, so a caller under a
budget can stop between two steps (``evaluate`` may also raise). ``seconds`` bounds the chain's
wall time: every routing solve gets at most what is left of it, and no step starts after it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, replace

from matec.assign.balancing import BalanceSettings, balance_by_waits, lowest_makespan
from matec.assign.evaluators import Evaluation
from matec.assign.minmax import CapSettings, bisect_makespan
from matec.assign.operators import Sequences
from matec.relaxation.vectorised import RelaxationCosts

#: the start's scalarisation: a balanced, makespan-oriented scenario
START_WEIGHTS: Mapping[str, float] = {"G1": 1.0, "G2": 30.0}
START_LABEL = "routing G1+30G2"
GIVEN_LABEL = "given start"
BALANCED_LABEL = "wait-balanced G1+30G2 (promoted waits)"
CAPPED_LABEL = "capped min-max"
CAPPED_BALANCED_LABEL = "capped min-max + wait-balanced (promoted waits)"


@dataclass(frozen=True)
class ChainSettings:
    """The chain's steps and limits (defaults: ``scripts/bench_bounds.py``'s)."""

    start_seconds: float = 10.0  # guided local search of the start
    start_solutions: int | None = None  # and its solution limit per task (None: time only)
    balance_start: bool = True  # step 2
    balance: BalanceSettings = field(default_factory=lambda: BalanceSettings(rounds=6))
    caps: CapSettings = field(
        default_factory=lambda: CapSettings(steps=6, solutions_per_task=40, time_limit=10.0)
    )
    from_all: bool = False  # step 4 from the least of the whole chain, not of the capped only

    def __post_init__(self) -> None:
        if not self.start_seconds > 0 or (self.start_solutions or 1) < 1:
            raise ValueError("start_seconds > 0 and start_solutions >= 1")


@dataclass(frozen=True)
class Candidate:
    """One evaluated step of the chain and what made it."""

    label: str
    evaluation: Evaluation


class _Clock:
    """What is left of the chain's ``seconds`` (None: no limit); over as well once ``spent``
    (the caller's budget) says so."""

    def __init__(self, seconds: float | None, spent: Callable[[], bool] | None = None) -> None:
        self.end = None if seconds is None else time.perf_counter() + seconds
        self.spent = spent

    def left(self) -> float | None:
        return None if self.end is None else self.end - time.perf_counter()

    def over(self) -> bool:
        left = self.left()
        return (left is not None and left <= 0.1) or (self.spent is not None and self.spent())

    def limit(self, seconds: float) -> float:
        """``seconds``, or what is left if less (at least 0.1 s)."""
        left = self.left()
        return seconds if left is None else max(0.1, min(seconds, left))


def makespan_chain(
    costs: RelaxationCosts,
    evaluate: Callable[[Sequences], Evaluation],
    *,
    allow_idle: bool,
    settings: ChainSettings | None = None,
    lower: int | None = None,
    seconds: float | None = None,
    spent: Callable[[], bool] | None = None,
    start: Sequences | None = None,
) -> Iterator[Candidate]:
    """The chain's evaluated steps in order (module docstring); ``lower``: the capped solves'
    lowest cap (a makespan bound; default :func:`~matec.assign.minmax.average_limit`);
    ``spent``: True once the caller's budget is spent (no routing solve starts then);
    ``start``: the chain's start instead of the routing solve (evaluated first, label
    :data:`GIVEN_LABEL`)."""
    from matec.relaxation.routing import solve_routes

    settings = settings or ChainSettings()
    clock = _Clock(seconds, spent)
    if clock.over():
        return
    label = GIVEN_LABEL
    if start is None:
        solutions = settings.start_solutions
        found = solve_routes(
            costs,
            START_WEIGHTS,
            idle=allow_idle,
            time_limit=clock.limit(settings.start_seconds),
            solution_limit=None if solutions is None else solutions * costs.n_tasks,
        )
        start, label = _sequences(costs, found.routes), START_LABEL
    first = evaluate(start)
    made = [first]
    yield Candidate(label, first)
    if settings.balance_start:
        for r, e in enumerate(_rounds(costs, first, evaluate, allow_idle, settings, clock), 1):
            made.append(e)
            yield Candidate(f"{BALANCED_LABEL} round {r}", e)
    capped = []
    caps = settings.caps
    index_of = {task: k for k, task in enumerate(costs.task_ids)}
    routes = [[index_of[t] for t in s] for s in first.sequences]
    if not clock.over():
        caps = replace(caps, time_limit=clock.limit(caps.time_limit))
        for solve in bisect_makespan(costs, routes, idle=allow_idle, lower=lower, settings=caps):
            if solve.feasible:
                capped.append(evaluate(_sequences(costs, solve.routes)))
                yield Candidate(f"{CAPPED_LABEL} cap {solve.cap}", capped[-1])
            if clock.over():
                break
    best = lowest_makespan(made + capped if settings.from_all else capped)
    if best is None:
        return
    for r, e in enumerate(_rounds(costs, best, evaluate, allow_idle, settings, clock), 1):
        yield Candidate(f"{CAPPED_BALANCED_LABEL} round {r}", e)


def _rounds(
    costs: RelaxationCosts,
    start: Evaluation,
    evaluate: Callable[[Sequences], Evaluation],
    allow_idle: bool,
    settings: ChainSettings,
    clock: _Clock,
) -> Iterator[Evaluation]:
    """Wait-balancing rounds from ``start``, one at a time, each within the clock."""
    current = start
    for _ in range(settings.balance.rounds):
        if clock.over():
            return
        one = replace(
            settings.balance, rounds=1, time_limit=clock.limit(settings.balance.time_limit)
        )
        made = balance_by_waits(costs, current, evaluate, allow_idle=allow_idle, settings=one)
        if not made:
            return
        yield made[-1]
        if not made[-1].ok:
            return
        current = made[-1]


def _sequences(costs: RelaxationCosts, routes: tuple[tuple[int, ...], ...]) -> Sequences:
    return tuple(tuple(costs.task_ids[k] for k in route) for route in routes)


#: under a time budget, the most of it the start's search, one capped solve and one
#: wait-balancing round of the hybrid's chain may take
START_SHARE, CAP_SHARE, ROUND_SHARE = 0.08, 0.05, 0.05


def hybrid_chain_settings(budget_seconds: float | None) -> ChainSettings:
    """The hybrid's chain: no rounds from the start, 5 capped solves, then 6 rounds from the
    least of all (``from_all``). Under an evaluation budget every solve stops at a solution
    limit of 4 per task (as the seeds' descents), so a seeded run is reproducible; under a time
    budget each gets its share of it (:data:`START_SHARE`, :data:`CAP_SHARE`,
    :data:`ROUND_SHARE`, at most 10 s) and the capped solves 40 solutions per task, as
    ``scripts/bench_bounds.py``'s."""

    def share(part: float) -> float:
        return 10.0 if budget_seconds is None else max(0.1, min(10.0, part * budget_seconds))

    return ChainSettings(
        start_seconds=15.0 if budget_seconds is None else share(START_SHARE),
        start_solutions=4 if budget_seconds is None else None,
        balance_start=False,
        balance=BalanceSettings(rounds=6, time_limit=share(ROUND_SHARE)),
        caps=CapSettings(
            steps=5,
            solutions_per_task=4 if budget_seconds is None else 40,
            time_limit=share(CAP_SHARE),
        ),
        from_all=True,
    )
