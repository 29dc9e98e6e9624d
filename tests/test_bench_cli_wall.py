"""bench_cli_wall.py reads what each run printed: `matec milp`'s status, `matec solve`'s front."""

from __future__ import annotations

import runpy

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
