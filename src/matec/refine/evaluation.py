"""What one per-scenario solve gives back, and the function that computes it with the MILP.

An :class:`Evaluation` is the outcome of solving the full problem (MILP) for one fixed scenario:
its status and zero or more achieved points (one with the lexicographic objective, the scenario's
non-dominated set with ``mode="front"``). Every point carries the schedule that achieves it; the
objective values are *recomputed from that schedule by the validator*, never taken from the
solver. A schedule the validator rejects turns the evaluation into an ``"error"``.

Evaluate functions have the signature ``(instance, scenario_key, mode, settings) -> Evaluation``
and must be module-level functions so that process pools and Dask can ship them by name.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from matec.instance import Instance
from matec.objectives import Objectives
from matec.vocabulary import PROVEN_STATUSES, ScenarioObjective, Status

MODES = tuple(ScenarioObjective)


@dataclass(frozen=True)
class SolvedPoint:
    """One achieved objective vector of a scenario and the schedule behind it."""

    objectives: Objectives
    status: str  # "optimal" (proven for its objective) or "time_limit" (feasible, not proven)
    schedule: dict[str, Any] | None = None
    gap: float | None = None

    @property
    def proven(self) -> bool:
        """True when the solver proved this point optimal."""
        return self.status == "optimal"

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (the store's format)."""
        return {
            "objectives": self.objectives.as_dict(),
            "status": self.status,
            "gap": self.gap,
            "schedule": self.schedule,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SolvedPoint:
        """Inverse of :meth:`as_dict`."""
        return cls(
            Objectives.from_dict(data["objectives"]),
            data["status"],
            data.get("schedule"),
            data.get("gap"),
        )


@dataclass(frozen=True)
class Evaluation:
    """The outcome of the full-problem solve(s) of one scenario."""

    key: str
    status: str
    points: tuple[SolvedPoint, ...] = ()
    wall: float = 0.0
    message: str = ""
    stats: dict[str, Any] = field(default_factory=dict)
    from_store: bool = False

    def __post_init__(self) -> None:
        if self.status not in set(Status):
            raise ValueError(f"unknown status {self.status!r}")
        if self.status == "optimal" and not self.points:
            raise ValueError("an optimal evaluation needs at least one point")

    @property
    def proven(self) -> bool:
        """True when the solve is conclusive (optimal, or proven infeasible)."""
        return self.status in PROVEN_STATUSES


Evaluate = Callable[[Instance, str, str, Any], Evaluation]


def worst_status(statuses: list[str]) -> str:
    """The least conclusive status of several solves (error > time_limit > optimal)."""
    for status in ("error", "time_limit", "infeasible"):
        if status in statuses:
            return status
    return "optimal"


def checked_point(instance: Instance, schedule: Any, status: str, gap: float | None) -> SolvedPoint:
    """Validate a solver's schedule and build its point from the *recomputed* objectives.

    Raises ``ValueError`` with the validator's summary when the schedule breaks a rule.
    """
    from matec.milp.checked import check_schedule
    from matec.schedule import schedule_to_dict

    checked = check_schedule(schedule, instance)
    if checked.objectives is None:
        raise ValueError(f"solver schedule rejected by the validator: {checked.error}"[:400])
    return SolvedPoint(checked.objectives, status, schedule_to_dict(checked.schedule), gap)


def recheck(instance: Instance, evaluation: Evaluation) -> str | None:
    """Why a stored evaluation of ``instance`` cannot be trusted, or ``None`` when it can.

    Every point must carry a schedule of this instance that serves exactly the evaluation's
    scenario, passes the validator, and whose recomputed objectives equal the stored ones. An
    ``infeasible`` claim is refuted when the heuristic planner finds a valid schedule.
    """
    from matec.errors import MatecInputError
    from matec.scenario import Scenario
    from matec.schedule import schedule_from_dict
    from matec.validator import validate_schedule

    try:
        scenario = Scenario.from_key(instance, evaluation.key)
    except MatecInputError as exc:
        return f"scenario key does not fit the instance ({exc})"
    for i, point in enumerate(evaluation.points, 1):
        if point.status not in ("optimal", "time_limit"):
            return f"point {i} has status {point.status!r}"
        if point.schedule is None:
            return f"point {i} has no schedule to check"
        try:
            schedule = schedule_from_dict(point.schedule)
        except MatecInputError as exc:
            return f"point {i}: unreadable schedule ({exc})"
        served = {r.id: tuple(r.tasks) for r in schedule.agvs}
        if any(served.get(agv, ()) != tasks for agv, tasks in scenario.items()):
            return f"point {i}: the schedule serves another scenario"
        report = validate_schedule(schedule, instance)
        if not report.ok:
            return f"point {i}: schedule rejected by the validator ({report.violations[0]})"
        stored, recomputed = point.objectives.as_tuple(), report.objectives.as_tuple()
        if not all(
            abs(a - b) <= 1e-6 * max(1.0, abs(b))  # False for NaN too
            for a, b in zip(stored, recomputed, strict=True)
        ):
            return (
                f"point {i}: stored objectives {list(stored)} differ from the recomputed "
                f"{list(recomputed)}"
            )
    if evaluation.status == "infeasible" and _plannable(instance, scenario):
        return "stored as infeasible, but the planner finds a valid schedule"
    return None


def _plannable(instance: Instance, scenario: Any) -> bool:
    """Does the heuristic planner find a schedule the validator accepts?"""
    from matec.heuristics.planner import plan
    from matec.validator import validate_schedule

    result = plan(instance, scenario)
    return bool(
        result.ok
        and result.schedule is not None
        and validate_schedule(result.schedule, instance).ok
    )


def _points_of(instance: Instance, results: list[Any]) -> tuple[list[SolvedPoint], list[str]]:
    points, statuses = [], []
    for result in results:
        statuses.append(result.status)
        if result.schedule is not None and result.status in ("optimal", "time_limit"):
            points.append(checked_point(instance, result.schedule, result.status, result.gap))
    return points, statuses


def milp_evaluate(instance: Instance, key: str, mode: str, settings: Any) -> Evaluation:
    """Solve the full problem for one fixed scenario with the MILP (``milp.solve.solve_scenario``).

    ``mode="lex"``: the lexicographic optimum (one point); ``mode="front"``: the scenario's exact
    non-dominated set by the epsilon-constraint method. Exceptions become ``"error"`` evaluations,
    so one failing solve never stops a run.
    """
    from matec.milp import solve as milp
    from matec.scenario import Scenario

    start = time.perf_counter()
    try:
        scenario = Scenario.from_key(instance, key)
        if mode == "front":
            results = list(milp.solve_scenario_front(instance, scenario, settings=settings))
        else:
            results = [milp.solve_scenario(instance, scenario, objective="lex", settings=settings)]
        points, statuses = _points_of(instance, results)
        status = worst_status(statuses) if results else "error"
        if status == "optimal" and not points:
            status = "error"
        stats = {
            "solves": len(results),
            "horizon": [getattr(r, "horizon", None) for r in results],
            "deadlines": _latest_deadlines(results),
        }
        return Evaluation(key, status, tuple(points), time.perf_counter() - start, stats=stats)
    except Exception as exc:  # noqa: BLE001 - a failed solve is recorded, the run goes on
        message = f"{type(exc).__name__}: {exc}"
        return Evaluation(
            key,
            "error",
            (),
            time.perf_counter() - start,
            message=message + "\n" + traceback.format_exc(limit=-3)[-800:],
        )


def _latest_deadlines(results: list[Any]) -> dict[str, int]:
    """Per AGV the latest deadline of the models the results come from (where the proof holds)."""
    out: dict[str, int] = {}
    for result in results:
        for agv, deadline in (getattr(result, "proof", None) or {}).get("deadlines", {}).items():
            out[agv] = max(out.get(agv, 0), int(deadline))
    return out
