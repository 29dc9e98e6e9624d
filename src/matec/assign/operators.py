"""Neighbourhood operators on the aisle representation (the paper's Section 4.3.1).

A solution is a tuple of task sequences, one per AGV in instance order. The operators look at it
through the *aisle representation*: "the list of tasks for each robot is represented by the number
of aisle they belong to" (each task labelled by ``instance.aisle_of``). The paper's idea: "assigning
tasks coming in the same aisle close to each other" cuts travel and collisions.

Every operator has the signature ``op(sequences, context, rng) -> sequences | None`` and returns
``None`` when it does not apply to this solution (e.g. guided swap when the slower AGV has all its
tasks in one aisle). None of them changes its input. ``context.agv_times`` are the per-AGV running
times of the solution (the evaluator's where it has them, else the relaxation's); only the guided
operators read them.

Choices the paper leaves open (documented in docs/assignment.md):

- the two AGVs A and B are a uniformly random pair of distinct AGVs; equal running times are
  broken at random;
- "the aisle with the highest task intensity" is the aisle with the most tasks of that AGV (ties at
  random); when no task fits for that aisle, the next most intense aisle is tried;
- guided arrangement works on the slowest AGV whose aisle groups are not yet consecutive and keeps
  the groups in order of first appearance; when every AGV is grouped already, it reorders the
  groups of the slowest AGV that has two or more, at random.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

Sequences = tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class OperatorContext:
    """What the operators need besides the solution itself."""

    aisle_of: Mapping[str, str]
    agv_times: Sequence[float]
    min_tasks: int = 1  # 1 unless the instance allows idle AGVs


Operator = Callable[[Sequences, OperatorContext, np.random.Generator], "Sequences | None"]


# ----- helpers --------------------------------------------------------------------------------
def _replace(sequences: Sequences, changes: Mapping[int, list[str]]) -> Sequences:
    return tuple(tuple(changes[i]) if i in changes else seq for i, seq in enumerate(sequences))


def _slower_first(
    pair: Sequence[int], times: Sequence[float], rng: np.random.Generator
) -> tuple[int, int]:
    """(A, B): A is the AGV of the pair with the higher running time; ties at random."""
    a, b = int(pair[0]), int(pair[1])
    if times[a] < times[b] or (times[a] == times[b] and rng.random() < 0.5):
        a, b = b, a
    return a, b


def _random_pair(sequences: Sequences, rng: np.random.Generator) -> tuple[int, int] | None:
    if len(sequences) < 2:
        return None
    pair = rng.choice(len(sequences), size=2, replace=False)
    return int(pair[0]), int(pair[1])


def aisles_by_intensity(
    tasks: Sequence[str], aisle_of: Mapping[str, str], rng: np.random.Generator
) -> list[str]:
    """The aisles of an AGV's tasks, most tasks first (ties in random order)."""
    counts = Counter(aisle_of[t] for t in tasks)
    labels = list(counts)
    tie_break = rng.permutation(len(labels))
    order = sorted(range(len(labels)), key=lambda i: (-counts[labels[i]], tie_break[i]))
    return [labels[i] for i in order]


def is_grouped(tasks: Sequence[str], aisle_of: Mapping[str, str]) -> bool:
    """True when the tasks of each aisle stand consecutively."""
    seen: set[str] = set()
    previous = None
    for task in tasks:
        aisle = aisle_of[task]
        if aisle != previous:
            if aisle in seen:
                return False
            seen.add(aisle)
            previous = aisle
    return True


def group_by_aisle(
    tasks: Sequence[str], aisle_of: Mapping[str, str], group_order: Sequence[str] | None = None
) -> list[str]:
    """Tasks with each aisle's tasks consecutive, in their relative order.

    Groups come in ``group_order`` if given, else in order of first appearance.
    """
    order = (
        list(group_order)
        if group_order is not None
        else list(dict.fromkeys(aisle_of[t] for t in tasks))
    )
    return [t for aisle in order for t in tasks if aisle_of[t] == aisle]


# ----- guided operators (Section 4.3.1) --------------------------------------------------------
def guided_swap(
    sequences: Sequences, context: OperatorContext, rng: np.random.Generator
) -> Sequences | None:
    """Swap toward the slower AGV's busiest aisle.

    Paper: "It begins by selecting two AGVs, A and B. Next, it identifies the vehicle with the
    higher running time, denoted as A. In AGV A, it then locates the aisle with the highest task
    intensity and chooses a task assigned to vehicle B from that aisle. This task is swapped with a
    task from vehicle A, ensuring that the selected task from vehicle A does not originate from the
    same high-intensity aisle." Each task takes the other's position.
    """
    pair = _random_pair(sequences, rng)
    if pair is None:
        return None
    a, b = _slower_first(pair, context.agv_times, rng)
    seq_a, seq_b = list(sequences[a]), list(sequences[b])
    for aisle in aisles_by_intensity(seq_a, context.aisle_of, rng):
        from_b = [i for i, t in enumerate(seq_b) if context.aisle_of[t] == aisle]
        from_a = [i for i, t in enumerate(seq_a) if context.aisle_of[t] != aisle]
        if from_b and from_a:
            i_b, i_a = int(rng.choice(from_b)), int(rng.choice(from_a))
            seq_a[i_a], seq_b[i_b] = seq_b[i_b], seq_a[i_a]
            return _replace(sequences, {a: seq_a, b: seq_b})
    return None


def guided_insertion(
    sequences: Sequences, context: OperatorContext, rng: np.random.Generator
) -> Sequences | None:
    """Move a task from the slower AGV into the faster one's busiest aisle.

    Paper: "It starts by selecting two AGVs, A and B. It then identifies the AGV with the greater
    running time, designated as A. Next, it determines the aisle with the highest task intensity
    assigned to vehicle B and selects a corresponding task from that same aisle in AGV A. Finally,
    this task is removed from AGV A and inserted into a random location in AGV B." An idle B (no
    aisle yet) receives a random task of A; A keeps at least ``min_tasks`` tasks.
    """
    pair = _random_pair(sequences, rng)
    if pair is None:
        return None
    a, b = _slower_first(pair, context.agv_times, rng)
    seq_a, seq_b = list(sequences[a]), list(sequences[b])
    if len(seq_a) <= context.min_tasks:
        return None
    aisles = aisles_by_intensity(seq_b, context.aisle_of, rng)
    candidate_sets = (
        [[i for i, t in enumerate(seq_a) if context.aisle_of[t] == aisle] for aisle in aisles]
        if seq_b
        else [list(range(len(seq_a)))]
    )
    for candidates in candidate_sets:
        if candidates:
            task = seq_a.pop(int(rng.choice(candidates)))
            seq_b.insert(int(rng.integers(len(seq_b) + 1)), task)
            return _replace(sequences, {a: seq_a, b: seq_b})
    return None


def guided_arrangement(
    sequences: Sequences, context: OperatorContext, rng: np.random.Generator
) -> Sequences | None:
    """Put an AGV's tasks of one aisle next to each other.

    Paper: "In the arrangement operation, tasks assigned to an AGV are reorganized such that tasks
    originating from the same aisle are positioned consecutively." The slowest AGV that is not
    grouped yet is arranged (groups in order of first appearance); if all are grouped, the slowest
    AGV with several aisle groups gets its groups in a new random order.
    """
    slowest_first = sorted(range(len(sequences)), key=lambda i: -context.agv_times[i])
    for i in slowest_first:
        if not is_grouped(sequences[i], context.aisle_of):
            return _replace(sequences, {i: group_by_aisle(sequences[i], context.aisle_of)})
    for i in slowest_first:
        groups = list(dict.fromkeys(context.aisle_of[t] for t in sequences[i]))
        if len(groups) >= 2:
            order = list(groups)
            while order == groups:
                order = [groups[j] for j in rng.permutation(len(groups))]
            return _replace(sequences, {i: group_by_aisle(sequences[i], context.aisle_of, order)})
    return None


# ----- random counterparts -------------------------------------------------------------------
def random_swap(
    sequences: Sequences, context: OperatorContext, rng: np.random.Generator
) -> Sequences | None:
    """Swap two random tasks of two random AGVs ("without predefined guidelines", Section 4.5)."""
    loaded = [i for i, seq in enumerate(sequences) if seq]
    if len(loaded) < 2:
        return None
    a, b = (int(v) for v in rng.choice(loaded, size=2, replace=False))
    seq_a, seq_b = list(sequences[a]), list(sequences[b])
    i_a, i_b = int(rng.integers(len(seq_a))), int(rng.integers(len(seq_b)))
    seq_a[i_a], seq_b[i_b] = seq_b[i_b], seq_a[i_a]
    return _replace(sequences, {a: seq_a, b: seq_b})


def random_insertion(
    sequences: Sequences, context: OperatorContext, rng: np.random.Generator
) -> Sequences | None:
    """Move a random task of a random AGV to a random position of another random AGV."""
    donors = [i for i, seq in enumerate(sequences) if len(seq) > context.min_tasks]
    if not donors or len(sequences) < 2:
        return None
    a = int(rng.choice(donors))
    b = int(rng.choice([i for i in range(len(sequences)) if i != a]))
    seq_a, seq_b = list(sequences[a]), list(sequences[b])
    task = seq_a.pop(int(rng.integers(len(seq_a))))
    seq_b.insert(int(rng.integers(len(seq_b) + 1)), task)
    return _replace(sequences, {a: seq_a, b: seq_b})


def random_arrangement(
    sequences: Sequences, context: OperatorContext, rng: np.random.Generator
) -> Sequences | None:
    """Reorder the tasks of a random AGV (with two or more tasks) by a random permutation."""
    candidates = [i for i, seq in enumerate(sequences) if len(seq) >= 2]
    if not candidates:
        return None
    i = int(rng.choice(candidates))
    seq = list(sequences[i])
    order = seq
    while order == seq:
        order = [seq[j] for j in rng.permutation(len(seq))]
    return _replace(sequences, {i: order})


GUIDED: dict[str, Operator] = {
    "guided_swap": guided_swap,
    "guided_insertion": guided_insertion,
    "guided_arrangement": guided_arrangement,
}
RANDOM: dict[str, Operator] = {
    "random_swap": random_swap,
    "random_insertion": random_insertion,
    "random_arrangement": random_arrangement,
}
COUNTERPART = dict(zip(GUIDED, RANDOM, strict=True))


def apply_operator(
    name: str,
    sequences: Sequences,
    context: OperatorContext,
    rng: np.random.Generator,
    operators: Mapping[str, Operator] | None = None,
) -> tuple[str, Sequences] | None:
    """Apply an operator by name; a guided one that does not apply falls back to its random twin.

    ``operators`` is the table to look the name up in (default: the six of this module; the
    hybrid variant adds its repairs). Returns ``(name of the operator that produced it,
    neighbour)`` or ``None``.
    """
    table = {**GUIDED, **RANDOM, **(operators or {})}
    result = table[name](sequences, context, rng)
    if result is None and name in COUNTERPART:
        name = COUNTERPART[name]
        result = table[name](sequences, context, rng)
    return None if result is None else (name, result)
