"""The A*'s shortcuts change nothing: the heap-free shortest-path descent returns exactly the
route and statistics of the full search, and the packed heap codes sort like the priority tuples."""

from __future__ import annotations

import numpy as np
import pytest

import matec.heuristics.astar as astar
import matec.heuristics.planner as planner
from conftest import INSTANCES
from matec.assign.chromosome import random_sequences
from matec.instance import load_instance
from matec.scenario import Scenario
from matec.validator import validate_schedule


def _scenarios(instance, count: int, seed: int) -> list[Scenario]:
    rng = np.random.default_rng(seed)
    ids = [k.id for k in instance.tasks]
    return [Scenario.round_robin(instance)] + [
        Scenario.from_lists(instance, random_sequences(ids, len(instance.agvs), 1, rng))
        for _ in range(count - 1)
    ]


@pytest.mark.parametrize("name", ["paper-21x47-36t-5a", "paper-10x10-5t-3a"])
def test_descent_returns_what_the_full_search_returns(monkeypatch, name):
    """Every search of whole planning runs, repeated with the descent switched off (about 2 s)."""
    instance = load_instance(INSTANCES / f"{name}.json")
    real_find, real_descend = astar.find_path, astar._descend
    used = {"descent": 0, "searches": 0}

    def no_descent(*args):
        return None

    def counting_descend(*args):
        cells = real_descend(*args)
        used["descent"] += cells is not None
        return cells

    def checked(space, table, req, limits=None):
        used["searches"] += 1
        fast = real_find(space, table, req, limits)
        monkeypatch.setattr(astar, "_descend", no_descent)
        full = real_find(space, table, req, limits)
        monkeypatch.setattr(astar, "_descend", counting_descend)
        assert (fast is None) == (full is None), req
        if fast is not None:
            assert fast.cells == full.cells, req
            assert fast.stats == full.stats, req
        return fast

    monkeypatch.setattr(astar, "_descend", counting_descend)
    monkeypatch.setattr(planner, "find_path", checked)
    for scenario in _scenarios(instance, 3, 11):
        result = planner.plan(instance, scenario)
        assert result.ok, result.message
        assert validate_schedule(result.schedule, instance).ok
    assert used["descent"] > used["searches"] // 4  # the shortcut is really exercised


def test_packed_heap_codes_sort_like_the_priority_tuples():
    rng = np.random.default_rng(5)
    n_cells, max_t = 37, 50
    code = astar._HeapCode(n_cells, max_t)
    nodes = [
        (
            int(rng.integers(0, 2 * max_t + 60)),
            int(rng.integers(0, 2 * max_t + 40)),
            int(rng.integers(0, 2 * max_t + 2)),
            int(rng.integers(0, n_cells)),
        )
        for _ in range(3000)
    ]
    nodes += [(f, m, t, c) for f, m, t, c in nodes[:200]]  # exact ties
    nodes += [(f, m, t, (c + 1) % n_cells) for f, m, t, c in nodes[:200]]  # ties up to the cell
    by_tuple = sorted(nodes, key=lambda n: (n[0], n[1], -n[2], n[2] * n_cells + n[3]))
    by_code = sorted(nodes, key=lambda n: code.pack(*n))
    assert by_code == by_tuple
    packed = code.pack(7, 9, 0, 5)
    assert (packed % n_cells, code.span - 1 - packed // n_cells % code.span) == (5, 0)
