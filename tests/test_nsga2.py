"""NSGA-II: chromosome, PMX, ARC with its repair, ranking, and what the search finds."""

from __future__ import annotations

import numpy as np
import pytest

from assign_support import front_of, relaxation_front
from matec.assign import make_evaluator, run_nsga2
from matec.assign.chromosome import Chromosome, arc, crossover, pmx, random_counts, repair_counts
from matec.assign.nsga2 import crowding_distance, rank_and_crowding, survivors
from matec.relaxation.enumerate import scenario_table


def test_chromosome_paper_example() -> None:
    """Fig. chromosome: 2 tasks to the first AGV, 3 to the second, 2 to the third."""
    chromosome = Chromosome(("K1", "K2", "K3", "K4", "K5", "K6", "K7"), (2, 3, 2))
    assert chromosome.sequences() == (("K1", "K2"), ("K3", "K4", "K5"), ("K6", "K7"))
    assert Chromosome.from_sequences(chromosome.sequences()) == chromosome
    with pytest.raises(ValueError):
        Chromosome(("K1", "K2"), (1, 2))


def test_pmx_textbook_example_by_hand() -> None:
    """Segment 3..8 of the first parent stays; 1 -> 7 and 2 -> 5 -> 6 -> 4 by the mapping."""
    first = tuple("8473625190")
    second = tuple("0123456789")
    assert pmx(first, second, (3, 8)) == tuple("0743625189")


def test_pmx_always_gives_a_permutation() -> None:
    """Random parents and cuts: the child is a permutation with the first parent's segment."""
    rng = np.random.default_rng(0)
    genes = [f"K{i}" for i in range(12)]
    for _ in range(200):
        a = tuple(rng.permutation(genes))
        b = tuple(rng.permutation(genes))
        lo, hi = sorted(rng.choice(13, size=2, replace=False))
        child = pmx(a, b, (lo, hi))
        assert sorted(child) == sorted(genes) and child[lo:hi] == a[lo:hi]


def test_arc_formula_and_repair_by_hand() -> None:
    """alpha=.5: floor(3,2,2) already sums to 7; alpha=.3: floor(3.4,1.6,2) = (3,1,2), the
    smallest count is raised once."""
    rng = np.random.default_rng(0)
    assert arc((2, 3, 2), (4, 1, 2), 0.5, 7, rng) == (3, 2, 2)
    assert arc((2, 3, 2), (4, 1, 2), 0.3, 7, rng) == (3, 2, 2)
    assert arc((2, 3, 2), (4, 1, 2), 1.0, 7, rng) == (2, 3, 2)


def test_repair_lowers_the_largest_count() -> None:
    """(4, 3, 1) for 6 tasks: 4 -> 3, then one of the two 3s -> 2."""
    outcomes = {repair_counts((4, 3, 1), 6, np.random.default_rng(s)) for s in range(20)}
    assert outcomes == {(2, 3, 1), (3, 2, 1)}


def test_crossover_children_are_valid_assignments() -> None:
    """PMX + ARC children serve every task once and keep one task per AGV."""
    rng = np.random.default_rng(3)
    tasks = [f"K{i}" for i in range(9)]
    for _ in range(100):
        parents = [
            Chromosome(tuple(rng.permutation(tasks)), random_counts(9, 4, 1, rng)) for _ in range(2)
        ]
        for child in crossover(*parents, rng):
            assert sorted(child.order) == sorted(tasks) and min(child.counts) >= 1


def test_random_counts_cover_all_splits() -> None:
    """Stars and bars: all C(4,2) = 6 splits of 5 tasks over 3 AGVs appear, nothing else."""
    rng = np.random.default_rng(0)
    seen = {random_counts(5, 3, 1, rng) for _ in range(500)}
    assert seen == {(1, 1, 3), (1, 3, 1), (3, 1, 1), (1, 2, 2), (2, 1, 2), (2, 2, 1)}


def test_crowding_distance_textbook_case() -> None:
    """Three points on a line: the ends are infinite, the middle one gets 1 + 1 = 2."""
    distance = crowding_distance(np.array([[0.0, 2.0], [1.0, 1.0], [2.0, 0.0]]))
    assert np.isinf(distance[0]) and np.isinf(distance[2]) and distance[1] == pytest.approx(2.0)


def test_rank_and_survival() -> None:
    """Ranks from moocore; survival keeps the first front, then the less crowded of the second."""
    points = np.array([[1, 3], [3, 1], [2, 2.5], [2, 4], [4, 2], [3.9, 3.9], [9, 9]], dtype=float)
    ranks, _ = rank_and_crowding(points)
    assert ranks.tolist() == [0, 0, 0, 1, 1, 1, 2]
    assert sorted(survivors(points, 3).tolist()) == [0, 1, 2]
    assert sorted(survivors(points, 5).tolist()) == [0, 1, 2, 3, 4]


def test_failed_evaluations_rank_last() -> None:
    """An infinite (failed) row never outranks a real one."""
    ranks, _ = rank_and_crowding(np.array([[5.0, 5.0], [np.inf, np.inf], [1.0, 9.0]]))
    assert ranks[1] > max(ranks[0], ranks[2])


@pytest.mark.parametrize("variant", ["improved", "benchmark"])
def test_nsga2_finds_the_relaxation_front_of_the_reference_case(reference, variant: str) -> None:
    """With the relaxation evaluator NSGA-II finds exactly the front of all 720 scenarios."""
    expected = relaxation_front(reference)
    for seed in (1, 2):
        result = run_nsga2(
            reference,
            make_evaluator("relaxation", reference),
            "1500evals",
            seed=seed,
            variant=variant,
        )
        assert front_of(result.points()) == expected
        assert result.evaluations == 1500


def test_nsga2_front_matches_the_enumerator(reference) -> None:
    """The front agrees with the relaxation's scenario table."""
    table = scenario_table(reference)
    assert len(table) == 720
    points = table[["G1", "G2", "G3", "G4"]].to_numpy(dtype=float)
    from matec.pareto import nondominated_mask

    expected = front_of(points[nondominated_mask(points)])
    result = run_nsga2(reference, make_evaluator("relaxation", reference), "1500evals", seed=7)
    assert front_of(result.points()) == expected


def test_nsga2_is_reproducible_and_seed_dependent(reference) -> None:
    """Same seed and evaluation budget: the same front and the same scenarios in the same order;
    another seed evaluates other scenarios."""
    evaluators = [make_evaluator("relaxation", reference) for _ in range(3)]
    seeds = (5, 5, 6)
    runs = [
        run_nsga2(reference, ev, "120evals", seed=s)
        for ev, s in zip(evaluators, seeds, strict=True)
    ]
    assert [e.key for e in runs[0].front] == [e.key for e in runs[1].front]
    assert list(evaluators[0].cache) == list(evaluators[1].cache)
    assert list(evaluators[0].cache) != list(evaluators[2].cache)


def test_nsga2_respects_one_task_per_agv(reference) -> None:
    """Every scenario it evaluates gives each AGV at least one task (allow_idle_agvs false)."""
    evaluator = make_evaluator("relaxation", reference)
    run_nsga2(reference, evaluator, "300evals", seed=3)
    assert all(all(e.sequences) for e in evaluator.cache.values())


def test_nsga2_may_idle_agvs_when_allowed(reference) -> None:
    """With allow_idle_agvs, idle AGVs appear among the evaluated scenarios."""
    relaxed = reference.with_parameters(allow_idle_agvs=True)
    evaluator = make_evaluator("relaxation", relaxed)
    run_nsga2(relaxed, evaluator, "300evals", seed=3)
    assert any(not all(e.sequences) for e in evaluator.cache.values())


def test_variants_differ_only_in_the_operators(reference) -> None:
    """Improved NSGA-II mutates with the guided operators, the benchmark with the random ones;
    an unknown variant is refused."""
    from matec.assign.nsga2 import NSGA2
    from matec.assign.operators import GUIDED, RANDOM

    evaluator = make_evaluator("relaxation", reference)
    improved = NSGA2(reference, evaluator, variant="improved")
    benchmark = NSGA2(reference, evaluator, variant="benchmark")
    assert improved.operators == list(GUIDED) and benchmark.operators == list(RANDOM)
    assert improved.settings == benchmark.settings
    with pytest.raises(ValueError):
        NSGA2(reference, evaluator, variant="fast")
