"""Scenarios: an ordered task list per AGV, with a stable human-readable key.

The key lists every AGV of the instance in instance order, e.g. ``A1:K2,K5|A2:K1|A3:K3,K4``; an
idle AGV is written ``A3:-``. Every later stage (relaxation, MILP, refinement, heuristics) names a
scenario by this key.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from matec.errors import MatecInputError
from matec.instance import Instance

IDLE = "-"


@dataclass(frozen=True)
class Scenario:
    """Task sequences aligned with ``instance.agvs`` (one tuple of task ids per AGV)."""

    agv_ids: tuple[str, ...]
    sequences: tuple[tuple[str, ...], ...]

    def __post_init__(self) -> None:
        if len(self.agv_ids) != len(self.sequences):
            raise ValueError("one task sequence per AGV is needed")

    @classmethod
    def round_robin(cls, instance: Instance) -> Scenario:
        """Task i (instance order) to AGV i mod #AGVs."""
        n = len(instance.agvs)
        lists = [[k.id for i, k in enumerate(instance.tasks) if i % n == j] for j in range(n)]
        return cls.from_lists(instance, lists)

    @classmethod
    def from_lists(cls, instance: Instance, sequences: Sequence[Sequence[str]]) -> Scenario:
        """Build from task lists in instance AGV order; checks it against the instance."""
        scenario = cls(tuple(a.id for a in instance.agvs), tuple(tuple(s) for s in sequences))
        scenario.check(instance)
        return scenario

    @classmethod
    def from_key(cls, instance: Instance, key: str) -> Scenario:
        """Parse a key such as ``A1:K2,K5|A2:K1|A3:-``; AGVs may come in any order."""
        by_agv: dict[str, tuple[str, ...]] = {}
        for part in key.strip().split("|"):
            agv_id, sep, tasks = part.partition(":")
            agv_id = agv_id.strip()
            if not sep:
                raise MatecInputError("scenario", f"{part!r} is not of the form AGV:TASK,TASK")
            if agv_id not in instance.agv_index:
                raise MatecInputError("scenario", f"unknown AGV id {agv_id!r}")
            if agv_id in by_agv:
                raise MatecInputError("scenario", f"AGV {agv_id!r} appears twice")
            tasks = tasks.strip()
            by_agv[agv_id] = (
                () if tasks in ("", IDLE) else tuple(t.strip() for t in tasks.split(","))
            )
        sequences = [by_agv.get(a.id, ()) for a in instance.agvs]
        return cls.from_lists(instance, sequences)

    @property
    def key(self) -> str:
        """The stable key of the scenario."""
        return "|".join(
            f"{agv}:{','.join(seq) if seq else IDLE}"
            for agv, seq in zip(self.agv_ids, self.sequences, strict=True)
        )

    def __str__(self) -> str:
        return self.key

    def tasks_of(self, agv_id: str) -> tuple[str, ...]:
        """The task sequence of one AGV."""
        return self.sequences[self.agv_ids.index(agv_id)]

    def items(self) -> Iterable[tuple[str, tuple[str, ...]]]:
        """``(agv_id, tasks)`` pairs in instance order."""
        return zip(self.agv_ids, self.sequences, strict=True)

    def check(self, instance: Instance) -> None:
        """Raise :class:`MatecInputError` unless every task is served exactly once."""
        if self.agv_ids != tuple(a.id for a in instance.agvs):
            raise MatecInputError("scenario", "AGVs must match the instance's AGVs in order")
        seen: dict[str, str] = {}
        for agv, seq in self.items():
            for task in seq:
                if task not in instance.task_index:
                    raise MatecInputError("scenario", f"unknown task id {task!r} (AGV {agv})")
                if task in seen:
                    where = (
                        f"twice in the list of {agv}"
                        if seen[task] == agv
                        else f"to both {seen[task]} and {agv}"
                    )
                    raise MatecInputError("scenario", f"task {task!r} is given {where}")
                seen[task] = agv
        missing = [k.id for k in instance.tasks if k.id not in seen]
        if missing:
            raise MatecInputError("scenario", f"tasks not assigned: {', '.join(missing)}")
        if not instance.parameters.allow_idle_agvs:
            idle = [agv for agv, seq in self.items() if not seq]
            if idle:
                raise MatecInputError(
                    "scenario",
                    f"AGV {idle[0]} has no task and the instance does not allow idle AGVs",
                )
