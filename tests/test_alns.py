"""ALNS: roulette wheel, dominance-based acceptance, restarts, archive, reproducibility."""

from __future__ import annotations

import numpy as np
import pytest

from assign_support import front_of, relaxation_front
from matec.assign import make_evaluator, run_alns
from matec.assign.alns import ALNS, roulette
from matec.assign.evaluators import Evaluation
from matec.assign.front import Archive, Budget
from matec.objectives import Objectives


def _evaluation(key: str, *values: float) -> Evaluation:
    return Evaluation(key, ((key,),), Objectives(*values), (1.0,))


def test_roulette_follows_the_weights() -> None:
    """Draw frequencies match weights 1:2:7; a zero weight is never drawn."""
    rng = np.random.default_rng(0)
    draws = (
        np.bincount(
            [roulette(np.array([1.0, 2.0, 7.0, 0.0]), rng) for _ in range(5000)], minlength=4
        )
        / 5000
    )
    assert draws == pytest.approx([0.1, 0.2, 0.7, 0.0], abs=0.02)
    assert draws[3] == 0


def test_archive_keeps_only_non_dominated_points() -> None:
    """A dominated point is refused, a dominating one evicts, an equal vector is not added twice."""
    archive = Archive()
    assert archive.add(_evaluation("a", 5, 5, 5, 5))
    assert archive.add(_evaluation("b", 4, 6, 5, 5))
    assert not archive.add(_evaluation("c", 6, 6, 6, 6))
    assert not archive.add(_evaluation("d", 5, 5, 5, 5))
    assert archive.add(_evaluation("e", 4, 5, 5, 5))  # dominates a and b
    assert [e.key for e in archive.items()] == ["e"]
    assert not archive.add(Evaluation("f", (("f",),), None, (1.0,)))


def test_budget_parsing() -> None:
    """500evals, 60s and 2m are read; nonsense is an input error naming the field."""
    from matec.errors import MatecInputError

    assert Budget.parse("500evals") == Budget("evals", 500)
    assert Budget.parse("60s") == Budget("seconds", 60)
    assert Budget.parse("2m").amount == 120
    for bad in ("", "500", "-3s", "1.5evals", "fast", "10000000000evals", "169h", "10081m"):
        with pytest.raises(MatecInputError, match="budget"):
            Budget.parse(bad)


def test_alns_benchmark_uses_only_random_operators(reference) -> None:
    """The benchmark variant has the three random operators; the improved one all six."""
    evaluator = make_evaluator("relaxation", reference)
    assert ALNS(reference, evaluator, variant="benchmark").names == [
        "random_swap",
        "random_insertion",
        "random_arrangement",
    ]
    assert len(ALNS(reference, evaluator, variant="improved").names) == 6


@pytest.mark.parametrize("variant", ["improved", "benchmark"])
def test_alns_finds_the_relaxation_front_of_the_reference_case(reference, variant: str) -> None:
    """With the relaxation evaluator ALNS finds exactly the front of all 720 scenarios."""
    expected = relaxation_front(reference)
    for seed in (1, 2):
        result = run_alns(
            reference,
            make_evaluator("relaxation", reference),
            "1500evals",
            seed=seed,
            variant=variant,
        )
        assert front_of(result.points()) == expected
        assert result.stats["restarts"] > 0 and result.evaluations == 1500


def test_alns_moves_only_to_dominating_neighbours(reference) -> None:
    """Between restarts each new current solution dominates the previous one (Algorithm 6)."""
    evaluator = make_evaluator("relaxation", reference)
    alns = ALNS(reference, evaluator)
    trail: list[Evaluation] = []
    original = alns._iterate

    def recording(current, rng, search):
        moved = original(current, rng, search)
        trail.append((current, moved))
        return moved

    alns._iterate = recording
    alns.run(Budget.parse("400evals"), seed=4)
    moves = [(a, b) for a, b in trail if b is not None]
    assert moves, "some iteration must move"
    for before, after in moves:
        new, old = after.vector(), before.vector()
        assert (new <= old).all() and (new < old).any()


def test_alns_is_reproducible(reference) -> None:
    """Same seed and evaluation budget: the same front and the same evaluated scenarios."""
    evaluators = [make_evaluator("relaxation", reference) for _ in range(2)]
    runs = [run_alns(reference, ev, "150evals", seed=9) for ev in evaluators]
    assert [e.key for e in runs[0].front] == [e.key for e in runs[1].front]
    assert list(evaluators[0].cache) == list(evaluators[1].cache)
    assert runs[0].stats["weights"] == runs[1].stats["weights"]


class SequentialEvaluator:
    """A test evaluator with schedules: AGVs run one after another (the later ones wait at their
    depots), built with the independent route helper of conftest; objectives recomputed."""

    name = "sequential"

    def __init__(self, instance) -> None:
        self.instance = instance

    def __call__(self, scenario):
        from conftest import straight_route
        from matec.schedule import Schedule
        from matec.validator import validate_schedule

        routes, delay = [], 0
        for agv, tasks in scenario.items():
            route = straight_route(self.instance, agv, tasks, delay=delay)
            routes.append(route)
            delay = route.finish + 1
        schedule = Schedule(self.instance.name, routes)
        report = validate_schedule(schedule, self.instance)
        if not report.ok:
            return Evaluation(scenario.key, scenario.sequences, None, (0.0,) * len(routes))
        schedule.objectives = report.objectives
        times = tuple(float(r.finish) for r in routes)
        return Evaluation(scenario.key, scenario.sequences, report.objectives, times, schedule)


def test_front_files_hold_one_valid_schedule_per_point(tiny, tmp_path) -> None:
    """front.csv lists the archive; every point's schedule file passes the validator and its
    recomputed objectives are the row's."""
    import pandas as pd

    from matec.assign.evaluators import CachedEvaluator
    from matec.schedule import load_schedule
    from matec.validator import validate_schedule

    result = run_alns(tiny, CachedEvaluator(SequentialEvaluator(tiny)), "60evals", seed=2)
    assert result.front
    result.write(tmp_path)
    table = pd.read_csv(tmp_path / "front.csv")
    assert len(table) == len(result.front)
    for row in table.itertuples():
        schedule = load_schedule(tmp_path / row.schedule)
        report = validate_schedule(schedule, tiny)
        assert report.ok, report.summary()
        assert report.objectives.as_tuple() == (row.G1, row.G2, row.G3, row.G4)
        assert schedule.meta["scenario"] == row.key


def test_cli_heuristic_prints_and_writes(reference, tmp_path, capsys) -> None:
    """`matec heuristic` (planner evaluator by default) prints the front table, writes
    front.csv and one valid schedule per point; relaxation values are labelled as lower bounds;
    a bad budget is rejected."""
    import pandas as pd

    from conftest import INSTANCES
    from matec.cli import main
    from matec.schedule import load_schedule
    from matec.validator import validate_schedule

    path = str(INSTANCES / "paper-10x10-5t-3a.json")
    code = main(
        [
            "heuristic",
            path,
            "--algorithm",
            "alns",
            "--variant",
            "benchmark",
            "--budget",
            "200evals",
            "--seed",
            "3",
            "--quiet",
            "--out",
            str(tmp_path),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0 and "alns (benchmark) with the planner evaluator" in out
    table = pd.read_csv(tmp_path / "front.csv")
    assert len(table) >= 1 and (table["G1"] >= 198).all()  # 198: the exact front's least G1
    for row in table.itertuples():
        report = validate_schedule(load_schedule(tmp_path / row.schedule), reference)
        assert report.ok and report.objectives.G1 == row.G1
    code = main(
        [
            "heuristic",
            path,
            "--algorithm",
            "alns",
            "--variant",
            "benchmark",
            "--evaluator",
            "relaxation",
            "--budget",
            "800evals",
            "--seed",
            "3",
            "--quiet",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0 and "lower bound" in out and "LB_G1" in out and "192" in out
    with pytest.raises(SystemExit) as exited:  # a usage error, before any work
        main(["heuristic", path, "--seed", "1", "--budget", "soon"])
    assert exited.value.code == 2 and "--budget" in capsys.readouterr().err
