"""The foundation commands: matec instance check|show|import and matec schedule check."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import INSTANCES, straight_route
from matec.cli import main
from matec.instance import load_instance
from matec.schedule import Schedule, save_schedule

BAD = Path(__file__).parent / "data" / "instances"
MATEC = Path(sys.executable).with_name("matec")
TINY = INSTANCES / "tiny-6x6-3t-2a.json"


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_instance_check_ok(capsys):
    """A good file: exit 0 and one summary line."""
    code, out, err = _run(capsys, "instance", "check", str(INSTANCES / "paper-10x10-5t-3a.json"))
    assert code == 0 and err == ""
    assert out == (
        "ok  paper-10x10-5t-3a: 10x10 grid, 5 tasks, 3 AGVs, 2 workstations, energy "
        "model per_second, return_to_depot=true\n"
    )


@pytest.mark.parametrize(
    "name, field",
    [
        ("agv-on-storage", "agvs[0].start"),
        ("unknown-top-key", "colour"),
        ("zero-lift-time", "parameters.lift_time"),
        ("malformed-json", str(BAD / "malformed-json.json")),
    ],
)
def test_instance_check_bad_is_one_line_exit_1(capsys, name, field):
    """A bad file: exit 1, one stderr line naming the field, nothing on stdout."""
    code, out, err = _run(capsys, "instance", "check", str(BAD / f"{name}.json"))
    assert code == 1 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"matec: error: {field}: ")


def test_instance_show_draws_depots_and_tasks(capsys):
    """The picture has the grid rows, digits for depots, letters for pods and the aisle labels."""
    code, out, _ = _run(capsys, "instance", "show", str(TINY))
    lines = out.splitlines()
    assert code == 0
    assert lines[1:7] == ["......", ".Pa.P.", ".cP.b.", "......", "1....2", "...W.."]
    assert "  a = K1 at [2, 1], aisle L2" in lines


def test_schedule_check_valid_and_invalid(capsys, tmp_path, tiny):
    """A valid schedule exits 0; the same schedule with a wrong G2 exits 1 naming G2."""
    routes = [
        straight_route(tiny, "A1", ("K3",)),
        straight_route(tiny, "A2", ("K1", "K2"), delay=40),
    ]
    s = Schedule(tiny.name, routes).with_objectives(tiny)
    good = tmp_path / "good.json"
    save_schedule(s, good)
    code, out, _ = _run(capsys, "schedule", "check", str(good), str(TINY))
    assert code == 0 and out.startswith("valid; recomputed G1=128  G2=98")
    data = json.loads(good.read_text())
    data["objectives"]["G2"] = 97
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    code, out, _ = _run(capsys, "schedule", "check", str(bad), str(TINY))
    assert code == 1
    assert out.splitlines()[1] == "[objective] G2 stated 97, recomputed 98"


def test_schedule_check_bad_file_is_exit_1(capsys, tmp_path):
    """A schedule file that is not JSON: exit 1 with one line."""
    bad = tmp_path / "s.json"
    bad.write_text("{")
    code, _, err = _run(capsys, "schedule", "check", str(bad), str(TINY))
    assert code == 1 and err.count("\n") == 1 and str(bad) in err


def test_instance_import_writes_a_valid_instance(capsys, tmp_path):
    """Importing a MovingAI map writes a file that loads, with the requested counts."""
    src = tmp_path / "hall.map"
    src.write_text(
        "type octile\nheight 5\nwidth 7\nmap\n.......\n.@@@@..\n.......\n.......\n.......\n"
    )
    out = tmp_path / "hall.json"
    code, stdout, _ = _run(
        capsys,
        "instance",
        "import",
        str(src),
        "--tasks",
        "3",
        "--agvs",
        "2",
        "--stations",
        "1",
        "--seed",
        "9",
        "--out",
        str(out),
    )
    assert code == 0 and stdout.startswith(f"wrote {out}")
    inst = load_instance(out)
    assert (len(inst.tasks), len(inst.agvs), len(inst.workstations)) == (3, 2, 1)
    assert inst.name == "hall" and inst.grid.rows[1].startswith(".PPPP.")


def test_instance_import_prints_json_and_reports_bad_maps(capsys, tmp_path):
    """Without --out the JSON goes to stdout; a bad map is one error line and exit 1."""
    src = tmp_path / "hall.map"
    src.write_text("type octile\nheight 4\nwidth 6\nmap\n......\n.@@...\n......\n......\n")
    code, stdout, _ = _run(
        capsys, "instance", "import", str(src), "--tasks", "1", "--agvs", "1", "--stations", "1"
    )
    assert code == 0 and json.loads(stdout)["format"] == "matec-instance/1"
    code, _, err = _run(
        capsys, "instance", "import", str(src), "--tasks", "9", "--agvs", "1", "--stations", "1"
    )
    assert code == 1 and err == "matec: error: tasks: need 1..2 tasks on this map, got 9\n"


def test_usage_errors_exit_2(capsys):
    """Unknown commands, missing arguments and no command at all are usage errors (exit 2)."""
    for argv in (["frobnicate"], ["instance"], ["instance", "check"], ["schedule", "check", "x"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2, argv
    assert main([]) == 2
    capsys.readouterr()


@pytest.mark.skipif(not MATEC.exists(), reason=f"console script not installed at {MATEC}")
def test_console_script_help_and_no_traceback():
    """The installed `matec`: --help teaches the commands; a bad file gives no traceback."""
    help_run = subprocess.run([str(MATEC), "--help"], capture_output=True, text=True, timeout=60)
    assert help_run.returncode == 0
    for word in ("instance", "schedule", "typical session"):
        assert word in help_run.stdout
    bad = subprocess.run(
        [str(MATEC), "instance", "check", str(BAD / "two-tasks-one-pod.json")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 1 and "Traceback" not in bad.stderr
    assert bad.stderr.strip() == (
        "matec: error: tasks[2].pod: pod [2, 1] is also the pod of task K1"
    )


def test_summary_reads_rows_by_columns_with_plurals(capsys):
    """The 21x47 instance is a 21x47 grid (rows x columns, as named); one workstation is one."""
    code, out, _ = _run(capsys, "instance", "check", str(INSTANCES / "paper-21x47-36t-5a.json"))
    assert code == 0 and ": 21x47 grid, 36 tasks, 5 AGVs, 3 workstations," in out
    code, out, _ = _run(capsys, "instance", "check", str(TINY))
    assert ": 6x6 grid, 3 tasks, 2 AGVs, 1 workstation," in out


def test_task_marks_never_repeat_past_z(capsys):
    """36 tasks: a-z once each, then '*' (never a letter again), each listed with its cell."""
    code, out, _ = _run(capsys, "instance", "show", str(INSTANCES / "paper-21x47-36t-5a.json"))
    key = [line for line in out.splitlines() if line.startswith("  ") and "= K" in line]
    marks = [line.split()[0] for line in key]
    assert code == 0 and len(marks) == 36
    assert marks[:26] == list("abcdefghijklmnopqrstuvwxyz") and set(marks[26:]) == {"*"}
    assert "  * = K27 at [46, 12]" in out


def test_names_with_terminal_escapes_are_refused_and_shown_escaped(capsys, tmp_path):
    """An instance name with an escape sequence is refused naming the field; the message shows
    it escaped (nothing reaches the terminal raw)."""
    data = json.loads(TINY.read_text())
    data["name"] = "evil\x1b]0;pwned\x07\x1b[2J"
    path = tmp_path / "evil.json"
    path.write_text(json.dumps(data))
    for argv in (["instance", "check", str(path)], ["instance", "show", str(path)]):
        code, out, err = _run(capsys, *argv)
        assert code == 1 and out == "" and err.startswith("matec: error: name: must be printable")
        assert "\x1b" not in err and "\x07" not in err and "evil" in err


def test_schedule_check_against_another_instance_stops_there(capsys, tmp_path, tiny):
    """A schedule of the tiny instance checked against the reference: one line, exit 1, no
    violation list."""
    routes = [
        straight_route(tiny, "A1", ("K3",)),
        straight_route(tiny, "A2", ("K1", "K2"), delay=40),
    ]
    path = tmp_path / "s.json"
    save_schedule(Schedule(tiny.name, routes).with_objectives(tiny), path)
    code, out, err = _run(
        capsys, "schedule", "check", str(path), str(INSTANCES / "paper-10x10-5t-3a.json")
    )
    assert code == 1 and out == ""
    assert err.count("\n") == 1 and "schedule of instance 'tiny-6x6-3t-2a'" in err


def test_schedule_check_prints_integral_energies_as_integers(capsys, tmp_path, tiny):
    """G3/G4 are printed as whole joules (37100), never in e-notation or with '.0'."""
    routes = [
        straight_route(tiny, "A1", ("K3",)),
        straight_route(tiny, "A2", ("K1", "K2"), delay=40),
    ]
    path = tmp_path / "s.json"
    save_schedule(Schedule(tiny.name, routes).with_objectives(tiny), path)
    code, out, _ = _run(capsys, "schedule", "check", str(path), str(TINY))
    first = out.splitlines()[0]
    assert code == 0 and "e+" not in first and ".0 " not in first + " "
    assert all(part.split("=")[1].isdigit() for part in first.split("recomputed ")[1].split())


def test_help_points_to_readme_sections_that_exist(capsys):
    """Every "README section '...'" that `matec --help` names is a heading of the README."""
    import re

    from matec.cli import build_parser

    text = build_parser().format_help()
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    headings = {line.lstrip("#").strip() for line in readme.splitlines() if line.startswith("#")}
    named = re.findall(r"README section '([^']+)'", text)
    assert named and set(named) <= headings, (named, headings)
