"""The grid: kinds, neighbours and distances under the movement rule."""

from __future__ import annotations

import pytest

from matec.grid import UNREACHABLE, CellKind, Grid

CORRIDOR = Grid.from_rows(
    [
        ".P.W",
        "....",
    ]
)


def test_bad_grids_are_rejected():
    """Empty, ragged or unknown-character grids raise ValueError."""
    with pytest.raises(ValueError):
        Grid.from_rows([])
    with pytest.raises(ValueError):
        Grid.from_rows(["..", "..."])
    with pytest.raises(ValueError, match="unknown grid characters"):
        Grid.from_rows([".x"])


def test_coordinates_are_x_column_y_row():
    """(x, y) = (column, row from the top)."""
    assert (CORRIDOR.width, CORRIDOR.height) == (4, 2)
    assert CORRIDOR.kind((1, 0)) == CellKind.STORAGE
    assert CORRIDOR.kind((3, 0)) == CellKind.WORKSTATION
    assert CORRIDOR.contains((3, 1)) and not CORRIDOR.contains((4, 0))
    assert not CORRIDOR.contains((-1, 0))
    assert CORRIDOR.cells(CellKind.FREE) == [(0, 0), (2, 0), (0, 1), (1, 1), (2, 1), (3, 1)]
    assert CORRIDOR.free_mask.shape == (2, 4) and CORRIDOR.free_mask[1].all()


def test_neighbours_stay_on_the_grid():
    """A corner cell has two neighbours, and free_neighbours filters by kind."""
    assert sorted(CORRIDOR.neighbours((0, 0))) == [(0, 1), (1, 0)]
    assert CORRIDOR.free_neighbours((0, 0)) == [(0, 1)]


def test_service_cells_are_reached_but_never_passed():
    """From (0,0) the way to (2,0) cannot cut through the pod at (1,0): 4 steps, not 2."""
    dist = CORRIDOR.distances_from((0, 0))
    assert dist[0, 1] == 1  # the pod itself is a valid destination
    assert dist[0, 2] == 4  # around it, through row 1
    assert dist[0, 3] == 5  # the workstation, via (3,1)


def test_paths_may_start_on_a_service_cell():
    """A leg leaving a pod starts on the pod: distances from it are finite."""
    dist = CORRIDOR.distances_from((1, 0))
    assert dist[1, 1] == 1 and dist[0, 3] == 2  # (1,0) -> (2,0) -> W (3,0)


def test_obstacles_and_enclosed_cells_are_unreachable():
    """Obstacles are never entered; a free cell walled in by service cells is unreachable."""
    grid = Grid.from_rows(["#P.", "...", ".PP"])
    dist = grid.distances_from((0, 1))
    assert dist[0, 0] == UNREACHABLE
    enclosed = Grid.from_rows(["P.P", ".P.", "P.P"]).distances_from((0, 1))
    assert enclosed[1, 1] == 1 and enclosed[0, 1] == UNREACHABLE


def test_shortest_path_respects_the_rule():
    """The path from (0,0) to (2,0) goes round the pod; to an unreachable cell it is None."""
    path = CORRIDOR.shortest_path((0, 0), (2, 0))
    assert path == [(0, 0), (0, 1), (1, 1), (2, 1), (2, 0)]
    assert all(CORRIDOR.is_free(c) for c in path[1:-1])
    grid = Grid.from_rows([".#."])
    assert grid.shortest_path((0, 0), (2, 0)) is None


def test_distances_are_symmetric_on_free_cells():
    """On free cells distance(a, b) == distance(b, a)."""
    grid = Grid.from_rows(["..P..", ".PP.#", ".....", "W...."])
    free = grid.cells(CellKind.FREE)
    table = {c: grid.distances_from(c) for c in free}
    for a in free:
        for b in free:
            assert table[a][b[1], b[0]] == table[b][a[1], a[0]]


def test_render_marks_cells():
    """render() overlays single-character marks."""
    assert CORRIDOR.render({(0, 1): "1", (1, 0): "a"}) == ".a.W\n1..."
