"""The parallel-aisle generator: the paper's 21 x 47 layout, the 10 x 10 case, nine instances."""

from __future__ import annotations

import importlib.util
import sys
from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import INSTANCES, ROOT, straight_route
from matec.aisles import find_aisles
from matec.errors import MatecInputError
from matec.grid import CellKind
from matec.instance import Parameters, instance_from_dict, instance_to_dict, load_instance
from matec.layouts import Margins, ParallelAisleLayout, paper_layout, small_layout, spread_pods
from matec.schedule import Schedule
from matec.validator import validate_schedule


def _load_script():
    path = ROOT / "scripts" / "make_instances.py"
    spec = importlib.util.spec_from_file_location("make_instances", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["make_instances"] = module
    spec.loader.exec_module(module)
    return module


def _runs(line: str, char: str) -> list[int]:
    """Lengths of the maximal runs of ``char`` in a string."""
    lengths, n = [], 0
    for c in line + "\0":
        if c == char:
            n += 1
        elif n:
            lengths.append(n)
            n = 0
    return lengths


def test_paper_layout_is_21_rows_by_47_columns():
    """21 m x 47 m: 21 rows (y) and 47 columns (x) of 1 m cells, 6 x 5 blocks of 14 pods."""
    layout = paper_layout()
    grid = layout.grid()
    assert (grid.height, grid.width) == (21, 47)
    assert len(grid.cells(CellKind.STORAGE)) == 420 == layout.n_pods


def test_paper_blocks_are_2_by_7_and_cross_aisles_3_wide():
    """Every pod row holds five runs of 7 pods separated by 3 free cells; blocks are 2 rows deep."""
    grid = paper_layout().grid()
    pod_rows = [y for y, row in enumerate(grid.rows) if "P" in row]
    assert pod_rows == [2, 3, 5, 6, 8, 9, 11, 12, 14, 15, 17, 18]
    for y in pod_rows:
        assert _runs(grid.rows[y], "P") == [7] * 5
        assert _runs(grid.rows[y].strip("P"), ".") == [3] * 4
    # aisles between blocks are exactly one row wide, and the blocks exactly two rows deep
    assert [b - a for a, b in zip(pod_rows[1::2], pod_rows[2::2], strict=False)] == [2] * 5


def test_paper_workstations_two_metres_below_nearest_pod():
    """Each workstation is on the bottom row, in line with a pod column 2 cells above it."""
    layout = paper_layout()
    grid = layout.grid()
    pods = grid.cells(CellKind.STORAGE)
    stations = layout.workstation_cells()
    assert len(stations) == 3
    for x, y in stations:
        assert y == grid.height - 1
        nearest = min(abs(px - x) + abs(py - y) for px, py in pods)
        assert nearest == 2
        assert grid.kind((x, y - 2)) == CellKind.STORAGE and grid.is_free((x, y - 1))


def test_every_pod_of_the_generator_is_labelled():
    """All 420 pods labelled; 35 storage aisles serving 7 (outer) or 14 (inner) pods each."""
    labels = paper_layout().aisle_labels()
    assert len(labels) == 420
    counts = Counter(labels.values())
    assert len(counts) == 35  # 7 aisle rows x 5 block columns
    assert set(counts.values()) == {7, 14}  # outer aisles serve one side, inner ones both
    aisles = find_aisles(paper_layout().grid())
    open_rows = sorted({a.cells[0][1] for a in aisles if not a.enclosed})
    assert open_rows == [1, 19]  # beside the depot line and the station line
    assert sum(a.enclosed for a in aisles) == 25


def test_small_layout_reproduces_the_shipped_10x10_grid():
    """The 10 x 10 reference grid and its two workstations are an output of the generator."""
    ref = load_instance(INSTANCES / "paper-10x10-5t-3a.json")
    layout = small_layout()
    assert layout.grid().rows == ref.grid.rows
    assert layout.workstation_cells() == [w.cell for w in ref.workstations]


def test_parameters_change_the_dimensions():
    """Block size, counts, aisle and cross-aisle widths all feed the grid size."""
    layout = ParallelAisleLayout(
        aisle_direction="vertical",
        block_depth=3,
        block_length=4,
        blocks_across=2,
        blocks_along=3,
        aisle_width=2,
        cross_aisle_width=1,
        margins=Margins(1, 3, 1, 1),
        station_offset=3,
        workstations=(1, 5),
    )
    grid = layout.grid()
    assert (grid.width, grid.height) == (1 + 3 + 2 + 3 + 1, 1 + 3 * 4 + 2 * 1 + 3)
    assert layout.block_size() == (3, 4)
    bottom = grid.height - 1
    assert grid.cells(CellKind.WORKSTATION) == [(1, bottom), (5, bottom)]
    assert len(grid.cells(CellKind.STORAGE)) == 2 * 3 * 12


def test_station_side_and_depots_opposite():
    """Stations on top put the depot line at the bottom edge."""
    layout = paper_layout(station_side="top")
    assert all(y == 0 for _, y in layout.workstation_cells())
    assert all(y == 20 for _, y in layout.depot_cells(4))


@pytest.mark.parametrize(
    "changes, field",
    [
        (dict(block_depth=0), "block_depth"),
        (dict(aisle_direction="diagonal"), "aisle_direction"),
        (dict(margins=Margins(top=2, bottom=1)), "margins.bottom"),
        (dict(station_side="middle"), "station_side"),
        (dict(workstations=0), "workstations"),
        (dict(station_offset=1), "station_offset"),
    ],
)
def test_bad_layout_parameters_are_named(changes, field):
    """A bad parameter raises MatecInputError naming it."""
    with pytest.raises(MatecInputError) as err:
        paper_layout(**changes)
    assert err.value.field == field


def test_spread_pods_balances_blocks_and_nests():
    """Tasks are spread: block counts differ by at most one; a shorter draw is a prefix."""
    layout = paper_layout()
    long = spread_pods(layout, 100, np.random.default_rng(7))
    short = spread_pods(layout, 36, np.random.default_rng(7))
    assert long[:36] == short and len(set(long)) == 100
    w, h = layout.block_size()
    per_block = Counter(
        next(
            i
            for i, (x0, y0) in enumerate(layout.block_origins())
            if x0 <= x < x0 + w and y0 <= y < y0 + h
        )
        for x, y in long
    )
    assert len(per_block) == 30 and max(per_block.values()) - min(per_block.values()) <= 1


def test_make_instances_regenerates_shipped_files_byte_for_byte(tmp_path):
    """The seeded script writes the nine shipped 21 x 47 instances again, identical bytes."""
    script = _load_script()
    paths = script.write_instances(tmp_path)
    assert len(paths) == 9
    for path in paths:
        shipped = INSTANCES / path.name
        assert shipped.exists(), f"{shipped.name} is not shipped"
        assert path.read_bytes() == shipped.read_bytes(), path.name


@pytest.mark.parametrize("n_tasks", [36, 72, 100])
@pytest.mark.parametrize("n_agvs", [5, 8, 10])
def test_nine_instances_have_the_paper_sizes_and_defaults(n_tasks, n_agvs):
    """Each shipped 21 x 47 file: the right counts, defaults, depots on free non-aisle cells."""
    inst = load_instance(INSTANCES / f"paper-21x47-{n_tasks}t-{n_agvs}a.json")
    assert (len(inst.tasks), len(inst.agvs), inst.grid.height, inst.grid.width) == (
        n_tasks,
        n_agvs,
        21,
        47,
    )
    assert inst.parameters == Parameters()
    assert inst.parameters.return_to_depot
    lane_cells = {c for a in find_aisles(inst.grid) for c in a.cells}
    for agv in inst.agvs:
        assert inst.grid.is_free(agv.start) and agv.start not in lane_cells
    assert all(inst.aisle_of(k.id) != "-" for k in inst.tasks)


def test_nine_instances_share_nested_task_sets():
    """The same tasks for every AGV count, and 36 tasks are a prefix of 72, 72 of 100."""
    pods = {
        (t, v): [k.pod for k in load_instance(INSTANCES / f"paper-21x47-{t}t-{v}a.json").tasks]
        for t in (36, 72, 100)
        for v in (5, 8, 10)
    }
    for t in (36, 72, 100):
        assert pods[(t, 5)] == pods[(t, 8)] == pods[(t, 10)]
    assert pods[(100, 5)][:72] == pods[(72, 5)] and pods[(72, 5)][:36] == pods[(36, 5)]


def test_a_shipped_21x47_instance_has_a_valid_schedule():
    """A sequential schedule (one AGV at a time, paths avoiding the parked AGVs' depots) serves
    all 36 tasks of paper-21x47-36t-5a and passes the validator: depots block no aisle."""
    inst = load_instance(INSTANCES / "paper-21x47-36t-5a.json")
    data = instance_to_dict(inst)
    task_ids = [k.id for k in inst.tasks]
    routes, delay = [], 0
    for j, agv in enumerate(inst.agvs):
        rows = [list(r) for r in data["grid"]]
        for other in inst.agvs:
            if other.id != agv.id:
                rows[other.start[1]][other.start[0]] = "#"
        alone = instance_from_dict(
            data
            | {
                "grid": ["".join(r) for r in rows],
                "agvs": [{"id": agv.id, "start": list(agv.start)}],
            }
        )
        route = straight_route(alone, agv.id, tuple(task_ids[j::5]), delay=delay)
        routes.append(route)
        delay = route.finish + 1
    report = validate_schedule(Schedule(inst.name, routes), inst)
    assert report.ok, report.summary()
    assert routes[-1].finish == report.objectives.G2


@settings(max_examples=40, deadline=None)
@given(
    direction=st.sampled_from(["horizontal", "vertical"]),
    depth=st.integers(1, 3),
    length=st.integers(1, 8),
    across=st.integers(1, 5),
    along=st.integers(1, 4),
    aisle=st.integers(1, 2),
    cross=st.integers(1, 3),
    offset=st.integers(2, 4),
    side=st.sampled_from(["top", "bottom", "left", "right"]),
    n_ws=st.integers(1, 3),
)
def test_any_parameterisation_is_consistent(
    direction, depth, length, across, along, aisle, cross, offset, side, n_ws
):
    """Any parameters: the sizes add up, every pod touching an aisle is labelled, and each
    workstation is exactly ``station_offset`` from its nearest pod."""
    margins = {s: 1 for s in ("top", "bottom", "left", "right")} | {side: offset + 1}
    try:
        layout = ParallelAisleLayout(
            aisle_direction=direction,
            block_depth=depth,
            block_length=length,
            blocks_across=across,
            blocks_along=along,
            aisle_width=aisle,
            cross_aisle_width=cross,
            margins=Margins(**margins),
            station_side=side,
            station_offset=offset,
            workstations=n_ws,
        )
        stations = layout.workstation_cells()
    except MatecInputError as exc:
        assert exc.field == "workstations"  # more stations than pod columns on the line
        return
    grid = layout.grid()
    pods = grid.cells(CellKind.STORAGE)
    assert len(pods) == layout.n_pods == across * along * depth * length
    along_extent = along * length + (along - 1) * cross
    across_extent = across * depth + (across - 1) * aisle
    horizontal = direction == "horizontal"
    assert grid.width == margins["left"] + margins["right"] + (
        along_extent if horizontal else across_extent
    )
    assert grid.height == margins["top"] + margins["bottom"] + (
        across_extent if horizontal else along_extent
    )
    for x, y in stations:
        assert min(abs(px - x) + abs(py - y) for px, py in pods) == offset
    if depth <= 2:
        assert len(layout.aisle_labels()) == len(pods)
