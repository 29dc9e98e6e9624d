"""The units of work of a protocol and the rows each one produces.

A task is a small frozen object (cheap to send to a worker); :func:`run_task` runs it and returns
its rows by table name. Every row carries the task's ``task`` id. Objective values always come from
the validator's recomputation of a schedule (the planner evaluator validates every schedule;
:func:`plan_scenario` does the same for the priority rules).

Tables
    ``runs``         one row per task-assignment run
    ``fronts``       the archive history of every run (:mod:`matec.experiments.recording`); the
                     scenario key of the points of the final front (the others: empty, to keep
                     the files small; rerunning the run gives them)
    ``checkpoints``  the wall time of every run at every checkpoint
    ``plans``        one row per (scenario, rule) of the priority rules
    ``bounds``       the certified lower bound of every objective per set and combination
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from matec.experiments.protocol import (
    ARMS,
    EVALUATOR_RULE,
    PLANNER_RULE,
    Arm,
    ExperimentSet,
    Protocol,
    Rule,
)
from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES
from matec.scenario import Scenario

Rows = dict[str, list[dict[str, Any]]]
TABLES = ("runs", "fronts", "checkpoints", "plans", "bounds")
G = list(OBJECTIVE_NAMES)


@dataclass(frozen=True)
class AssignmentTask:
    """One run of one arm on one task combination with one seed."""

    set_name: str
    combination: int
    seed: int
    arm: Arm
    checkpoints: tuple[int, ...]

    @property
    def id(self) -> str:
        """Unique within a protocol."""
        return f"assign/{self.set_name}/c{self.combination}/s{self.seed}/{self.arm}"

    @property
    def cost(self) -> float:
        """Relative cost (for ordering: longest first)."""
        return ExperimentSet.parse(self.set_name).tasks * self.checkpoints[-1]


@dataclass(frozen=True)
class PriorityTask:
    """The random scenarios of one task combination, each planned by both rules."""

    set_name: str
    combination: int
    scenarios: int

    @property
    def id(self) -> str:
        """Unique within a protocol."""
        return f"priority/{self.set_name}/c{self.combination}"

    @property
    def cost(self) -> float:
        """Relative cost (for ordering: longest first)."""
        return ExperimentSet.parse(self.set_name).tasks * self.scenarios * 2


@dataclass(frozen=True)
class BoundTask:
    """The certified lower bounds of one task combination."""

    set_name: str
    combination: int
    time_limit: float

    @property
    def id(self) -> str:
        """Unique within a protocol."""
        return f"bound/{self.set_name}/c{self.combination}"

    @property
    def cost(self) -> float:
        """Relative cost (for ordering: longest first)."""
        return ExperimentSet.parse(self.set_name).tasks * 50


Task = AssignmentTask | PriorityTask | BoundTask


def protocol_tasks(protocol: Protocol) -> list[Task]:
    """Every task of the protocol: the priority rules first, then set by set in protocol order,
    longest first within a set (a stopped run has whole sets; a pool ends balanced)."""
    tasks: list[Task] = [
        PriorityTask(name, c, protocol.priority_scenarios)
        for name in protocol.priority_sets
        for c in range(1, protocol.priority_combinations + 1)
    ]
    for name in protocol.sets:
        in_set: list[Task] = []
        for c in range(1, protocol.combinations + 1):
            if protocol.bounds:
                in_set.append(BoundTask(name, c, protocol.bound_time_limit))
            for s in range(1, protocol.seeds + 1):
                seed = (c - 1) * protocol.seeds + s
                for arm in protocol.arms:
                    in_set.append(AssignmentTask(name, c, seed, arm, protocol.checkpoints))
        tasks += sorted(in_set, key=lambda t: -t.cost)
    return tasks


def run_task(task: Task) -> Rows:
    """Run one task; its rows by table name."""
    if isinstance(task, AssignmentTask):
        return run_assignment(task)
    if isinstance(task, PriorityTask):
        return run_priority(task)
    return run_bounds(task)


def _keys(task: Task, instance: Instance) -> dict[str, Any]:
    return {
        "task": task.id,
        "set": task.set_name,
        "instance": instance.name,
        "combination": task.combination,
    }


def run_assignment(task: AssignmentTask) -> Rows:
    """One heuristic run with the planner evaluator; the archive's history and the timings."""
    from matec.assign import NSGA2Settings, run_alns, run_nsga2
    from matec.assign.evaluators import PlannerEvaluator
    from matec.assign.polish import PolishSettings
    from matec.experiments.recording import STILL_IN, RecordingEvaluator

    instance = ExperimentSet.parse(task.set_name).instance(task.combination)
    spec = ARMS[task.arm]
    evaluator = RecordingEvaluator(
        PlannerEvaluator(instance, rule=EVALUATOR_RULE), checkpoints=task.checkpoints
    )
    budget = f"{task.checkpoints[-1]}evals"
    # the hybrid's exact polish (instances of at most 10 tasks) evaluates with the MILP past the
    # recorded evaluator; it never applies to the paper's sets (36-100 tasks), so it is off here
    polish = PolishSettings(enabled=False)
    if spec.algorithm == "nsga2":
        settings = NSGA2Settings(count_crossover=spec.count_crossover)
        result = run_nsga2(
            instance,
            evaluator,
            budget,
            seed=task.seed,
            variant=spec.variant,
            settings=settings,
            polish=polish,
        )
    else:
        result = run_alns(
            instance, evaluator, budget, seed=task.seed, variant=spec.variant, polish=polish
        )
    final = evaluator.front(result.evaluations)
    if not np.array_equal(final, result.points()):
        raise AssertionError(f"{task.id}: the recorded archive differs from the search's front")
    keys = {**_keys(task, instance), "seed": task.seed, "arm": str(task.arm)}
    run = {
        **keys,
        "tasks": len(instance.tasks),
        "agvs": len(instance.agvs),
        "evaluations": result.evaluations,
        "distinct": result.distinct,
        "seconds": round(result.seconds, 3),
        "front_points": len(result.front),
    }
    fronts = [
        {
            **keys,
            "entered": m.entered,
            "left": m.left,
            "seconds": round(m.seconds, 3),
            **dict(zip(G, m.evaluation.vector().tolist(), strict=True)),
            "key": m.evaluation.key if m.left == STILL_IN else "",
        }
        for m in evaluator.members
    ]
    checkpoints = [
        {**keys, "evaluations": c, "seconds": round(evaluator.checkpoint_seconds[c], 3)}
        for c in task.checkpoints
        if c in evaluator.checkpoint_seconds
    ]
    assert all(row["left"] == STILL_IN or row["left"] > row["entered"] for row in fronts)
    return {"runs": [run], "fronts": fronts, "checkpoints": checkpoints}


def random_scenario(instance: Instance, rng: np.random.Generator) -> Scenario:
    """A random task order cut at random points into one non-empty list per AGV."""
    tasks = [k.id for k in instance.tasks]
    order = [tasks[i] for i in rng.permutation(len(tasks))]
    n = len(instance.agvs)
    cuts = np.sort(rng.choice(np.arange(1, len(tasks)), size=n - 1, replace=False))
    return Scenario.from_lists(instance, [list(part) for part in np.split(order, cuts)])


def priority_scenarios(instance: Instance, combination: int, count: int) -> list[Scenario]:
    """The ``count`` scenarios of a combination (reproducible: seeded by the combination)."""
    rng = np.random.default_rng(combination)
    return [random_scenario(instance, rng) for _ in range(count)]


def plan_scenario(instance: Instance, scenario: Scenario, rule: str) -> dict[str, Any]:
    """Plan with one rule; G1..G4 from the validator, never from the planner."""
    from matec.heuristics.planner import plan
    from matec.validator import validate_schedule

    started = time.perf_counter()
    result = plan(instance, scenario, rule=rule)
    seconds = time.perf_counter() - started
    row: dict[str, Any] = {"ok": False, **{g: np.nan for g in G}, "wasted_energy": np.nan}
    if result.ok and result.schedule is not None:
        report = validate_schedule(result.schedule, instance)
        if not report.ok:
            raise AssertionError(f"planner wrote an invalid schedule: {report.summary()[:300]}")
        row.update(
            ok=True,
            **report.objectives.as_dict(),
            wasted_energy=float(sum(result.wasted_energy.values())),
        )
    row["seconds"] = round(seconds, 3)
    return row


def run_priority(task: PriorityTask) -> Rows:
    """Every scenario of the combination planned by both rules."""
    instance = ExperimentSet.parse(task.set_name).instance(task.combination)
    rows = []
    for index, scenario in enumerate(
        priority_scenarios(instance, task.combination, task.scenarios)
    ):
        for rule in Rule:
            rows.append(
                {
                    **_keys(task, instance),
                    "scenario": index,
                    "rule": str(rule),
                    **plan_scenario(instance, scenario, PLANNER_RULE[rule]),
                }
            )
    return {"plans": rows}


def run_bounds(task: BoundTask) -> Rows:
    """``matec bound``'s ideal-point bounds (each objective's certified lower bound)."""
    from matec.bounds import lower_bound_set
    from matec.milp.solvers import quiet_stdout

    instance = ExperimentSet.parse(task.set_name).instance(task.combination)
    with quiet_stdout(True):
        bound_set = lower_bound_set(instance, time_limit=task.time_limit)
    rows = [
        {
            **_keys(task, instance),
            "objective": g,
            "bound": bound.value,
            "method": str(bound.method),
            "status": str(bound.status),
            "seconds": round(bound_set.seconds, 3),
        }
        for g, bound in bound_set.ideal.items()
    ]
    return {"bounds": rows}
