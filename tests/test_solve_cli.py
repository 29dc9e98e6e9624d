"""``matec solve``: files, validated schedules, methods agreeing, Ctrl-C and resume (real MILP)."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from matec.cli import main
from matec.instance import load_instance
from matec.schedule import load_schedule
from matec.validator import validate_schedule

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "instances" / "tiny-6x6-3t-2a.json"
REFERENCE = ROOT / "instances" / "paper-10x10-5t-3a.json"
G = ["G1", "G2", "G3", "G4"]

pytestmark = pytest.mark.solver


def front_vectors(out: Path) -> set[tuple[float, ...]]:
    """The distinct objective vectors of a run's front.csv."""
    front = pd.read_csv(out / "front.csv")
    return {tuple(float(v) for v in row) for row in front[G].itertuples(index=False)}


def assert_front_files_valid(out: Path, instance_path: Path) -> pd.DataFrame:
    """Every front point's schedule file passes the validator and matches its row."""
    instance = load_instance(instance_path)
    front = pd.read_csv(out / "front.csv")
    assert len(front) > 0
    for row in front.itertuples(index=False):
        schedule = load_schedule(out / row.schedule)
        report = validate_schedule(schedule, instance)
        assert report.ok, report.summary()
        assert report.objectives.as_tuple() == (row.G1, row.G2, row.G3, row.G4)
        key = "|".join(f"{r.id}:{','.join(r.tasks) or '-'}" for r in schedule.agvs)
        assert key == row.key  # the schedule serves that scenario
    return front


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    """One Algorithm 1 run of the tiny instance with the scenarios' lexicographic optima, in
    process (shared by several tests)."""
    out = tmp_path_factory.mktemp("tiny")
    args = ["solve", str(TINY), "--out", str(out), "--workers", "0", "--objective", "lex"]
    assert main(args) == 0
    return out


def test_default_is_the_whole_problem_front(tmp_path):
    """Without --objective, `matec solve` answers with the exact front of the whole problem
    (each scenario's own front; `--per-scenario-front` is the same); `--objective lex` is the
    non-dominated set of the scenarios' lexicographic optima, never dominating it."""
    from matec.cli import build_parser

    parser = build_parser()
    assert parser.parse_args(["solve", str(TINY)]).objective == "front"
    assert parser.parse_args(["validate", str(TINY)]).objective == "front"
    assert parser.parse_args(["solve", str(TINY), "--objective", "lex"]).objective == "lex"
    out = tmp_path / "front"
    assert main(["solve", str(TINY), "--out", str(out), "--workers", "0", "--no-picture"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mode"] == "front" and summary["exact"]
    front = assert_front_files_valid(out, TINY)
    lex_out = tmp_path / "lex"
    args = ["solve", str(TINY), "--out", str(lex_out), "--workers", "0", "--no-picture"]
    assert main([*args, "--objective", "lex"]) == 0
    assert json.loads((lex_out / "summary.json").read_text())["mode"] == "lex"
    lex = assert_front_files_valid(lex_out, TINY)
    points = front[G].to_numpy()
    for row in lex[G].to_numpy():  # every lex point is weakly dominated by a front point
        assert ((points <= row).all(axis=1)).any()


def test_tiny_run_writes_every_file(tiny_run, capsys):
    """front.csv, all_scenarios.csv, points.csv, summary.json, front.png and one schedule per
    front point; the counts in summary.json agree with the scenario table."""
    for name in (
        "front.csv",
        "all_scenarios.csv",
        "points.csv",
        "summary.json",
        "front.png",
        "results.sqlite",
    ):
        assert (tiny_run / name).stat().st_size > 0, name
    front = assert_front_files_valid(tiny_run, TINY)
    table = pd.read_csv(tiny_run / "all_scenarios.csv")
    summary = json.loads((tiny_run / "summary.json").read_text())
    counts = summary["counts"]
    assert len(table) == counts["scenarios"] == 12
    assert table["in_P_init"].sum() == counts["p_init"] >= 1
    solved_count = counts["p_init"] + counts["c_add"]
    assert table["solved"].sum() == counts["candidates_solved"] == solved_count
    assert table["on_front"].sum() == len(front) == counts["front_points"]
    assert summary["exact"] and set(front["status"]) == {"optimal"}
    # each solved scenario's point is at least its lower bound, objective by objective
    solved = table[table["solved"]]
    for g in G:
        assert (solved[g] >= solved[f"LB_{g}"]).all()


def test_mdtsp_bounds_give_the_same_front(tiny_run, tmp_path, capsys):
    """--relaxation mdtsp: the report names the bounds and the front equals the default
    (capacity) run's. (The solve counts differ either way: tighter bounds make P_init smaller,
    so Algorithm 1's first stage can screen out less — 8 solves vs 4 on tiny.)"""
    out = tmp_path / "mdtsp"
    assert (
        main(
            [
                "solve",
                str(TINY),
                "--out",
                str(out),
                "--workers",
                "0",
                "--relaxation",
                "mdtsp",
                "--store",
                str(tiny_run / "results.sqlite"),
            ]
        )
        == 0
    )
    assert "12 scenarios with mdtsp lower bounds" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    default = json.loads((tiny_run / "summary.json").read_text())
    assert (summary["relaxation"], default["relaxation"]) == ("mdtsp", "capacity")
    vectors = {tuple(r) for r in pd.read_csv(out / "front.csv")[G].to_numpy()}
    assert vectors == {tuple(r) for r in pd.read_csv(tiny_run / "front.csv")[G].to_numpy()}
    assert summary["counts"]["p_init"] > default["counts"]["p_init"]


@pytest.mark.timeout(900)
def test_front_is_the_nondominated_set_of_all_scenarios(tiny_run):
    """Solving every one of the 12 scenarios (in process) gives no vector the front lacks."""
    from matec.pareto import nondominated_mask
    from matec.refine.algorithm import bound_table
    from matec.refine.evaluation import milp_evaluate
    from matec.refine.store import ResultStore, config_of

    instance = load_instance(TINY)
    points = []
    with ResultStore(tiny_run / "results.sqlite") as store:
        from matec.milp.formulation import SolverSettings

        config = config_of("lex", SolverSettings(), "matec.refine.evaluation.milp_evaluate")
        stored = store.get_many(instance.content_hash, config)
        for key in bound_table(instance)["key"]:
            evaluation = stored.get(key) or milp_evaluate(instance, key, "lex", SolverSettings())
            points += [p.objectives.as_tuple() for p in evaluation.points]
    matrix = pd.DataFrame(points).to_numpy(float)
    every = {tuple(p) for p in matrix[nondominated_mask(matrix)]}
    assert every == front_vectors(tiny_run)


def test_prune_gives_the_same_front_as_algorithm1(tiny_run, tmp_path):
    """Bound-and-prune with two worker processes, from scratch, finds Algorithm 1's front with
    no more solves than scenarios and prints the same table."""
    code = main(
        [
            "solve",
            str(TINY),
            "--out",
            str(tmp_path),
            "--workers",
            "2",
            "--method",
            "prune",
            "--no-picture",
        ]
    )
    assert code == 0
    assert front_vectors(tmp_path) == front_vectors(tiny_run)
    assert_front_files_valid(tmp_path, TINY)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["counts"]["reused"] == 0
    assert summary["counts"]["pruned"] + summary["counts"]["candidates_solved"] == 12


def test_second_run_resumes_from_the_store(tiny_run, tmp_path, capsys):
    """Running the same command again solves nothing new; --fresh solves everything again."""
    out = tmp_path / "again"
    out.mkdir()
    (out / "results.sqlite").write_bytes((tiny_run / "results.sqlite").read_bytes())
    assert main(["solve", str(TINY), "--out", str(out), "--workers", "0", "--no-picture"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"]["new_solves"] == 0
    assert summary["counts"]["reused"] == summary["counts"]["candidates_solved"]
    assert front_vectors(out) == front_vectors(tiny_run)
    assert "MILP solves this run" in capsys.readouterr().out


def test_ctrl_c_stops_cleanly_and_the_rerun_completes(tiny_run, tmp_path):
    """SIGINT after the first stored solve: exit 130, a message naming the store; the rerun
    reuses the stored solves and ends with the same front. The run is the tiny case's slowest
    (every scenario's lexicographic optimum under the MDTSP bounds, about 2 s of solves): the
    default front took 0.6 s, and the signal sometimes came after its last solve."""
    out = tmp_path / "interrupted"
    store = out / "results.sqlite"
    slow = ["--objective", "lex", "--method", "algorithm1", "--relaxation", "mdtsp"]
    command = [
        sys.executable,
        "-m",
        "matec.cli",
        "solve",
        str(TINY),
        "--out",
        str(out),
        "--workers",
        "1",
        "--fresh",
        "--no-picture",
        *slow,
    ]
    child = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        # Ctrl-C as in a shell: a child inherits an ignored SIGINT (a pytest-xdist worker's),
        # and Python then never raises KeyboardInterrupt in it
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 120
    stored = 0
    while time.monotonic() < deadline and child.poll() is None and stored == 0:
        time.sleep(0.05)
        if store.exists():
            with sqlite3.connect(store) as db:
                try:
                    stored = db.execute("SELECT COUNT(*) FROM solves").fetchone()[0]
                except sqlite3.OperationalError:
                    stored = 0
    assert child.poll() is None, "the run finished before it could be interrupted"
    os.kill(child.pid, signal.SIGINT)
    _, err = child.communicate(timeout=60)
    assert child.returncode == 130, err[-2000:]
    assert "interrupted" in err and str(store) in err
    with sqlite3.connect(store) as db:
        kept = db.execute("SELECT COUNT(*) FROM solves").fetchone()[0]
    assert kept >= 1
    rerun = ["solve", str(TINY), "--out", str(out), "--workers", "0", "--no-picture", *slow]
    assert main(rerun) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"]["reused"] >= 1
    assert (
        summary["counts"]["new_solves"] + summary["counts"]["reused"]
        == summary["counts"]["candidates_solved"]
    )
    assert front_vectors(out) == front_vectors(tiny_run)  # on tiny, lex front = whole front


def test_bad_scheduler_gives_one_line(capsys, tmp_path):
    """A scheduler that cannot be reached exits 1 with one line naming the option."""
    assert main(["solve", str(TINY), "--out", str(tmp_path), "--scheduler", "bogus://x"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--scheduler" in err


@pytest.mark.parametrize(
    "argv, field",
    [
        (["--workers", "-1"], "--workers"),
        (["--time-limit", "0"], "--time-limit"),
        (["--time-limit", "nan"], "--time-limit"),
    ],
)
def test_bad_numbers_are_usage_errors(argv, field, capsys, tmp_path):
    """Out-of-range numbers are refused by the parser (exit 2) naming the option."""
    with pytest.raises(SystemExit) as exc:
        main(["solve", str(TINY), "--out", str(tmp_path), *argv])
    assert exc.value.code == 2 and field in capsys.readouterr().err


def test_missing_instance_file(capsys, tmp_path):
    """A missing instance file is a one-line error."""
    assert main(["solve", str(tmp_path / "nope.json")]) == 1
    assert "nope.json" in capsys.readouterr().err


@pytest.mark.timeout(2400)  # about 80 lexicographic MILP solves, twice the fronts' work
def test_reference_case_readme_command(tmp_path, capsys):
    """The README's command on the 10x10 case: prints the counts beside the paper's and the front;
    every front schedule is valid; Algorithm 1 (reusing the prune run's store, so it only solves
    what prune skipped) finds the same front and needs at least as many solves."""
    out = tmp_path / "ref"
    assert (
        main(["solve", str(REFERENCE), "--out", str(out), "--method", "prune", "--workers", "2"])
        == 0
    )
    printed = capsys.readouterr().out
    assert "paper (its own 10x10 layout)" in printed and "|P_init|" in printed
    assert_front_files_valid(out, REFERENCE)
    pruned = json.loads((out / "summary.json").read_text())
    assert pruned["counts"]["scenarios"] == 720
    again = tmp_path / "ref-a1"
    again.mkdir()
    (again / "results.sqlite").write_bytes((out / "results.sqlite").read_bytes())
    assert (
        main(["solve", str(REFERENCE), "--out", str(again), "--workers", "2", "--no-picture"]) == 0
    )
    algorithm1 = json.loads((again / "summary.json").read_text())
    assert front_vectors(again) == front_vectors(out)
    assert algorithm1["counts"]["candidates_solved"] >= pruned["counts"]["candidates_solved"]
    assert_front_files_valid(again, REFERENCE)


def test_unproven_front_exits_3(tmp_path, capsys):
    """A front stopped by its time budget is written but not proven: exit code 3, said so."""
    from matec.errors import ExitCode

    code = main(
        [
            "solve",
            str(TINY),
            "--method",
            "bnb",
            "--workers",
            "0",
            "--out",
            str(tmp_path),
            "--no-picture",
            "--time-budget",
            "1e-9",
        ]
    )
    assert code == ExitCode.UNPROVEN == 3
    assert "exit code 3" in capsys.readouterr().out
    assert json.loads((tmp_path / "summary.json").read_text())["exact"] is False


def test_the_report_names_the_files_it_wrote_and_an_unknown_gap_plainly(tmp_path, capsys):
    """The "wrote" line lists the files in the folder (it used to list front-*.json and say
    "5 files" beside six names when none was written); a budget that found no point says so
    without the sentence about the gap's factor; 1.9e+46 scenarios are not 47 digits; one
    distinct vector is singular."""
    out = tmp_path / "budget"
    argv = ["solve", str(TINY), "--method", "bnb", "--workers", "0", "--out", str(out)]
    assert main([*argv, "--no-picture", "--time-budget", "1e-9"]) == 3
    text = capsys.readouterr().out
    written = sorted(p.name for p in out.iterdir() if p.suffix in (".csv", ".json", ".png"))
    written.remove(".matec-outputs.json")
    assert f"wrote {len(written)} files to {out}/: {', '.join(written)}" in text
    assert "front-" not in text and "gap unknown: no point found" in text
    assert "within a factor" not in text
    assert main([*argv, "--no-picture"]) == 0
    text = capsys.readouterr().out
    assert "front-1.json, front-2.json" in text and "2 distinct vectors" in text
    big = ROOT / "instances" / "paper-21x47-36t-5a.json"
    argv = ["solve", str(big), "--method", "bnb", "--workers", "0", "--out", str(tmp_path / "b")]
    assert main([*argv, "--no-picture", "--time-budget", "1e-9"]) == 3
    text = capsys.readouterr().out
    assert "1.9e+46" in text and "19477570590719227746624451105177731072000000000" not in text
    assert "19,477,570" not in text
