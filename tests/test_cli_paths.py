"""An output path never lands on an input file (or on another output of the same run).

`matec milp inst.json --out inst.json` used to replace the instance by the schedule, `--log
inst.json` appended the solver log to it, `--store inst.json --fresh` moved it aside for a results
store: the check in :func:`matec.commands.arguments.check_outputs_spare_inputs` refuses each one
before any work, naming the option.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from conftest import INSTANCES
from test_cli_bad_input import run_cli as _run

TINY = INSTANCES / "tiny-6x6-3t-2a.json"
KEY = "A1:K1,K3|A2:K2"


def _argvs(inst: str, other: str, folder: Path) -> dict[str, tuple[list[str], str]]:
    """command -> (argv writing onto ``inst`` or onto ``other`` twice, the option refused)."""
    return {
        "milp --out": (["milp", inst, "--scenario", KEY, "--out", inst], "--out"),
        "milp --log": (["milp", inst, "--scenario", KEY, "--log", inst], "--log"),
        "milp --lp": (["milp", inst, "--scenario", KEY, "--lp", inst], "--lp"),
        "milp --lp = --out": (
            ["milp", inst, "--scenario", KEY, "--lp", other, "--out", other],
            "--lp",
        ),
        "plan --out": (["plan", inst, "--out", inst], "--out"),
        "solve --store": (
            ["solve", inst, "--out", str(folder), "--store", inst, "--fresh", "--workers", "0"],
            "--store",
        ),
        "validate --store": (
            ["validate", inst, "--out", str(folder), "--store", inst, "--fresh"],
            "--store",
        ),
        "instance show --png": (["instance", "show", inst, "--png", inst], "--png"),
        "relax --csv": (["relax", inst, "--csv", inst], "--csv"),
        "render --html": (["render", inst, inst, "--html", inst], "--html"),
    }


@pytest.mark.parametrize("case", list(_argvs("I", "O", Path("."))))
def test_an_output_on_an_input_is_refused_and_the_input_kept(
    case: str, tmp_path: Path, capsys
) -> None:
    """Exit 1, one line naming the option, the input file byte for byte unchanged, nothing
    written beside it."""
    inst = tmp_path / ("x.png" if "png" in case else "x.lp" if "--lp" in case else "x.json")
    inst.write_bytes(TINY.read_bytes())
    other = tmp_path / "model.lp"
    argv, option = _argvs(str(inst), str(other), tmp_path / "out")[case]
    code, out, err = _run(capsys, argv)
    assert code == 1 and out == "", (code, out, err)
    assert err.count("\n") == 1 and err.startswith(f"matec: error: {option}: "), err
    assert "--out" in err if "= --out" in case else "input" in err
    assert inst.read_bytes() == TINY.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == [inst.name]


def test_a_link_to_the_instance_is_the_instance(tmp_path: Path, capsys) -> None:
    """A symbolic link (or another spelling) of the input file is the input file."""
    inst = tmp_path / "x.json"
    inst.write_bytes(TINY.read_bytes())
    link = tmp_path / "link.json"
    os.symlink(inst, link)
    for target in (str(link), str(tmp_path / "." / "x.json")):
        code, _, err = _run(capsys, ["milp", str(inst), "--scenario", KEY, "--out", target])
        assert code == 1 and "--out" in err and "input" in err, err
    assert inst.read_bytes() == TINY.read_bytes()


def test_distinct_outputs_still_work(tmp_path: Path, capsys) -> None:
    """The check refuses only collisions: a schedule and an LP file beside the instance are
    written."""
    inst = tmp_path / "x.json"
    inst.write_bytes(TINY.read_bytes())
    code, out, _ = _run(
        capsys,
        [
            "milp",
            str(inst),
            "--scenario",
            KEY,
            "--out",
            str(tmp_path / "s.json"),
            "--lp",
            str(tmp_path / "m.lp"),
        ],
    )
    assert code == 0 and "status       optimal" in out
    assert {p.name for p in tmp_path.iterdir()} == {"x.json", "s.json", "m.lp"}


def test_front_schedules_are_numbered_in_the_file_name_only(tmp_path: Path, capsys) -> None:
    """`--objective front --out run.d/sched.json` writes run.d/sched-1.json: the number goes
    into the file name, never into a folder name (`--out run.d/sched` used to write
    run-1.d/sched, outside the folder given)."""
    folder = tmp_path / "run.d"
    folder.mkdir()
    for out, written in (("sched.json", "sched-1.json"), ("sched", "sched-1")):
        argv = ["milp", str(TINY), "--scenario", KEY, "--objective", "front"]
        code, text, err = _run(
            capsys, [*argv, "--front-objectives", "G1", "--out", str(folder / out)]
        )
        assert code == 0, err
        assert f"schedule     {folder / written}" in text
    assert sorted(p.name for p in folder.iterdir()) == ["sched-1", "sched-1.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.d"]


def test_front_files_of_an_earlier_larger_front_are_named_not_left_unsaid(
    tmp_path: Path, capsys
) -> None:
    """A front written over the files of an earlier one with more points: the run says which
    files it did not write (they would pass for points of this front), and leaves them."""
    for i in (1, 2, 3):
        (tmp_path / f"sched-{i}.json").write_text("{}", encoding="utf-8")
    argv = ["milp", str(TINY), "--scenario", KEY, "--objective", "front"]
    code, text, err = _run(
        capsys, [*argv, "--front-objectives", "G1", "--out", str(tmp_path / "sched.json")]
    )
    assert code == 0, err
    assert "--- point 1 of 1" in text and "--- point 2" not in text
    assert "note: sched-2.json, sched-3.json not written by this run" in err, err
    assert (tmp_path / "sched-2.json").read_text(encoding="utf-8") == "{}"
    assert (tmp_path / "sched-1.json").read_text(encoding="utf-8") != "{}"


def test_milp_prints_its_gap_in_three_digits(tmp_path: Path, capsys) -> None:
    """The gap line is `gap 0` for a proven result (never `0.0228310502283105`-like digits or
    a Python repr)."""
    code, out, _ = _run(capsys, ["milp", str(TINY), "--scenario", KEY])
    assert code == 0 and out.splitlines()[-1] == "horizon      68  gap 0"


@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (["bound", "{inst}", "--time-limit", "2"], "bounds.json"),
        (["validate", "{inst}", "--budget", "5evals"], "validation.csv"),
        (["solve", "{inst}", "--workers", "0"], "summary.json"),
        (["solve", "{inst}", "--workers", "0"], "front-1.json"),
        (["heuristic", "{inst}", "--seed", "1", "--budget", "5evals"], "run.json"),
    ],
    ids=lambda v: v if isinstance(v, str) else v[0],
)
def test_an_instance_in_the_output_folder_under_an_output_name_is_kept(
    argv: list[str], name: str, tmp_path: Path, capsys
) -> None:
    """`matec bound out/bounds.json --out out` replaced the instance by the bounds (validate,
    solve and heuristic likewise with their file names): refused before any work, naming --out;
    an instance of another name in the folder is fine."""
    inst = tmp_path / name
    inst.write_bytes(TINY.read_bytes())
    argv = [a.format(inst=inst) for a in argv] + ["--out", str(tmp_path)]
    code, out, err = _run(capsys, argv)
    assert code == 1 and out == "", (code, out, err)
    assert err.count("\n") == 1 and err.startswith("matec: error: --out: the input instance "), err
    assert inst.read_bytes() == TINY.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_an_instance_beside_the_outputs_is_fine(tmp_path: Path, capsys) -> None:
    """The rule is about names, not folders: `matec bound x.json --out .` runs."""
    inst = tmp_path / "x.json"
    inst.write_bytes(TINY.read_bytes())
    code, _, err = _run(capsys, ["bound", str(inst), "--time-limit", "2", "--out", str(tmp_path)])
    assert code == 0, err
    assert inst.read_bytes() == TINY.read_bytes() and (tmp_path / "bounds.json").exists()


@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (["bound", str(TINY)], "bounds.csv"),
        (["validate", str(TINY), "--algorithm", "nsga2"], "fronts.csv"),
        (["solve", str(TINY), "--workers", "0"], "results.sqlite"),
        (["heuristic", str(TINY), "--seed", "1", "--budget", "5evals"], "front-1.json"),
    ],
    ids=lambda v: v if isinstance(v, str) else v[0],
)
def test_a_link_in_the_output_folder_is_not_written_through(
    argv: list[str], name: str, tmp_path: Path, capsys
) -> None:
    """A symbolic link in --out under a name the command writes (or a dangling one) would
    have the file it points to, outside the folder, overwritten: refused before any work,
    naming --out, the target untouched."""
    out, outside = tmp_path / "out", tmp_path / "outside.txt"
    out.mkdir()
    outside.write_text("not matec's\n", encoding="utf-8")
    (out / name).symlink_to(outside)
    (out / "dangling.csv").symlink_to(tmp_path / "nowhere")  # a name no command writes: fine
    code, printed, err = _run(capsys, [*argv, "--out", str(out)])
    assert code == 1 and printed == "", (code, printed, err)
    assert err.count("\n") == 1 and err.startswith("matec: error: --out: "), err
    assert "symbolic link" in err and name in err
    assert outside.read_text(encoding="utf-8") == "not matec's\n"
    assert {p.name for p in out.iterdir()} == {"dangling.csv", name}


@pytest.mark.parametrize(
    ("argv", "link"),
    [
        (["bound", str(TINY)], "bound/bounds.json"),
        (["solve", str(TINY), "--workers", "0"], "summary.json"),
        (["validate", str(TINY), "--algorithm", "nsga2"], "validate/validation.csv"),
        (["validate", str(TINY), "--algorithm", "nsga2"], "results.sqlite"),  # solve's store
    ],
    ids=lambda v: v if isinstance(v, str) else v[0],
)
def test_a_link_in_the_default_folder_is_not_written_through(
    argv: list[str], link: str, tmp_path: Path, monkeypatch, capsys
) -> None:
    """Without --out the default folder out/<instance>/ is checked the same way: a link
    there under a name the command writes is refused before any work."""
    monkeypatch.chdir(tmp_path)
    target = tmp_path / "outside.txt"
    target.write_text("not matec's\n", encoding="utf-8")
    path = tmp_path / "out" / "tiny-6x6-3t-2a" / link
    path.parent.mkdir(parents=True)
    path.symlink_to(target)
    code, printed, err = _run(capsys, argv)
    assert code == 1 and err.count("\n") == 1, (code, printed, err)
    assert "symbolic link" in err and path.name in err
    assert target.read_text(encoding="utf-8") == "not matec's\n"


@pytest.mark.parametrize(("name", "head"), [("model.LP", "\\* Source Pyomo"), ("model.Mps", "*")])
def test_a_model_export_in_capitals_is_written(
    name: str, head: str, tmp_path: Path, capsys
) -> None:
    """`--lp model.LP` passes the suffix check (any case) and is written in that format (Pyomo
    could not infer the format: a ValueError traceback)."""
    path = tmp_path / name
    code, out, err = _run(capsys, ["milp", str(TINY), "--scenario", KEY, "--lp", str(path)])
    assert code == 0 and "Traceback" not in err, err
    assert path.read_text(encoding="utf-8").startswith(head)


def test_a_front_written_onto_the_instance_is_refused(tmp_path: Path, capsys) -> None:
    """`matec milp x-2.json --objective front --out x.json` writes its points to x-1.json,
    x-2.json, ...: refused before the solve, the instance kept (it was overwritten by point
    2); a folder where point 1 goes is refused before the solve too (it failed after it)."""
    inst = tmp_path / "x-2.json"
    inst.write_bytes(TINY.read_bytes())
    argv = ["milp", str(inst), "--scenario", KEY, "--objective", "front"]
    code, out, err = _run(capsys, [*argv, "--out", str(tmp_path / "x.json")])
    assert code == 1 and out == "", (code, out, err)
    assert err.startswith("matec: error: --out: the front's files x-1.json, ...") and "x-2" in err
    assert inst.read_bytes() == TINY.read_bytes()
    (tmp_path / "y-1.json").mkdir()
    code, out, err = _run(capsys, [*argv, "--out", str(tmp_path / "y.json")])
    assert code == 1 and out == "" and "is a folder" in err, (code, out, err)
