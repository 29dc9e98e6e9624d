"""How long a protocol's tasks take: worker seconds per task, fitted on a finished run.

A rough estimate, made before any work starts: per kind of task, the finished run's seconds
(per evaluation for assignment runs, per plan for the priority rules, per task for the bound
sets) fitted linearly in the number of tasks of the set, then summed over the tasks to run. The
committed run ``results/reduced`` is the default reference (docs/experiments.md), so the figures
are of the machine that made it; they are worker seconds, to be divided by the workers.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from matec.experiments.protocol import ExperimentSet
from matec.experiments.tasks import AssignmentTask, BoundTask, PriorityTask, Task

#: (slope, intercept) of seconds in the number of tasks of a set; None: no sample to fit
Line = tuple[float, float] | None


def fit_line(tasks: np.ndarray, seconds: np.ndarray) -> Line:
    """Least-squares line of ``seconds`` in ``tasks`` (a constant when one size only, None when
    there is no sample)."""
    if len(seconds) == 0:
        return None
    if len(np.unique(tasks)) < 2:
        return (0.0, float(np.mean(seconds)))
    slope, intercept = np.polyfit(tasks, seconds, 1)
    return (float(slope), float(intercept))


@dataclass(frozen=True)
class TaskRates:
    """Worker seconds per evaluation, per plan and per bound task, each a line in the tasks."""

    evaluation: Line
    plan: Line
    bound: Line

    @classmethod
    def fit(cls, runs: pd.DataFrame, plans: pd.DataFrame, tasks: pd.DataFrame) -> TaskRates:
        """The rates of a finished run's ``runs``, ``plans`` and ``tasks`` tables (a table
        without rows, or an absent one, gives no rate)."""
        evaluation = plan = bound = None
        if len(runs):
            per_evaluation = (runs["seconds"] / runs["evaluations"]).to_numpy()
            evaluation = fit_line(runs["tasks"].to_numpy(float), per_evaluation)
        if len(plans):
            plan_tasks = np.array([_set_tasks(s) for s in plans["set"]], dtype=float)
            plan = fit_line(plan_tasks, plans["seconds"].to_numpy(float))
        bound_rows = tasks[tasks["kind"] == "bound"] if len(tasks) else tasks
        if len(bound_rows):
            sizes = np.array([_set_tasks(t.split("/")[1]) for t in bound_rows["task"]], float)
            bound = fit_line(sizes, bound_rows["seconds"].to_numpy(float))
        return cls(evaluation=evaluation, plan=plan, bound=bound)

    def unfitted(self) -> list[str]:
        """The kinds of task the reference run has no finished sample of."""
        lines = {"assignment": self.evaluation, "priority": self.plan, "bound": self.bound}
        return [kind for kind, line in lines.items() if line is None]

    def seconds(self, task: Task) -> float:
        """The estimated worker seconds of one task (never negative); a kind without a fitted
        rate (:meth:`unfitted`) is a ValueError, not zero."""
        size = _set_tasks(task.set_name)
        match task:
            case AssignmentTask():
                per, count = self.evaluation, task.checkpoints[-1]
            case PriorityTask():
                per, count = self.plan, 2 * task.scenarios
            case BoundTask():
                per, count = self.bound, 1
        if per is None:
            raise ValueError(f"no finished sample to estimate a {type(task).__name__}")
        return count * max(0.0, per[0] * size + per[1])


def worker_seconds(tasks: Iterable[Task], rates: TaskRates) -> float:
    """The estimated worker seconds of all ``tasks``."""
    return sum(rates.seconds(task) for task in tasks)


def _set_tasks(name: str) -> int:
    """The number of tasks of a set's instances."""
    return ExperimentSet.parse(name).tasks
