"""Aisle detection and pod labelling."""

from __future__ import annotations

from matec.aisles import aisle_of_cells, find_aisles, label_pods
from matec.grid import Grid


def test_reference_aisles_numbered_without_gaps(reference):
    """On the 10 x 10 case the eight storage aisles are L1..L8, left to right, top then bottom."""
    storage = [a for a in find_aisles(reference.grid) if a.serves_pods]
    assert [a.label for a in storage] == [f"L{i}" for i in range(1, 9)]
    assert [a.cells[0] for a in storage] == [
        (0, 1),
        (0, 5),
        (3, 1),
        (3, 5),
        (6, 1),
        (6, 5),
        (9, 1),
        (9, 5),
    ]
    assert all(a.direction == "vertical" and len(a.cells) == 3 for a in storage)


def test_reference_tasks_spread_over_aisles(reference):
    """K1 and K2 face each other across aisle x=3; the 5 tasks use four aisles."""
    labels = {k.id: reference.aisle_of(k.id) for k in reference.tasks}
    assert labels == {"K1": "L3", "K2": "L3", "K3": "L5", "K4": "L6", "K5": "L8"}


def test_every_reference_pod_is_labelled_by_an_adjacent_aisle(reference):
    """Every pod gets the label of an aisle cell next to it."""
    grid = reference.grid
    labels = label_pods(grid)
    where = aisle_of_cells(grid)
    assert len(labels) == len(grid.cells(grid.kind((1, 1))))
    for pod, label in labels.items():
        assert any(where.get(n) == label for n in grid.neighbours(pod)), pod


def test_outer_aisle_open_on_one_side_is_an_aisle():
    """A lane along a wide block with open floor beyond still serves the block's pods."""
    grid = Grid.from_rows(
        [
            ".....",
            ".....",
            "PPPP.",
            "PPPP.",
            ".....",
        ]
    )
    labels = label_pods(grid)
    top = {labels[(x, 2)] for x in range(4)}
    bottom = {labels[(x, 3)] for x in range(4)}
    assert len(top) == len(bottom) == 1 and top != bottom
    aisle = next(a for a in find_aisles(grid) if a.label in top)
    assert aisle.direction == "horizontal" and aisle.cells == ((0, 1), (1, 1), (2, 1), (3, 1))
    assert not aisle.enclosed  # row 0 above it is open floor


def test_enclosed_flags_true_corridors(reference):
    """On the 10 x 10 case every storage aisle is walled in (pods or the grid edge both sides)."""
    assert all(a.enclosed for a in find_aisles(reference.grid))


def test_single_pod_is_served_from_its_sides():
    """A lone pod counts as a tall block: the 1-wide cells left and right of it serve it."""
    grid = Grid.from_rows(
        [
            "#####",
            "#...#",
            "#.P.#",
            "#...#",
            "#####",
        ]
    )
    label = label_pods(grid)[(2, 2)]
    aisle = next(a for a in find_aisles(grid) if a.label == label)
    assert aisle.direction == "vertical" and (1, 2) in aisle.cells


def test_pod_facing_only_open_floor_has_no_label():
    """A pod walled in on its serving sides and facing open floor otherwise gets no label."""
    grid = Grid.from_rows([".....", ".....", ".#P#.", ".....", "....."])
    assert label_pods(grid) == {}


def test_equal_aisles_tie_to_the_lower_label():
    """A 2x1 wide block: horizontal lanes above and below, equally long; the upper one wins."""
    open_grid = Grid.from_rows(["......", "......", "..PP..", "......", "......", "......"])
    labels = label_pods(open_grid)
    assert labels[(2, 2)] == labels[(3, 2)] == "L1"
    upper = next(a for a in find_aisles(open_grid) if a.label == "L1")
    assert upper.cells == ((2, 1), (3, 1))


def test_cross_aisle_stretches_do_not_serve_pods(reference):
    """1-wide cross-aisle stretches are corridors but no pod is labelled with them."""
    others = [a for a in find_aisles(reference.grid) if not a.serves_pods]
    assert others and all(a.direction == "horizontal" for a in others)
    used = set(label_pods(reference.grid).values())
    assert not used & {a.label for a in others}
