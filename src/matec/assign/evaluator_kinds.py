"""The scenario evaluators by name (one vocabulary for the library and the CLI's choices)."""

from __future__ import annotations

from enum import StrEnum


class EvaluatorKind(StrEnum):
    """How the task-assignment search scores a scenario."""

    PLANNER = "planner"  # the heuristic planner: a validated schedule per scenario (default)
    RELAXATION = "relaxation"  # the collision-free lower bound: fast, bounds only, no schedule
    MILP = "milp"  # the fixed-scenario MILP (planner schedule kept when a time limit is hit)


DEFAULT_EVALUATOR = EvaluatorKind.PLANNER
#: Largest number of tasks for ``--evaluator milp``: beyond it one lexicographic MILP takes
#: minutes (36 tasks / 5 AGVs of the 21x47 layout: about 100 s per evaluation).
MILP_EVALUATOR_MAX_TASKS = 10
