"""The NSGA-II chromosome (the paper's Section 4.4) and its two crossovers, PMX and ARC.

"This chromosome has two sections. The first section shows the tasks of the solution and second
section contains the number of tasks assigned to each AGV in that solution." So
``order = (K3, K1, K5, K2, K4)`` with ``counts = (2, 1, 2)`` means A1: K3,K1 | A2: K5 | A3: K2,K4.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from matec.assign.operators import Sequences
from matec.assign.variants import CountCrossover


@dataclass(frozen=True)
class Chromosome:
    """Task permutation plus tasks per AGV (instance AGV order)."""

    order: tuple[str, ...]
    counts: tuple[int, ...]

    def __post_init__(self) -> None:
        if sum(self.counts) != len(self.order) or min(self.counts, default=0) < 0:
            raise ValueError(f"counts {self.counts} do not split {len(self.order)} tasks")

    @classmethod
    def from_sequences(cls, sequences: Sequences) -> Chromosome:
        """The chromosome of a solution."""
        return cls(tuple(t for seq in sequences for t in seq), tuple(len(s) for s in sequences))

    def sequences(self) -> Sequences:
        """Split the permutation by the counts: the task lists per AGV."""
        out, start = [], 0
        for count in self.counts:
            out.append(self.order[start : start + count])
            start += count
        return tuple(out)


def random_counts(
    n_tasks: int, n_agvs: int, min_tasks: int, rng: np.random.Generator
) -> tuple[int, ...]:
    """Tasks per AGV uniformly over all splits with at least ``min_tasks`` each (stars and bars)."""
    spare = n_tasks - n_agvs * min_tasks
    if spare < 0:
        raise ValueError(f"{n_tasks} tasks cannot give {n_agvs} AGVs {min_tasks} each")
    bars = np.sort(rng.choice(spare + n_agvs - 1, size=n_agvs - 1, replace=False))
    edges = np.concatenate(([-1], bars, [spare + n_agvs - 1]))
    return tuple(int(v) + min_tasks for v in np.diff(edges) - 1)


def random_sequences(
    task_ids: Sequence[str], n_agvs: int, min_tasks: int, rng: np.random.Generator
) -> Sequences:
    """The paper's "Randomly assign set of tasks to AGVs": uniform over all scenarios."""
    order = tuple(task_ids[i] for i in rng.permutation(len(task_ids)))
    return Chromosome(order, random_counts(len(task_ids), n_agvs, min_tasks, rng)).sequences()


def pmx(first: Sequence[str], second: Sequence[str], cut: tuple[int, int]) -> tuple[str, ...]:
    """Partially matched crossover: ``first[lo:hi]`` kept in place, the rest from ``second``.

    Paper: "It exchanges a segment of the sequence between parents and resolves any duplicate
    values through a mapping process." A gene of ``second`` outside the segment that already is in
    the segment is replaced by following the mapping ``first[i] -> second[i]`` until it is free.
    """
    lo, hi = cut
    child: list[str | None] = [None] * len(first)
    child[lo:hi] = first[lo:hi]
    in_segment = set(first[lo:hi])
    position_in_first = {gene: i for i, gene in enumerate(first)}
    for i in [*range(lo), *range(hi, len(second))]:
        gene = second[i]
        while gene in in_segment:
            gene = second[position_in_first[gene]]
        child[i] = gene
    return tuple(g for g in child if g is not None)


def random_cut(length: int, rng: np.random.Generator) -> tuple[int, int]:
    """Two cut points ``0 <= lo < hi <= length`` (a non-empty segment)."""
    lo, hi = sorted(int(v) for v in rng.choice(length + 1, size=2, replace=False))
    return lo, hi


def repair_counts(counts: Sequence[int], total: int, rng: np.random.Generator) -> tuple[int, ...]:
    """The paper's ARC repair until the counts add up to the number of tasks.

    "If the total number of tasks assigned to the children exceeds the total available tasks, the
    vehicle with the highest number of tasks is identified, and its task count is reduced by one
    ... if [it] is less than the total available tasks, the vehicle with the fewest tasks is
    identified, and its task count is increased by one." Ties between vehicles at random.
    """
    fixed = np.array(counts, dtype=int)
    while fixed.sum() != total:
        target = fixed.max() if fixed.sum() > total else fixed.min()
        choice = int(rng.choice(np.flatnonzero(fixed == target)))
        fixed[choice] += -1 if fixed.sum() > total else 1
    return tuple(int(v) for v in fixed)


def arc(
    x_i: Sequence[int], x_j: Sequence[int], alpha: float, total: int, rng: np.random.Generator
) -> tuple[int, ...]:
    """Arithmetic crossover of the counts: ``floor(alpha * x_i + (1 - alpha) * x_j)``, repaired.

    With parents that give every AGV at least one task the child does too: the floor of a convex
    combination of integers >= 1 is >= 1, and the repair only lowers a maximum (>= 2 while the
    sum is too large) or raises a minimum.
    """
    a, b = np.asarray(x_i, dtype=float), np.asarray(x_j, dtype=float)
    mixed = np.floor(alpha * a + (1 - alpha) * b)
    return repair_counts([int(v) for v in mixed], total, rng)


def crossover(
    mother: Chromosome,
    father: Chromosome,
    rng: np.random.Generator,
    counts: CountCrossover = CountCrossover.ARC,
) -> tuple[Chromosome, Chromosome]:
    """Two children: PMX on the permutations (one cut, both ways) and ARC on the counts.

    ``counts=INHERIT`` (the ablation of ARC) gives each child the counts of the parent whose
    segment PMX kept; the random numbers drawn are the same, so only the counts differ.
    """
    cut = random_cut(len(mother.order), rng)
    alpha = float(rng.random())
    total = len(mother.order)
    first_counts = arc(mother.counts, father.counts, alpha, total, rng)
    second_counts = arc(father.counts, mother.counts, alpha, total, rng)
    if counts is CountCrossover.INHERIT:
        first_counts, second_counts = mother.counts, father.counts
    first = Chromosome(pmx(mother.order, father.order, cut), first_counts)
    second = Chromosome(pmx(father.order, mother.order, cut), second_counts)
    return first, second
