"""The experiments (matec.experiments): protocol, archive history, statistics, runner (local pool
and Dask), and the doc's tables regenerated from the committed result files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from matec.assign import make_evaluator, run_alns, run_nsga2
from matec.assign.chromosome import Chromosome, crossover
from matec.assign.evaluators import PlannerEvaluator
from matec.assign.variants import CountCrossover
from matec.errors import MatecInputError
from matec.experiments import report
from matec.experiments.analysis import Results
from matec.experiments.command import main
from matec.experiments.protocol import (
    PAPER_ARMS,
    PROTOCOLS,
    Arm,
    ExperimentSet,
    Protocol,
    ProtocolName,
)
from matec.experiments.recording import RecordingEvaluator
from matec.experiments.runner import execute, read_table
from matec.experiments.statistics import Verdict, holm, kruskal, paired, pairwise
from matec.experiments.tasks import (
    plan_scenario,
    priority_scenarios,
    protocol_tasks,
    random_scenario,
)
from matec.instance import load_instance
from matec.objectives import OBJECTIVE_NAMES
from matec.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results" / "reduced"
DOC = ROOT / "docs" / "experiments.md"
G = list(OBJECTIVE_NAMES)
SMALL = "small-10x10-5t-3a"

TINY = Protocol(
    name="tiny",
    description="the tests' protocol",
    sets=(SMALL,),
    arms=(*PAPER_ARMS, Arm.NSGA2_NO_ARC),
    combinations=1,
    seeds=3,
    checkpoints=(4, 8),
    priority_sets=(SMALL,),
    priority_combinations=1,
    priority_scenarios=3,
    bounds=False,
)


def comparable(folder: Path, table: str) -> pd.DataFrame:
    """A table without its timings, in a fixed row order."""
    frame = read_table(folder, table).drop(columns=["seconds"])
    return frame.sort_values(list(frame.columns)).reset_index(drop=True)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny protocol run in this process."""
    out = tmp_path_factory.mktemp("tiny")
    assert execute(TINY, out, workers=1, progress=False) == 1 * 3 * 5 + 1
    return out


# --- protocol --------------------------------------------------------------------------------


def test_combination_one_is_the_shipped_file() -> None:
    """Combination 1 of a paper set is the instance file; combination 2 is another task draw."""
    experiment_set = ExperimentSet.parse("paper-21x47-72t-8a")
    shipped = load_instance(ROOT / "instances" / "paper-21x47-72t-8a.json")
    first, second = experiment_set.instance(1), experiment_set.instance(2)
    assert first.tasks == shipped.tasks and first.agvs == shipped.agvs
    assert first.grid == shipped.grid and first.parameters == shipped.parameters
    assert second.tasks != shipped.tasks and len(second.tasks) == 72


def test_protocols_are_checked() -> None:
    """Bad names and budgets are refused naming the field; the named protocols are consistent."""
    with pytest.raises(MatecInputError, match="set"):
        ExperimentSet.parse("paper-36t-5a")
    with pytest.raises(MatecInputError, match="checkpoints"):
        Protocol(**{**TINY.to_dict(), "checkpoints": (8, 4)})
    with pytest.raises(MatecInputError, match="seeds"):
        Protocol(**{**TINY.to_dict(), "seeds": 0})
    reduced = PROTOCOLS["reduced"]
    assert reduced.combinations * reduced.seeds >= 10 and reduced.combinations >= 2
    assert set(PAPER_ARMS) <= set(reduced.arms) and Arm.NSGA2_NO_ARC in reduced.arms
    assert Protocol.from_dict(reduced.to_dict()) == reduced


def test_random_scenarios_give_every_agv_a_task() -> None:
    """The priority-rule draws are valid scenarios with no idle AGV, reproducible."""
    instance = ExperimentSet.parse("paper-21x47-36t-5a").instance(1)
    draws = [random_scenario(instance, np.random.default_rng(7)) for _ in range(2)]
    assert draws[0] == draws[1]
    for scenario in draws:
        assert all(len(tasks) >= 1 for tasks in scenario.sequences)
        assert sorted(t for s in scenario.sequences for t in s) == sorted(
            k.id for k in instance.tasks
        )


# --- the archive history and the ARC ablation -------------------------------------------------


@pytest.mark.parametrize("algorithm", ["nsga2", "alns"])
def test_front_at_a_checkpoint_is_the_front_of_that_budget(algorithm: str) -> None:
    """One run to 30 evaluations gives, at 12, exactly the front of a run with budget 12."""
    instance = ExperimentSet.parse(SMALL).instance(2)
    runner = run_nsga2 if algorithm == "nsga2" else run_alns
    recorder = RecordingEvaluator(PlannerEvaluator(instance), checkpoints=(12, 30))
    long = runner(instance, recorder, "30evals", seed=4, variant="improved")
    short = runner(instance, make_evaluator("planner", instance), "12evals", seed=4)
    assert np.array_equal(recorder.front(30), long.points())
    assert np.array_equal(recorder.front(12), short.points())
    assert sorted(recorder.checkpoint_seconds) == [12, 30]
    assert len(recorder.front(1)) == 1


def test_the_record_holds_the_evaluations_of_a_second_evaluator() -> None:
    """A phase that evaluates with its own planner (the hybrid's promoting one, the exact
    polish) spends the same budget: the record counts its evaluations and archives its points,
    so the recorded front after the run is the search's front (the hybrid's history lost these
    once and its rerun differed by 5 points)."""
    from matec.assign.front import Budget, SearchRun

    instance = ExperimentSet.parse(SMALL).instance(2)
    recorder = RecordingEvaluator(PlannerEvaluator(instance), checkpoints=(2,))
    search = SearchRun(instance, recorder, Budget.parse("5evals"))
    agvs = tuple(a.id for a in instance.agvs)
    scenarios = [random_scenario(instance, np.random.default_rng(seed)) for seed in (1, 2)]
    search.evaluate(scenarios[0].sequences)
    second = make_evaluator("planner", instance)
    search.evaluate_with(second, Scenario(agvs, scenarios[1].sequences))
    assert len(search.archive) == 2  # neither point dominates the other
    assert recorder.requests == search.spent == 2
    assert sorted(recorder.checkpoint_seconds) == [2]
    searched = np.array([e.vector() for e in search.archive.items()])
    assert np.array_equal(recorder.front(2), searched[np.lexsort(searched.T[::-1])])


def test_arc_ablation_keeps_the_parents_counts() -> None:
    """INHERIT: same permutations as ARC, the counts of the parent of the PMX segment."""
    mother = Chromosome(("K1", "K2", "K3", "K4", "K5", "K6"), (4, 1, 1))
    father = Chromosome(("K6", "K5", "K4", "K3", "K2", "K1"), (1, 1, 4))
    arc = crossover(mother, father, np.random.default_rng(3))
    kept = crossover(mother, father, np.random.default_rng(3), CountCrossover.INHERIT)
    assert [c.order for c in arc] == [c.order for c in kept]
    assert [c.counts for c in kept] == [mother.counts, father.counts]
    assert [c.counts for c in arc] != [c.counts for c in kept]


# --- statistics -------------------------------------------------------------------------------


def test_holm_adjustment() -> None:
    """Holm's step-down values, in input order (worked by hand)."""
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5]) == [0.5] and holm([0.4, 0.9]) == pytest.approx([0.8, 0.9])


def test_tests_give_directions_and_degenerate_samples_p_one() -> None:
    """Separated samples differ in the right direction; equal samples have p = 1."""
    low, high = np.arange(10.0), np.arange(10.0) + 20
    (forward,) = pairwise({"high": high, "low": low}, [("high", "low")])
    assert forward.p < 0.001 and forward.verdict() is Verdict.HOLDS
    assert forward.verdict(larger_is_better=False) is Verdict.CONTRADICTED
    assert kruskal({"a": [1, 1], "b": [1, 1]}) == (0.0, 1.0)
    assert kruskal({"a": low, "b": high, "c": low})[1] < 0.001
    same = paired([1, 2, 3], [1, 2, 3], ("a", "b"))
    assert same.p == 1.0 and same.verdict() is Verdict.NOT_SHOWN
    better = paired(high, low, ("a", "b"))
    assert better.p < 0.01 and better.effect == 1.0


# --- runner ------------------------------------------------------------------------------------


def test_runner_resumes_and_keeps_its_folder(tiny_run: Path) -> None:
    """Rerun: nothing to do; another protocol: refused; half-written rows: ignored."""
    assert execute(TINY, tiny_run, workers=1, progress=False) == 0
    with pytest.raises(MatecInputError, match="--out"):
        execute(Protocol(**{**TINY.to_dict(), "seeds": 2}), tiny_run, workers=1, progress=False)
    runs = read_table(tiny_run, "runs")
    assert len(runs) == 15 and (runs["evaluations"] == 8).all()
    assert sorted(runs[runs["arm"] == str(Arm.ALNS_IMPROVED)]["seed"]) == [1, 2, 3]
    fronts = pd.read_csv(tiny_run / "fronts.csv")
    orphan = fronts.iloc[:1].assign(task="assign/not-finished")
    orphan.to_csv(tiny_run / "fronts.csv", mode="a", header=False, index=False)
    assert len(read_table(tiny_run, "fronts")) == len(fronts)


#: one arm, one seed, two priority scenarios: a run of about a second
SHORT = Protocol(
    **{**TINY.to_dict(), "arms": (Arm.ALNS_IMPROVED,), "seeds": 1, "priority_scenarios": 2}
)


def test_a_task_interrupted_before_its_record_is_rerun_once(tmp_path: Path) -> None:
    """Rows written, the task's line in tasks.csv not (Ctrl-C between the two): the resumed run
    runs the task again and its rows are there once, not twice."""
    assert execute(SHORT, tmp_path, workers=1, progress=False) == 2
    before = {t: comparable(tmp_path, t) for t in ("runs", "fronts", "checkpoints", "plans")}
    tasks = pd.read_csv(tmp_path / "tasks.csv")
    for lost in tasks["task"]:
        tasks[tasks["task"] != lost].to_csv(tmp_path / "tasks.csv", index=False)
        assert execute(SHORT, tmp_path, workers=1, progress=False) == 1
        for table, rows in before.items():
            pd.testing.assert_frame_equal(comparable(tmp_path, table), rows)
        tasks = pd.read_csv(tmp_path / "tasks.csv")


@pytest.mark.parametrize(
    ("damage", "says"),
    [
        ("protocol.json", "protocol.json"),
        ("protocol.json/", "protocol.json"),
        ("tasks.csv", "tasks.csv"),
    ],
)
def test_a_damaged_result_folder_is_one_clear_error(
    damage: str, says: str, tmp_path: Path, capsys
) -> None:
    """A malformed protocol.json or tasks.csv (or a folder in its place): exit 1, one line naming
    --out and the file, no traceback, nothing run."""
    out = tmp_path / "run"
    out.mkdir()
    if damage.endswith("/"):
        (out / damage).mkdir()
    else:
        if damage == "tasks.csv":
            (out / "protocol.json").write_text(json.dumps(PROTOCOLS["smoke"].to_dict()))
        (out / damage).write_text('{"name": \n"a,b\nc,d,e,f,g\n')
    code = main(["run", "--protocol", "smoke", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("error: --out: ") and says in last, err
    assert not (out / "runs.csv").exists()


@pytest.mark.parametrize("workers", ["0", "-1", "100000", "1000000000000", "two"])
def test_runner_worker_counts_are_checked_by_the_parser(workers: str, tmp_path: Path) -> None:
    """A worker count out of range is a usage error (exit 2) before anything is printed or
    created (1e12 used to be a traceback from the process pool)."""
    with pytest.raises(SystemExit) as exited:
        main(["run", "--protocol", "smoke", "--out", str(tmp_path / "o"), "--workers", workers])
    assert exited.value.code == 2 and not (tmp_path / "o").exists()


def test_report_of_an_unfinished_run_says_so(tiny_run: Path, tmp_path: Path, capsys) -> None:
    """A run stopped half-way: the report is refused in one line that says how far the run got
    and how to resume it (it used to be a traceback from the statistics); nothing is written."""
    import shutil

    half = tmp_path / "half"
    shutil.copytree(tiny_run, half)
    tasks = pd.read_csv(half / "tasks.csv")
    tasks.iloc[:8].to_csv(half / "tasks.csv", index=False)
    doc = tmp_path / "doc.md"
    doc.write_text(f"{report.BEGIN}\n{report.END}\n", encoding="utf-8")
    argv = ["report", "--results", str(half), "--doc", str(doc), "--figures", str(tmp_path / "f")]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: --results: "), err
    assert "8 of 16 tasks" in err and "run --protocol tiny" in err
    assert doc.read_text(encoding="utf-8") == f"{report.BEGIN}\n{report.END}\n"
    assert not (tmp_path / "f").exists()


@pytest.mark.timeout(120, method="thread")  # a hang in C ignores signals
@pytest.mark.parametrize(("table", "value"), [("fronts", "nan"), ("plans", "inf"), ("fronts", "x")])
def test_report_of_a_changed_table_names_the_value(
    table: str, value: str, tiny_run: Path, tmp_path: Path, capsys
) -> None:
    """A G value in fronts.csv or plans.csv that is not a finite number (an edit after the run):
    one line naming the file, the task and the column (a NaN made moocore's hypervolume loop
    for ever: the report never ended); nothing is written."""
    import shutil

    changed = tmp_path / "changed"
    shutil.copytree(tiny_run, changed)
    frame = pd.read_csv(changed / f"{table}.csv", keep_default_na=False)
    frame["G2"] = frame["G2"].astype(object)
    frame.loc[1, "G2"] = value
    frame.to_csv(changed / f"{table}.csv", index=False)
    doc = tmp_path / "doc.md"
    doc.write_text(f"{report.BEGIN}\n{report.END}\n", encoding="utf-8")
    argv = ["report", "--results", str(changed), "--doc", str(doc)]
    assert main([*argv, "--figures", str(tmp_path / "f")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: --results: "), err
    assert f"{table}.csv: G2 of a point of task {frame.loc[1, 'task']} is " in err
    assert "not a finite number" in err
    assert doc.read_text(encoding="utf-8") == f"{report.BEGIN}\n{report.END}\n"


def test_a_failing_task_names_itself_and_crosses_processes() -> None:
    """A task's error comes back as one picklable error naming the task (a pool can send it)."""
    import pickle

    from matec.experiments.runner import TaskFailed, timed_task
    from matec.experiments.tasks import BoundTask

    with pytest.raises(TaskFailed, match=r"task bound/small-10x10-5t-3a/c1 failed: .*time-limit"):
        timed_task(BoundTask(SMALL, 1, -1.0))
    error = TaskFailed("task x failed: reason")
    assert str(pickle.loads(pickle.dumps(error))) == str(error)


def test_dask_local_cluster_gives_the_same_rows(tiny_run: Path, tmp_path: Path) -> None:
    """Every task as a Dask task on worker processes: the rows of the in-process run."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster:
        assert execute(TINY, tmp_path, scheduler=cluster.scheduler_address, progress=False) == 16
    for table in ("runs", "fronts", "checkpoints", "plans"):
        pd.testing.assert_frame_equal(comparable(tmp_path, table), comparable(tiny_run, table))


def test_bad_runner_options_are_one_clear_error(tmp_path: Path, monkeypatch, capsys) -> None:
    """A scheduler address nobody listens on: exit 1, one line naming the option."""
    pytest.importorskip("distributed")
    monkeypatch.setattr("matec.experiments.runner.CONNECT_TIMEOUT", 1)
    code = main(
        ["run", "--protocol", "smoke", "--out", str(tmp_path), "--scheduler", "tcp://127.0.0.1:9"]
    )
    assert code == 1
    assert "--scheduler: no Dask scheduler at tcp://127.0.0.1:9" in capsys.readouterr().err


# --- report --------------------------------------------------------------------------------------


def test_report_writes_figures_and_its_check_catches_an_edit(
    tiny_run: Path, tmp_path: Path
) -> None:
    """The report fills the doc's markers; a changed number makes the check fail."""
    doc = tmp_path / "doc.md"
    doc.write_text(f"# x\n\n{report.BEGIN}\n{report.END}\n\nhand-written tail\n", encoding="utf-8")
    written = report.write_report(tiny_run, doc, tmp_path / "figures")
    assert all(p.exists() and p.stat().st_size > 0 for p in written)
    assert len(written) == 1 + 1 + 2  # the doc, one box plot per set, curves, priority rules
    text = doc.read_text(encoding="utf-8")
    assert text.endswith("hand-written tail\n") and "Kruskal-Wallis" in text
    assert report.check_doc(tiny_run, doc, tmp_path / "figures") == ""
    row = next(line for line in text.splitlines() if line.startswith("| 5 | 3 | 3 |"))
    doc.write_text(text.replace(row, row.replace("±", "+-", 1)), encoding="utf-8")
    assert "+-" in report.check_doc(tiny_run, doc, tmp_path / "figures")


def test_hv_table_is_the_mean_of_the_runs(tiny_run: Path) -> None:
    """The HV of a run is recomputed here from its front rows and the instance's scale."""
    from matec.experiments import analysis
    from matec.metrics import hypervolume

    results = Results.load(tiny_run)
    curves = analysis.hv_curves(results)
    fronts = results.fronts
    ideal, nadir = fronts[G].min().to_numpy(), fronts[G].max().to_numpy()
    task = results.runs["task"].iloc[0]
    final = fronts[(fronts["task"] == task) & (fronts["left"] == 0)][G].to_numpy(float)
    got = curves[(curves["task"] == task) & (curves["evaluations"] == 8)]["HV"].item()
    assert got == pytest.approx(hypervolume(final, ideal, nadir))
    assert (curves.groupby("task")["HV"].apply(lambda s: s.is_monotonic_increasing)).all()


# --- the committed results -------------------------------------------------------------------


def test_doc_tables_regenerate_from_the_committed_results() -> None:
    """docs/experiments.md's generated part is what results/reduced gives, to the character."""
    differences = report.check_doc(RESULTS, DOC, ROOT / "docs" / "figures")
    assert differences == "", (
        "docs/experiments.md differs from the committed results; regenerate with "
        "`scripts/experiments.py report`:\n" + differences[:3000]
    )


def test_committed_values_are_the_planners_validated_values() -> None:
    """Front points and priority plans of the committed files, re-planned and validated here."""
    fronts = read_table(RESULTS, "fronts")
    final = fronts[(fronts["left"] == 0) & fronts["set"].str.contains("36t")]
    for _, row in final.sample(3, random_state=1).iterrows():
        instance = ExperimentSet.parse(row["set"]).instance(int(row["combination"]))
        scenario = Scenario.from_key(instance, row["key"])
        again = plan_scenario(instance, scenario, "energy")
        assert [again[g] for g in G] == pytest.approx([row[g] for g in G])
    plans = read_table(RESULTS, "plans")
    row = plans[plans["set"].str.contains("36t")].iloc[-1]
    instance = ExperimentSet.parse(row["set"]).instance(int(row["combination"]))
    scenario = priority_scenarios(instance, int(row["combination"]), int(row["scenario"]) + 1)[-1]
    rule = {"benchmark": "arrival", "proposed": "energy"}[row["rule"]]
    again = plan_scenario(instance, scenario, rule)
    assert [again[g] for g in G] == pytest.approx([row[g] for g in G])


@pytest.mark.slow
@pytest.mark.parametrize("arm", [Arm.ALNS_BENCHMARK, Arm.NSGA2_HYBRID, Arm.NSGA2_NO_ARC])
def test_a_committed_run_reruns_to_the_same_history(arm: Arm) -> None:
    """One committed task-assignment run, run again: the same archive history, point by point."""
    from matec.experiments.tasks import AssignmentTask, run_assignment

    runs = read_table(RESULTS, "runs")
    first = runs[runs["set"].str.contains("36t") & (runs["arm"] == str(arm))]
    row = first.sort_values(["combination", "seed"]).iloc[0]
    protocol = Results.load(RESULTS).protocol
    task = AssignmentTask(
        row["set"], int(row["combination"]), int(row["seed"]), Arm(row["arm"]), protocol.checkpoints
    )
    again = pd.DataFrame(run_assignment(task)["fronts"]).drop(columns=["seconds"])
    again["key"] = again["key"].replace("", np.nan)  # how an empty cell reads back
    committed = read_table(RESULTS, "fronts")
    committed = committed[committed["task"] == task.id].drop(columns=["seconds"])
    pd.testing.assert_frame_equal(
        again.reset_index(drop=True), committed.reset_index(drop=True), check_dtype=False
    )


def test_the_estimate_reproduces_the_reference_runs_worker_time() -> None:
    """The rates fitted on results/reduced, summed over that protocol's tasks, give back its
    recorded worker seconds within 5 % (a rate per evaluation that ignored the set size, or an
    estimate that left out a kind of task, misses by more)."""
    from matec.experiments.estimate import TaskRates, worker_seconds
    from matec.experiments.tasks import protocol_tasks

    reduced = Results.load(ROOT / "results" / "reduced")
    rates = TaskRates.fit(reduced.runs, reduced.plans, reduced.tasks)
    estimate = worker_seconds(protocol_tasks(reduced.protocol), rates)
    recorded = float(reduced.tasks["seconds"].sum())
    assert abs(estimate - recorded) <= 0.05 * recorded, (estimate, recorded)
    for kind, share in reduced.tasks.groupby("kind")["seconds"].sum().items():
        kinds = {"assignment": "AssignmentTask", "priority": "PriorityTask", "bound": "BoundTask"}
        of_kind = [t for t in protocol_tasks(reduced.protocol) if type(t).__name__ == kinds[kind]]
        assert abs(worker_seconds(of_kind, rates) - share) <= 0.25 * share, kind


@pytest.mark.parametrize(
    "argv", [["--protocol", "paper"], ["--protocol", "hour", "--max-hours", "0.25"]]
)
def test_a_local_run_longer_than_max_hours_is_refused_before_anything_is_written(
    argv: list[str], tmp_path: Path, capsys, monkeypatch
) -> None:
    """The paper's protocol on 2 local workers (about 130 h by the estimate) and the hour
    protocol (about 1 h) under a 0.25 h limit: exit 1, one error line naming --max-hours after
    the estimate, and no output folder (a run that starts fails at once)."""
    from matec.experiments import runner

    def started(*args, **kwargs):
        raise AssertionError("the run started")

    monkeypatch.setattr(runner, "execute", started)
    out = tmp_path / "run"
    code = main(["run", *argv, "--workers", "2", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert lines[-2].startswith("estimate: ") and " h on 2 local worker(s)" in lines[-2], err
    assert lines[-1].startswith("error: --max-hours: the run is estimated at "), err
    assert not out.exists()


def test_a_reference_run_without_finished_tasks_gives_no_estimate(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    """A reference folder whose tasks.csv lists nothing (it is being rerun) has no rates: the
    run says so instead of estimating 0.0 worker hours, and is not refused for it."""
    from matec.experiments import command

    reference = tmp_path / "reference"
    reference.mkdir()
    (reference / "tasks.csv").write_text("task,kind,seconds\n")
    monkeypatch.setattr(command, "REFERENCE", reference)
    args = command._parser().parse_args(["run", "--protocol", "paper", "--max-hours", "1"])
    command.check_estimate(protocol_tasks(PROTOCOLS[ProtocolName.PAPER]), args)
    err = capsys.readouterr().err
    assert "no time estimate" in err and "assignment, priority, bound" in err, err
    assert "0.0 worker hours" not in err


@pytest.mark.parametrize("hours", ["0", "-3", "nan", "inf", "many"])
def test_max_hours_is_checked_by_the_parser(hours: str, tmp_path: Path) -> None:
    """A --max-hours that is not a finite positive number: usage error, nothing created."""
    with pytest.raises(SystemExit) as exited:
        main(["run", "--out", str(tmp_path / "o"), "--max-hours", hours])
    assert exited.value.code == 2 and not (tmp_path / "o").exists()


def test_sigterm_during_a_run_is_an_interrupt(tmp_path: Path, monkeypatch, capsys) -> None:
    """`kill PID` of a run exits 130 with the line that says the finished tasks are kept, as
    Ctrl-C does (SIGTERM ended it without a word: exit -15)."""
    import os
    import signal

    import matec.experiments.runner as runner

    class Killed(Exception):
        """What the default SIGTERM would have done: the test process gone."""

    def execute(*args: object, **kwargs: object) -> int:
        os.kill(os.getpid(), signal.SIGTERM)
        raise AssertionError("SIGTERM did not stop the run")

    previous = signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(Killed()))
    try:
        monkeypatch.setattr(runner, "execute", execute)
        code = main(["run", "--protocol", "smoke", "--out", str(tmp_path / "o"), "--quiet"])
    finally:
        signal.signal(signal.SIGTERM, previous)
    err = capsys.readouterr().err
    assert code == 130, err
    assert err.strip().splitlines()[-1].startswith("interrupted: the finished tasks are kept")


@pytest.mark.slow
def test_ctrl_c_stops_the_running_tasks_of_a_local_pool() -> None:
    """Ctrl-C during a run on 2 local workers ends within seconds and leaves no worker: the
    running tasks are stopped (only the waiting ones were cancelled, so Ctrl-C waited for the
    running ones to finish, here a million scenarios each)."""
    import multiprocessing
    import signal
    import time

    from matec.experiments.runner import _local
    from matec.experiments.tasks import PriorityTask

    def interrupt(*_: object) -> None:
        raise KeyboardInterrupt

    tasks = [PriorityTask("small-10x10-5t-3a", c, 10**6) for c in (1, 2, 3)]
    previous = signal.signal(signal.SIGALRM, interrupt)
    signal.setitimer(signal.ITIMER_REAL, 15, 15)  # again every 15 s: a wait is interrupted too
    started = time.perf_counter()
    try:
        with pytest.raises(KeyboardInterrupt):
            for _ in _local(tasks, 2):
                raise AssertionError("a task of a million scenarios finished")
        elapsed = time.perf_counter() - started
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        for child in multiprocessing.active_children():  # the workers the old code left running
            child.terminate()
    assert elapsed < 25, elapsed  # the first interrupt, not the second one 15 s later
    assert not multiprocessing.active_children()
