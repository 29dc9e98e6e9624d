"""Neighbourhood operators on the aisle representation: the paper's examples and invariants."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from matec.assign.chromosome import random_sequences
from matec.assign.operators import (
    GUIDED,
    RANDOM,
    OperatorContext,
    aisles_by_intensity,
    apply_operator,
    group_by_aisle,
    guided_arrangement,
    guided_insertion,
    guided_swap,
    is_grouped,
    random_arrangement,
    random_insertion,
    random_swap,
)

# tasks named by their aisle: "a1" is in aisle 1, "c3" in aisle 3 ...
AISLE = {t: t[1] for t in ["a1", "b1", "c1", "d2", "e2", "f2", "g3", "h3", "i4", "j1", "k2"]}


def aisles(sequence: tuple[str, ...]) -> list[str]:
    return [AISLE[t] for t in sequence]


def test_guided_swap_paper_example() -> None:
    """Fig. swap: A is slower, its busiest aisle is 1; B's first task (aisle 1) is swapped with
    A's task that is not from aisle 1 (A's first task)."""
    a = ("d2", "a1", "b1")  # aisles 2 1 1 -> busiest aisle 1
    b = ("c1", "g3")  # B's first task comes from aisle 1
    context = OperatorContext(AISLE, agv_times=[120, 80])
    after = guided_swap((a, b), context, np.random.default_rng(0))
    assert after == (("c1", "a1", "b1"), ("d2", "g3"))
    assert aisles(after[0]) == ["1", "1", "1"]


def test_guided_swap_slower_agv_is_a_whichever_order() -> None:
    """Roles follow the running times, not the AGV order: with B listed first nothing changes."""
    context = OperatorContext(AISLE, agv_times=[80, 120])
    after = guided_swap((("c1", "g3"), ("d2", "a1", "b1")), context, np.random.default_rng(1))
    assert after == (("d2", "g3"), ("c1", "a1", "b1"))


def test_guided_swap_not_applicable_returns_none() -> None:
    """All of A's tasks in one aisle and B has none of it: no guided swap exists."""
    context = OperatorContext(AISLE, agv_times=[120, 80])
    assert guided_swap((("a1", "b1"), ("d2", "g3")), context, np.random.default_rng(0)) is None


def test_guided_insertion_paper_example() -> None:
    """Fig. insertion: B is faster, its busiest aisle is 2; A's fifth task is the one from aisle 2;
    it is removed from A and inserted somewhere in B."""
    a = ("a1", "g3", "b1", "h3", "d2")  # aisles 1 3 1 3 2: only the fifth is from aisle 2
    b = ("e2", "f2", "i4")  # busiest aisle 2
    context = OperatorContext(AISLE, agv_times=[150, 90])
    for seed in range(5):
        after = guided_insertion((a, b), context, np.random.default_rng(seed))
        assert after is not None
        assert after[0] == ("a1", "g3", "b1", "h3")
        assert sorted(after[1]) == sorted(b + ("d2",))
        assert [t for t in after[1] if t != "d2"] == list(b)  # B's own order kept


def test_guided_insertion_keeps_one_task_per_agv() -> None:
    """A slower AGV with a single task gives nothing away unless idle AGVs are allowed."""
    strict = OperatorContext(AISLE, agv_times=[150, 90], min_tasks=1)
    idle = OperatorContext(AISLE, agv_times=[150, 90], min_tasks=0)
    solution = (("d2",), ("e2", "f2"))
    assert guided_insertion(solution, strict, np.random.default_rng(0)) is None
    after = guided_insertion(solution, idle, np.random.default_rng(0))
    assert after is not None and after[0] == () and sorted(after[1]) == ["d2", "e2", "f2"]


def test_guided_arrangement_paper_example() -> None:
    """Fig. arrangement: the slowest AGV's tasks of one aisle become consecutive."""
    a = ("a1", "d2", "b1", "g3", "e2")  # aisles 1 2 1 3 2
    b = ("c1", "f2")
    context = OperatorContext(AISLE, agv_times=[200, 50])
    after = guided_arrangement((a, b), context, np.random.default_rng(0))
    assert after == (("a1", "b1", "d2", "e2", "g3"), b)
    assert is_grouped(after[0], AISLE)


def test_guided_arrangement_reorders_groups_when_all_grouped() -> None:
    """Once every AGV is grouped, the slowest AGV's groups get a new order (still grouped)."""
    a = ("a1", "b1", "d2", "g3")
    context = OperatorContext(AISLE, agv_times=[200, 50])
    after = guided_arrangement((a, ("c1",)), context, np.random.default_rng(0))
    assert after is not None and after[0] != a and is_grouped(after[0], AISLE)
    assert Counter(after[0]) == Counter(a) and after[1] == ("c1",)


def test_aisle_helpers() -> None:
    """Intensity order, grouping test and stable grouping."""
    rng = np.random.default_rng(0)
    assert aisles_by_intensity(("d2", "a1", "e2", "g3", "f2"), AISLE, rng)[0] == "2"
    assert is_grouped(("a1", "b1", "d2"), AISLE) and not is_grouped(("a1", "d2", "b1"), AISLE)
    assert group_by_aisle(("d2", "a1", "e2", "b1"), AISLE) == ["d2", "e2", "a1", "b1"]


def test_random_operators_change_the_solution() -> None:
    """Each random counterpart returns a different solution with the same tasks."""
    solution = (("a1", "b1", "c1"), ("d2", "e2"), ("g3",))
    context = OperatorContext(AISLE, agv_times=[1, 2, 3])
    for op in (random_swap, random_insertion, random_arrangement):
        after = op(solution, context, np.random.default_rng(4))
        assert after is not None and after != solution
        assert sorted(t for s in after for t in s) == sorted(t for s in solution for t in s)


def test_random_arrangement_touches_one_agv_only() -> None:
    """Random arrangement permutes one AGV's list and leaves the others alone."""
    solution = (("a1", "b1", "c1"), ("d2",))
    after = random_arrangement(solution, OperatorContext(AISLE, [1, 1]), np.random.default_rng(2))
    assert after is not None and after[1] == ("d2",) and sorted(after[0]) == sorted(solution[0])


def test_apply_operator_falls_back_to_random_twin() -> None:
    """A guided swap that cannot apply is replaced by a random swap, and says so."""
    context = OperatorContext(AISLE, agv_times=[120, 80])
    name, after = apply_operator(
        "guided_swap", (("a1", "b1"), ("d2", "g3")), context, np.random.default_rng(0)
    )
    assert name == "random_swap" and after != (("a1", "b1"), ("d2", "g3"))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), name=st.sampled_from([*GUIDED, *RANDOM]), idle=st.booleans())
def test_every_operator_keeps_a_valid_assignment(
    reference, seed: int, name: str, idle: bool
) -> None:
    """On the reference case every operator keeps each task exactly once and, unless idle AGVs
    are allowed, at least one task per AGV."""
    rng = np.random.default_rng(seed)
    min_tasks = 0 if idle else 1
    tasks = [k.id for k in reference.tasks]
    solution = random_sequences(tasks, len(reference.agvs), min_tasks, rng)
    aisle_of = {t: reference.aisle_of(t) for t in tasks}
    times = rng.integers(50, 150, size=len(reference.agvs)).tolist()
    after = {**GUIDED, **RANDOM}[name](solution, OperatorContext(aisle_of, times, min_tasks), rng)
    if after is None:
        return
    assert after != solution
    assert sorted(t for s in after for t in s) == sorted(tasks)
    assert all(len(s) >= min_tasks for s in after)
    assert len(after) == len(reference.agvs)


@pytest.mark.parametrize("seed", range(3))
def test_random_sequences_respect_minimum(seed: int) -> None:
    """The random initial assignment gives every AGV a task unless idle AGVs are allowed."""
    rng = np.random.default_rng(seed)
    for _ in range(50):
        solution = random_sequences(list("ABCDE"), 3, 1, rng)
        assert all(solution) and sorted(t for s in solution for t in s) == list("ABCDE")
