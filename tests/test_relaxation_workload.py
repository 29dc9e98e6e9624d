"""The one enumeration guard: scenario counts and capacity-bound work before anything starts."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from conftest import INSTANCES
from matec.cli import main
from matec.errors import MatecInputError
from matec.instance import dumps_instance, load_instance
from matec.relaxation.capacity import (
    CAPACITY_WORK_LIMIT,
    affordable_instance,
    combinations_per_scenario,
)
from matec.relaxation.enumerate import compositions
from matec.relaxation.workload import ENUMERATION_LIMIT, check_enumerable, enumeration_work

BIG = INSTANCES / "paper-21x47-36t-5a.json"


@pytest.fixture(scope="module")
def eight_by_three():
    """8 tasks / 3 AGVs of the 21x47 layout: 846,720 scenarios, unaffordable capacity bounds."""
    big = load_instance(BIG)
    return dataclasses.replace(big, name="eight", tasks=big.tasks[:8], agvs=big.agvs[:3])


def test_reference_work_is_counted_exactly(reference) -> None:
    """720 scenarios; 5! x (sum over the 6 compositions of 2^5 x orders) capacity combinations,
    the same sum the capacity bound iterates."""
    work = check_enumerable(reference, command="relax", instead="-", capacity=True)
    assert work.scenarios == 720
    expected = math.factorial(5) * sum(combinations_per_scenario(2, c) for c in compositions(5, 3))
    assert work.capacity_combinations == expected == 576_000
    assert work.capacity_per_scenario == 2**5 * math.factorial(5) // (2 * 2 * 1) == 960  # (2,2,1)
    assert work.capacity_affordable() and affordable_instance(reference)


def test_too_many_scenarios_name_the_size_and_the_alternative() -> None:
    """36 tasks / 5 AGVs: refused with the count and the sentence given."""
    with pytest.raises(
        MatecInputError,
        match=r"solve: 36 tasks / 5 AGVs give 1\.9e\+46 "
        r"scenarios, more than the 5,000,000 .*; run plan",
    ) as exc:
        check_enumerable(load_instance(BIG), command="solve", instead="run plan")
    assert exc.value.field == "solve"
    assert enumeration_work(load_instance(BIG)).capacity_combinations is None  # never computed


def test_capacity_bound_cost_is_checked(eight_by_three) -> None:
    """846,720 scenarios are enumerable, but their capacity bounds are not: refused when asked
    for, and `auto` falls back to the MDTSP bounds without reading a key."""
    work = check_enumerable(eight_by_three, command="solve", instead="-")
    assert work.scenarios == 846_720 <= ENUMERATION_LIMIT
    assert work.capacity_combinations > CAPACITY_WORK_LIMIT
    with pytest.raises(MatecInputError, match="combinations.*--relaxation mdtsp"):
        check_enumerable(eight_by_three, command="solve", instead="-", capacity=True)
    assert not affordable_instance(eight_by_three)


def test_relax_capacity_on_eight_tasks_is_refused(eight_by_three, tmp_path, capsys) -> None:
    """`matec relax --capacity` on 8 tasks / 3 AGVs: one line naming the work, exit 1."""
    path = tmp_path / "eight.json"
    path.write_text(dumps_instance(eight_by_three), encoding="utf-8")
    assert main(["relax", str(path), "--capacity"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "846,720 scenarios" in err and "without --capacity" in err


def test_solve_on_36_tasks_names_bnb_plan_and_heuristic(tmp_path, capsys) -> None:
    """`matec solve` on the 36-task set: exit 1, one line, three ways forward, nothing written."""
    assert main(["solve", str(BIG), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    for hint in ("--method bnb --time-budget", "matec plan", "matec heuristic"):
        assert hint in err
    assert not (tmp_path / "o").exists()
    assert json.loads(BIG.read_text())["name"] == "paper-21x47-36t-5a"
