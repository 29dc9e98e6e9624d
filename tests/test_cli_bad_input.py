"""Every command x every class of bad input: exit 1 (one stderr line) or 2 (usage), never a
traceback, nothing computed first.

Bad instance files are refused by the loader before any work; bad option values by the parser;
work that is too large by the one enumeration guard.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import INSTANCES
from matec.cli import main

TINY = INSTANCES / "tiny-6x6-3t-2a.json"
BIG = INSTANCES / "paper-21x47-36t-5a.json"
TINY_KEY = "A1:K1,K3|A2:K2"


def _tiny() -> dict:
    return json.loads(TINY.read_text(encoding="utf-8"))


def _with_parameter(name: str, value: object) -> dict:
    data = _tiny()
    data.setdefault("parameters", {})[name] = value
    return data


def _huge_grid() -> dict:
    data = _tiny()
    data["grid"] = ["." * 501] * 501  # 251,001 cells: one more row of 501 than allowed
    return data


#: name -> instance JSON text that the loader must refuse, and the field it must name.
BAD_INSTANCES = {
    "missing-file": (None, "nope.json"),
    "malformed-json": ("{", "malformed JSON"),
    "lift-time-1e30": (json.dumps(_with_parameter("lift_time", 10**30)), "parameters.lift_time"),
    "station-time-1e18": (
        json.dumps(_with_parameter("station_time", 10**18)),
        "parameters.station_time",
    ),
    "release-time-1e9": (
        json.dumps(_with_parameter("release_time", 10**9)),
        "parameters.release_time",
    ),
    "energy-1e308": (
        json.dumps(_with_parameter("energy_loaded", 1e308)),
        "parameters.energy_loaded",
    ),
    "energy-10**400": (
        json.dumps(_with_parameter("energy_unloaded", 10**400)),
        "parameters.energy_unloaded",
    ),
    "grid-too-large": (json.dumps(_huge_grid()), "grid"),
}


def _commands(instance: str, tmp: Path, schedule: str) -> dict[str, list[str]]:
    """Every command that reads an instance, with harmless other arguments."""
    return {
        "instance check": ["instance", "check", instance],
        "instance show": ["instance", "show", instance],
        "schedule check": ["schedule", "check", schedule, instance],
        "relax": ["relax", instance],
        "milp": ["milp", instance, "--scenario", TINY_KEY],
        "solve": ["solve", instance, "--out", str(tmp / "solve"), "--workers", "0"],
        "plan": ["plan", instance],
        "heuristic": ["heuristic", instance, "--seed", "1", "--budget", "5evals", "--quiet"],
        "validate": [
            "validate",
            instance,
            "--out",
            str(tmp / "validate"),
            "--store",
            str(tmp / "store.sqlite"),
        ],
        "render": ["render", schedule, instance, "--png", str(tmp / "x.png")],
        "bound": ["bound", instance, "--out", str(tmp / "bound")],
    }


COMMANDS = list(_commands("I", Path("."), "S"))


def run_cli(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str, str]:
    """``matec argv`` in this process: exit code (argparse's SystemExit too), stdout, stderr."""
    try:
        code = int(main(argv))
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def assert_clean_refusal(code: int, err: str, expected: int | None = None) -> None:
    """Exit 1 with exactly one stderr line, or a usage error (2); never a traceback."""
    assert "Traceback" not in err
    assert code in (1, 2), (code, err)
    if expected is not None:
        assert code == expected, (code, err)
    if code == 1:
        assert err.count("\n") == 1 and err.startswith("matec: error: "), err


@pytest.fixture
def schedule_file(tmp_path: Path) -> str:
    """A schedule file of the tiny instance (content irrelevant: the instance is refused first)."""
    path = tmp_path / "s.json"
    path.write_text(
        json.dumps({"format": "matec-schedule/1", "instance": "tiny-6x6-3t-2a", "agvs": []}),
        encoding="utf-8",
    )
    return str(path)


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("bad", list(BAD_INSTANCES))
def test_every_command_refuses_every_bad_instance(
    command: str, bad: str, tmp_path: Path, schedule_file: str, capsys
) -> None:
    """The loader's one-line error, naming the field, whatever the command."""
    text, field = BAD_INSTANCES[bad]
    path = tmp_path / "nope.json"
    if text is not None:
        path = tmp_path / f"{bad}.json"
        path.write_text(text, encoding="utf-8")
    argv = _commands(str(path), tmp_path, schedule_file)[command]
    code, out, err = run_cli(capsys, argv)
    assert_clean_refusal(code, err, expected=1)
    assert field in err
    assert not (tmp_path / "solve" / "results.sqlite").exists()  # nothing was started


#: command -> option lists the parser must refuse (exit 2).
BAD_OPTIONS = {
    "milp": [
        ["--time-limit", "nan"],
        ["--time-limit", "inf"],
        ["--time-limit", "-1"],
        ["--weights", "G1=nan", "--objective", "weighted"],
        ["--weights", "G1=inf", "--objective", "weighted"],
        ["--weights", "G1=1,G3=1,G1=2", "--objective", "weighted"],  # the last one was kept
        ["--mip-gap", "nan"],
        ["--threads", "0"],
        ["--threads", "100000"],  # HiGHS used to start them all and stall past its time limit
        ["--threads", "1000000000000"],
        ["--scenario", ""],
        ["--out", ""],
        ["--weights", "G1=1"],  # without --objective weighted: used to be ignored, lex solved
        ["--front-objectives", "G1"],  # without --objective front: ignored as well
        ["--objective", "front", "--front-objectives", "G5"],
        ["--objective", "front", "--front-objectives", ""],
        # an option of the other solver used to be ignored
        ["--solver", "search", "--threads", "2"],
        ["--solver", "search", "--formulation", "paper"],
        ["--solver", "search", "--milp-only"],
        ["--solver", "search", "--time-limit", "5"],
        ["--max-states", "10"],
        ["--solver", "search", "--objective", "front", "--lp", "x.lp"],  # after the export
        ["--solver", "cpsat", "--presolve", "on"],  # HiGHS' own options
        ["--solver", "cpsat", "--backend", "pyomo"],
        ["--solver", "scip", "--log", "x.log"],  # no log was written
    ],
    "solve": [
        ["--time-limit", "nan"],
        ["--time-limit", "inf"],
        ["--time-limit", "-1"],
        ["--workers", "-1"],
        ["--workers", "1000000000000"],  # used to be a traceback from the process pool
        ["--time-budget", "nan"],
        ["--objective", "lex", "--per-scenario-front"],  # used to solve fronts silently
    ],
    "plan": [["--scenario", ""], ["--scenario", "  "]],
    "heuristic": [
        ["--seed", "-1"],
        ["--seed", "1.5"],
        ["--milp-time-limit", "nan"],
        ["--budget", "0evals"],
        ["--budget", "99999999999999999999evals"],  # used to run (and polish) without end
        ["--budget", "9999999999h"],  # more than the one week any time limit may be
        ["--budget", "soon"],
        # no exact polish and no MILP evaluator: they used to be ignored
        ["--variant", "improved", "--no-polish"],
        ["--evaluator", "relaxation", "--no-polish"],
        ["--variant", "benchmark", "--milp-time-limit", "3"],
        ["--no-polish", "--milp-time-limit", "3"],
    ],
    "validate": [
        ["--seed", "-1"],
        ["--time-limit", "nan"],
        ["--workers", "-1"],
        ["--workers", "100000"],
        ["--bound-time-limit", "inf"],
        ["--budget", "0evals"],  # used to be refused only after the exact front was computed
        ["--budget", "1e308s"],
        ["--objective", "lex", "--per-scenario-front"],
        # refused by the parser: they were refused after the output folder and store were made
        ["--algorithm", "garbage"],
        ["--algorithm", ","],
        ["--variant", "hybrid,nope"],
    ],
    "relax": [
        ["--limit", "nan"],
        ["--limit", "-1"],
        ["--limit", "0.5"],  # was taken, then "more than the 0 that can be enumerated"
        ["--top", "-1"],
        ["--routing", "--time-limit", "inf"],
        ["--routing", "--weights", "G1=nan"],
        # an option of the other mode used to be ignored (--routing --csv wrote no file, exit 0)
        ["--objective", "G2"],
        ["--weights", "G1=1"],
        ["--time-limit", "9"],
        ["--routing", "--csv", "x.csv"],
        ["--routing", "--parquet", "x.parquet"],
        ["--routing", "--capacity"],
        ["--routing", "--limit", "5"],
        ["--routing", "--top", "3"],
        ["--routing", "--method", "direct"],
        ["--routing", "--objective", "G3", "--weights", "G1=1"],  # minimised G1
        ["--method", "direct", "--cpsat-model", "circuit"],  # enumerated directly
    ],
    "bound": [["--time-limit", "nan"], ["--time-limit", "0"]],
}


@pytest.mark.parametrize(
    ("command", "extra"), [(c, e) for c, es in BAD_OPTIONS.items() for e in es]
)
def test_bad_option_values_are_usage_errors(
    command: str, extra: list[str], tmp_path: Path, schedule_file: str, capsys
) -> None:
    """NaN, infinities, negative counts and empty keys stop at the parser: exit 2."""
    argv = _commands(str(TINY), tmp_path, schedule_file)[command] + extra
    code, out, err = run_cli(capsys, argv)
    assert_clean_refusal(code, err, expected=2)
    assert out == ""


@pytest.mark.parametrize(
    ("command", "extra", "option"),
    [
        ("solve", ["--order", "lex"], "--order"),  # Algorithm 1 has no order: was ignored
        ("solve", ["--method", "bnb", "--order", "lex"], "--order"),
        # refused only after the output folder was made
        ("solve", ["--method", "prune", "--time-budget", "5"], "--time-budget"),
        ("validate", ["--against", "exact", "--bound-time-limit", "5"], "--bound-time-limit"),
    ],
)
def test_an_option_of_another_method_is_refused_before_any_folder(
    command: str, extra: list[str], option: str, tmp_path: Path, schedule_file: str, capsys
) -> None:
    """An option the chosen method does not use: one line naming it, exit 1, and the output
    folder is not made."""
    argv = _commands(str(TINY), tmp_path, schedule_file)[command] + extra
    code, out, err = run_cli(capsys, argv)
    assert_clean_refusal(code, err, expected=1)
    assert err.startswith(f"matec: error: {option}: ")
    assert not (tmp_path / command).exists()


def test_import_refuses_bad_counts(tmp_path: Path, capsys) -> None:
    """`instance import` with a negative seed or zero tasks is a usage error."""
    src = tmp_path / "hall.map"
    src.write_text("type octile\nheight 3\nwidth 4\nmap\n....\n.@@.\n....\n")
    for extra in (
        ["--tasks", "1", "--seed", "-1"],
        ["--tasks", "0"],
        ["--tasks", "1", "--agvs", "nan"],
    ):
        code, _, err = run_cli(capsys, ["instance", "import", str(src), *extra])
        assert_clean_refusal(code, err, expected=2)


@pytest.mark.parametrize(
    "argv",
    [
        ["solve", str(BIG), "--workers", "0"],
        ["solve", str(BIG), "--method", "algorithm1"],
        ["validate", str(BIG), "--against", "exact"],
        ["relax", str(BIG)],
        ["heuristic", str(BIG), "--seed", "1", "--evaluator", "milp"],
    ],
)
def test_work_too_large_is_refused_in_seconds(argv: list[str], tmp_path: Path, capsys) -> None:
    """36 tasks / 5 AGVs: one line saying how big the work is and what to run instead."""
    code, out, err = run_cli(
        capsys, [*argv, "--out", str(tmp_path / "o")] if argv[0] in ("solve", "validate") else argv
    )
    assert_clean_refusal(code, err, expected=1)
    if argv[0] != "heuristic":
        assert "1.9e+46 scenarios" in err
    assert "matec plan" in err or "--evaluator planner" in err or "--routing" in err
    assert not (tmp_path / "o" / "results.sqlite").exists()


def _many_tasks(tasks: int) -> dict:
    """An instance of ``tasks`` tasks and 2 AGVs: rows of pods between free rows."""
    width = 41
    rows = ["W" + "." * (width - 1)]
    while sum(row.count("P") for row in rows) < tasks:
        rows += ["." + "P." * (width // 2), "." * width]
    pods = [[x, y] for y, row in enumerate(rows) for x, c in enumerate(row) if c == "P"]
    return {
        "format": "matec-instance/1",
        "name": f"many-{tasks}",
        "grid": rows,
        "workstations": [{"id": "W1", "cell": [0, 0]}],
        "agvs": [{"id": "A1", "start": [2, 0]}, {"id": "A2", "start": [4, 0]}],
        "tasks": [{"id": f"K{i + 1}", "pod": pod} for i, pod in enumerate(pods)],
    }


@pytest.mark.parametrize(
    "argv",
    [
        ["solve", "--workers", "0"],
        ["validate", "--against", "exact"],
        ["validate", "--time-limit", "5"],  # auto: the bound set, its reason names the count
        ["relax"],
    ],
)
def test_more_scenarios_than_a_float_holds_is_one_line(argv, tmp_path: Path, capsys) -> None:
    """200 tasks on 2 AGVs give 1.6e+377 scenarios, beyond the largest float: the size check's line
    (it was an OverflowError traceback from the count's display)."""
    path = tmp_path / "many.json"
    path.write_text(json.dumps(_many_tasks(200)), encoding="utf-8")
    extra = ["--out", str(tmp_path / "o")] if argv[0] != "relax" else []
    code, out, err = run_cli(capsys, [argv[0], str(path), *argv[1:], *extra])
    assert_clean_refusal(code, err, expected=1)
    assert "1.6e+377 scenarios" in err or err.startswith("matec: error: --time-limit: ")


#: every option whose values are a vocabulary (a StrEnum), with the values it must list.
VOCABULARY_OPTIONS = [
    (["heuristic", str(TINY), "--variant"], "hybrid"),
    (["heuristic", str(TINY), "--evaluator"], "planner"),
    (["milp", str(TINY), "--scenario", TINY_KEY, "--relaxation"], "capacity"),
    (["solve", str(TINY), "--method"], "bnb"),
    (["solve", str(TINY), "--relaxation"], "mdtsp"),
    (["solve", str(TINY), "--objective"], "front, lex"),
    (["validate", str(TINY), "--objective"], "front, lex"),
    (["validate", str(TINY), "--against"], "bounds"),
]


@pytest.mark.parametrize(("argv", "listed"), VOCABULARY_OPTIONS, ids=lambda a: str(a)[-24:])
def test_a_bad_vocabulary_value_lists_the_values(argv, listed, capsys):
    """A usage error (exit 2) naming the option and listing its values as the user types them,
    never as Python reprs like <Method.BNB: 'bnb'>."""
    with pytest.raises(SystemExit) as exited:
        main([*argv, "nope"])
    err = capsys.readouterr().err
    assert exited.value.code == 2
    assert f"argument {argv[-1]}: invalid choice: 'nope'" in err and listed in err
    assert "<" not in err.splitlines()[-1]


@pytest.mark.parametrize(
    ("key", "says"),
    [
        ("A1:K1,K1,K3|A2:K2", "task 'K1' is given twice in the list of A1"),
        ("A1:K1,K3|A2:K1,K2", "task 'K1' is given to both A1 and A2"),
    ],
)
def test_a_task_given_twice_says_where(key: str, says: str, capsys) -> None:
    """One line that says where the task is repeated (not "given to both A1 and A1")."""
    code, out, err = run_cli(capsys, ["plan", str(TINY), "--scenario", key])
    assert_clean_refusal(code, err, expected=1)
    assert err == f"matec: error: scenario: {says}\n"


@pytest.mark.parametrize("address", ["garbage", "tcp://host", "tcp://127.0.0.1:99999"])
def test_a_malformed_scheduler_address_is_one_line_at_once(
    address: str, tmp_path: Path, capsys
) -> None:
    """No port (or none that exists): one line naming --scheduler within a second, before any
    Dask client is made (a half-made one used to hang 20 s in its __del__ and print a
    traceback at exit)."""
    import time

    pytest.importorskip("distributed")
    argv = ["solve", str(TINY), "--out", str(tmp_path / "o"), "--scheduler", address]
    started = time.perf_counter()
    code, _, err = run_cli(capsys, argv)
    assert_clean_refusal(code, err, expected=1)
    assert err.startswith("matec: error: --scheduler: ") and "needs a host and a port" in err
    assert time.perf_counter() - started < 10  # no connection attempt (10 s timeout)


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["heuristic", str(TINY), "--seed", str(10**20)], "from 0 to 1e+12, got 1000"),
        (["instance", "import", "x.map", "--tasks", str(10**13)], "from 1 to 1e+12, got 1000"),
    ],
)
def test_a_too_large_count_says_the_largest(argv: list[str], says: str, capsys) -> None:
    """A seed of 1e20 is a whole number >= 0: the refusal names the upper end it broke (it
    said "must be a whole number >= 0, got 100000000000000000000")."""
    code, out, err = run_cli(capsys, argv)
    assert_clean_refusal(code, err, expected=2)
    assert says in err.splitlines()[-1]


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["schedule", "check", "{instance}", "{schedule}"], "an instance, not a schedule"),
        (["render", "{instance}", "{schedule}", "--png", "{png}"], "a schedule, not an instance"),
        (["plan", "{schedule}"], "a schedule, not an instance"),
    ],
)
def test_files_given_in_the_wrong_order_say_so(argv, says, tmp_path: Path, capsys) -> None:
    """An instance where a schedule is expected (or the other way round): one line naming the
    format and the likely mistake (it said "name: unknown key" without naming any file)."""
    schedule = tmp_path / "s.json"
    schedule.write_text(json.dumps({"format": "matec-schedule/1", "agvs": []}), encoding="utf-8")
    files = {"instance": str(TINY), "schedule": str(schedule), "png": str(tmp_path / "x.png")}
    code, out, err = run_cli(capsys, [a.format(**files) for a in argv])
    assert_clean_refusal(code, err, expected=1)
    assert err.startswith("matec: error: format: must be ") and says in err, err
