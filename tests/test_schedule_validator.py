"""The schedule validator: hand-made valid schedules, each violation kind, G1..G4 by hand.

The base schedule on the tiny instance: A1 serves K3 (finish 30); A2 waits 40 s at its depot and
then serves K1, K2 (finish 98). Each test damages it in one way and checks the kind, AGV, second
and cell the validator reports.
"""

from __future__ import annotations

import copy
import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import straight_route, walk
from matec.errors import MatecInputError
from matec.grid import Cell
from matec.instance import instance_from_dict, instance_to_dict
from matec.objectives import Objectives
from matec.schedule import (
    AGVRoute,
    Event,
    Schedule,
    compute_objectives,
    load_schedule,
    save_schedule,
    schedule_from_dict,
    schedule_to_dict,
)
from matec.validator import validate_schedule


def _base(tiny) -> Schedule:
    return Schedule(
        tiny.name,
        [straight_route(tiny, "A1", ("K3",)), straight_route(tiny, "A2", ("K1", "K2"), delay=40)],
    )


def _shift(route: AGVRoute, after: int, delta: int) -> None:
    """Move every event starting after second ``after`` by ``delta`` seconds."""
    route.events = [
        Event(e.t + delta, e.kind, e.task, e.station) if e.t > after else e for e in route.events
    ]


def _detour(instance, route: AGVRoute, target: Cell, at: int = 0) -> int:
    """Insert a shortest round trip to ``target`` after second ``at``; returns its length."""
    here = route.positions[at]
    out = walk(instance, here, target)
    back = walk(instance, target, here)
    trip = out + back
    route.positions[at + 1 : at + 1] = trip
    _shift(route, at, len(trip))
    return len(trip)


def _only(report, kind):
    found = [v for v in report.violations if v.kind == kind]
    assert found, report.summary()
    return found


def test_base_schedule_is_valid(tiny):
    """The hand-made base schedule passes and its objectives are recomputed from positions."""
    report = validate_schedule(_base(tiny), tiny)
    assert report.ok, report.summary()
    assert report.agv_times == {"A1": 30, "A2": 98}
    assert report.objectives.G1 == 128 and report.objectives.G2 == 98


def test_vertex_conflict(tiny):
    """A1 walks to A2's depot while A2 waits there: one vertex conflict at t=5, cell (5,4)."""
    s = _base(tiny)
    _detour(tiny, s.route("A1"), (5, 4))
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"vertex_conflict"}, report.summary()
    (v,) = report.violations
    assert (v.agv, v.t, v.cell) == ("A1", 5, (5, 4))
    assert "A1, A2" in v.message


def test_swap_conflict(tiny):
    """A1 and A2 walk towards each other along row 4 and pass through each other twice."""
    s = _base(tiny)
    _detour(tiny, s.route("A1"), (3, 4))
    _detour(tiny, s.route("A2"), (2, 4))
    assert s.route("A1").positions[2:5] == [(2, 4), (3, 4), (2, 4)]
    assert s.route("A2").positions[2:5] == [(3, 4), (2, 4), (3, 4)]
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"swap_conflict"}, report.summary()
    assert [(v.agv, v.t, v.cell) for v in report.violations] == [
        ("A1", 2, (2, 4)),
        ("A1", 3, (3, 4)),
    ]


def test_finished_agv_still_occupies_its_cell(tiny):
    """A1 finished at t=30 on its depot (0,4); A2 passing there later is a vertex conflict."""
    s = _base(tiny)
    a2 = s.route("A2")
    _detour(tiny, a2, (0, 4), at=35)
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"vertex_conflict"}, report.summary()
    (v,) = report.violations
    assert v.cell == (0, 4) and v.t == 40 and v.t > s.route("A1").finish


def test_short_dwell(tiny):
    """A1 leaves the workstation one second early: a dwell violation at the second it is gone."""
    s = _base(tiny)
    a1 = s.route("A1")
    del a1.positions[11]  # one of the nine seconds 11..19 at W1 (3, 5)
    _shift(a1, 11, -1)
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"dwell"}, report.summary()
    (v,) = report.violations
    assert (v.agv, v.t, v.cell) == ("A1", 19, (2, 5))
    assert "8 s" in v.message


def test_teleport(tiny):
    """A1 skips a cell on its way to the workstation: a jump from (2,3) to (3,4) at t=8."""
    s = _base(tiny)
    a1 = s.route("A1")
    del a1.positions[9]  # (3, 3)
    _shift(a1, 9, -1)
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"teleport"}, report.summary()
    (v,) = report.violations
    assert (v.agv, v.t, v.cell) == ("A1", 8, (2, 3))


def test_pod_of_another_agv_entered(tiny):
    """A1 drives into K1's pod (2,1), A2's task: forbidden at the second it is there."""
    s = _base(tiny)
    _detour(tiny, s.route("A1"), (2, 1))
    assert s.route("A1").positions[7] == (2, 1)  # 7 steps: round the blocks via column 3
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"forbidden_cell"}, report.summary()
    (v,) = report.violations
    assert (v.agv, v.t, v.cell) == ("A1", 7, (2, 1))
    assert "pod cell" in v.message


def test_own_pod_entered_outside_its_leg(tiny):
    """A2 visits its second pod K2 (4,2) while waiting for its first task: outside the leg."""
    s = _base(tiny)
    _detour(tiny, s.route("A2"), (4, 2))
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"forbidden_cell"}, report.summary()
    (v,) = report.violations
    assert (v.agv, v.t, v.cell) == ("A2", 3, (4, 2))


def test_workstation_passed_through_is_forbidden(tiny):
    """The workstation is a service cell: being there on a leg not ending there is forbidden."""
    s = _base(tiny)
    _detour(tiny, s.route("A2"), (3, 5))
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"forbidden_cell"}, report.summary()
    assert report.violations[0].cell == (3, 5) and "workstation" in report.violations[0].message


def test_obstacle_cell(tiny):
    """With an obstacle at (5,3) above A2's depot, stepping onto it is reported."""
    data = instance_to_dict(tiny)
    data["grid"][3] = ".....#"
    walled = instance_from_dict(data)
    s = Schedule(
        walled.name,
        [
            straight_route(walled, "A1", ("K3",)),
            straight_route(walled, "A2", ("K1", "K2"), delay=40),
        ],
    )
    assert validate_schedule(s, walled).ok
    s.route("A2").positions[10] = (5, 3)
    report = validate_schedule(s, walled)
    assert report.kinds() == {"forbidden_cell"}, report.summary()
    (v,) = report.violations
    assert (v.agv, v.t, v.cell) == ("A2", 10, (5, 3)) and "obstacle" in v.message


def test_off_grid_position(tiny):
    """A position outside the grid is reported (and does not crash the other checks)."""
    s = _base(tiny)
    s.route("A2").positions[10] = (6, 4)
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"off_grid"}
    assert (report.violations[0].t, report.violations[0].cell) == (10, (6, 4))


def test_wrong_start(tiny):
    """A1 begins one cell away from its depot."""
    s = _base(tiny)
    a1 = s.route("A1")
    a1.positions[0] = a1.positions[1]
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"start"}, report.summary()
    (v,) = report.violations
    assert (v.agv, v.t, v.cell) == ("A1", 0, (1, 4))


def test_missing_return_to_depot(tiny):
    """A1 stops one step short of its depot."""
    s = _base(tiny)
    s.route("A1").positions.pop()
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"return_to_depot"}, report.summary()
    (v,) = report.violations
    assert (v.agv, v.t, v.cell) == ("A1", 29, (0, 3))


def test_without_return_the_route_ends_at_the_last_release(tiny):
    """return_to_depot=false: ending exactly at the release is valid, staying longer is not."""
    inst = tiny.with_parameters(return_to_depot=False)
    s = Schedule(
        inst.name,
        [straight_route(inst, "A1", ("K3",)), straight_route(inst, "A2", ("K1", "K2"), delay=40)],
    )
    report = validate_schedule(s, inst)
    assert report.ok, report.summary()
    assert report.agv_times["A1"] == 24 + 3
    s.route("A1").positions.append((1, 2))
    report = validate_schedule(s, inst)
    assert report.kinds() == {"finish"} and report.violations[0].agv == "A1"


def test_task_served_twice_and_not_at_all(tiny):
    """A2 serves K1 and K3 as well as A1 serving K3: K3 twice, K2 never."""
    s = _base(tiny)
    s.agvs[1] = straight_route(tiny, "A2", ("K1", "K3"), delay=40)
    report = validate_schedule(s, tiny)
    counts = sorted(v.message for v in report.violations if v.kind == "task_count")
    assert counts == [
        "task K2 served 0 times (must be exactly once)",
        "task K3 served 2 times (must be exactly once)",
    ]


def test_unknown_agv_and_missing_agv(tiny):
    """A route for an AGV the instance lacks, and an instance AGV without a route."""
    s = _base(tiny)
    s.agvs[1].id = "A9"
    report = validate_schedule(s, tiny)
    assert {"unknown_agv", "agv_count"} <= report.kinds()
    assert _only(report, "unknown_agv")[0].agv == "A9"
    assert _only(report, "agv_count")[0].agv == "A2"


def test_unknown_task(tiny):
    """A task id the instance does not have."""
    s = _base(tiny)
    s.route("A1").tasks = ("K3", "K9")
    report = validate_schedule(s, tiny)
    assert _only(report, "unknown_task")[0].agv == "A1"
    assert "event_order" in report.kinds()


def test_event_order(tiny):
    """A2's task list says K2 first but its events serve K1 first."""
    s = _base(tiny)
    s.route("A2").tasks = ("K2", "K1")
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"event_order"}, report.summary()
    assert report.violations[0].agv == "A2"


def test_overlapping_events(tiny):
    """A release starting before the station dwell ends."""
    s = _base(tiny)
    a1 = s.route("A1")
    a1.events[2] = Event(15, "release", "K3")
    report = validate_schedule(s, tiny)
    v = _only(report, "event_time")[0]
    assert (v.agv, v.t, v.cell) == ("A1", 15, (1, 2))
    assert "dwell" in report.kinds()


def test_wrong_objective_value(tiny):
    """A stated G1 one second too low is caught; the others match."""
    s = _base(tiny)
    true = compute_objectives(s, tiny)
    s.objectives = Objectives(true.G1 - 1, true.G2, true.G3, true.G4)
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"objective"}
    assert report.violations[0].message == f"G1 stated {true.G1 - 1:g}, recomputed {true.G1:g}"


def test_nan_objective_is_wrong(tiny):
    """A stated NaN never matches the recomputed value."""
    s = _base(tiny)
    true = compute_objectives(s, tiny)
    s.objectives = Objectives(true.G1, true.G2, float("nan"), true.G4)
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"objective"} and "G3" in report.violations[0].message


def test_several_violations_are_all_reported(tiny):
    """A vertex conflict, a teleport, a forbidden pod and a wrong G4 together: all four found."""
    s = _base(tiny)
    a1, a2 = s.route("A1"), s.route("A2")
    _detour(tiny, a1, (5, 4))  # vertex conflict at t=5
    del a1.positions[19]  # teleport on A1's way to the workstation (positions shifted by 10)
    _shift(a1, 19, -1)
    _detour(tiny, a2, (4, 2), at=20)  # A2 into its second pod while waiting
    true = compute_objectives(s, tiny)
    s.objectives = Objectives(true.G1, true.G2, true.G3, true.G4 + 100)
    report = validate_schedule(s, tiny)
    assert report.kinds() == {"vertex_conflict", "teleport", "forbidden_cell", "objective"}
    assert {(v.kind, v.agv) for v in report.violations} >= {
        ("vertex_conflict", "A1"),
        ("teleport", "A1"),
        ("forbidden_cell", "A2"),
    }


# ----- G1..G4 by hand -----------------------------------------------------------------------
TWIN = {
    "format": "matec-instance/1",
    "name": "twin",
    "grid": ["P..W", "P..W"],
    "workstations": [{"id": "W1", "cell": [3, 0]}, {"id": "W2", "cell": [3, 1]}],
    "agvs": [{"id": "A1", "start": [2, 0]}, {"id": "A2", "start": [2, 1]}],
    "tasks": [{"id": "K1", "pod": [0, 0]}, {"id": "K2", "pod": [0, 1]}],
}


def _twin_route(agv: str, y: int, delay: int) -> AGVRoute:
    """Depot (2,y) -> pod (0,y) -> workstation (3,y) -> pod -> depot, after ``delay`` s waiting."""
    d = delay
    wait = [(2, y)] * d
    to_pod = [(2, y), (1, y), (0, y)]  # t = d .. d+2
    lift = [(0, y)] * 3  # d+3 .. d+5
    to_ws = [(1, y), (2, y), (3, y)]  # d+6 .. d+8
    station = [(3, y)] * 8  # d+9 .. d+16
    back = [(2, y), (1, y), (0, y)]  # d+17 .. d+19
    release = [(0, y)] * 3  # d+20 .. d+22
    home = [(1, y), (2, y)]  # d+23, d+24
    positions = wait + to_pod + lift + to_ws + station + back + release + home
    task = "K1" if y == 0 else "K2"
    ws = "W1" if y == 0 else "W2"
    events = [
        Event(d + 2, "lift", task),
        Event(d + 8, "station", task, ws),
        Event(d + 19, "release", task),
    ]
    return AGVRoute(agv, (task,), positions, events)


def test_objectives_by_hand_per_second():
    """per_second: A1 finishes at 24, loaded during [5, 22) = 17 s, unloaded 7 s:
    17*500 + 7*200 = 9900 J; A2 starts 2 s later: finish 26, 17*500 + 9*200 = 10300 J."""
    inst = instance_from_dict(copy.deepcopy(TWIN))
    s = Schedule("twin", [_twin_route("A1", 0, 0), _twin_route("A2", 1, 2)])
    report = validate_schedule(s, inst)
    assert report.ok, report.summary()
    assert report.agv_times == {"A1": 24, "A2": 26}
    assert report.agv_energies == {"A1": 9900, "A2": 10300}
    assert report.objectives == Objectives(G1=50, G2=26, G3=20200, G4=10300)


def test_objectives_by_hand_per_metre():
    """per_metre: 4 unloaded moves (2 out, 2 home) and 6 loaded moves (3 there, 3 back):
    6*500 + 4*200 = 3800 J for each AGV; waiting is free, so A2's delay costs nothing."""
    data = copy.deepcopy(TWIN)
    data["parameters"] = {"energy_model": "per_metre"}
    inst = instance_from_dict(data)
    s = Schedule("twin", [_twin_route("A1", 0, 0), _twin_route("A2", 1, 2)])
    report = validate_schedule(s, inst)
    assert report.ok, report.summary()
    assert report.agv_energies == {"A1": 3800, "A2": 3800}
    assert report.objectives == Objectives(G1=50, G2=26, G3=7600, G4=3800)


def test_objectives_follow_the_rates():
    """Other rates: E_L=10, E_UL=1 per second -> A1: 17*10 + 7*1 = 177 J."""
    data = copy.deepcopy(TWIN)
    data["parameters"] = {"energy_loaded": 10, "energy_unloaded": 1}
    inst = instance_from_dict(data)
    s = Schedule("twin", [_twin_route("A1", 0, 0), _twin_route("A2", 1, 2)])
    assert validate_schedule(s, inst).agv_energies == {"A1": 177, "A2": 179}


# ----- the schedule file ----------------------------------------------------------------------
def test_schedule_file_round_trip(tiny, tmp_path):
    """save -> load keeps routes, events and objectives."""
    s = _base(tiny).with_objectives(tiny)
    path = tmp_path / "s.json"
    save_schedule(s, path)
    back = load_schedule(path)
    assert schedule_to_dict(back) == schedule_to_dict(s)
    assert validate_schedule(back, tiny).ok


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda d: d.update(colour=1), "colour"),
        (lambda d: d.update(format="x"), "format"),
        (lambda d: d.update(agvs={}), "agvs"),
        (lambda d: d["agvs"][0].update(positions=5), "agvs[0].positions"),
        (lambda d: d["agvs"][0]["positions"].__setitem__(3, [1, "2"]), "agvs[0].positions[3]"),
        (lambda d: d["agvs"][0].update(tasks=[1]), "agvs[0].tasks"),
        (lambda d: d["agvs"][0].update(id=None), "agvs[0].id"),
        (lambda d: d["agvs"][1]["events"][0].update(t="3"), "agvs[1].events[0]"),
        (lambda d: d["agvs"][1]["events"][1].update(station=3), "agvs[1].events[1].station"),
        (lambda d: d["agvs"][1]["events"][1].update(extra=3), "agvs[1].events[1].extra"),
        (lambda d: d.update(objectives={"G1": "fast"}), "objectives"),
        (lambda d: d.update(meta=[]), "meta"),
    ],
)
def test_bad_schedule_files_name_the_field(tiny, mutate, field):
    """Structural faults of a schedule file raise MatecInputError naming the field."""
    data = json.loads(json.dumps(schedule_to_dict(_base(tiny).with_objectives(tiny))))
    mutate(data)
    with pytest.raises(MatecInputError) as err:
        schedule_from_dict(data)
    assert err.value.field == field


def test_malformed_schedule_json(tmp_path):
    """Truncated JSON is an input error naming the file."""
    path = tmp_path / "bad.json"
    path.write_text('{"format": "matec-schedule/1", "agvs": [')
    with pytest.raises(MatecInputError) as err:
        load_schedule(path)
    assert err.value.field == str(path)


# ----- robustness: the judge never crashes ----------------------------------------------------
_json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-50, 200)
    | st.floats(allow_nan=True)
    | st.text(max_size=4)
    | st.sampled_from(["A1", "A2", "K1", "K2", "K3", "W1", "lift"]),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner, max_size=3)
    ),
    max_leaves=8,
)


def _schedule_paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _schedule_paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node[:6]):
            yield from _schedule_paths(v, (*prefix, i))


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_damaged_schedules_never_crash_the_validator(tiny, data):
    """Any single value of a valid schedule file replaced by a random JSON value: the parser
    raises MatecInputError or the validator returns a report — no other exception."""
    doc = json.loads(json.dumps(schedule_to_dict(_base(tiny).with_objectives(tiny))))
    paths = [p for p in _schedule_paths(doc) if p]
    path = data.draw(st.sampled_from(paths))
    parent = doc
    for step in path[:-1]:
        parent = parent[step]
    parent[path[-1]] = data.draw(_json_values)
    try:
        schedule = schedule_from_dict(doc)
    except MatecInputError:
        return
    report = validate_schedule(schedule, tiny)
    assert isinstance(report.ok, bool)


def test_idle_agv_must_stay_parked(tiny):
    """With idle AGVs allowed, an idle AGV parked at its depot is fine; one that wanders is not."""
    from dataclasses import replace

    from conftest import straight_route
    from matec.schedule import AGVRoute, Schedule
    from matec.validator import validate_schedule

    instance = replace(tiny, parameters=replace(tiny.parameters, allow_idle_agvs=True))
    worker = straight_route(instance, "A1", ("K3", "K1", "K2"))
    depot = instance.agv("A2").start
    parked = AGVRoute("A2", (), [depot], [])
    report = validate_schedule(Schedule(instance.name, [worker, parked]), instance)
    assert report.ok, report.summary()
    assert report.agv_times["A2"] == 0 and report.agv_energies["A2"] == 0
    step = (depot[0] - 1, depot[1])
    wandering = AGVRoute("A2", (), [depot, step, depot], [])
    report = validate_schedule(Schedule(instance.name, [worker, wandering]), instance)
    assert [v.kind for v in report.violations] == ["idle_moved"]
    assert report.violations[0].agv == "A2"
