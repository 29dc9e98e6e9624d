"""scripts/bench_assignment.py --resume: the rows already in --out are kept and only the missing
(instance, seed, run) are made, so the many-seed table can be accumulated over sessions."""

from __future__ import annotations

import sys

import pandas as pd
import pytest

from conftest import INSTANCES
from script_support import load_script

TINY = str(INSTANCES / "tiny-6x6-3t-2a.json")


def _bench(monkeypatch, out, *arguments: str) -> list[tuple[int, tuple[str, ...]]]:
    """Run the script's main with ``arguments`` (relaxation evaluator, no bounds); the (seed,
    runs) of every run_seed call it made."""
    bench = load_script("bench_assignment")
    calls: list[tuple[int, tuple[str, ...]]] = []
    real = bench.run_seed

    def recording(instance, labels, budget, seed, evaluator, quiet):
        calls.append((seed, tuple(labels)))
        return real(instance, labels, budget, seed, evaluator, quiet)

    monkeypatch.setattr(bench, "run_seed", recording)
    argv = ["bench_assignment.py", "--instances", TINY, "--evaluator", "relaxation"]
    argv += ["--no-bounds", "--budget", "12evals", "--quiet", "--out", str(out), *arguments]
    monkeypatch.setattr(sys, "argv", argv)
    bench.main()
    return calls


def test_resume_makes_only_the_missing_runs_and_keeps_the_rest(tmp_path, monkeypatch) -> None:
    """A first session runs two variants on seed 1; the resumed one asked for three variants on
    seeds 1 and 2 makes only ALNS_imp on seed 1 and all three on seed 2, keeps the first rows
    as they were, and recomputes seed 1's coverage from the stored fronts; a third finds
    nothing to do. Without --resume the folder's rows are replaced."""
    out = tmp_path / "bench"
    pair = ["NSGA-II_hybrid", "NSGA-II_imp"]
    assert _bench(monkeypatch, out, "--runs", *pair, "--seeds", "1") == [(1, tuple(pair))]
    first = pd.read_csv(out / "bench-runs.csv")
    first_cov = pd.read_csv(out / "bench-coverage.csv")
    assert len(first) == 2 and len(first_cov) == 1

    three = [*pair, "ALNS_imp"]
    calls = _bench(monkeypatch, out, "--runs", *three, "--seeds", "1", "2", "--resume")
    assert calls == [(1, ("ALNS_imp",)), (2, tuple(three))]
    runs = pd.read_csv(out / "bench-runs.csv")
    assert len(runs) == 6 and not runs.duplicated(["instance", "seed", "run"]).any()
    kept = runs[(runs["seed"] == 1) & runs["run"].isin(pair)].reset_index(drop=True)
    columns = ["run", "points", "best_G1", "best_G2", "evaluations"]
    pd.testing.assert_frame_equal(kept[columns], first[columns])
    cov = pd.read_csv(out / "bench-coverage.csv")
    assert len(cov) == 2  # NSGA-II hybrid vs imp on both seeds (ALNS has no hybrid run here)
    again = cov[cov["seed"] == 1].reset_index(drop=True)
    pd.testing.assert_frame_equal(again, first_cov)
    fronts = pd.read_csv(out / "bench-fronts.csv")
    sizes = fronts.groupby(["seed", "run"]).size()
    assert sizes.to_dict() == runs.set_index(["seed", "run"])["points"].to_dict()

    assert _bench(monkeypatch, out, "--runs", *three, "--seeds", "1", "2", "--resume") == []
    assert len(pd.read_csv(out / "bench-runs.csv")) == 6

    assert _bench(monkeypatch, out, "--runs", "NSGA-II_imp", "--seeds", "1") == [
        (1, ("NSGA-II_imp",))
    ]
    assert len(pd.read_csv(out / "bench-runs.csv")) == 1


def test_resume_needs_out(monkeypatch, capsys) -> None:
    """--resume without --out is a usage error naming both options."""
    bench = load_script("bench_assignment")
    monkeypatch.setattr(sys, "argv", ["bench_assignment.py", "--resume", "--instances", TINY])
    with pytest.raises(SystemExit) as stopped:
        bench.main()
    assert stopped.value.code == 2 and "--resume needs --out" in capsys.readouterr().err


RUNS_HEADER = "run,seed,instance,T,V,best_G1,best_G2,gap_G1,gap_G2\n"


def _report(monkeypatch, *paths) -> None:
    bench = load_script("bench_assignment")
    monkeypatch.setattr(sys, "argv", ["bench_assignment.py", "--report", *map(str, paths)])
    bench.main()


@pytest.mark.parametrize(
    ("name", "rows", "says"),
    [
        (
            "x_runs.csv",
            "NSGA-II_hybrid,1,x,36,5,abc,1,0.1,0.1\n",
            "column 'best_G1' holds 'abc' (row 1), not a number",
        ),
        ("x_runs.csv", "NSGA-II_imp,1,x,36,5,1,1,0.1,0.1\n", "no rows of a hybrid run"),
        ("x.csv", "NSGA-II_hybrid,1,x,36,5,1,1,0.1,0.1\n", "has no 'runs' in its name"),
    ],
    ids=["a value that is no number", "no hybrid run", "no coverage file beside it"],
)
def test_report_of_a_tampered_table_names_the_problem(
    tmp_path, monkeypatch, name: str, rows: str, says: str
) -> None:
    """--report used to end in a TypeError traceback on a value that is no number, print
    nothing and exit 0 without a hybrid run, and read the runs file itself as its coverage file
    (then "no column 'hybrid'") when its name has no 'runs'."""
    from matec.errors import MatecInputError

    runs = tmp_path / name
    runs.write_text(RUNS_HEADER + rows)
    (tmp_path / "x_coverage.csv").write_text("")
    with pytest.raises(MatecInputError) as refused:
        _report(monkeypatch, runs)
    assert refused.value.field == "--report" and says in refused.value.reason


def test_exact_check_append_refuses_a_bad_table_before_any_front(tmp_path, monkeypatch) -> None:
    """--append's bench-exact.csv is read before the exact fronts (it was read after them: a
    KeyError traceback, the fronts' rows lost)."""
    from matec.errors import MatecInputError

    bench = load_script("bench_assignment")
    solved = []
    monkeypatch.setattr("matec.validate.exact_front", lambda *a, **k: solved.append(a))
    (tmp_path / "bench-exact.csv").write_text("zzz\n1\n")
    argv = ["bench_assignment.py", "--exact-check", "--subsets", "reference", "--append"]
    monkeypatch.setattr(sys, "argv", [*argv, "--out", str(tmp_path)])
    with pytest.raises(MatecInputError, match="no column 'instance'"):
        bench.main()
    assert solved == [] and (tmp_path / "bench-exact.csv").read_text() == "zzz\n1\n"


def test_resume_refuses_runs_under_another_budget_or_evaluator(tmp_path, monkeypatch) -> None:
    """The rows record their budget and evaluator; resuming with another one is refused before
    any run (it added rows of another budget to the same medians)."""
    from matec.errors import MatecInputError

    out = tmp_path / "bench"
    assert _bench(monkeypatch, out, "--runs", "NSGA-II_imp", "--seeds", "1") == [
        (1, ("NSGA-II_imp",))
    ]
    runs = pd.read_csv(out / "bench-runs.csv")
    assert runs[["budget", "evaluator"]].values.tolist() == [["12evals", "relaxation"]]
    before = (out / "bench-runs.csv").read_text()
    calls: list = []
    with pytest.raises(MatecInputError, match="--budget.*made with budget 12evals, not 13evals"):
        calls = _bench(
            monkeypatch,
            out,
            "--runs",
            "NSGA-II_imp",
            "--seeds",
            "2",
            "--resume",
            "--budget",
            "13evals",
        )
    assert calls == [] and (out / "bench-runs.csv").read_text() == before
    assert _bench(monkeypatch, out, "--runs", "NSGA-II_imp", "--seeds", "2", "--resume") == [
        (2, ("NSGA-II_imp",))
    ]
