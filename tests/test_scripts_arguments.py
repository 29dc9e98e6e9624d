"""The scripts (benchmarks, generators) follow the command line's rules on bad input.

A number out of range is a usage error (exit 2) from the shared argument types; a bad file, an
output that cannot be written or work too large is one line and exit 1 before any work
(:func:`matec.cli.run_reporting_errors`, :func:`matec.commands.arguments.parse_checked`); never a
traceback. They used to end in tracebacks (``--n -1``: numpy's "negative dimensions", ``--seeds
-1``, ``--time-limit nan``, a missing instance), and ``bench_relaxation.py --tasks 30`` ran on
into an enumeration of 6.3e+36 scenarios.
"""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

import pytest

from conftest import INSTANCES, ROOT

SCRIPTS = ROOT / "scripts"
TINY = str(INSTANCES / "tiny-6x6-3t-2a.json")


def _cases(folder: Path, afile: Path) -> dict[str, tuple[list[str], int, str]]:
    """name -> (script and arguments, exit code, text of the one error line)."""
    return {
        "time limit nan": (["bench_milp_solvers.py", "--time-limit", "nan"], 2, "--time-limit"),
        "negative sample": (["bench_milp_solvers.py", "--n", "-1"], 2, "--n"),
        "missing instance": (
            ["bench_milp_solvers.py", "--n", "1", "--instance", str(folder / "nope.json")],
            1,
            "nope.json: cannot read file",
        ),
        "csv onto a folder": (["bench_milp_tuning.py", "--out", str(folder)], 1, "--out"),
        "negative seed": (["bench_assignment.py", "--seeds", "-1"], 2, "--seeds"),
        "bad budget": (
            ["bench_assignment.py", "--budget", "soon", "--instances", TINY, "--no-bounds"],
            1,
            "budget: must look like",
        ),
        "store onto a folder": (
            ["bench_assignment.py", "--store", str(folder), "--exact-check"],
            1,
            "--store",
        ),
        "too many scenarios": (
            ["bench_relaxation.py", "--tasks", "30", "--agvs", "5"],
            1,
            "6.3e+36 scenarios",
        ),
        "workers 1e5": (["bench_refine.py", "--workers", "100000"], 2, "--workers"),
        "output folder a file": (["bench_planner.py", "--out", str(afile)], 1, "--out"),
        "search time limit inf": (["bench_search.py", "--time-limit", "inf"], 2, "--time-limit"),
        "bounds csv onto a folder": (["bench_bounds.py", "--csv", str(folder)], 1, "--csv"),
        "unknown set (bounds)": (["bench_bounds.py", "--instances", "36t-10a,99t-1a"], 1, "99t-1a"),
        "unknown set (ng-routes)": (["bench_ngroutes.py", "--instances", "7t-2a"], 1, "7t-2a"),
        "unknown variant": (["bench_ngroutes.py", "--variants", "ng,x"], 1, "--variants"),
        "unknown set (re-plan)": (["bench_replan.py", "--instances", "../x"], 1, "--instances"),
        "unknown set (promotion)": (["bench_promotion.py", "--instances", "36t-5b"], 1, "36t-5b"),
        "negative slack": (["export_models.py", "--slack", "-2"], 2, "--slack"),
        "zero repeats": (["bench_milp_tuning.py", "--repeat", "0"], 2, "--repeat"),
        "trace time limit nan": (
            ["trace_solve.py", "A1:K1", "--time-limit", "nan"],
            2,
            "--time-limit",
        ),
        "trace bad scenario": (["trace_solve.py", "A9:K1"], 1, "unknown AGV id 'A9'"),
        "trace unknown variant": (["trace_solve.py", "A1:K1", "--variant", "x"], 2, "--variant"),
        "trace missing instance": (
            ["trace_solve.py", "A1:K1", "--instance", str(folder / "nope.json")],
            1,
            "nope.json: cannot read file",
        ),
        "unknown tuning objective": (
            ["bench_milp_tuning.py", "--objective", "G9"],
            2,
            "--objective",
        ),
        "unknown tuning variant": (
            ["bench_milp_tuning.py", "--variants", "base,nope"],
            1,
            "--variants: unknown ['nope']",
        ),
        "sweep doc without markers": (
            ["bench_milp_tuning.py", "--sweep", "--doc", str(afile)],
            1,
            "--doc: ",
        ),
        "sweep option without the sweep": (
            ["bench_milp_tuning.py", "--hardest", "3"],
            1,
            "--hardest: is read only with --sweep",
        ),
        "ranking without a ranked pick": (
            ["bench_milp_tuning.py", "--sweep", "--rank", str(afile)],
            1,
            "--rank: is read only with --hardest or --easiest",
        ),
        "zero promotion rounds": (["bench_promotion.py", "--rounds", "0"], 2, "--rounds"),
        "promotion csv onto a folder": (["bench_promotion.py", "--csv", str(folder)], 1, "--csv"),
        "report of a file that is no runs table": (
            ["bench_assignment.py", "--report", str(afile)],
            1,
            f"--report: {afile} is not a results table of this script (no column 'run')",
        ),
        "report of a missing file": (
            ["bench_assignment.py", "--report", str(folder / "nope.csv")],
            1,
            "--report: cannot read",
        ),
        "rows that are not JSON lines": (
            ["bench_search.py", "--from-rows", str(afile)],
            1,
            f"--from-rows: {afile} is not a results table",
        ),
        "before neither a tree nor a commit": (
            ["bench_planner_speed.py", "--before", "no-such-commit"],
            1,
            "--before: 'no-such-commit' is neither a source tree",
        ),
        "cli wall: unknown commit": (
            ["bench_cli_wall.py", "--before", "no-such-commit", "--repeat", "1"],
            1,
            "--before: 'no-such-commit' is neither a source tree",
        ),
        "cli wall: no runs": (
            ["bench_cli_wall.py", "--before", "HEAD", "--repeat", "0"],
            2,
            "--repeat",
        ),
        "cbs speed: unknown commit": (
            ["bench_cbs_speed.py", "--before", "no-such-commit"],
            1,
            "--before: 'no-such-commit' is neither a source tree",
        ),
        "cbs speed: no tree to compare": (["bench_cbs_speed.py"], 2, "--before is required"),
        "cbs speed: csv onto a folder": (
            ["bench_cbs_speed.py", "--before", "HEAD", "--out", str(folder)],
            1,
            "--out",
        ),
        "cbs speed: no runs": (
            ["bench_cbs_speed.py", "--before", "HEAD", "--repeat", "0"],
            2,
            "--repeat",
        ),
        "sweep order from a file that is no ranking": (
            ["bench_milp_tuning.py", "--sweep", "--rank", str(afile), "--hardest", "3"],
            1,
            f"--rank: {afile} is not a results table of this script (no column 'scenario')",
        ),
        "ranking of a file that is no ranking": (
            ["rank_fronts.py", "--check-only", "--out", str(afile)],
            1,
            f"--out: {afile} is not a results table of this script (no column 'scenario')",
        ),
        "ranking check of an instance": (
            ["rank_fronts.py", "--check-only", "--instance", TINY],
            1,
            "--instance: is read only without --check-only",
        ),
        "ranking against a missing sweep": (  # was skipped without a word, the ranking written
            ["rank_fronts.py", "--sweep-csv", str(folder / "nope.csv"), "--out", "r.csv"],
            1,
            "--sweep-csv: cannot read",
        ),
        "re-plan table of a file that is no table": (  # was an AttributeError traceback
            ["bench_replan.py", "--from-csv", "--csv", str(afile)],
            1,
            f"--csv: {afile} is not a results table of this script (no column 'set')",
        ),
        "re-plan table with an option of a run": (  # was ignored
            ["bench_replan.py", "--from-csv", "--seconds", "5"],
            1,
            "--seconds: is an option of a run",
        ),
        "promotion table of a file that is no table": (  # was an AttributeError traceback
            ["bench_promotion.py", "--from-csv", "--csv", str(afile)],
            1,
            f"--csv: {afile} is not a results table of this script (no column 'set')",
        ),
        "promotion table with an option of a run": (  # the --from-csv runs ignored them
            ["bench_promotion.py", "--from-csv", "--rounds", "2"],
            1,
            "--rounds: is an option of a run",
        ),
        "bounds table with an option of a run": (
            ["bench_bounds.py", "--from-csv", "--time-limit", "5"],
            1,
            "--time-limit: is an option of a run",
        ),
        "ng-route table with an option of a run": (
            ["bench_ngroutes.py", "--from-csv", "--variants", "ng"],
            1,
            "--variants: is an option of a run",
        ),
        "search summary with an option of a run": (  # was ignored
            ["bench_search.py", "--from-rows", str(afile), "--cases", "3"],
            1,
            "--cases: is an option of a run, not of --from-rows",
        ),
        "summary of rows that are not this script's": (
            ["bench_milp_tuning.py", "--table-only", "--out", str(afile)],
            1,
            "lacks columns",
        ),
        "summary of no rows": (
            ["bench_milp_tuning.py", "--table-only", "--out", str(folder / "none.csv")],
            1,
            "none.csv is not a file of rows",
        ),
        "sweep run with the table's --also": (  # a run's sweep ignored it
            ["bench_milp_tuning.py", "--sweep", "--also", str(afile)],
            1,
            "--also: is read only with --table-only",
        ),
        "search of an unknown target": (
            ["search_best.py", "--targets", "36t-10a:G3"],
            1,
            "--targets: '36t-10a:G3' is not set:objective",
        ),
        "best-known store onto a file": (["search_best.py", "--store", str(afile)], 1, "--store"),
        "best-known store in /proc": (
            ["search_best.py", "--store", "/proc/matec-best", "--targets", "36t-10a:G1"],
            1,
            "--store: cannot create folder '/proc/matec-best'",
        ),
        "no restart": (["search_best.py", "--restarts", "0"], 2, "--restarts"),
        "bounds store not a folder": (
            ["bench_bounds.py", "--store", str(folder / "nope")],
            1,
            "--store: ",
        ),
        "bounds csv that is no table": (
            ["bench_bounds.py", "--from-csv", "--csv", str(afile)],
            1,
            f"--csv: {afile} is not a results table of this script (no column 'set')",
        ),
        "ng-routes csv that is no table": (
            ["bench_ngroutes.py", "--from-csv", "--csv", str(afile)],
            1,
            f"--csv: {afile} is not a results table of this script (no column 'set')",
        ),
        "ng-routes table of a missing csv": (
            ["bench_ngroutes.py", "--from-csv", "--csv", str(folder / "nope.csv")],
            1,
            "--csv: cannot read",
        ),
        "bounds table of a missing csv": (
            ["bench_bounds.py", "--from-csv", "--csv", str(folder / "nope.csv")],
            1,
            "--csv: cannot read",
        ),
        "bounds of no set": (
            ["bench_bounds.py", "--instances", ",", "--csv", str(folder / "x.csv")],
            1,
            "--instances: names no set",
        ),
        "ng-routes of no set": (
            ["bench_ngroutes.py", "--instances", "", "--csv", str(folder / "x.csv")],
            1,
            "--instances: names no set",
        ),
        "subset that is not TxV": (
            ["bench_assignment.py", "--exact-check", "--subsets", "axb"],
            2,
            "argument --subsets: 'axb' is neither 'reference' nor TxV",
        ),
        "no instances": (["bench_assignment.py", "--instances", "--no-bounds"], 2, "--instances"),
        "refine size that is not TxV": (
            ["bench_refine.py", "--sizes", "5x3,5x"],
            2,
            "argument --sizes: '5x' is not TxV",
        ),
        "refine bnb size of no AGV": (
            ["bench_refine.py", "--bnb-sizes", "8x0"],
            2,
            "argument --bnb-sizes: '8x0' is not TxV",
        ),
        "more tuning scenarios than the instance has": (
            [
                "bench_milp_tuning.py",
                "--instance",
                TINY,
                "--n",
                "13",
                "--out",
                str(folder / "t.csv"),
            ],
            1,
            "--n: 13 scenarios asked, the instance has only 12",
        ),
        "more formulation scenarios than the instance has": (
            ["bench_milp_formulations.py", "--instance", TINY, "--n", "13"],
            1,
            "--n: 13 scenarios asked, the instance has only 12",
        ),
        "revisions: before no tree": (
            ["bench_revisions.py", "--before", str(folder)],
            1,
            "--before: ",
        ),
        "revisions: after no tree": (
            ["bench_revisions.py", "--before", str(ROOT), "--after", str(afile)],
            1,
            "is no source tree of matec",
        ),
        "revisions: more scenarios than the instance has": (
            ["bench_revisions.py", "--before", str(ROOT), "--instance", TINY, "--n", "13"],
            1,
            "--n: 13 scenarios asked, the instance has only 12",
        ),
        "planner speed: after no tree": (
            ["bench_planner_speed.py", "--before", str(ROOT), "--after", str(folder)],
            1,
            "--after: ",
        ),
        "unknown free-front variant": (
            ["bench_free_front.py", "--variants", "before,nope"],
            1,
            "--variants: unknown ['nope']",
        ),
    }


@pytest.mark.parametrize("case", list(_cases(Path("."), Path("f"))))
def test_bad_script_input_is_one_line_or_a_usage_error(
    case: str, tmp_path: Path, monkeypatch, capsys
) -> None:
    """The exit code, the option or file named on stderr, no traceback, nothing written."""
    afile = tmp_path / "afile"
    afile.write_text("mine\n")
    argv, expected, says = _cases(tmp_path, afile)[case]
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", [str(SCRIPTS / argv[0]), *argv[1:]])
    with pytest.raises(SystemExit) as exited:
        runpy.run_path(str(SCRIPTS / argv[0]), run_name="__main__")
    err = capsys.readouterr().err
    assert exited.value.code == expected and "Traceback" not in err, err
    assert says in err, err
    if expected == 1:
        assert err.count("\n") == 1 and err.startswith(f"{argv[0]}: error: "), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]
    assert afile.read_text() == "mine\n"


def test_export_models_writes_into_a_new_folder_outside_the_repository(
    tmp_path: Path, monkeypatch, capsys
) -> None:
    """`export_models.py --out DIR` with DIR outside the repository (and not there yet): the
    models and exports.csv are written there, the table names the files by absolute path (it
    ended in relative_to's ValueError traceback after the first model)."""
    out = tmp_path / "new" / "models"
    argv = ["export_models.py", "--instance", TINY, "--scenario", "A1:K1,K3|A2:K2"]
    monkeypatch.setattr(sys, "argv", [str(SCRIPTS / argv[0]), *argv[1:], "--out", str(out)])
    with pytest.raises(SystemExit) as exited:
        runpy.run_path(str(SCRIPTS / argv[0]), run_name="__main__")
    err = capsys.readouterr().err
    assert exited.value.code == 0 and "Traceback" not in err, err
    models = sorted(p.name for p in out.glob("*.lp"))
    assert len(models) == 2 and all(m.startswith("tiny-6x6-3t-2a_") for m in models)
    listed = (out / "exports.csv").read_text(encoding="utf-8")
    assert all(str(out / m) in listed for m in models)


def test_export_models_names_files_by_safe_names_only(tmp_path: Path, monkeypatch, capsys) -> None:
    """Task ids may hold '/' and '.': a scenario key of such ids is no path (the model of
    `A1:K/../../x` was written two folders above --out); the shipped keys keep their names."""
    import json

    data = json.loads(Path(TINY).read_text(encoding="utf-8"))
    data["tasks"][0]["id"] = "K/../../x"
    instance = tmp_path / "odd.json"
    instance.write_text(json.dumps(data), encoding="utf-8")
    out = tmp_path / "a" / "b" / "models"
    key = "A1:K/../../x,K3|A2:K2"
    argv = ["export_models.py", "--instance", str(instance), "--scenario", key, "--out", str(out)]
    monkeypatch.setattr(sys, "argv", [str(SCRIPTS / argv[0]), *argv[1:]])
    with pytest.raises(SystemExit) as exited:
        runpy.run_path(str(SCRIPTS / argv[0]), run_name="__main__")
    assert exited.value.code == 0, capsys.readouterr().err
    written = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.lp"))
    assert len(written) == 2 and all(w.startswith("a/b/models/tiny-6x6-3t-2a_") for w in written)
    slug = runpy.run_path(str(SCRIPTS / "export_models.py"))["slug"]
    assert slug("A1:K1|A2:K2,K3|A3:K4,K5") == "A1-K1_A2-K2.K3_A3-K4.K5"


@pytest.mark.parametrize(
    ("script", "work"), [("bench_replan", "bench_set"), ("bench_promotion", "rows_of")]
)
def test_an_interrupted_benchmark_keeps_the_sets_done(
    script: str, work: str, tmp_path: Path, monkeypatch
) -> None:
    """Ctrl-C in the second set: the CSV holds the first set's rows (it was written only after
    the last set, so an interrupt lost every set)."""
    from script_support import load_script

    module = load_script(script)

    def one_set(name: str, *args: object) -> list[dict]:
        if name == "72t-10a":
            raise KeyboardInterrupt
        return [{"set": name, "value": 1}]

    monkeypatch.setattr(module, work, one_set)
    csv = tmp_path / "rows.csv"
    argv = [script, "--instances", "36t-10a,72t-10a", "--csv", str(csv)]
    monkeypatch.setattr(sys, "argv", argv)
    with pytest.raises(KeyboardInterrupt):
        module.main()
    assert csv.read_text(encoding="utf-8").splitlines() == ["set,value", "36t-10a,1"]
