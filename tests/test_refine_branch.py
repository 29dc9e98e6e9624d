"""Branch-and-bound over assignments: valid node bounds, the same front as enumeration, resume."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from matec.cli import main
from matec.instance import Instance, load_instance
from matec.objectives import Objectives
from matec.pareto import nondominated_mask
from matec.refine.algorithm import solve_front
from matec.refine.branch import (
    Node,
    SearchCosts,
    branch_and_bound,
    children,
    epsilon_gap,
    root,
    scenario_key,
)
from matec.refine.evaluation import Evaluation, SolvedPoint, milp_evaluate
from matec.refine.execute import InlineExecutor, SolveRunner
from matec.relaxation.enumerate import count_for, scenario_table

ROOT = Path(__file__).resolve().parents[1]
G = ["G1", "G2", "G3", "G4"]


def tree(costs: SearchCosts, node: Node) -> tuple[list[tuple[Node, list[str]]], list[Node]]:
    """Every node of the subtree with the keys of its leaves; and the leaves."""
    if node.is_leaf:
        return [(node, [scenario_key(costs, node.lists)])], [node]
    rows, leaves = [], []
    for child in children(costs, node):
        sub_rows, sub_leaves = tree(costs, child)
        rows += sub_rows
        leaves += sub_leaves
    keys = [scenario_key(costs, leaf.lists) for leaf in leaves]
    return [(node, keys), *rows], leaves


def vectors(result) -> set[tuple[float, ...]]:  # noqa: ANN001
    return {tuple(float(v) for v in p.objectives.as_tuple()) for p in result.front}


@pytest.mark.parametrize("name", ["tiny-6x6-3t-2a", "paper-10x10-5t-3a"])
def test_tree_has_every_scenario_once_and_bounds_hold(name):
    """The leaves are exactly the enumerated scenarios, each once, with the table's MDTSP bound
    bit for bit; every inner node's bound is <= the bound of every leaf below it."""
    instance = load_instance(ROOT / "instances" / f"{name}.json")
    costs = SearchCosts.from_instance(instance)
    table = scenario_table(instance).set_index("key")[G]
    nodes, leaves = tree(costs, root(costs, len(instance.tasks)))
    keys = [scenario_key(costs, leaf.lists) for leaf in leaves]
    assert len(keys) == len(set(keys)) == len(table) == count_for(instance)
    for leaf, key in zip(leaves, keys, strict=True):
        assert leaf.bound == tuple(float(v) for v in table.loc[key])
    checked = 0
    for node, below in nodes:
        low = np.array(node.bound)
        assert (table.loc[below].to_numpy(float) >= low).all(), node
        checked += not node.is_leaf
    assert checked > 100 or name.startswith("tiny")


def test_idle_agvs_and_per_metre_energy(tiny):
    """With idle AGVs allowed and per-metre energy the tree still holds every scenario (idle
    ones too) and the bounds stay below every leaf's."""
    from dataclasses import replace

    instance = replace(
        tiny, parameters=replace(tiny.parameters, allow_idle_agvs=True, energy_model="per_metre")
    )
    costs = SearchCosts.from_instance(instance)
    table = scenario_table(instance).set_index("key")[G]
    nodes, leaves = tree(costs, root(costs, len(instance.tasks)))
    assert sorted(scenario_key(costs, leaf.lists) for leaf in leaves) == sorted(table.index)
    assert any(key.endswith(":-") or ":-|" in key for key in table.index)
    for node, below in nodes:
        assert (table.loc[below].to_numpy(float) >= np.array(node.bound)).all()


@pytest.mark.solver
def test_node_bounds_are_below_every_completions_true_optimum(tiny):
    """On tiny, every node's bound is <= the MILP optimum (lexicographic point) of each of its
    completions: all 12 scenarios solved."""
    costs = SearchCosts.from_instance(tiny)
    nodes, leaves = tree(costs, root(costs, len(tiny.tasks)))
    true = {}
    for leaf in leaves:
        key = scenario_key(costs, leaf.lists)
        evaluation = milp_evaluate(tiny, key, "lex", None)
        assert evaluation.status == "optimal"
        true[key] = np.array(evaluation.points[0].objectives.as_tuple(), dtype=float)
    for node, below in nodes:
        for key in below:
            assert (true[key] >= np.array(node.bound)).all(), (node.lists, key)


class Synthetic:
    """True points = each scenario's MDTSP bound plus seeded noise (0 for many: ties)."""

    def __init__(self, instance: Instance, seed: int, n_points: int = 1) -> None:
        rng = np.random.default_rng(seed)
        table = scenario_table(instance)
        self.true: dict[str, list[tuple[float, ...]]] = {}
        for key, *bound in table[["key", *G]].itertuples(index=False):
            extra = rng.integers(0, 3, size=(n_points, 4)) * rng.integers(0, 2, size=(n_points, 1))
            self.true[key] = [
                tuple(float(b) + 100 * e for b, e in zip(bound, row, strict=True)) for row in extra
            ]
        self.calls: list[str] = []

    def evaluate(self, instance, key, mode, settings) -> Evaluation:  # noqa: ANN001
        self.calls.append(key)
        return Evaluation(
            key, "optimal", tuple(SolvedPoint(Objectives(*p), "optimal") for p in self.true[key])
        )

    def exhaustive(self) -> set[tuple[float, ...]]:
        points = np.array([p for pts in self.true.values() for p in pts], dtype=float)
        return {tuple(p) for p in points[nondominated_mask(points)]}


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("parallel", [1, 2])
def test_front_equals_the_exhaustive_front_on_synthetic_points(reference, seed, parallel):
    """With true points at or above the bounds (many exactly on them), the search finds the
    non-dominated set of all 720 scenarios' points while solving only a few leaves."""
    synthetic = Synthetic(reference, seed, n_points=1 + seed % 2)
    runner = SolveRunner(
        reference, InlineExecutor(), max_in_flight=parallel, evaluate=synthetic.evaluate
    )
    evaluations, search = branch_and_bound(reference, runner, relaxation="mdtsp")
    front = {p.objectives.as_tuple() for e in evaluations.values() for p in e.points}
    points = np.array(sorted(front), dtype=float)
    found = {tuple(p) for p in points[nondominated_mask(points)]}
    assert found == synthetic.exhaustive()
    assert len(set(synthetic.calls)) == len(synthetic.calls) < 720
    assert search.complete and search.stats.gap == 0.0 and len(search.lower_set) == 0


@pytest.mark.parametrize("seed", range(3))
def test_bounded_queue_dives_and_finds_the_same_front(reference, seed):
    """With room for 20 open nodes the search goes depth-first below the full queue: the open
    set stays within 20 plus one stack of children per level, the front is still exhaustive."""
    synthetic = Synthetic(reference, seed)
    runner = SolveRunner(reference, InlineExecutor(), evaluate=synthetic.evaluate)
    evaluations, search = branch_and_bound(reference, runner, relaxation="mdtsp", max_open=20)
    points = np.array([p.objectives.as_tuple() for e in evaluations.values() for p in e.points])
    assert {tuple(p) for p in points[nondominated_mask(points)]} == synthetic.exhaustive()
    n_tasks = len(reference.tasks)
    assert 20 <= search.stats.peak_open <= 20 + (n_tasks + 1) * (n_tasks + len(reference.agvs))


def test_time_budget_stops_with_a_certified_lower_set(reference):
    """A zero budget solves nothing: the lower-bound set is the root's bound, the gap unknown,
    the result not exact."""
    synthetic = Synthetic(reference, 0)
    runner = SolveRunner(reference, InlineExecutor(), evaluate=synthetic.evaluate)
    evaluations, search = branch_and_bound(reference, runner, relaxation="mdtsp", time_budget=0)
    costs = SearchCosts.from_instance(reference)
    assert not evaluations and not search.complete and search.stats.gap is None
    assert search.lower_set.tolist() == [list(root(costs, len(reference.tasks)).bound)]


def sleepy_evaluate(instance, key, mode, settings) -> Evaluation:  # noqa: ANN001
    """A solve that takes far longer than the budget (module level: shipped to a pool)."""
    import time

    time.sleep(60)
    return Evaluation(key, "error", (), message="should have been stopped")


def test_time_budget_stops_running_solves(reference):
    """The budget is kept even while a solve runs: the pool's worker is stopped, the leaf it was
    solving stays open in the lower-bound set, nothing is reported as solved."""
    import time

    started = time.perf_counter()
    result = solve_front(
        reference, method="bnb", workers=1, evaluate=sleepy_evaluate, time_budget=2.0
    )
    assert time.perf_counter() - started < 30
    summary = result.extra["summary"]
    assert not result.complete and not result.exact and not result.evaluations
    assert len(summary["solves_stopped_by_time_budget"]) == 1
    assert summary["lower_bound_set"] and summary["gap"] is None


def test_epsilon_gap():
    """The gap is the factor by which the front may still be beaten, 0 with nothing open."""
    assert epsilon_gap([(10.0, 10.0, 10.0, 10.0)], np.zeros((0, 4))) == 0.0
    lower = np.array([[8.0, 10.0, 10.0, 10.0], [10.0, 5.0, 10.0, 10.0]])
    front = [(10.0, 10.0, 10.0, 10.0), (12.0, 5.0, 10.0, 10.0)]
    assert epsilon_gap(front, lower) == pytest.approx(0.25)
    assert epsilon_gap([], lower) is None


@pytest.mark.solver
@pytest.mark.parametrize("name", ["tiny-6x6-3t-2a", "paper-10x10-5t-3a"])
def test_same_front_as_bound_and_prune(name, tmp_path):
    """The real MILP: bnb (two workers) finds bound-and-prune's front; the store is shared as a
    cache only (no stored result is fed first), so bnb picks its own leaves."""
    instance = load_instance(ROOT / "instances" / f"{name}.json")
    store = tmp_path / "r.sqlite"
    prune = solve_front(instance, method="prune", workers=2, store=store)
    bnb = solve_front(instance, method="bnb", workers=2, store=store, stored_first=False)
    assert vectors(bnb) == vectors(prune) and bnb.exact and prune.exact
    assert bnb.counts()["scenarios"] == len(prune.bounds)
    assert bnb.counts()["leaves_solved"] <= len(prune.bounds)


@pytest.mark.solver
def test_interrupted_bnb_run_resumes_to_the_same_front(tiny, tmp_path):
    """Ctrl-C after the first solve keeps it in the store; the rerun reuses it and ends with the
    complete run's front."""
    store = tmp_path / "r.sqlite"
    complete = solve_front(tiny, method="bnb", store=tmp_path / "other.sqlite")

    def stop(evaluation: Evaluation) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        solve_front(tiny, method="bnb", store=store, on_result=stop)
    resumed = solve_front(tiny, method="bnb", store=store)
    assert resumed.stats.reused >= 1
    assert vectors(resumed) == vectors(complete) and resumed.exact


@pytest.mark.solver
def test_cli_bnb_and_time_budget(tmp_path, capsys):
    """`matec solve --method bnb` writes the usual files with exact true; a zero-ish budget says
    exact false with the lower-bound set; --time-budget without bnb is a one-line error."""
    tiny = ROOT / "instances" / "tiny-6x6-3t-2a.json"
    out = tmp_path / "bnb"
    assert (
        main(
            [
                "solve",
                str(tiny),
                "--method",
                "bnb",
                "--workers",
                "0",
                "--out",
                str(out),
                "--no-picture",
            ]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "bnb" and summary["exact"] is True and summary["gap"] == 0.0
    assert summary["counts"]["scenarios"] == 12
    assert "search nodes explored" in capsys.readouterr().out
    budget = tmp_path / "budget"
    main(
        [
            "solve",
            str(tiny),
            "--method",
            "bnb",
            "--workers",
            "0",
            "--out",
            str(budget),
            "--no-picture",
            "--time-budget",
            "1e-9",
            "--fresh",
        ]
    )
    summary = json.loads((budget / "summary.json").read_text())
    assert summary["exact"] is False and summary["stopped_by_time_budget"] is True
    assert len(summary["lower_bound_set"]) == 1
    assert "NOT PROVEN: the time budget" in capsys.readouterr().out
    assert (
        main(
            [
                "solve",
                str(tiny),
                "--method",
                "prune",
                "--time-budget",
                "5",
                "--out",
                str(tmp_path / "x"),
            ]
        )
        == 1
    )
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--time-budget" in err


@pytest.mark.slow
@pytest.mark.solver
@pytest.mark.timeout(3600)
@pytest.mark.parametrize("n_tasks", [5, 6, 7])
def test_layout_subsets_same_front_as_prune(n_tasks, tmp_path):
    """21x47 subsets of 5-7 tasks, 3 AGVs: the same front as bound-and-prune."""
    from matec.layouts import layout_instance, paper_layout

    instance = layout_instance(
        paper_layout(), name=f"l{n_tasks}", n_tasks=n_tasks, n_agvs=3, seed=1
    )
    store = tmp_path / "r.sqlite"
    prune = solve_front(instance, method="prune", workers=2, store=store)
    bnb = solve_front(instance, method="bnb", workers=2, store=store, stored_first=False)
    assert vectors(bnb) == vectors(prune) and bnb.exact and prune.exact


@pytest.mark.slow
@pytest.mark.solver
@pytest.mark.timeout(1800)
def test_per_scenario_front_same_as_prune(tiny, tmp_path):
    """Each leaf's own front (epsilon-constraint) instead of its lexicographic optimum: bnb gives
    bound-and-prune's exact front of the whole problem on tiny."""
    from matec.milp.formulation import SolverSettings

    settings = SolverSettings(time_limit=300)
    store = tmp_path / "r.sqlite"
    prune = solve_front(
        tiny, method="prune", mode="front", settings=settings, workers=2, store=store
    )
    bnb = solve_front(
        tiny,
        method="bnb",
        mode="front",
        settings=settings,
        workers=2,
        store=store,
        stored_first=False,
    )
    if not (bnb.exact and prune.exact):
        assert bnb.complete and (bnb.unresolved or prune.unresolved)  # says why: a time limit
        pytest.skip("a scenario front was not proven within the MILP time limit")
    assert vectors(bnb) == vectors(prune)
    assert vectors(bnb) == {(94, 64, 37100.0, 24800.0), (96, 58, 37500.0, 23600.0)}
