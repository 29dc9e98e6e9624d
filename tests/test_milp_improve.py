"""The start schedule's local improvement: valid, never worse, and on the reference case optimal."""

from __future__ import annotations

import pytest

from matec.milp import deadlines as deadlines_module
from matec.milp.deadlines import DeadlineSearch, quick_start
from matec.milp.formulation import SolverSettings
from matec.milp.horizon import HorizonBounds
from matec.milp.improve import improve_schedule
from matec.milp.network import build_network, idle_blocks
from matec.milp.upper import prioritized_schedule
from matec.scenario import Scenario
from matec.search.generate import corridor_of_three, generate_case
from matec.validator import validate_schedule

LEX = ("G1", "G3", "G2", "G4")


def _key(o):
    return tuple(o.as_dict()[n] for n in LEX)


def _improved(instance, scenario, slack=14):
    start = prioritized_schedule(instance, scenario, slack)
    assert start is not None
    hb = HorizonBounds.of(instance, scenario)
    blocked = idle_blocks(instance, dict(scenario.items()))
    nets = {
        a: build_network(instance, a, tasks, hb.times[a] + slack, blocked)
        for a, tasks in scenario.items()
        if tasks
    }
    return start, improve_schedule(instance, scenario, start, nets, blocked, _key)


def test_improvement_reaches_the_lexicographic_optimum_of_the_hardest_reference_scenario(
    reference,
):
    """Prioritized planning gives (211, 83600, 95, 37900); rerouting one AGV at a time against
    the others reaches (210, 81300, 95, 35800), the proven lexicographic optimum (the MILP's, in
    models/staged.md), as a valid schedule whose carried values are the validator's."""
    scenario = Scenario.from_key(reference, "A1:K2,K3|A2:K1|A3:K5,K4")
    start, better = _improved(reference, scenario)
    assert _key(start.values()) == (211, 83600, 95, 37900)
    report = validate_schedule(better, reference)
    assert report.ok, report.summary()
    assert report.objectives == better.values()
    assert _key(better.values()) == (210, 81300, 95, 35800)


def _case_with_start(n: int):
    """The n-th generated case (in seed order) that prioritized planning can route: the
    improvement needs a start (cases without one are the probe's job)."""
    seeds = iter(range(10 * (n + 1)))
    found = -1
    while found < n:
        case = generate_case(next(seeds))
        start = prioritized_schedule(case.instance, case.scenario, 14)
        found += start is not None
    return case, start


@pytest.mark.parametrize("n", range(6))
def test_improvement_is_valid_and_never_worse_on_generated_cases(n):
    case, start = _case_with_start(n)
    _, better = _improved(case.instance, case.scenario)
    report = validate_schedule(better, case.instance)
    assert report.ok, report.summary()
    assert report.objectives == better.values()
    assert _key(better.values()) <= _key(start.values())


def test_quick_start_keeps_the_improved_start_and_says_so(monkeypatch):
    """The corridor of three: the start goes through the improvement (logged when it helps)
    and stays a valid schedule; switched off, the planning schedule is kept as it is."""
    instance, scenario = corridor_of_three()
    settings = SolverSettings()
    hb = HorizonBounds.of(instance, scenario)
    search = DeadlineSearch(instance, scenario, "staged", settings, hb)
    assert quick_start(search) is None
    assert search.start is not None
    assert validate_schedule(search.start, instance).ok
    monkeypatch.setattr(deadlines_module, "IMPROVE_START", False)
    plain = DeadlineSearch(instance, scenario, "staged", settings, hb)
    quick_start(plain)
    assert plain.start is not None
    assert _key(search.start.values()) <= _key(plain.start.values())
    improved = any(line.startswith("start improved") for line in search.log)
    assert improved == (_key(search.start.values()) < _key(plain.start.values()))


def _free_by_definition(arc, res, depots_later) -> bool:
    """The reservation rule for one arc, second by second (the oracle of ``free_arcs``)."""
    from matec.milp.network import MOVE

    if arc.kind == MOVE and (arc.to, arc.cell, arc.t) in res.moves:
        return False  # a planned AGV makes the opposite move in the same second
    for s in range(arc.t + 1, arc.t + arc.duration + 1):
        if (arc.to, s) in res.cells or (arc.to in res.parked and s >= res.parked[arc.to]):
            return False
        if s <= 1 and arc.to in depots_later:
            return False
    return True


@pytest.mark.parametrize("seed", range(6))
def test_free_arcs_follow_the_reservations_second_by_second(seed):
    """``free_arcs`` (all arcs at once, numpy) against the rule per arc and second on generated
    cases: every other AGV of a planning schedule reserved (cells, moves, parking from its
    finish), an idle block parked from 0, and the depots of AGVs planned later; both answers
    occur."""
    from matec.milp.upper import _Reservations, free_arcs

    case, start = _case_with_start(seed)
    instance, scenario = case.instance, case.scenario
    busy = [a for a, tasks in scenario.items() if tasks]
    blocked = idle_blocks(instance, dict(scenario.items()))
    agv = busy[seed % len(busy)]
    res = _Reservations()
    for c in blocked:
        res.parked[c] = 0
    for route in start.agvs:
        if route.id != agv and scenario.tasks_of(route.id):
            res.add(route.positions)
    later = {instance.agv(a).start for a in busy if a != agv}
    hb = HorizonBounds.of(instance, scenario)
    net = build_network(instance, agv, scenario.tasks_of(agv), hb.times[agv] + 14, blocked)
    for depots in (set(), later):
        got = free_arcs(net, res, depots).tolist()
        expected = [_free_by_definition(arc, res, depots) for arc in net.arcs]
        assert got == expected
        assert (True in got) and (len(busy) == 1 or False in got)
