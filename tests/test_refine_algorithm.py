"""Algorithm 1 and bound-and-prune: exactness on synthetic tables and on the real MILP."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from matec.objectives import Objectives
from matec.pareto import nondominated_mask
from matec.refine.algorithm import (
    algorithm1,
    bound_and_prune,
    bound_table,
    candidate_order,
    final_front,
    init_mask,
)
from matec.refine.evaluation import Evaluation, SolvedPoint
from matec.refine.execute import InlineExecutor, SolveRunner

G = ["G1", "G2", "G3", "G4"]


class Table:
    """A synthetic instance: lower bounds and the 'true' points (each >= its bound) per key."""

    def __init__(self, lower: np.ndarray, true: list[list[tuple[float, ...]]]) -> None:
        self.keys = [f"S{i}" for i in range(len(lower))]
        self.bounds = pd.DataFrame(lower, columns=G).assign(key=self.keys)[["key", *G]]
        self.true = dict(zip(self.keys, true, strict=True))
        self.calls: list[str] = []

    def evaluate(self, instance, key, mode, settings) -> Evaluation:  # noqa: ANN001
        self.calls.append(key)
        points = tuple(SolvedPoint(Objectives(*p), "optimal") for p in self.true[key])
        return Evaluation(key, "optimal" if points else "infeasible", points)

    def runner(self, parallel: int = 1) -> SolveRunner:
        return SolveRunner(
            None,
            InlineExecutor(),
            max_in_flight=parallel,  # type: ignore[arg-type]
            evaluate=self.evaluate,
        )

    def exhaustive_front(self) -> set[tuple[float, ...]]:
        points = np.array([p for pts in self.true.values() for p in pts], dtype=float)
        if len(points) == 0:
            return set()
        return {tuple(p) for p in points[nondominated_mask(points)]}


def random_table(rng: np.random.Generator, n: int, points_per_key: int = 1) -> Table:
    lower = rng.integers(0, 12, size=(n, 4)).astype(float)
    true = [
        [tuple(lower[i] + rng.integers(0, 6, size=4)) for _ in range(points_per_key)]
        for i in range(n)
    ]
    return Table(lower, true)


def vectors(result) -> set[tuple[float, ...]]:  # noqa: ANN001
    return {tuple(float(v) for v in p.objectives.as_tuple()) for p in result.front}


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 40),
    per_key=st.integers(1, 3),
    parallel=st.integers(1, 3),
)
def test_both_methods_find_the_exhaustive_front(seed, n, per_key, parallel):
    """On random bounds/true points, Algorithm 1, bound-and-prune (both orders) and solving every
    scenario give the same set of non-dominated vectors, whatever the parallelism."""
    table = random_table(np.random.default_rng(seed), n, per_key)
    expected = table.exhaustive_front()
    assert vectors(algorithm1(table.bounds, table.runner(parallel))) == expected
    for order in ("sum", "lex"):
        assert vectors(bound_and_prune(table.bounds, table.runner(parallel), order)) == expected


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 40),
    parallel=st.integers(1, 3),
    order=st.sampled_from(["sum", "lex"]),
)
def test_prune_never_solves_what_algorithm1_skips(seed, n, parallel, order):
    """Thanks to P_init first and the barrier after it, every scenario bound-and-prune solves is
    one Algorithm 1 solves too (bounds drawn from few values, so that copies are common)."""
    rng = np.random.default_rng(seed)
    lower = rng.integers(0, 4, size=(n, 4)).astype(float)
    true = [[tuple(lower[i] + rng.integers(0, 2, size=4))] for i in range(n)]
    table = Table(lower, true)
    algorithm1(table.bounds, table.runner(parallel))
    by_algorithm1 = set(table.calls)
    table.calls.clear()
    bound_and_prune(table.bounds, table.runner(parallel), order)
    assert set(table.calls) <= by_algorithm1
    assert len(table.calls) == len(set(table.calls))  # nothing solved twice


def test_p_init_keeps_equal_bound_vectors():
    """Two scenarios with the same non-dominated bound are both in P_init (and both solved)."""
    lower = np.array([[1, 1, 1, 1], [1, 1, 1, 1], [2, 2, 2, 2], [0, 5, 0, 5]], dtype=float)
    table = Table(lower, [[(3, 3, 3, 3)], [(1, 1, 1, 1)], [(2, 2, 2, 2)], [(0, 5, 0, 5)]])
    assert init_mask(table.bounds).tolist() == [True, True, False, True]
    result = algorithm1(table.bounds, table.runner())
    assert result.p_init == ["S0", "S1", "S3"]
    assert vectors(result) == {(1, 1, 1, 1), (0, 5, 0, 5)}


def test_screening_uses_weak_dominance():
    """C_add holds a bound no E_init point weakly dominates; a bound *equal* to an achieved point
    is screened out (strict dominance would keep it), a bound better in one objective is kept."""
    lower = np.array(
        [
            [1, 1, 1, 1],  # P_init, achieves (4, 4, 4, 4)
            [4, 4, 4, 4],  # equal to the achieved point: weakly dominated -> out
            [3, 9, 9, 9],  # better G1 than the achieved point -> C_add
            [5, 5, 5, 5],
        ],  # dominated -> out
        dtype=float,
    )
    table = Table(lower, [[(4, 4, 4, 4)], [(4, 4, 4, 4)], [(3, 9, 9, 9)], [(6, 6, 6, 6)]])
    result = algorithm1(table.bounds, table.runner())
    assert result.p_init == ["S0"]
    assert result.c_add == ["S2"]
    assert table.calls == ["S0", "S2"]
    assert result.counts()["candidates_solved"] == 2
    assert vectors(result) == {(4, 4, 4, 4), (3, 9, 9, 9)}


def test_prune_skips_what_a_true_point_covers():
    """Bound-and-prune solves in order and never solves a scenario whose bound a true point
    already weakly dominates."""
    lower = np.array([[0, 0, 0, 0], [1, 1, 1, 1], [2, 2, 2, 2], [0, 9, 0, 9]], dtype=float)
    table = Table(lower, [[(1, 1, 1, 1)], [(1, 1, 1, 1)], [(2, 2, 2, 2)], [(0, 9, 0, 9)]])
    result = bound_and_prune(table.bounds, table.runner(), "lex")
    assert table.calls == ["S0", "S3"]
    assert sorted(result.pruned) == ["S1", "S2"]
    assert vectors(result) == {(1, 1, 1, 1), (0, 9, 0, 9)}


def test_order_puts_p_init_first_and_copies_last():
    """P_init before the rest even when a dominated bound has a smaller sum; within a tier the
    first scenario of each bound vector comes before its copies."""
    bounds = pd.DataFrame(
        {
            "key": list("xyzdc"),
            "G1": [0, 10, 1, 2, 0],
            "G2": [10, 0, 1, 2, 10],
            "G3": [0, 0, 0, 0, 0],
            "G4": [0, 0, 0, 0, 0],
        }
    )
    # P_init: x, y, z and c (a copy of x); d = (2, 2) is dominated by z = (1, 1).
    # Normalised sums: x = y = c = 1.0, z = 0.2, d = 0.4 (smaller than x's, yet d comes last).
    order = [bounds["key"][i] for i in candidate_order(bounds, "sum")]
    assert order == ["z", "x", "y", "c", "d"]
    lex = [bounds["key"][i] for i in candidate_order(bounds, "lex")]
    assert lex == ["x", "z", "y", "c", "d"]


def test_candidate_orders():
    """``lex`` sorts by G1, G2, G3, G4; ``sum`` by the sum of bounds normalised per objective."""
    bounds = pd.DataFrame(
        {
            "key": ["a", "b", "c"],
            "G1": [1, 0, 2],
            "G2": [0, 10, 0],
            "G3": [0, 0, 0],
            "G4": [0, 0, 0],
        }
    )
    assert candidate_order(bounds, "lex").tolist() == [1, 0, 2]
    # normalised: a = 0.5 + 0, b = 0 + 1, c = 1 + 0  -> a first, then b and c tie (G1 decides: b)
    assert candidate_order(bounds, "sum").tolist() == [0, 1, 2]
    with pytest.raises(ValueError):
        candidate_order(bounds, "random")


def test_failed_solves_are_reported_not_fatal():
    """A solve that errors is recorded; the front is built from the rest and flagged unproven."""
    lower = np.array([[0, 5, 0, 5], [5, 0, 5, 0]], dtype=float)
    table = Table(lower, [[(0, 5, 0, 5)], [(5, 0, 5, 0)]])

    def evaluate(instance, key, mode, s):  # noqa: ANN001
        if key == "S1":
            raise RuntimeError("solver crashed")
        return table.evaluate(instance, key, mode, s)

    runner = SolveRunner(None, InlineExecutor(), evaluate=evaluate)  # type: ignore[arg-type]
    result = algorithm1(table.bounds, runner)
    assert result.evaluations["S1"].status == "error"
    assert "solver crashed" in result.evaluations["S1"].message
    assert vectors(result) == {(0, 5, 0, 5)}
    assert not result.exact and result.unresolved == ["S1"]


def test_front_rows_are_sorted_and_keep_ties():
    """The final front lists every scenario reaching a non-dominated vector, sorted by vector."""
    pt = lambda *v: SolvedPoint(Objectives(*v), "optimal")  # noqa: E731
    evaluations = {
        "x": Evaluation("x", "optimal", (pt(2, 1, 2, 1),)),
        "y": Evaluation("y", "optimal", (pt(1, 2, 1, 2),)),
        "z": Evaluation("z", "optimal", (pt(2, 1, 2, 1),)),
        "w": Evaluation("w", "optimal", (pt(3, 3, 3, 3),)),
    }
    assert [f.key for f in final_front(evaluations)] == ["y", "x", "z"]


def test_reference_bound_table(reference):
    """The reference case has 720 scenarios (5! x C(4,2)), all keys distinct, bounds positive."""
    bounds = bound_table(reference)
    assert len(bounds) == 720 and bounds["key"].is_unique
    assert (bounds[G].to_numpy() > 0).all()


# ----- the real MILP -----------------------------------------------------------------------------
@pytest.mark.solver
@pytest.mark.timeout(1800)  # 12 epsilon-constraint fronts: about a minute, more on a busy machine
def test_per_scenario_front_is_the_exact_front_of_the_whole_problem(tiny, tmp_path):
    """With each scenario's epsilon-constraint front, the refinement's front equals the
    non-dominated set of the union of the fronts of all 12 scenarios. (The assignment-free
    model's own front is compared in tests/test_milp_paper.py, marked slow: 5-6 minutes.)"""
    from matec.milp.formulation import SolverSettings
    from matec.refine.algorithm import solve_front
    from matec.refine.evaluation import milp_evaluate
    from matec.refine.store import ResultStore, config_of
    from matec.schedule import schedule_from_dict
    from matec.validator import validate_schedule

    settings = SolverSettings(time_limit=120)
    store = tmp_path / "r.sqlite"
    result = solve_front(
        tiny, method="prune", mode="front", settings=settings, workers=2, store=store
    )
    config = config_of("front", settings, "matec.refine.evaluation.milp_evaluate")
    with ResultStore(store) as opened:
        known = opened.get_many(tiny.content_hash, config)
    every = [
        known.get(k) or milp_evaluate(tiny, k, "front", settings) for k in bound_table(tiny)["key"]
    ]
    if not all(e.proven for e in every):
        pytest.skip("a scenario front was not proven within the MILP time limit")
    points = np.array([p.objectives.as_tuple() for e in every for p in e.points], dtype=float)
    union_front = {tuple(p) for p in points[nondominated_mask(points)]}
    assert result.exact
    assert vectors(result) == union_front
    for point in result.front:
        assert validate_schedule(schedule_from_dict(point.schedule), tiny).ok
