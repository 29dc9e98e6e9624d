"""An evaluator that records the history of the search's archive.

The searches (:mod:`matec.assign`) put every evaluation request into an archive of non-dominated
points (:class:`matec.assign.front.Archive`: a point enters unless a member weakly dominates it,
and it removes the members it dominates). :class:`RecordingEvaluator` keeps the same archive beside
the search and writes down, for every point that was ever a member, the request at which it entered
and the request at which it left. The front after ``c`` requests is then the members with
``entered <= c < left``: one run under a budget ``B`` gives the fronts of all budgets ``c <= B``.
It also notes the wall time at each checkpoint (HV against seconds). A search phase that evaluates
with another evaluator on the same budget (:meth:`matec.assign.front.SearchRun.evaluate_with`)
reports each of those evaluations here too (:meth:`RecordingEvaluator.count_foreign`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from matec.assign.evaluators import CachedEvaluator, Evaluation
from matec.objectives import OBJECTIVE_NAMES
from matec.scenario import Scenario

#: ``left`` of a point still in the archive at the end
STILL_IN = 0


@dataclass
class Member:
    """One point that was in the archive."""

    evaluation: Evaluation
    entered: int  # request number (1-based) at which it entered
    seconds: float  # wall time since the start when it entered
    left: int = STILL_IN  # request number at which a dominating point removed it


@dataclass
class RecordingEvaluator(CachedEvaluator):
    """A cached evaluator that also keeps the archive's history (module docstring)."""

    checkpoints: tuple[int, ...] = ()
    members: list[Member] = field(default_factory=list)
    checkpoint_seconds: dict[int, float] = field(default_factory=dict)
    started: float = field(default_factory=time.perf_counter)

    def __call__(self, scenario: Scenario) -> Evaluation:
        return self._record(super().__call__(scenario))

    def count_foreign(self, evaluation: Evaluation) -> Evaluation:
        """Record an evaluation of another of the search's evaluators (the hybrid's promoting
        planner, the exact polish) like one of this evaluator's own."""
        return self._record(super().count_foreign(evaluation))

    def _record(self, evaluation: Evaluation) -> Evaluation:
        self._archive(evaluation)
        if self.requests in self.checkpoints:
            self.checkpoint_seconds[self.requests] = time.perf_counter() - self.started
        return evaluation

    def _archive(self, evaluation: Evaluation) -> None:
        """The archive's rule: enter unless weakly dominated; remove what it dominates."""
        if not evaluation.ok:
            return
        point = evaluation.vector()
        current = [m for m in self.members if m.left == STILL_IN]
        if any((m.evaluation.vector() <= point).all() for m in current):
            return
        for member in current:
            if (point <= member.evaluation.vector()).all():
                member.left = self.requests
        self.members.append(Member(evaluation, self.requests, time.perf_counter() - self.started))

    def front(self, after: int) -> np.ndarray:
        """The archive's points after ``after`` requests, sorted by G1..G4."""
        rows = [
            m.evaluation.vector()
            for m in self.members
            if m.entered <= after and (m.left == STILL_IN or m.left > after)
        ]
        points = np.array(rows).reshape(-1, len(OBJECTIVE_NAMES))
        return points[np.lexsort(points.T[::-1])] if len(points) else points


def front_at(entered: np.ndarray, left: np.ndarray, points: np.ndarray, after: int) -> np.ndarray:
    """The front after ``after`` requests from a history table (entered, left, G1..G4 rows)."""
    alive = (entered <= after) & ((left == STILL_IN) | (left > after))
    return points[alive]
