"""Ctrl-C during a scenario's exact solve keeps what was found.

`matec milp` lost everything found so far on Ctrl-C (or SIGTERM): the interrupt went up to the
CLI's handler, which printed "interrupted" with nothing written. The solves now raise
:class:`~matec.milp.solve.MilpInterrupted`: a front with the points of the zones searched so
far and the start schedule (non-dominated), a lexicographic solve with its start or planner's
schedule; each validated, ``time_limit`` with the relaxation's bound and a gap. The command
reports and writes them and exits 130.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest

from conftest import INSTANCES
from matec.instance import load_instance
from matec.milp import cbs_zones, solvers
from matec.milp import levels as levels_module
from matec.milp import solve as solve_module
from matec.milp.solve import INTERRUPTED, MilpInterrupted, solve_scenario, solve_scenario_front
from matec.scenario import Scenario
from matec.schedule import load_schedule
from matec.validator import validate_schedule
from test_cli_bad_input import run_cli

pytestmark = pytest.mark.solver

TINY = INSTANCES / "tiny-6x6-3t-2a.json"
KEY = "A1:K1,K2|A2:K3"  # two points, both zones answered by the conflict-based search


def _interrupt_on_call(monkeypatch, owner, name: str, call: int) -> list[int]:
    """Make ``owner.name`` raise KeyboardInterrupt on its ``call``-th call (counted)."""
    real = getattr(owner, name)
    calls: list[int] = []

    def counted(*args, **kwargs):
        calls.append(1)
        if len(calls) == call:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(owner, name, counted)
    return calls


def _vectors(results) -> list[tuple[float, ...]]:
    return [r.objectives.as_tuple() for r in results]


def _weakly_dominated_by_some(vector: tuple[float, ...], front: list[tuple[float, ...]]) -> bool:
    return any(all(f <= v for f, v in zip(point, vector, strict=True)) for point in front)


def _check_unproven_points(results, instance, front: list[tuple[float, ...]]) -> None:
    """Each kept point: a valid schedule whose values the validator recomputes, not proven,
    with a bound and a gap, at least as good as no true point; none dominates another."""
    assert results
    for r in results:
        report = validate_schedule(r.schedule, instance)
        assert report.ok, report
        assert report.objectives.as_tuple() == r.objectives.as_tuple()
        assert r.status == "time_limit" and INTERRUPTED in r.certificate
        assert r.gap is not None and r.proof["bound"]
        assert _weakly_dominated_by_some(r.objectives.as_tuple(), front)
    vectors = _vectors(results)
    for i, v in enumerate(vectors):
        assert not any(j != i and _weakly_dominated_by_some(v, [w]) for j, w in enumerate(vectors))


def test_an_interrupted_front_keeps_the_zones_searched_so_far(monkeypatch) -> None:
    """Ctrl-C in the second zone's search: the first zone's point comes back, one of the
    true front's two points."""
    instance = load_instance(TINY)
    scenario = Scenario.from_key(instance, KEY)
    front = _vectors(solve_scenario_front(instance, scenario))
    assert len(front) == 2
    calls = _interrupt_on_call(monkeypatch, solve_module, "zone_by_search", 2)
    with pytest.raises(MilpInterrupted) as stop:
        solve_scenario_front(instance, scenario)
    assert len(calls) == 2
    _check_unproven_points(stop.value.results, instance, front)
    assert _vectors(stop.value.results) == [front[0]]  # the first zone holds the least G1
    assert isinstance(stop.value, KeyboardInterrupt)  # callers that do not handle it


def test_an_interrupted_solve_of_a_zone_keeps_the_start_schedule(monkeypatch) -> None:
    """Without the search's zones the model answers them; Ctrl-C in its first solve keeps
    the planner's start schedule (the child process or thread of the solve is ended)."""
    instance = load_instance(TINY)
    scenario = Scenario.from_key(instance, KEY)
    front = _vectors(solve_scenario_front(instance, scenario))
    monkeypatch.setattr(cbs_zones, "CBS_ZONES", False)
    _interrupt_on_call(monkeypatch, solvers.DirectHighs, "solve", 1)
    with pytest.raises(MilpInterrupted) as stop:
        solve_scenario_front(instance, scenario)
    _check_unproven_points(stop.value.results, instance, front)
    assert "the start schedule kept" in " ".join(stop.value.results[0].proof["search"])


def test_matec_milp_writes_the_points_found_before_ctrl_c(
    monkeypatch, tmp_path: Path, capsys
) -> None:
    """`matec milp --objective front --out` interrupted: exit 130, the points so far printed
    and written (files the validator accepts), and the command says the front is not proven."""
    _interrupt_on_call(monkeypatch, solve_module, "zone_by_search", 2)
    out = tmp_path / "sched.json"
    argv = ["milp", str(TINY), "--scenario", KEY, "--objective", "front", "--out", str(out)]
    code, text, err = run_cli(capsys, argv)
    assert code == 130, err
    assert "--- point 1 of 1" in text and "status       time_limit" in text
    assert "interrupted: 1 point(s) of the front found so far" in err and "Traceback" not in err
    written = load_schedule(tmp_path / "sched-1.json")
    assert validate_schedule(written, load_instance(TINY)).ok
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sched-1.json"]


def test_an_interrupted_lexicographic_solve_keeps_its_start(monkeypatch) -> None:
    """Ctrl-C in the first level: the start schedule comes back, valid, not proven, with a
    gap to the relaxation bound, no better than the optimum."""
    instance = load_instance(TINY)
    scenario = Scenario.from_key(instance, KEY)
    best = solve_scenario(instance, scenario)
    assert best.status == "optimal"
    _interrupt_on_call(monkeypatch, levels_module, "first_level", 1)
    with pytest.raises(MilpInterrupted) as stop:
        solve_scenario(instance, scenario)
    (kept,) = stop.value.results
    _check_unproven_points([kept], instance, [best.objectives.as_tuple()])
    assert kept.objectives.G1 >= best.objectives.G1
    again = pickle.loads(pickle.dumps(stop.value))  # as a worker process sends it back
    assert isinstance(again, MilpInterrupted) and again.results[0].objectives == kept.objectives


def test_an_interrupt_before_any_schedule_is_a_plain_interrupt(monkeypatch) -> None:
    """Nothing found yet (Ctrl-C while the start is planned): a KeyboardInterrupt, not an
    empty answer."""
    instance = load_instance(TINY)
    _interrupt_on_call(monkeypatch, solve_module, "quick_start", 1)
    with pytest.raises(KeyboardInterrupt) as stop:
        solve_scenario(instance, Scenario.from_key(instance, KEY))
    assert not isinstance(stop.value, MilpInterrupted)


def test_matec_milp_writes_the_start_schedule_on_ctrl_c(
    monkeypatch, tmp_path: Path, capsys
) -> None:
    """`matec milp --out` interrupted in the first level: exit 130, the kept schedule printed
    and written."""
    _interrupt_on_call(monkeypatch, levels_module, "first_level", 1)
    out = tmp_path / "sched.json"
    code, text, err = run_cli(capsys, ["milp", str(TINY), "--scenario", KEY, "--out", str(out)])
    assert code == 130, err
    assert "status       time_limit" in text and INTERRUPTED in text
    assert "interrupted: the best schedule found so far reported" in err
    assert validate_schedule(load_schedule(out), load_instance(TINY)).ok
