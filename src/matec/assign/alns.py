"""Adaptive large neighbourhood search for the task assignment (Section 4.5, Algorithm 6).

One iteration from the current solution ``I_S``:

1. generate ``neighbours`` solutions, each by an operator drawn by roulette wheel on the weights
   ``R_w`` (all equal at the start: "the possibility of choosing each one is equal 1/6");
2. ``cur_best = I_S``; for each neighbour in turn, "if i dominates cur_best" it becomes
   ``cur_best`` (dominance-based acceptance, Algorithm 6 lines 8-12);
3. no neighbour dominated: a local optimum. The paper stops here ("break"); we *restart* from a new
   random solution, keeping the weights and the archive, until the budget is spent;
4. otherwise ``I_S = cur_best`` and the weights are updated.

Weight update (the paper only says the winning operator "has a higher weight"): every operator used
in the iteration gets ``w <- decay * w + (1 - decay) * score`` with score 3 for the operator whose
neighbour became the new current solution, 1 for a neighbour that entered the archive, 0 otherwise
(the usual Ropke-Pisinger scheme), with a floor so no operator's probability vanishes.

Variants: *improved* uses all six operators (three random, three guided); *benchmark* uses the
three random operators only (both the paper's). *Hybrid* (ours) evaluates every relaxation seed
first (:mod:`matec.assign.seeding`), starts from the first and restarts from the next seed instead
of a random scenario, then from a random member of the archive; its operators are the six plus the
relaxation repairs (:mod:`matec.assign.repair`). The archive of every non-dominated point
evaluated is the result.

Why not the ``alns`` package: it is built around one scalar objective (its acceptance criteria and
its operator selection compare floats) and destroy/repair operator pairs; here acceptance is Pareto
dominance, the result is an archive, and the operators are single moves — so the loop (one screen)
is written here in the package's plug-in style instead.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from matec.assign.balancing import hybrid_starts
from matec.assign.chromosome import random_sequences
from matec.assign.evaluators import CachedEvaluator, Evaluation
from matec.assign.front import Budget, BudgetSpent, HeuristicResult, SearchRun
from matec.assign.makespan import makespan_phase, reserve_share, variant_parts
from matec.assign.operators import OperatorContext, Sequences
from matec.assign.polish import PolishSettings
from matec.assign.seeding import SeedSettings
from matec.assign.variants import Variant, mutation_operators, parse_variant
from matec.instance import Instance
from matec.pareto import dominates

SCORE_ACCEPTED, SCORE_NEW_IN_ARCHIVE = 3.0, 1.0


@dataclass(frozen=True)
class ALNSSettings:
    """Neighbours per iteration, weight decay and the weight floor."""

    neighbours: int = 6
    decay: float = 0.8
    min_weight: float = 0.05


def roulette(weights: np.ndarray, rng: np.random.Generator) -> int:
    """Index drawn with probability proportional to its weight."""
    return int(rng.choice(len(weights), p=weights / weights.sum()))


class ALNS:
    """ALNS with restarts; ``variant``: six operators, the three random ones, or hybrid."""

    def __init__(
        self,
        instance: Instance,
        evaluator: CachedEvaluator,
        *,
        variant: str = "improved",
        settings: ALNSSettings | None = None,
        seeding: SeedSettings | None = None,
        polish: PolishSettings | None = None,
        promote: bool = True,
        replan: bool = False,
    ) -> None:
        self.instance = instance
        self.evaluator = evaluator
        self.variant = parse_variant(variant)
        self.settings = settings or ALNSSettings()
        self.seeding = seeding or SeedSettings()
        parts = variant_parts(
            instance,
            evaluator,
            self.variant,
            polish or PolishSettings(),
            promote=promote,
            replan=replan,
        )
        self.polisher, self.costs, self.makespan = parts.polisher, parts.costs, parts.makespan
        self.promoting = parts.promoting
        self.operators = mutation_operators(
            self.variant, self.costs, instance.parameters.allow_idle_agvs, with_random=True
        )
        self.names = list(self.operators)
        self.weights = np.ones(len(self.names))
        self.min_tasks = 0 if instance.parameters.allow_idle_agvs else 1
        self.aisle_of = {k.id: instance.aisle_of(k.id) for k in instance.tasks}
        self.task_ids = [k.id for k in instance.tasks]

    def run(self, budget: Budget, seed: int, *, quiet: bool = True) -> HeuristicResult:
        """Iterate and restart until the budget is spent; the archive's front is the result."""
        rng = np.random.default_rng(seed)
        self.weights = np.ones(len(self.names))
        search = SearchRun(
            self.instance,
            self.evaluator,
            budget,
            quiet=quiet,
            label=f"alns/{self.variant}",
            reserve=reserve_share(self.polisher, self.makespan),
        )
        iterations = 0
        seeds: list[dict[str, Any]] = []
        try:
            starts = self._seeds(search, seeds)
            current = starts.pop(0) if starts else search.evaluate(self._random(rng))
            while True:
                iterations += 1
                spent = search.spent
                moved = self._iterate(current, rng, search)
                if moved is None:
                    search.restarts += 1
                    moved = self._restart(starts, search, rng, idle=search.spent == spent)
                current = moved
        except BudgetSpent:
            pass
        makespan = makespan_phase(
            self.instance, self.costs, self.evaluator, search, self.makespan, self.promoting
        )
        try:
            polished = self.polisher.run(search, self.evaluator) if self.polisher else None
        finally:
            search.close()
        solved = len(polished["solved"]) if polished else 0
        return HeuristicResult(
            self.instance.name,
            "alns",
            self.variant,
            self.evaluator.name,
            seed,
            str(budget),
            search.archive.items(),
            search.spent,
            self.evaluator.distinct + solved,
            search.seconds,
            {
                "iterations": iterations,
                "restarts": search.restarts,
                "seeds": seeds,
                "makespan": makespan,
                "polish": polished,
                "weights": dict(zip(self.names, np.round(self.weights, 3).tolist(), strict=True)),
            },
        )

    def _random(self, rng: np.random.Generator) -> Sequences:
        return random_sequences(self.task_ids, len(self.instance.agvs), self.min_tasks, rng)

    def _seeds(self, search: SearchRun, seeds: list[dict[str, Any]]) -> list[Evaluation]:
        """Hybrid: every relaxation seed evaluated (the start and restart points); else none."""
        if self.variant is not Variant.HYBRID:
            return []
        return hybrid_starts(
            self.instance,
            self.seeding,
            self.costs,
            search.evaluate,
            seeds,
            budget_seconds=search.budget_seconds,
            promoted=search.evaluate_by(self.promoting) if self.promoting else None,
            spent=search.exhausted,
        )

    def _restart(
        self,
        starts: list[Evaluation],
        search: SearchRun,
        rng: np.random.Generator,
        *,
        idle: bool = False,
    ) -> Evaluation:
        """A random scenario (paper); hybrid: the next seed, then a random archive member.

        ``idle``: the last iteration evaluated nothing (no operator applied); then a new random
        scenario is evaluated, so that every round spends budget and the search ends.
        """
        if self.variant is not Variant.HYBRID or idle:
            return search.evaluate(self._random(rng))
        if starts:
            return starts.pop(0)
        members = search.archive.items()
        return (
            members[int(rng.integers(len(members)))]
            if members
            else search.evaluate(self._random(rng))
        )

    def _neighbour(
        self, current: Evaluation, rng: np.random.Generator
    ) -> tuple[int, tuple[tuple[str, ...], ...]] | None:
        """(operator index, neighbour) by roulette wheel; inapplicable draws are retried."""
        context = OperatorContext(self.aisle_of, current.agv_times, self.min_tasks)
        for _ in range(4 * len(self.names)):
            index = roulette(self.weights, rng)
            neighbour = self.operators[self.names[index]](current.sequences, context, rng)
            if neighbour is not None:
                return index, neighbour
        return None

    def _iterate(
        self, current: Evaluation, rng: np.random.Generator, search: SearchRun
    ) -> Evaluation | None:
        """One iteration of Algorithm 6; the new current solution, or None at a local optimum."""
        scores: dict[int, float] = {}
        best, best_op = current, None
        for _ in range(self.settings.neighbours):
            drawn = self._neighbour(current, rng)
            if drawn is None:
                break
            index, sequences = drawn
            evaluation = search.evaluate(sequences)
            gained = SCORE_NEW_IN_ARCHIVE if search.last_added else 0.0
            scores[index] = max(scores.get(index, 0.0), gained)
            if evaluation.ok and dominates(evaluation.vector(), best.vector()):
                best, best_op = evaluation, index
        if best_op is not None:
            scores[best_op] = SCORE_ACCEPTED
        self._update(scores)
        return None if best_op is None else best

    def _update(self, scores: dict[int, float]) -> None:
        s = self.settings
        for index, score in scores.items():
            blended = s.decay * self.weights[index] + (1 - s.decay) * score
            self.weights[index] = max(s.min_weight, blended)


def run_alns(
    instance: Instance,
    evaluator: CachedEvaluator,
    budget: Budget | str,
    *,
    seed: int,
    variant: str = "improved",
    settings: ALNSSettings | None = None,
    seeding: SeedSettings | None = None,
    polish: PolishSettings | None = None,
    quiet: bool = True,
    promote: bool = True,
    replan: bool = False,
) -> HeuristicResult:
    """Run ALNS once (convenience wrapper)."""
    budget = Budget.parse(budget) if isinstance(budget, str) else budget
    alns = ALNS(
        instance,
        evaluator,
        variant=variant,
        settings=settings,
        seeding=seeding,
        polish=polish,
        promote=promote,
        replan=replan,
    )
    return alns.run(budget, seed, quiet=quiet)
