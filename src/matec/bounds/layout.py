"""The states and moves the route programme of :mod:`matec.bounds.configuration` runs over.

A **layout** lists the programme's states (each the walks that have just served one task, with
whatever else a state remembers: an ng-memory, :mod:`.ngroutes`; subset-row parities,
:mod:`.subsetrow`) and, per state, its **slots**: the moves into it, each from one predecessor
task's state, with a penalty taken off the walk's value. A state may have several slots from
the same predecessor task (then ``distinct`` is False and the programme keeps its two entries
per state apart by predecessor task, not by slot). ``start`` marks the states a walk may begin
in, ``readout`` those whose walks are read off as routes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from matec.bounds.ngroutes import States


@dataclass(frozen=True)
class Layout:
    """States and slots of the route programme (indices into the tasks it runs over)."""

    task: np.ndarray  # (S,) the task of each state
    start: np.ndarray  # (S,) bool: a walk may start in the state (with its task)
    readout: np.ndarray  # (S,) bool: the state's walks are read off
    pred: np.ndarray  # (S, W) the predecessor task of each slot
    source: np.ndarray  # (S, W) the state a slot's walks come from
    allowed: np.ndarray  # (S, W) bool: the slot is a move (padding and forbidden moves: False)
    penalty: np.ndarray  # (S, W) value taken off a walk moving through the slot (>= 0)
    distinct: bool  # each state's allowed slots have distinct predecessor tasks

    @property
    def count(self) -> int:
        """Number of states."""
        return int(len(self.task))


def layout_from_states(states: States, n: int, predecessors: np.ndarray | None) -> Layout:
    """One slot per predecessor task (all tasks, or ``predecessors`` ((n, K)) of each task):
    the plain or ng programme; every state may start, the states of any memory are read off."""
    pred = np.tile(np.arange(n), (n, 1)) if predecessors is None else predecessors
    slots = pred[states.task]  # (S, K)
    rows = np.arange(states.count)[:, None]
    readout = np.zeros(states.count, dtype=bool)
    readout[states.full] = True
    return Layout(
        task=states.task,
        start=np.ones(states.count, dtype=bool),
        readout=readout,
        pred=slots,
        source=states.source[rows, slots],
        allowed=states.allowed[rows, slots],
        penalty=np.zeros(slots.shape),
        distinct=True,
    )
