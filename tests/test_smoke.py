"""First checks of the shared vocabulary on the shipped instances."""

from conftest import straight_route
from matec.schedule import Schedule
from matec.validator import validate_schedule


def test_shipped_instances_load(tiny, reference):
    """Both shipped small instances load and have the sizes the issues promise."""
    assert (len(tiny.tasks), len(tiny.agvs)) == (3, 2)
    assert (len(reference.tasks), len(reference.agvs)) == (5, 3)
    assert (reference.grid.width, reference.grid.height) == (10, 10)


def test_straight_routes_are_valid_when_apart(tiny):
    """A1 serves K3 while A2 waits long enough: a conflict-free hand-made schedule."""
    a1 = straight_route(tiny, "A1", ("K3",))
    a2 = straight_route(tiny, "A2", ("K1", "K2"), delay=40)
    report = validate_schedule(Schedule(tiny.name, [a1, a2]), tiny)
    assert report.ok, report.summary()
    # A1: 3 (depot->K3: (0,4)->(0,3)->(0,2)->(1,2)) + lift 3 + to W1 + 8 + back + 3 + home
    assert report.agv_times["A1"] == a1.finish
    assert max(a1.finish, a2.finish) == report.objectives.G2
