"""Limited-memory subset-row cuts for the covering LP of :mod:`matec.bounds.configuration`.

In a scenario every task lies on exactly one route, so for three tasks ``S`` at most one route
serves two or more of them: ``sum_r floor(|r ∩ S| / 2) x_r <= 1`` for the scenario's routes
``x`` (a rank-1 Chvátal-Gomory cut of the partitioning rows, weight 1/2 on each row of ``S``).
A **limited memory** ``M ⊇ S`` weakens the coefficient to what a walk can count while it stays
within ``M``: walking ``k_1, k_2, ...`` a parity starts at 0 whenever the walk enters ``M``
from outside (or starts), flips at every visit of a task of ``S`` and charges one each time it
flips from 1 back to 0. On a route (every task once) the charges are at most ``floor(|r ∩ S| /
2)``, so the cut with these coefficients still holds for every scenario; on walks that repeat a
task within ``M`` it also counts the repeats.

With cut prices ``sigma_c >= 0`` the route programme takes ``sigma_c`` off a walk at each
charge: its states remember, besides the task and the ng-memory, one parity bit per cut whose
memory holds the task (:func:`cut_layout`). Proof and the certificate in docs/bounds.md
("Subset-row cuts").
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from matec.bounds.layout import Layout
from matec.bounds.ngroutes import States

#: tasks of a cut's memory at most
MAX_MEMORY = 8
#: cuts whose memory holds one task at most (its states double with each)
MAX_CUTS_PER_TASK = 5
#: cuts added per separation at most
CUTS_PER_ROUND = 12
#: a cut must be violated by more than this
VIOLATION = 1e-3


@dataclass(frozen=True)
class SubsetRow:
    """A subset-row cut on three tasks ``tasks`` with memory ``memory`` (task indices)."""

    tasks: tuple[int, int, int]
    memory: frozenset[int]

    def __post_init__(self) -> None:
        if len(set(self.tasks)) != 3 or not set(self.tasks) <= self.memory:
            raise ValueError(f"a subset-row cut needs 3 tasks within its memory, got {self}")

    def coefficient(self, walk: Sequence[int]) -> int:
        """The charges of ``walk`` (module docstring)."""
        parity, charges, inside = 0, 0, False
        for task in walk:
            if task not in self.memory:
                inside = False
                continue
            if not inside:
                parity, inside = 0, True
            if task in self.tasks:
                charges += parity
                parity ^= 1
        return charges

    def restricted(self, index: dict[int, int]) -> SubsetRow | None:
        """The cut in the indices ``index`` (task -> position) of a subset of tasks holding
        its three tasks; memory tasks outside the subset dropped. None if a task of ``tasks``
        is outside."""
        if not all(k in index for k in self.tasks):
            return None
        a, b, c = (index[k] for k in self.tasks)
        return SubsetRow((a, b, c), frozenset(index[k] for k in self.memory if k in index))


@dataclass(frozen=True)
class CutLayout:
    """A :class:`.Layout` with parity bits and where each cut charges (``priced`` fills in
    the penalties for cut prices)."""

    layout: Layout
    charge_state: np.ndarray  # (C,) state, slot and cut of each charge
    charge_slot: np.ndarray
    charge_cut: np.ndarray

    def priced(self, sigma: np.ndarray) -> Layout:
        """The layout with penalty ``sigma[c]`` at every charge of cut ``c``."""
        penalty = np.zeros(self.layout.pred.shape)
        np.add.at(penalty, (self.charge_state, self.charge_slot), sigma[self.charge_cut])
        return Layout(
            self.layout.task,
            self.layout.start,
            self.layout.readout,
            self.layout.pred,
            self.layout.source,
            self.layout.allowed,
            penalty,
            self.layout.distinct,
        )


def cut_layout(
    states: States, n: int, cuts: Sequence[SubsetRow], predecessors: np.ndarray | None
) -> CutLayout:
    """The states of ``states`` (over ``n`` tasks), each split by the parity bits of the cuts
    whose memory holds its task, and their slots (all tasks, or ``predecessors`` ((n, K)), may
    precede a task).

    A walk moving from ``q`` to ``k``: a cut with both in its memory carries ``q``'s bit on,
    flipped if ``k`` is one of its tasks (a charge when it flips from 1 to 0); a cut with ``k``
    only starts at 0 (then flips if ``k`` is one of its tasks); a cut with ``q`` only forgets
    the bit — so that move has a slot from each of ``q``'s bits. A walk starts in the state of
    its first task whose bits are its cuts' starts. Every walk of the ng-programme of
    ``states`` is a walk of this layout, with the charges of :meth:`SubsetRow.coefficient`.
    """
    own = [[c for c, cut in enumerate(cuts) if k in cut.memory] for k in range(n)]
    flips = [[k in cuts[c].tasks for c in own[k]] for k in range(n)]
    base = states.count
    split = np.array([1 << len(own[int(states.task[s])]) for s in range(base)], dtype=np.int64)
    offset = np.concatenate([[0], np.cumsum(split)[:-1]])
    total = int(split.sum())
    task = np.repeat(states.task, split)
    start = np.zeros(total, dtype=bool)
    readout = np.zeros(total, dtype=bool)
    for s in range(base):
        k = int(states.task[s])
        start[offset[s] + sum(int(f) << j for j, f in enumerate(flips[k]))] = True
    for s in states.full:
        readout[offset[s] : offset[s] + split[s]] = True
    pred_of = np.tile(np.arange(n), (n, 1)) if predecessors is None else predecessors
    slots: list[list[tuple[int, int, tuple[int, ...]]]] = []  # per state: (q, source, charged)
    for s in range(base):
        k = int(states.task[s])
        for bits in range(int(split[s])):
            mine = {c: (bits >> j) & 1 for j, c in enumerate(own[k])}
            slot: list[tuple[int, int, tuple[int, ...]]] = []
            for q in pred_of[k]:
                q = int(q)
                if not states.allowed[s, q]:
                    continue
                fresh = [j for j, c in enumerate(own[k]) if c not in own[q]]
                if any(mine[own[k][j]] != int(flips[k][j]) for j in fresh):
                    continue  # a cut the walk enters at k starts at 0, flipped if k is in S
                fixed, free, charged = 0, [], []
                for j, c in enumerate(own[q]):
                    if c in mine:
                        flip = k in cuts[c].tasks
                        fixed |= (mine[c] ^ int(flip)) << j
                        if flip and mine[c] == 0:
                            charged.append(c)
                    else:
                        free.append(j)
                q0 = int(states.source[s, q])
                for choice in itertools.product((0, 1), repeat=len(free)):
                    bits_q = fixed | sum(b << j for b, j in zip(choice, free, strict=True))
                    slot.append((q, int(offset[q0]) + bits_q, tuple(charged)))
            slots.append(slot)
    width = max(1, max(len(x) for x in slots))
    pred = np.zeros((total, width), dtype=np.int64)
    source = np.zeros((total, width), dtype=np.int64)
    allowed = np.zeros((total, width), dtype=bool)
    where: list[tuple[int, int, int]] = []
    distinct = True
    for s, slot in enumerate(slots):
        for w, (q, src, by) in enumerate(slot):
            pred[s, w], source[s, w], allowed[s, w] = q, src, True
            where += [(s, w, c) for c in by]
        distinct &= len({q for q, _, _ in slot}) == len(slot)
    pred[~allowed] = np.repeat(task[:, None], width, axis=1)[~allowed]  # padding: never a move
    charges = np.array(where, dtype=np.int64).reshape(-1, 3)
    layout = Layout(task, start, readout, pred, source, allowed, np.zeros(pred.shape), distinct)
    return CutLayout(layout, charges[:, 0], charges[:, 1], charges[:, 2])


def separate(
    walks: Sequence[Sequence[int]],
    x: np.ndarray,
    n: int,
    known: Sequence[SubsetRow],
    limit: int = CUTS_PER_ROUND,
) -> list[SubsetRow]:
    """Subset-row cuts that the LP solution ``x`` over ``walks`` violates, most violated
    first: every triple of tasks whose cut with full memory ``x`` violates, its memory the
    tasks between the first and last visit of the triple on every walk serving two of them
    (at most :data:`MAX_MEMORY`, each task in at most :data:`MAX_CUTS_PER_TASK` memories of
    ``known`` and the new cuts); kept if still violated with that memory."""
    used = [j for j in range(len(walks)) if x[j] > 1e-9]
    if not used:
        return []
    visits = np.zeros((n, len(used)))
    for j, column in enumerate(used):
        np.add.at(visits[:, j], np.asarray(walks[column], dtype=np.int64), 1.0)
    weight = x[used]
    candidates: list[tuple[float, tuple[int, int, int]]] = []
    for a in range(n):
        for b in range(a + 1, n - 1):
            pair = visits[a] + visits[b]
            if not np.any(pair >= 1):
                continue
            sums = np.floor((pair[None, :] + visits[b + 1 :]) / 2) @ weight
            for c in np.nonzero(sums > 1 + VIOLATION)[0]:
                candidates.append((float(sums[c]), (a, b, b + 1 + int(c))))
    candidates.sort(key=lambda v: -v[0])
    count = np.zeros(n, dtype=np.int64)
    for cut in known:
        count[list(cut.memory)] += 1
    seen = {tuple(sorted(cut.tasks)) for cut in known}
    found: list[SubsetRow] = []
    for _, triple in candidates:
        if len(found) >= limit:
            break
        if triple in seen:
            continue
        memory = set(triple)
        for j in used:
            walk = walks[j]
            at = [i for i, k in enumerate(walk) if k in triple]
            if len(at) >= 2:
                memory.update(int(k) for k in walk[at[0] : at[-1] + 1])
        if len(memory) > MAX_MEMORY or np.any(count[list(memory)] >= MAX_CUTS_PER_TASK):
            continue
        cut = SubsetRow(triple, frozenset(memory))
        lhs = sum(cut.coefficient(walks[j]) * x[j] for j in used)
        if lhs > 1 + VIOLATION:
            found.append(cut)
            seen.add(triple)
            count[list(memory)] += 1
    return found
