"""MovingAI and Kiva map import: conversion rules, seeded placement, errors, the real maps."""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import SHARED_MAPS, straight_route
from matec.errors import MatecInputError
from matec.grid import CellKind
from matec.instance import dumps_instance
from matec.maps import (
    is_depot_candidate,
    is_station_candidate,
    map_instance,
    parse_kiva,
    parse_movingai,
    read_kiva,
    read_map,
    read_movingai,
)
from matec.schedule import Schedule
from matec.validator import validate_schedule

DATA = Path(__file__).parent / "data" / "maps"
WAREHOUSE = SHARED_MAPS / "warehouse-20-40-10-2-1.map"
KIVA = SHARED_MAPS / "kiva.map"
needs_warehouse = pytest.mark.skipif(
    not WAREHOUSE.exists(), reason=f"real MovingAI map not available at {WAREHOUSE}"
)
needs_kiva = pytest.mark.skipif(not KIVA.exists(), reason=f"RHCR Kiva map not available at {KIVA}")

SMALL = """type octile
height 7
width 12
map
@@@@@@@@@@@@
@..........@
@.@@@@.....@
@.@@@@.....@
@.@@@@...T.@
@..........@
@@@@@@@@@@@@
"""


def test_movingai_shelves_next_to_floor_become_pods():
    """Outer shelf cells -> 'P', the enclosed shelf cell -> '#', walls and trees -> '#'."""
    grid = parse_movingai(SMALL).grid
    assert grid.rows == (
        "############",
        "#..........#",
        "#.PPPP.....#",
        "#.P##P.....#",
        "#.PPPP...#.#",
        "#..........#",
        "############",
    )


def test_movingai_border_shelves_when_not_walls():
    """With border_as_obstacle=False a border '@' next to the floor is a shelf (pod) too."""
    grid = parse_movingai(SMALL, border_as_obstacle=False).grid
    assert grid.kind((1, 0)) == CellKind.STORAGE and grid.kind((0, 0)) == CellKind.OBSTACLE


def test_given_workstations_and_depots_are_used_as_given():
    """User cells become the workstations and depots; the tasks are drawn by the seed."""
    mg = parse_movingai(SMALL)
    inst = map_instance(mg, n_tasks=3, workstations=[(7, 5)], agvs=[(1, 1), (7, 1)], seed=4)
    assert [w.cell for w in inst.workstations] == [(7, 5)]
    assert inst.grid.kind((7, 5)) == CellKind.WORKSTATION
    assert [a.start for a in inst.agvs] == [(1, 1), (7, 1)]
    assert len({k.pod for k in inst.tasks}) == 3
    assert all(inst.grid.kind(k.pod) == CellKind.STORAGE for k in inst.tasks)


def test_placement_is_seeded_and_follows_the_rules():
    """Same seed -> the same instance; the rule's cells satisfy the station/depot predicates."""
    mg = parse_movingai(SMALL)
    a = map_instance(mg, n_tasks=4, n_agvs=2, n_workstations=1, seed=11)
    b = map_instance(mg, n_tasks=4, n_agvs=2, n_workstations=1, seed=11)
    assert dumps_instance(a) == dumps_instance(b)
    others = {
        dumps_instance(map_instance(mg, n_tasks=4, n_agvs=2, n_workstations=1, seed=s))
        for s in range(8)
    }
    assert len(others) > 1
    before = mg.grid
    for w in a.workstations:
        assert is_station_candidate(before, w.cell)
    for agv in a.agvs:
        assert is_depot_candidate(a.grid, agv.start)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(workstations=[(2, 2)]), "workstations[0]"),
        (dict(workstations=[(20, 2)]), "workstations[0]"),
        (dict(n_workstations=30), "workstations"),
        (dict(n_tasks=99), "tasks"),
        (dict(n_agvs=40), "agvs"),
        (dict(agvs=[(2, 2)]), "agvs[0].start"),
    ],
)
def test_bad_import_options_name_the_field(kwargs, field):
    """Bad user placements or counts raise MatecInputError naming the option."""
    options = dict(n_tasks=3, seed=0) | kwargs
    with pytest.raises(MatecInputError) as err:
        map_instance(parse_movingai(SMALL), **options)
    assert err.value.field == field


KIVA_SMALL = """5,8
6
4
100
........
.rr.eee.
.rr.@@@.
....eee.
........
"""


def test_kiva_conversion_and_stations_on_home_cells():
    """'@' -> pods, 'e' and 'r' -> free; workstations and depots are drawn from the 'r' cells."""
    mg = parse_kiva(KIVA_SMALL)
    assert mg.grid.rows[2] == "....PPP."
    assert set(mg.station_cells) == {(1, 1), (2, 1), (1, 2), (2, 2)}
    assert mg.meta == {"endpoints": 6, "robots": 4, "time_limit": 100}
    inst = map_instance(mg, n_tasks=2, n_agvs=1, n_workstations=1, seed=3)
    homes = set(mg.station_cells)
    assert inst.workstations[0].cell in homes and inst.agvs[0].start in homes


@pytest.mark.parametrize(
    "name, line, words",
    [
        ("missing-map-line.map", "line 4", "missing 'map' line"),
        ("bad-height.map", "line 2", "height"),
        ("missing-width.map", "header", "width"),
        ("bad-type.map", "line 1", "octile"),
        ("unknown-header.map", "line 4", "colour"),
        ("row-too-long.map", "line 6", "5 characters"),
        ("too-few-rows.map", "line 5", "expected 3 grid rows"),
        ("unknown-char.map", "line 6", "'x'"),
        ("kiva-endpoints-mismatch.map", "line 2", "endpoints"),
        ("kiva-robots-mismatch.map", "line 3", "robots"),
        ("kiva-bad-size.map", "line 1", "rows,cols"),
        ("kiva-bad-time-limit.map", "line 4", "time limit"),
        ("kiva-truncated.map", "line 3", "Kiva map needs"),
        ("kiva-unknown-char.map", "line 6", "'?'"),
    ],
)
def test_bad_map_files_name_the_line(name, line, words):
    """Each malformed map file raises MatecInputError naming the file, the line and the field."""
    path = DATA / name
    with pytest.raises(MatecInputError) as err:
        read_map(path)
    assert err.value.field == f"{path}:{line}"
    assert words in err.value.reason


def test_header_without_map_line_or_grid():
    """A header that just stops is reported at the line after the file's end."""
    with pytest.raises(MatecInputError) as err:
        parse_movingai("type octile\nheight 1\nwidth 1\n")
    assert err.value.field == "map:line 4" and "missing 'map' line" in err.value.reason


def test_unreadable_map_file(tmp_path):
    """A missing file is a MatecInputError, not an OSError."""
    with pytest.raises(MatecInputError, match="cannot read file"):
        read_map(tmp_path / "nope.map")


def test_small_map_file_reads_like_the_text():
    """read_map on a file equals parse_movingai on its text."""
    assert read_map(DATA / "ok-small.map").grid.rows == ("....", ".PP.", "....")


@needs_kiva
def test_real_kiva_map():
    """RHCR's Kiva map: 33 x 46, its 240 shelves become pods, an importable, servable instance."""
    inst = read_kiva(KIVA, n_tasks=12, n_agvs=4, n_workstations=2, seed=5)
    grid = inst.grid
    assert (grid.height, grid.width) == (33, 46)
    assert len(grid.cells(CellKind.STORAGE)) == 240
    assert not grid.cells(CellKind.OBSTACLE)
    assert all(inst.aisle_of(k.id) != "-" for k in inst.tasks)
    one = read_kiva(KIVA, n_tasks=1, n_agvs=1, n_workstations=2, seed=5)
    route = straight_route(one, "A1", ("K1",))
    report = validate_schedule(Schedule(one.name, [route]), one)
    assert report.ok, report.summary()
    assert report.objectives.G1 == route.finish > 14


@needs_warehouse
def test_real_movingai_warehouse():
    """The MovingAI warehouse (123 x 321): border walls stay '#', shelf edges become pods."""
    inst = read_movingai(WAREHOUSE, n_tasks=20, n_agvs=6, n_workstations=3, seed=2)
    grid = inst.grid
    assert (grid.height, grid.width) == (123, 321)
    assert set(grid.rows[0]) == {"#"} and {r[0] for r in grid.rows} == {"#"}
    pods = grid.cells(CellKind.STORAGE)
    assert len(pods) > 10_000
    for w in inst.workstations:
        assert any(
            not grid.contains(n) or grid.kind(n) == CellKind.OBSTACLE
            for n in grid.neighbours(w.cell)
        )
    assert len({inst.aisle_of(k.id) for k in inst.tasks}) > 10
    assert all(inst.aisle_of(k.id) != "-" for k in inst.tasks)
