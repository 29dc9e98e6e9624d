"""NSGA-II for the task assignment (the paper's Section 4.4, Algorithm 5).

One generation:

1. rank the population by non-dominated sorting (``moocore.pareto_rank``) and crowding distance;
2. choose ``m`` parents by binary tournament on (rank, crowding);
3. ``floor(m/2)`` of them are paired for crossover: PMX on the task permutation, ARC on the tasks
   per AGV (:mod:`matec.assign.chromosome`);
4. the others each get one neighbourhood operator: a guided one (swap, insertion, arrangement,
   uniformly; a guided operator that does not apply falls back to its random twin) in the
   *improved* variant, a random one in the *benchmark* variant;
5. survival: the best ``population`` distinct scenarios of parents plus offspring by (rank,
   crowding), as in Deb et al.'s NSGA-II.

The *benchmark* variant is exactly this algorithm with the random operators in step 4; crossover,
selection and survival are identical. The *hybrid* variant (ours, not the paper's) starts from the
relaxation's seeds (:mod:`matec.assign.seeding`; all of them evaluated, the population filled up
with guided neighbours of them) and adds the relaxation repairs (:mod:`matec.assign.repair`) to the
guided operators of step 4. Every evaluated scenario also goes into an archive of all
non-dominated points, which is the front returned. Step 5 keeps the parents (elitism) where the
paper's line 9 writes ``I_S = m1 U m2``; the archive makes the returned front independent of that.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import moocore
import numpy as np

from matec.assign.balancing import hybrid_starts
from matec.assign.chromosome import Chromosome, crossover, random_sequences
from matec.assign.evaluators import CachedEvaluator, Evaluation
from matec.assign.front import Budget, BudgetSpent, HeuristicResult, SearchRun
from matec.assign.makespan import makespan_phase, reserve_share, variant_parts
from matec.assign.operators import OperatorContext, Sequences, apply_operator
from matec.assign.polish import PolishSettings
from matec.assign.seeding import SeedSettings
from matec.assign.variants import CountCrossover, Variant, mutation_operators, parse_variant
from matec.instance import Instance


@dataclass(frozen=True)
class NSGA2Settings:
    """Population size, the number ``m`` of parents per generation and the counts' crossover
    (ARC, the paper's; ``INHERIT`` only for its ablation)."""

    population: int = 20
    parents: int = 20
    count_crossover: CountCrossover = CountCrossover.ARC


def crowding_distance(points: np.ndarray) -> np.ndarray:
    """Deb's crowding distance inside one front (boundary points get infinity).

    moocore has non-dominated sorting but no crowding distance; this is the 10-line textbook
    formula (sum over objectives of the normalised gap between a point's two neighbours).
    """
    n = len(points)
    distance = np.zeros(n)
    if n <= 2:
        return np.full(n, np.inf)
    for column in points.T:
        order = np.argsort(column, kind="stable")
        span = column[order[-1]] - column[order[0]]
        distance[order[0]] = distance[order[-1]] = np.inf
        if span > 0:
            distance[order[1:-1]] += (column[order[2:]] - column[order[:-2]]) / span
    return distance


def rank_and_crowding(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pareto rank (0 = non-dominated) and crowding distance inside its rank, per row."""
    finite = np.where(np.isfinite(points), points, np.nan)
    worst = np.nanmax(finite) if np.isfinite(finite).any() else 0.0
    ranks = np.asarray(moocore.pareto_rank(np.where(np.isfinite(points), points, 10 * worst + 1)))
    crowding = np.zeros(len(points))
    for rank in np.unique(ranks):
        members = np.flatnonzero(ranks == rank)
        crowding[members] = crowding_distance(points[members])
    return ranks, crowding


def survivors(points: np.ndarray, size: int) -> np.ndarray:
    """Indices of the ``size`` best rows by (rank, larger crowding first)."""
    ranks, crowding = rank_and_crowding(points)
    order = np.lexsort((-crowding, ranks))
    return order[:size]


def tournament(
    ranks: np.ndarray, crowding: np.ndarray, count: int, rng: np.random.Generator
) -> list[int]:
    """Binary tournaments: the lower rank wins, then the larger crowding distance."""
    picks = []
    for _ in range(count):
        a, b = (int(v) for v in rng.integers(len(ranks), size=2))
        better = a if (ranks[a], -crowding[a]) <= (ranks[b], -crowding[b]) else b
        picks.append(better)
    return picks


class NSGA2:
    """NSGA-II; ``variant``: guided (improved), random (benchmark) or hybrid (module docstring)."""

    def __init__(
        self,
        instance: Instance,
        evaluator: CachedEvaluator,
        *,
        variant: str = "improved",
        settings: NSGA2Settings | None = None,
        seeding: SeedSettings | None = None,
        polish: PolishSettings | None = None,
        promote: bool = True,
        replan: bool = False,
    ) -> None:
        self.instance = instance
        self.evaluator = evaluator
        self.variant = parse_variant(variant)
        self.settings = settings or NSGA2Settings()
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
        self.table = mutation_operators(
            self.variant, self.costs, instance.parameters.allow_idle_agvs, with_random=False
        )
        self.operators = list(self.table)
        self.min_tasks = 0 if instance.parameters.allow_idle_agvs else 1
        self.aisle_of = {k.id: instance.aisle_of(k.id) for k in instance.tasks}
        self.task_ids = [k.id for k in instance.tasks]

    def run(self, budget: Budget, seed: int, *, quiet: bool = True) -> HeuristicResult:
        """Search until the budget is spent; the archive's front is the result."""
        rng = np.random.default_rng(seed)
        search = SearchRun(
            self.instance,
            self.evaluator,
            budget,
            quiet=quiet,
            label=f"nsga2/{self.variant}",
            reserve=reserve_share(self.polisher, self.makespan),
        )
        generations = 0
        seeds: list[dict[str, Any]] = []
        try:
            population = self._initial(rng, search, seeds)
            while True:
                offspring = self._offspring(population, rng, search)
                population = self._survive(population + offspring)
                generations += 1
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
            "nsga2",
            self.variant,
            self.evaluator.name,
            seed,
            str(budget),
            search.archive.items(),
            search.spent,
            self.evaluator.distinct + solved,
            search.seconds,
            {"generations": generations, "seeds": seeds, "polish": polished, "makespan": makespan},
        )

    def _random(self, rng: np.random.Generator) -> tuple[tuple[str, ...], ...]:
        return random_sequences(self.task_ids, len(self.instance.agvs), self.min_tasks, rng)

    def _initial(
        self, rng: np.random.Generator, search: SearchRun, seeds: list[dict[str, Any]]
    ) -> list[Evaluation]:
        """Random scenarios (paper); hybrid: every relaxation seed, filled up with neighbours."""
        size = self.settings.population
        if self.variant is not Variant.HYBRID:
            return [search.evaluate(self._random(rng)) for _ in range(size)]
        population = hybrid_starts(
            self.instance,
            self.seeding,
            self.costs,
            search.evaluate,
            seeds,
            budget_seconds=search.budget_seconds,
            promoted=search.evaluate_by(self.promoting) if self.promoting else None,
            spent=search.exhausted,
        )
        for i in range(size - len(population)):
            population.append(search.evaluate(self._mutate(population[i % len(seeds)], rng)))
        return self._survive(population) if len(population) > size else population

    def _offspring(
        self, population: list[Evaluation], rng: np.random.Generator, search: SearchRun
    ) -> list[Evaluation]:
        points = np.array([e.vector() for e in population])
        ranks, crowding = rank_and_crowding(points)
        parents = tournament(ranks, crowding, self.settings.parents, rng)
        n_cross = len(parents) // 2
        children: list[Evaluation] = []
        for i in range(0, n_cross, 2):
            mother = Chromosome.from_sequences(population[parents[i]].sequences)
            partner = (
                parents[i + 1] if i + 1 < n_cross else parents[int(rng.integers(len(parents)))]
            )
            father = Chromosome.from_sequences(population[partner].sequences)
            pair = crossover(mother, father, rng, self.settings.count_crossover)
            for child in pair[: min(2, n_cross - i)]:
                children.append(search.evaluate(child.sequences()))
        for index in parents[n_cross:]:
            children.append(search.evaluate(self._mutate(population[index], rng)))
        return children

    def _mutate(self, parent: Evaluation, rng: np.random.Generator) -> Sequences:
        context = OperatorContext(self.aisle_of, parent.agv_times, self.min_tasks)
        for name in rng.permutation(self.operators):
            applied = apply_operator(str(name), parent.sequences, context, rng, self.table)
            if applied is not None:
                return applied[1]
        return parent.sequences  # no operator applies (one AGV with one task)

    def _survive(self, candidates: list[Evaluation]) -> list[Evaluation]:
        distinct = list({e.key: e for e in candidates}.values())
        points = np.array([e.vector() for e in distinct])
        return [distinct[i] for i in survivors(points, self.settings.population)]


def run_nsga2(
    instance: Instance,
    evaluator: CachedEvaluator,
    budget: Budget | str,
    *,
    seed: int,
    variant: str = "improved",
    settings: NSGA2Settings | None = None,
    seeding: SeedSettings | None = None,
    polish: PolishSettings | None = None,
    quiet: bool = True,
    promote: bool = True,
    replan: bool = False,
) -> HeuristicResult:
    """Run NSGA-II once (convenience wrapper)."""
    budget = Budget.parse(budget) if isinstance(budget, str) else budget
    nsga2 = NSGA2(
        instance,
        evaluator,
        variant=variant,
        settings=settings,
        seeding=seeding,
        polish=polish,
        promote=promote,
        replan=replan,
    )
    return nsga2.run(budget, seed, quiet=quiet)
