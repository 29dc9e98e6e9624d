"""Heuristic fronts vs exact fronts (matec.validate and ``matec validate``).

Most tests replace the MILP by the *planner used as the exact solver* (``planner_as_exact``): the
plumbing is then checked against facts known in advance (every route gap is zero, a heuristic that
sees every scenario finds every exact point and has HV ratio 1). The tests marked ``solver`` use the
real MILP.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from matec.assign.evaluators import Evaluation as HeuristicPoint
from matec.assign.front import HeuristicResult
from matec.assign.variants import PAPER_VARIANTS, VALIDATED_VARIANTS
from matec.cli import main
from matec.errors import MatecError, MatecInputError
from matec.instance import Instance, load_instance
from matec.metrics import coverage, hypervolumes
from matec.objectives import Objectives
from matec.refine.evaluation import Evaluation, SolvedPoint, checked_point
from matec.scenario import Scenario
from matec.validate import (
    EXACT,
    ExactFront,
    comparison_table,
    exact_points_found,
    fronts_frame,
    parse_choices,
    route_gaps,
    validate_heuristics,
)

G = ["G1", "G2", "G3", "G4"]


def planner_as_exact(instance: Instance, key: str, mode: str, settings: object) -> Evaluation:
    """A stand-in for the MILP: the planner's validated schedule, reported as 'optimal'."""
    from matec.heuristics.planner import plan

    started = time.perf_counter()
    result = plan(instance, Scenario.from_key(instance, key))
    if not result.ok:
        return Evaluation(key, "error", (), message=result.message)
    point = checked_point(instance, result.schedule, "optimal", 0.0)
    return Evaluation(key, "optimal", (point,), time.perf_counter() - started)


def failing_solve(instance: Instance, key: str, mode: str, settings: object) -> Evaluation:
    """A solver that always fails."""
    return Evaluation(key, "error", (), message="RuntimeError: no solver here")


def heuristic_result(label: str, points: list[tuple[str, tuple[float, ...]]]) -> HeuristicResult:
    """A hand-made heuristic run with the given (key, G1..G4) front."""
    front = [HeuristicPoint(key, (), Objectives(*vector), ()) for key, vector in points]
    algorithm, variant = label.split("-")
    return HeuristicResult("hand", algorithm, variant, "planner", 1, "10evals", front, 10, 10, 0.1)


def optimum(key: str, vector: tuple[float, ...]) -> Evaluation:
    """A hand-made lexicographic optimum."""
    return Evaluation(key, "optimal", (SolvedPoint(Objectives(*vector), "optimal"),))


def test_route_gaps_are_relative_to_the_milp() -> None:
    """gap = (planner - MILP) / MILP per objective; G1 below the MILP's optimum is flagged."""
    runs = {
        "nsga2-improved": heuristic_result(
            "nsga2-improved", [("s1", (110, 50, 2000, 900)), ("s2", (90, 40, 1800, 800))]
        )
    }
    optima = {"s1": optimum("s1", (100, 50, 1000, 900)), "s2": optimum("s2", (100, 40, 1800, 800))}
    gaps = route_gaps(runs, optima)
    assert list(gaps["key"]) == ["s1", "s2"]
    assert gaps.loc[0, "gap_G1"] == pytest.approx(0.1) and gaps.loc[0, "gap_G3"] == pytest.approx(1)
    assert gaps.loc[0, "gap_G2"] == 0 and not gaps.loc[0, "planner_better_G1"]
    assert gaps.loc[1, "gap_G1"] == pytest.approx(-0.1) and gaps.loc[1, "planner_better_G1"]
    assert not gaps["route_optimal"].any()


def test_route_gaps_mark_missing_optima() -> None:
    """A scenario the MILP did not solve has NaN gaps and status 'missing', never a zero gap."""
    runs = {"alns-benchmark": heuristic_result("alns-benchmark", [("s1", (1, 1, 1, 1))])}
    gaps = route_gaps(runs, {})
    assert gaps.loc[0, "milp_status"] == "missing" and np.isnan(gaps.loc[0, "gap_G1"])
    assert not gaps.loc[0, "route_optimal"]


def test_exact_points_found_counts_equal_vectors_only() -> None:
    """Only exact vectors reproduced by the heuristic count; dominated or nearby ones do not."""
    exact = np.array([[1, 2, 3, 4], [2, 1, 3, 4], [3, 3, 1, 1]], dtype=float)
    heuristic = np.array([[1, 2, 3, 4], [2, 1, 3, 4.5], [3, 3, 1, 1]], dtype=float)
    assert exact_points_found(heuristic, exact) == 2
    assert exact_points_found(np.zeros((0, 4)), exact) == 0


def test_comparison_table_metrics() -> None:
    """HV ratio, both coverages and the exact-point count agree with matec.metrics."""
    exact_points = np.array([[10, 5, 100, 50], [12, 4, 110, 45]], dtype=float)
    exact = ExactFront(exact_points, ["e1", "e2"], "lex", True, {"candidates_solved": 3}, 0.5)
    runs = {
        "nsga2-improved": heuristic_result(
            "nsga2-improved", [("e1", (10, 5, 100, 50)), ("h2", (14, 6, 120, 60))]
        )
    }
    gaps = route_gaps(
        runs, {"e1": optimum("e1", (10, 5, 100, 50)), "h2": optimum("h2", (13, 6, 115, 55))}
    )
    table = comparison_table(exact, runs, gaps).set_index("front")
    heur = runs["nsga2-improved"].points()
    hv = hypervolumes({EXACT: exact_points, "h": heur})
    row = table.loc["nsga2-improved"]
    assert row["HV"] == pytest.approx(hv["h"])
    assert row["HV_ratio"] == pytest.approx(hv["h"] / hv[EXACT]) and row["HV_ratio"] < 1
    assert row["C(H,E)"] == coverage(heur, exact_points) == 0.5
    assert row["C(E,H)"] == coverage(exact_points, heur) == 1.0
    assert row["exact_found"] == 1 and row["route_optimal"] == 1
    assert row["gap_G1_max"] == pytest.approx(1 / 13)
    assert table.loc[EXACT, "HV_ratio"] == 1.0


def test_parse_choices() -> None:
    """Comma lists are split, deduplicated and checked."""
    assert parse_choices("nsga2, alns,nsga2", ("nsga2", "alns"), "algorithm") == ["nsga2", "alns"]
    with pytest.raises(MatecInputError, match="algorithm"):
        parse_choices("nsga3", ("nsga2", "alns"), "algorithm")
    with pytest.raises(MatecInputError):
        parse_choices("", ("nsga2", "alns"), "algorithm")


@pytest.fixture(scope="module")
def planner_validation(tiny: Instance):
    """The whole validation of the tiny case with the planner standing in for the MILP (the
    paper's variants: their routes are the plain planner's; the hybrid's are improved beyond it)."""
    return validate_heuristics(
        tiny, variants=PAPER_VARIANTS, budget="40evals", seed=2, evaluate=planner_as_exact
    )


def test_with_planner_as_exact_every_gap_is_zero(planner_validation) -> None:
    """When the 'exact' solver is the planner itself, the planner's routes are 'optimal'."""
    gaps = planner_validation.gaps
    assert len(gaps) == sum(len(r.front) for r in planner_validation.runs.values()) > 0
    assert (gaps["milp_status"] == "optimal").all()
    assert (gaps[[f"gap_{g}" for g in G]] == 0).all().all() and gaps["route_optimal"].all()


def test_heuristics_that_see_every_scenario_find_the_exact_front(
    planner_validation, tiny: Instance
) -> None:
    """40 evaluations cover the tiny case's 12 scenarios: every exact point found, ratio 1."""
    table = planner_validation.table.set_index("front")
    n_exact = len(planner_validation.exact.points)
    assert n_exact >= 1 and planner_validation.exact.proven
    assert list(table.index) == [
        EXACT,
        "nsga2-improved",
        "nsga2-benchmark",
        "alns-improved",
        "alns-benchmark",
    ]
    for label, run in planner_validation.runs.items():
        if run.distinct < 12:
            continue  # the search did not visit every scenario: no claim
        assert table.loc[label, "exact_found"] == n_exact
        assert table.loc[label, "HV_ratio"] == pytest.approx(1.0)
        assert table.loc[label, "C(H,E)"] == table.loc[label, "C(E,H)"] == 1.0
    assert any(run.distinct == 12 for run in planner_validation.runs.values())


def test_validation_files(planner_validation, tmp_path: Path) -> None:
    """validation.csv is the table; fronts.csv holds every front; the picture is written."""
    files = planner_validation.write(tmp_path)
    assert {p.name for p in files} == {
        "validation.csv",
        "route_gaps.csv",
        "fronts.csv",
        "fronts.png",
    }
    table = pd.read_csv(tmp_path / "validation.csv")
    assert list(table["front"]) == list(planner_validation.table["front"])
    fronts = pd.read_csv(tmp_path / "fronts.csv")
    expected = fronts_frame(planner_validation)
    assert list(fronts["front"]) == list(expected["front"])
    assert list(fronts["key"]) == list(expected["key"])
    assert np.array_equal(fronts[G].to_numpy(float), expected[G].to_numpy(float))
    exact = fronts[fronts["front"] == EXACT][G].to_numpy(float)
    assert np.array_equal(exact, planner_validation.exact.points)
    assert (tmp_path / "fronts.png").stat().st_size > 1000


def test_empty_exact_front_is_a_clear_error(tiny: Instance) -> None:
    """If every solve fails, the user learns why instead of getting a KeyError."""
    with pytest.raises(MatecError, match="exact front of tiny-6x6-3t-2a is empty.*no solver here"):
        validate_heuristics(tiny, budget="5evals", evaluate=failing_solve)


def test_cli_validate_rejects_unknown_algorithms(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """A bad --algorithm is a usage error (exit 2) naming it, before anything is written (it
    was refused after the output folder and the store were made)."""
    out = tmp_path / "out"
    argv = ["validate", "instances/tiny-6x6-3t-2a.json", "--algorithm", "nsga3"]
    with pytest.raises(SystemExit) as exited:
        main([*argv, "--store", str(tmp_path / "s.sqlite"), "--out", str(out)])
    err = capsys.readouterr().err
    assert exited.value.code == 2 and "argument --algorithm" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


# ----- teaching: switch the swap constraint off, the validator catches it ------------------------
def load_swap_demo():
    """models/swap_demo.py as a module (it is a script, not part of the package)."""
    import importlib.util
    import sys

    path = Path(__file__).resolve().parents[1] / "models" / "swap_demo.py"
    spec = importlib.util.spec_from_file_location("swap_demo", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("swap_demo", module)  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


@pytest.mark.solver
@pytest.mark.parametrize(
    ("formulation", "constraint"), [("staged", "swap"), ("paper", "eq18_swap")]
)
def test_without_the_swap_constraint_the_agvs_pass_through_each_other(
    formulation: str, constraint: str
) -> None:
    """With every constraint the optimum is valid; with the swap constraint deactivated the
    MILP saves time by letting the AGVs cross head-on, and the validator reports exactly that."""
    demo = load_swap_demo()
    instance = load_instance(demo.INSTANCE)
    scenario = Scenario.from_key(instance, demo.SCENARIO)
    full = demo.solve_without(instance, scenario, formulation=formulation)
    cut = demo.solve_without(instance, scenario, [constraint], formulation=formulation)
    assert full.report.ok, full.report.summary()
    assert cut.report.kinds() == {"swap_conflict"}, cut.report.summary()
    assert cut.report.objectives.G1 < full.report.objectives.G1
    (violation,) = cut.report.violations
    a1, a2 = cut.schedule.route("A1"), cut.schedule.route("A2")
    t = violation.t
    assert (a1.positions[t], a1.positions[t + 1]) == (a2.positions[t + 1], a2.positions[t])


@pytest.mark.solver
def test_walkthrough_names_only_constraints_that_exist() -> None:
    """Every `eqNN_...` name models/walkthrough.md cites is a constraint of the paper model
    (fixed-scenario or assignment-free mode), and its staged names exist in the staged model."""
    import re

    import pyomo.environ as pyo

    from matec.milp.formulation import get_builder

    root = Path(__file__).resolve().parents[1]
    text = (root / "models" / "walkthrough.md").read_text(encoding="utf-8")
    cited = set(re.findall(r"`(eq\d+[a-z]?_[a-z_]+)`", text))
    assert len(cited) >= 20
    instance = load_instance(root / "models" / "swap-demo-9x3.json")
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    names = set()
    for mode in (scenario, None):
        model = get_builder("paper")(instance, mode, 31).model
        names |= {c.name for c in model.component_objects(pyo.Constraint)}
    assert cited <= names, sorted(cited - names)
    staged = get_builder("staged")(instance, scenario, 31).model
    assert {c.name for c in staged.component_objects(pyo.Constraint)} >= {"flow", "vertex", "swap"}


@pytest.mark.solver
def test_cli_validate_with_the_milp_on_the_tiny_case(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`matec validate` end to end with the real MILP: the table names all six heuristics, the
    planner is never better than the MILP's G1 optimum, and a second run loads every MILP solve
    from the results store instead of solving again."""
    args = [
        "validate",
        "instances/tiny-6x6-3t-2a.json",
        "--budget",
        "12evals",
        "--seed",
        "3",
        "--store",
        str(tmp_path / "store.sqlite"),
        "--out",
        str(tmp_path / "v"),
        "--no-picture",
        "--objective",
        "lex",
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    for algorithm in ("nsga2", "alns"):
        for variant in VALIDATED_VARIANTS:
            assert f"{algorithm}-{variant}" in out
    assert "exact front proven" in out and "WARNING" not in out
    gaps = pd.read_csv(tmp_path / "v" / "route_gaps.csv")
    assert len(gaps) and (gaps["milp_status"] == "optimal").all()
    assert (gaps["gap_G1"] >= 0).all() and not gaps["planner_better_G1"].any()
    table = pd.read_csv(tmp_path / "v" / "validation.csv").set_index("front")
    assert (table.loc[table.index != EXACT, "HV_ratio"] > 0).all()
    assert main(args) == 0
    assert ": exact front (lex)" in (second := capsys.readouterr().out)
    assert " 0 new MILP solves" in second


@pytest.mark.solver
def test_walkthrough_shows_what_the_swap_demo_and_the_planner_print(tmp_path, capsys) -> None:
    """models/walkthrough.md quotes the swap demo's violation line and the planner's A3 figures
    as the commands print them today."""
    from matec.cli import main

    text = (Path(__file__).resolve().parents[1] / "models" / "walkthrough.md").read_text()
    demo = load_swap_demo()
    assert demo.main(["--without", "swap", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out.splitlines()
    conflict = next(line for line in printed if line.startswith("[swap_conflict]"))
    assert conflict in text
    cells = conflict.split("swap cells ")[1]  # "[3, 1] <-> [4, 1]" -> edge (3,1)-(4,1)
    first, second = (c.strip("[] ").replace(" ", "") for c in cells.split("<->"))
    assert f"edge ({first})-({second})" in text
    assert (
        main(["plan", "instances/paper-10x10-5t-3a.json", "--scenario", "A1:K1,K2|A2:K3|A3:K4,K5"])
        == 0
    )
    plan_out = capsys.readouterr().out
    assert "recomputed G1=202  G2=82" in plan_out and "conflicts 0" in plan_out
    a3 = next(line.split() for line in plan_out.splitlines() if line.startswith("A3 "))
    assert a3[3] == "10"  # wasted_time_s
    assert "G1 = 202 s and G2 = 82 s" in text and "A3 with 10 s of `wasted_time_s`" in text


def test_cli_validate_exits_3_when_the_exact_front_is_unproven(
    monkeypatch, tmp_path, capsys
) -> None:
    """The comparison is printed and written, but an unproven reference front gives exit 3."""
    from types import SimpleNamespace

    import matec.validate as module
    from matec.cli import main

    fake = SimpleNamespace(
        exact=SimpleNamespace(proven=False),
        summary=lambda: "table",
        write=lambda out, picture: [Path(out) / "validation.csv"],
    )
    monkeypatch.setattr(module, "validate_heuristics", lambda *a, **k: fake)
    code = main(
        [
            "validate",
            "instances/tiny-6x6-3t-2a.json",
            "--out",
            str(tmp_path / "v"),
            "--store",
            str(tmp_path / "s.sqlite"),
        ]
    )
    assert code == 3 and "exact front is not proven" in capsys.readouterr().out


def test_cli_validate_keeps_its_store_inside_the_chosen_out_folder(
    monkeypatch, tmp_path, capsys
) -> None:
    """With --out DIR and no --store, the results store is DIR/results.sqlite: nothing is written
    under the current folder's out/ (it was, before)."""
    from types import SimpleNamespace

    import matec.validate as module

    instance = Path("instances/tiny-6x6-3t-2a.json").resolve()
    seen: dict[str, object] = {}

    def fake(*args, store, **kwargs):
        seen["store"] = store
        return SimpleNamespace(
            exact=SimpleNamespace(proven=True),
            summary=lambda: "table",
            write=lambda out, picture: [Path(out) / "validation.csv"],
        )

    monkeypatch.setattr(module, "validate_heuristics", fake)
    monkeypatch.chdir(tmp_path)
    assert main(["validate", str(instance), "--out", str(tmp_path / "v")]) == 0
    assert f"(store: {tmp_path / 'v' / 'results.sqlite'})" in capsys.readouterr().out
    assert (tmp_path / "v" / "results.sqlite").exists() and not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "option",
    [
        ["--objective", "lex"],
        ["--per-scenario-front"],
        ["--time-limit", "5"],
        ["--workers", "2"],
        ["--store", "s.sqlite"],
        ["--fresh"],
    ],
)
def test_exact_front_options_against_the_bounds_are_refused(option, tmp_path, capsys):
    """Against the bound set no exact front is solved, so an exact-front option given by the user
    would be ignored: it is refused in one line naming it, before any work or folder."""
    out = tmp_path / "v"
    argv = [
        "validate",
        "instances/tiny-6x6-3t-2a.json",
        "--against",
        "bounds",
        "--out",
        str(out),
        *option,
    ]
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 1 and err.startswith(f"matec: error: {option[0]}: "), err
    assert "--bound-time-limit" in err and err.count("\n") == 1
    assert not out.exists()


def test_the_bounds_chosen_by_the_user_are_not_called_necessary(tmp_path, capsys):
    """The 12-scenario tiny instance validated --against bounds says it was asked for (it said
    "too large for the exact front")."""
    argv = ["validate", "instances/tiny-6x6-3t-2a.json", "--against", "bounds"]
    argv += ["--algorithm", "nsga2", "--variant", "improved", "--budget", "10evals"]
    assert main([*argv, "--out", str(tmp_path / "v"), "--no-picture"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("tiny-6x6-3t-2a: --against bounds; heuristic fronts against the lower")
    assert "too large" not in first
