"""The modified space-time A* for one leg: shortest when alone, waits/detours around reservations,
parks only where it may stay for ever, backs out of an aisle in a head-on meeting."""

from __future__ import annotations

import pytest

from matec.grid import Grid
from matec.heuristics.astar import LegRequest, SearchLimits, Space, find_path
from matec.heuristics.reservation import ReservationTable
from matec.instance import AGV, Instance, Task, Workstation


def corridor_instance() -> Instance:
    """A 1-wide horizontal aisle (row 1, x = 1..5) between two pod rows."""
    grid = Grid.from_rows([".PPPPP..", "........", ".PPPPP..", "......W."])
    return Instance(
        name="corridor",
        grid=grid,
        workstations=(Workstation("W1", (6, 3)),),
        agvs=(AGV("A1", (7, 1)), AGV("A2", (3, 1))),
        tasks=(Task("K1", (2, 0)), Task("K2", (5, 2))),
    )


def reserve_path(table: ReservationTable, space: Space, agv: int, cells: list, start: int) -> None:
    """Put an AGV on a timed list of (x, y) cells."""
    for i, cell in enumerate(cells):
        table.reserve(space.index(cell), start + i, agv)


def conflicts(space: Space, mine: list[int], start: int, theirs: dict[int, int]) -> list[int]:
    """Seconds at which ``mine`` meets ``theirs`` (vertex or swap), ``theirs``: t -> cell."""
    bad = []
    for i, cell in enumerate(mine):
        t = start + i
        if theirs.get(t) == cell:
            bad.append(t)
        if i and theirs.get(t - 1) == cell and theirs.get(t) == mine[i - 1]:
            bad.append(t)
    return bad


@pytest.fixture
def corridor():
    inst = corridor_instance()
    return inst, Space(inst)


def test_alone_the_route_is_a_shortest_path(reference):
    """With an empty table the arrival equals the movement-rule distance, both heuristics."""
    space = Space(reference)
    origin, dest = space.index((0, 0)), space.index((7, 5))
    for heuristic in ("exact", "manhattan"):
        path = find_path(
            space,
            ReservationTable(space.n_cells),
            LegRequest(0, origin, dest, 5, 3),
            SearchLimits(heuristic=heuristic),
        )
        assert path is not None
        assert path.arrival - 5 == space.distances_to(dest)[origin] == 12
        assert path.cells[0] == origin and path.cells[-1] == dest


def test_waits_for_a_cell_taken_at_the_same_second(corridor):
    """An AGV crossing the only way out is let through: arrival one or more seconds later."""
    inst, space = corridor
    table = ReservationTable(space.n_cells)
    # B sits at (6,1) during seconds 0..5 (the cell A2 needs to leave the aisle to the right)
    reserve_path(table, space, 0, [(6, 1)] * 6, 0)
    req = LegRequest(1, space.index((4, 1)), space.index((7, 1)), 0, 0)
    path = find_path(space, table, req)
    assert path is not None
    theirs = {t: space.index((6, 1)) for t in range(6)}
    assert conflicts(space, path.cells, 0, theirs) == []
    assert path.arrival > 3  # the unobstructed route would arrive at t = 3


def test_never_swaps_cells(corridor):
    """A head-on swap in one step is a conflict: the A* never produces it."""
    inst, space = corridor
    table = ReservationTable(space.n_cells)
    b_cells = [(6, 1), (5, 1), (4, 1), (3, 1), (2, 1), (2, 0), (2, 0), (2, 0), (2, 0)]
    reserve_path(table, space, 0, b_cells, 0)
    req = LegRequest(1, space.index((4, 1)), space.index((7, 1)), 0, 0)
    path = find_path(space, table, req)
    assert path is not None
    theirs = {t: space.index(c) for t, c in enumerate(b_cells)}
    assert conflicts(space, path.cells, 0, theirs) == []


def test_head_on_in_aisle_backs_out(corridor):
    """Oncoming B fills the aisle: A2, inside it, retreats (moves away from its goal, out past
    B's turn-off), lets B pass and then reaches its pod; no vertex or swap conflict."""
    inst, space = corridor
    table = ReservationTable(space.n_cells)
    b_cells = [(7, 1), (6, 1), (5, 1), (4, 1), (3, 1), (2, 1)] + [(2, 0)] * 10
    reserve_path(table, space, 0, b_cells, 0)
    req = LegRequest(1, space.index((4, 1)), space.index((5, 2)), 1, 3)
    path = find_path(space, table, req)
    assert path is not None
    xs = [space.cell(c)[0] for c in path.cells]
    assert min(xs) <= 1, f"A2 must back out to x <= 1 to let B turn into (2,0): {xs}"
    theirs = {t: space.index(c) for t, c in enumerate(b_cells)}
    assert conflicts(space, path.cells, 1, theirs) == []
    assert path.cells[-1] == space.index((5, 2))
    # B turns into its pod at t = 6; A2 is back on (2,1) at t = 6 at the earliest, pod at t = 10
    assert path.arrival == 10


def test_back_out_macro_is_used_when_meeting_in_the_aisle(corridor):
    """The paper's Algorithm 3: A2 runs into the aisle, meets oncoming B head-on and backs out
    the way it came (a back-out node, counted in the stats) until B has turned into its pod at
    (1,0); the route stays conflict-free and reaches the far end."""
    inst, space = corridor
    table = ReservationTable(space.n_cells)
    b_cells = [(7, 1), (6, 1), (5, 1), (4, 1), (3, 1), (2, 1), (1, 1)] + [(1, 0)] * 10
    reserve_path(table, space, 0, b_cells, 0)
    req = LegRequest(1, space.index((0, 1)), space.index((7, 1)), 0, 0)
    path = find_path(space, table, req)
    assert path is not None
    assert path.stats.backouts >= 1
    theirs = {t: space.index(c) for t, c in enumerate(b_cells)}
    assert conflicts(space, path.cells, 0, theirs) == []
    assert path.cells[-1] == space.index((7, 1))
    # B turns into (1,0) at t = 7; A2, back at (0,1), follows onto (1,1) at t = 7 and reaches
    # (7,1) six steps later: t = 13 (against 7 if the aisle were empty). Going in and backing
    # out arrives no earlier than waiting at the entrance, and among equally early routes the
    # search keeps the one with fewest moves: 7 moves, no wandering.
    assert path.arrival == 13
    assert sum(u != v for u, v in zip(path.cells, path.cells[1:], strict=False)) == 7


def test_parks_only_where_it_may_stay_for_ever(corridor):
    """A final leg may not end on a cell another AGV passes later: it arrives after that."""
    inst, space = corridor
    table = ReservationTable(space.n_cells)
    reserve_path(table, space, 0, [(6, 2)], 20)  # someone passes the parking cell at t = 20
    req = LegRequest(1, space.index((4, 1)), space.index((6, 2)), 0, 0, park=True)
    path = find_path(space, table, req)
    assert path is not None and path.arrival == 21


def test_blocked_destination_gives_none(corridor):
    """A destination held for ever by another AGV: the search says so (None), quickly."""
    inst, space = corridor
    table = ReservationTable(space.n_cells)
    table.block(space.index((6, 3)), 0, 0)
    req = LegRequest(1, space.index((4, 1)), space.index((6, 3)), 0, 8)
    assert find_path(space, table, req) is None


def test_expansion_limit_gives_none(reference):
    """With a tiny expansion budget the search gives up instead of returning a partial route."""
    space = Space(reference)
    req = LegRequest(0, space.index((0, 0)), space.index((7, 5)), 0, 3)
    assert (
        find_path(space, ReservationTable(space.n_cells), req, SearchLimits(max_expansions=2))
        is None
    )


def test_distance_maps_match_the_grid(reference, tiny):
    """The A*'s integer BFS gives exactly Grid.distances_from for every key cell."""
    for inst in (reference, tiny):
        space = Space(inst)
        for cell in space.travel.key_cells():
            expected = inst.grid.distances_from(cell).ravel().tolist()
            assert space.distances_to(space.index(cell)) == expected


def test_space_travel_graph_agrees_with_the_plain_one(reference):
    """The space's travel graph (fast BFS) gives the same distances and legs as TravelGraph."""
    from matec.travel import TravelGraph

    plain, fast = TravelGraph(reference), Space(reference).travel
    cells = plain.key_cells()
    assert (fast.matrix(cells) == plain.matrix(cells)).all()
    assert fast.legs("A1", ("K1", "K4")) == plain.legs("A1", ("K1", "K4"))


def test_second_agv_behind_in_the_aisle_is_a_deadlock(corridor):
    """Algorithm 3's deadlock: A2 meets oncoming B in the aisle while C follows A2 in, so the
    retreat runs into C; the search records the wait 2 x added_time and still returns a route
    that avoids both (the planner then also tries leaving after that wait, keeping the faster)."""
    inst, space = corridor
    table = ReservationTable(space.n_cells)
    b_cells = [(7, 1), (6, 1), (5, 1), (4, 1), (3, 1), (2, 1), (1, 1)] + [(1, 0)] * 10
    c_cells = [(0, 3), (0, 3), (0, 2), (0, 1), (1, 1)] + [(1, 2)] * 10  # C turns into (1,2)
    reserve_path(table, space, 0, b_cells, 0)
    reserve_path(table, space, 2, c_cells, 0)
    req = LegRequest(1, space.index((0, 0)), space.index((7, 1)), 0, 0)
    path = find_path(space, table, req)
    assert path is not None
    assert path.stats.deadlock_wait == 2
    for cells in (b_cells, c_cells):
        theirs = {t: space.index(c) for t, c in enumerate(cells)}
        assert conflicts(space, path.cells, 0, theirs) == []


def test_deadlock_replans_after_waiting_and_keeps_the_faster(corridor):
    """The planner's side of the deadlock: it also plans the leg leaving 2 x added_time later and
    keeps whichever arrives first (never later than the plain search), counting the deadlock."""
    from matec.heuristics.planner import PlannerOptions, _Run
    from matec.scenario import Scenario

    inst, space = corridor
    run = _Run(inst, Scenario.from_key(inst, "A1:K1|A2:K2"), "energy", PlannerOptions(), space)
    run.table = ReservationTable(space.n_cells)
    b_cells = [(7, 1), (6, 1), (5, 1), (4, 1), (3, 1), (2, 1), (1, 1)] + [(1, 0)] * 10
    c_cells = [(0, 3), (0, 3), (0, 2), (0, 1), (1, 1)] + [(1, 2)] * 10
    reserve_path(run.table, space, 0, b_cells, 0)
    reserve_path(run.table, space, 2, c_cells, 0)
    req = LegRequest(1, space.index((0, 0)), space.index((7, 1)), 0, 0)
    plain = find_path(space, run.table, req)
    kept = run._search(req)
    assert run.stats["deadlocks"] == 1
    assert kept is not None and plain is not None and kept.arrival <= plain.arrival
    assert kept.cells[0] == req.origin and kept.start == req.start
    for cells in (b_cells, c_cells):
        theirs = {t: space.index(c) for t, c in enumerate(cells)}
        assert conflicts(space, kept.cells, 0, theirs) == []
