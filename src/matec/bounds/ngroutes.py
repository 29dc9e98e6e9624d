"""ng-route memories for the route programme of :mod:`matec.bounds.configuration`.

Every task ``l`` has a **neighbourhood** ``N(l)``, a set of other tasks. A walk ``start_i ->
k_1 -> ... -> k_c -> end_i`` carries a **memory**: after ``k_1`` it is ``{k_1}``; moving on to
``l`` it becomes ``(memory ∩ N(l)) ∪ {l}``. The walk is an **ng-route** when it never enters a
task its memory holds. A route that visits every task once is one, whatever the
neighbourhoods; a cycle ``l, a_1, ..., a_j, l`` is not one once ``l`` is in every ``N(a_s)``
(the memory keeps ``l`` all the way round). The neighbourhoods start empty and grow where the
covering LP's columns repeat a task (:meth:`Neighbourhoods.grow`, decremental state-space
relaxation): never above :data:`MAX_NEIGHBOURS` per task nor :data:`MAX_STATES_PER_TASK`
states per task on average.

:meth:`Neighbourhoods.states` lays out the programme's states over a set of tasks: one state
per task ``l`` and memory mask ``M`` over ``N(l)``, standing for the walks that have just
served ``l`` with memory within ``{l} ∪ M``. A walk at ``q`` may move to ``l`` only if ``q``
is outside ``N(l)`` or its bit is in ``M`` (``q`` stays remembered at ``l``), and then it may
come from the state of ``q`` with the largest mask whose memory moved to ``l`` lands within
``M``: a neighbour ``w`` of ``q`` must be forgotten if ``w`` is ``l`` itself, follows ``M`` if
``w`` is in ``N(l)``, and is free otherwise. A state's walks are then exactly those of that
source state (for every ``q``) extended by ``l``, so the programme over the states ranges over
exactly the ng-routes (docs/bounds.md, "ng-routes").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

#: most tasks a task's neighbourhood holds (its states double with each)
MAX_NEIGHBOURS = 6
#: the programme's states stay below this many per task on average (the pricing's time grows
#: with them)
MAX_STATES_PER_TASK = 8.0


@dataclass(frozen=True)
class States:
    """The programme's states over some tasks (indices into those tasks)."""

    task: np.ndarray  # (S,) the task of each state
    full: np.ndarray  # (n,) each task's state with every neighbour's bit set (any memory)
    source: np.ndarray  # (S, n): the state a walk comes from when it moves from task q
    allowed: np.ndarray  # (S, n) bool: whether a walk may move from task q into the state

    @property
    def count(self) -> int:
        """Number of states."""
        return int(len(self.task))


def plain_states(n: int) -> States:
    """One state per task (every neighbourhood empty)."""
    tasks = np.arange(n)
    source = np.tile(tasks, (n, 1))
    return States(tasks, tasks, source, ~np.eye(n, dtype=bool))


@dataclass
class Neighbourhoods:
    """``N(l)`` for every task ``l`` (task indices), grown during the search."""

    n_tasks: int
    sets: list[set[int]] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.sets:
            self.sets = [set() for _ in range(self.n_tasks)]

    @property
    def empty(self) -> bool:
        """Whether no task remembers anything (the plain programme)."""
        return not any(self.sets)

    def feasible(self, walk: Sequence[int]) -> bool:
        """Whether ``walk`` is an ng-route (module docstring)."""
        memory: set[int] = set()
        for task in walk:
            if task in memory:
                return False
            memory = (memory & self.sets[task]) | {task}
        return True

    def grow(self, walk: Sequence[int]) -> bool:
        """Add, for every cycle ``l, a_1, .., a_j, l`` of ``walk``, ``l`` to each ``N(a_s)``
        within the limits; whether anything was added."""
        changed, seen = False, dict[int, int]()
        budget = MAX_STATES_PER_TASK * self.n_tasks
        for i, task in enumerate(walk):
            if task in seen:
                for a in walk[seen[task] + 1 : i]:
                    if task in self.sets[a] or len(self.sets[a]) >= MAX_NEIGHBOURS:
                        continue
                    if self.state_count() + 2 ** len(self.sets[a]) > budget:
                        return changed
                    self.sets[a].add(task)
                    changed = True
            seen[task] = i
        return changed

    def state_count(self) -> int:
        """States of the programme over all tasks."""
        return sum(2 ** len(s) for s in self.sets)

    def states(self, tasks: np.ndarray) -> States:
        """The states over ``tasks`` (task indices; the neighbourhoods restricted to them)."""
        n = len(tasks)
        if self.empty:
            return plain_states(n)
        index = {int(t): i for i, t in enumerate(tasks)}
        near = [sorted(index[w] for w in self.sets[int(t)] if w in index) for t in tasks]
        size = np.array([len(x) for x in near], dtype=np.int64)
        count = 1 << size
        offset = np.concatenate([[0], np.cumsum(count)[:-1]])
        task = np.repeat(np.arange(n), count)
        mask = np.arange(int(count.sum())) - offset[task]  # (S,) the memory mask of a state
        width = max(1, int(size.max()))
        position = np.full((n, n), -1)  # position[l, w]: the bit of w in N(l), -1 if outside
        padded = np.full((n, width), -1)  # padded[q, b]: the b-th neighbour of q
        for k, members in enumerate(near):
            position[k, members] = np.arange(len(members))
            padded[k, : len(members)] = members
        own = position[task]  # (S, n): the bit of q in N(l)
        allowed = (own < 0) | ((mask[:, None] >> np.maximum(own, 0)) & 1 == 1)
        allowed[np.arange(len(task)), task] = False
        neighbour = np.maximum(padded, 0)  # (n, width)
        kept = own[:, neighbour]  # (S, n, width): the bit of q's b-th neighbour in N(l)
        bit = np.where(kept < 0, 1, (mask[:, None, None] >> np.maximum(kept, 0)) & 1)
        bit = np.where((padded[None] >= 0) & (padded[None] != task[:, None, None]), bit, 0)
        source = offset[None, :] + (bit << np.arange(width)).sum(axis=2)
        return States(task, offset + count - 1, source, allowed)
