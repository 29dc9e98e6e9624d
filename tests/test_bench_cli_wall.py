"""bench_cli_wall.py reads what each run printed: `matec milp`'s status, `matec solve`'s front."""

from __future__ import annotations

import math
import runpy

import pytest

from conftest import ROOT

outcome = runpy.run_path(str(ROOT / "scripts" / "bench_cli_wall.py"))["outcome"]

SOLVE_REPORT = """\
                       |P_final| (front points)   10                           16
                         distinct front vectors    4
every solve was conclusive: the front is exact (whole problem)
"""


def test_a_milp_run_is_its_status_and_objectives() -> None:
    out = "status       optimal\nobjectives   G1=210  G2=95\n"
    assert outcome(out, 0) == ("optimal", "G1=210 G2=95")


def test_a_solve_run_is_its_exact_front_and_sizes() -> None:
    assert outcome(SOLVE_REPORT, 0) == (
        "exact",
        "|P_final| (front points) 10 distinct front vectors 4",
    )
    # a front that is not proven, or another size, is not the same result
    assert outcome(SOLVE_REPORT.replace("the front is exact", "NOT PROVEN"), 0)[0] == "exit 0"
    assert outcome(SOLVE_REPORT.replace("vectors    4", "vectors    5"), 0)[1].endswith("5")


def test_nothing_printed_is_the_exit_code() -> None:
    assert outcome("", 2) == ("exit 2", "")


def test_a_ratio_over_zero_seconds_is_nan_not_a_crash() -> None:
    """A command that prints solve_seconds=0.000 (the joint-state search closed it) used to end
    the benchmark in a ZeroDivisionError after every run was done."""
    ratio = runpy.run_path(str(ROOT / "scripts" / "bench_cli_wall.py"))["ratio"]
    assert ratio(1.0, 2.0) == 0.5
    assert math.isnan(ratio(0.3, 0.0))


def test_the_command_runs_in_the_users_folder(tmp_path, monkeypatch, capsys) -> None:
    """A relative output of the measured command lands in the current folder (it used to land
    in the repository, the child's working folder); --after must be a source tree (it used to
    measure the installed matec when it was not)."""
    from matec.errors import MatecInputError

    main = runpy.run_path(str(ROOT / "scripts" / "bench_cli_wall.py"))["main"]
    monkeypatch.chdir(tmp_path)
    tiny = str(ROOT / "instances" / "tiny-6x6-3t-2a.json")
    command = ["--", "plan", tiny, "--out", "fuzz-wall-plan.json"]
    with pytest.raises(MatecInputError, match="--after: .* is no source tree"):
        main(["--before", str(ROOT), "--after", str(tmp_path), "--repeat", "1", *command])
    main(["--before", str(ROOT), "--repeat", "1", *command])
    assert (tmp_path / "fuzz-wall-plan.json").is_file()
    assert not (ROOT / "fuzz-wall-plan.json").exists()
