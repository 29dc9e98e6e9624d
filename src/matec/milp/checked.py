"""One place where a solver's schedule is validated and its objectives recomputed.

Every schedule a MILP returns goes through :func:`check_schedule`: the project's validator
(:func:`matec.validator.validate_schedule`) must accept it, and the objectives it recomputes from
the positions must agree with the solver's values (when given). The checked schedule carries the
*recomputed* objectives, never the solver's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from matec.instance import Instance
from matec.milp import horizon as hz
from matec.objectives import Objectives
from matec.schedule import Schedule
from matec.validator import validate_schedule


@dataclass(frozen=True)
class CheckedSchedule:
    """A schedule after the validator: with its recomputed objectives, or the reason it failed."""

    schedule: Schedule
    objectives: Objectives | None
    error: str | None

    def __post_init__(self) -> None:
        if (self.objectives is None) == (self.error is None):
            raise ValueError("a checked schedule has either objectives or an error")

    @property
    def ok(self) -> bool:
        """True when the validator accepted the schedule and the values agree."""
        return self.error is None


def check_schedule(
    schedule: Schedule, instance: Instance, solver_values: Objectives | None = None, **meta: Any
) -> CheckedSchedule:
    """Validate ``schedule``; compare the recomputed objectives with ``solver_values``.

    The returned schedule is a copy carrying the recomputed objectives and ``meta``.
    """
    report = validate_schedule(schedule, instance)
    if not report.ok:
        reasons = "; ".join(map(str, report.violations[:3]))
        return CheckedSchedule(schedule, None, f"extracted schedule is invalid: {reasons}")
    recomputed = report.objectives
    if solver_values is not None and any(
        abs(a - b) > hz.tolerance(b)
        for a, b in zip(recomputed.as_tuple(), solver_values.as_tuple(), strict=True)
    ):
        error = f"MILP objectives {solver_values} differ from the schedule's {recomputed}"
        return CheckedSchedule(schedule, None, error)
    return CheckedSchedule(schedule.with_values(recomputed, **meta), recomputed, None)
