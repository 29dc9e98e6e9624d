"""The experimental protocol of the paper's Section 5, stated once.

A protocol is a set of *task-assignment runs* and a set of *priority-rule plans*:

Task assignment
    every set x arm x task combination x seed is one run of the arm's algorithm with the planner
    evaluator (energy rule) under an evaluation budget (the last checkpoint). The run records the
    archive at every checkpoint (:mod:`matec.experiments.recording`), so one run gives the whole
    HV-against-evaluations curve and, through the time at each checkpoint, HV against seconds.
    An evaluation budget makes a run reproducible from its seed; the archive after ``c``
    evaluations of a run with budget ``B >= c`` is the archive of a run with budget ``c``.
Arms
    the paper's four algorithms (ALNS and NSGA-II, each with random operators only, "benchmark",
    and with the guided operators, "improved"), this toolkit's hybrid NSGA-II (relaxation seeds and
    repairs), and the ablation of ARC (NSGA-II improved whose children keep a parent's tasks per
    AGV). The ablation of the guided operators is the benchmark variant itself: it is the improved
    variant with the guided operators replaced by the random ones and nothing else changed. The
    hybrid's exact polish (MILP solves on instances of at most 10 tasks) is off: it never applies
    to the paper's sets, and its MILP evaluations would bypass the recording.
Seeds
    run ``s`` (1..seeds) on combination ``c`` uses the seed ``(c - 1) * seeds + s``: every run of
    an arm on a set has its own seed (10 runs: seeds 1..10).
Task combinations
    combination ``c`` of a set is the set's layout with ``n_tasks`` pods drawn with task seed
    ``TASK_SEED_BASE + c``; combination 1 is the shipped file ``instances/<set>.json`` (seed 2025).
Priority rules
    per set and combination, ``priority_scenarios`` random scenarios (a random task order cut at
    random points into one non-empty list per AGV), each planned by the benchmark rule (arrival
    order) and the proposed rule (least wasted energy).
Bounds
    per set and combination, ``matec bound``'s certified lower bounds on G1..G4, so the best value
    of every run has a certified gap.

The paper's own effort (Section 5.2): 9 sets x 30 task combinations x 4 algorithms x 20 minutes
per run = 360 CPU hours; :data:`PAPER_EFFORT_SECONDS`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from enum import StrEnum
from typing import Any

from matec.assign.variants import CountCrossover, Variant
from matec.errors import MatecInputError
from matec.instance import Instance

#: combination c uses task seed TASK_SEED_BASE + c (c = 1: the shipped files' seed 2025)
TASK_SEED_BASE = 2024
#: the paper's Section 5.2: 9 sets x 30 combinations x 4 algorithms x 20 minutes
PAPER_EFFORT_SECONDS = 9 * 30 * 4 * 20 * 60
#: the planner's priority rule inside the task-assignment evaluator (the paper's proposal)
EVALUATOR_RULE = "energy"


class Arm(StrEnum):
    """One algorithm with one variant: a column of the task-assignment tables."""

    ALNS_BENCHMARK = "ALNS_benchmark"
    ALNS_IMPROVED = "ALNS_improved"
    NSGA2_BENCHMARK = "NSGA-II_benchmark"
    NSGA2_IMPROVED = "NSGA-II_improved"
    NSGA2_HYBRID = "NSGA-II_hybrid"
    NSGA2_NO_ARC = "NSGA-II_improved_noARC"


@dataclass(frozen=True)
class ArmSpec:
    """What an arm runs."""

    algorithm: str  # "alns" or "nsga2"
    variant: Variant
    count_crossover: CountCrossover = CountCrossover.ARC


ARMS: dict[Arm, ArmSpec] = {
    Arm.ALNS_BENCHMARK: ArmSpec("alns", Variant.BENCHMARK),
    Arm.ALNS_IMPROVED: ArmSpec("alns", Variant.IMPROVED),
    Arm.NSGA2_BENCHMARK: ArmSpec("nsga2", Variant.BENCHMARK),
    Arm.NSGA2_IMPROVED: ArmSpec("nsga2", Variant.IMPROVED),
    Arm.NSGA2_HYBRID: ArmSpec("nsga2", Variant.HYBRID),
    Arm.NSGA2_NO_ARC: ArmSpec("nsga2", Variant.IMPROVED, CountCrossover.INHERIT),
}
#: the paper's four algorithms, in the order of its tables
PAPER_ARMS = (Arm.ALNS_BENCHMARK, Arm.ALNS_IMPROVED, Arm.NSGA2_BENCHMARK, Arm.NSGA2_IMPROVED)


class Rule(StrEnum):
    """The two priority rules of the paper's Table "priority rules" (label -> planner rule)."""

    BENCHMARK = "benchmark"  # arrival: the AGV that reaches the conflict first goes first
    PROPOSED = "proposed"  # energy: the priority order with the least wasted energy


PLANNER_RULE = {Rule.BENCHMARK: "arrival", Rule.PROPOSED: "energy"}


class LayoutName(StrEnum):
    """The layouts a set can be drawn on (matec.layouts)."""

    PAPER = "paper"  # 21 x 47 m, the paper's RMFS
    SMALL = "small"  # 10 x 10 m, the paper's small case (tests and smoke runs)


@dataclass(frozen=True)
class ExperimentSet:
    """A (layout, tasks, AGVs) set: one row of the paper's tables."""

    layout: LayoutName
    tasks: int
    agvs: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "layout", LayoutName(self.layout))
        if self.agvs < 1 or self.tasks < self.agvs:
            raise MatecInputError(
                "set", f"needs 1 <= AGVs <= tasks, got {self.tasks}t {self.agvs}a"
            )

    @property
    def name(self) -> str:
        """``paper-21x47-36t-5a`` (the shipped file's stem) or ``small-10x10-5t-3a``."""
        size = "21x47" if self.layout is LayoutName.PAPER else "10x10"
        return f"{self.layout}-{size}-{self.tasks}t-{self.agvs}a"

    @classmethod
    def parse(cls, name: str) -> ExperimentSet:
        """The set named like :attr:`name`; an input error naming the field otherwise."""
        parts = name.split("-")
        try:
            layout, _, tasks, agvs = parts
            made = cls(
                LayoutName(layout), int(tasks.removesuffix("t")), int(agvs.removesuffix("a"))
            )
        except ValueError:
            raise MatecInputError(
                "set", f"must look like paper-21x47-36t-5a or small-10x10-5t-3a, got {name!r}"
            ) from None
        if made.name != name:
            raise MatecInputError("set", f"{name!r} is not a set name (did you mean {made.name}?)")
        return made

    def instance(self, combination: int) -> Instance:
        """Task combination ``combination`` (1 = the shipped file) of this set."""
        from matec.layouts import layout_instance, paper_layout, small_layout

        if combination < 1:
            raise MatecInputError("combination", f"must be at least 1, got {combination}")
        layout = paper_layout() if self.layout is LayoutName.PAPER else small_layout()
        return layout_instance(
            layout,
            name=f"{self.name}-c{combination}",
            n_tasks=self.tasks,
            n_agvs=self.agvs,
            seed=TASK_SEED_BASE + combination,
        )


#: the paper's nine sets, in the order of its tables
PAPER_SETS = tuple(
    ExperimentSet(LayoutName.PAPER, t, v).name for v in (5, 8, 10) for t in (36, 72, 100)
)


@dataclass(frozen=True)
class Protocol:
    """Everything that is run; built with keywords, checked on construction."""

    name: str
    description: str
    sets: tuple[str, ...]
    arms: tuple[Arm, ...]
    combinations: int
    seeds: int
    checkpoints: tuple[int, ...]  # evaluation counts; the budget of every run is the last one
    priority_sets: tuple[str, ...]
    priority_combinations: int
    priority_scenarios: int
    bound_time_limit: float = 40.0
    bounds: bool = True  # the certified lower bounds of every combination

    def __post_init__(self) -> None:
        object.__setattr__(self, "arms", tuple(Arm(a) for a in self.arms))
        for name in (*self.sets, *self.priority_sets):
            ExperimentSet.parse(name)
        counts = {
            "combinations": self.combinations,
            "seeds": self.seeds,
            "priority_combinations": self.priority_combinations,
            "priority_scenarios": self.priority_scenarios,
        }
        for label, value in counts.items():
            if value < 1:
                raise MatecInputError(label, f"must be at least 1, got {value}")
        if not self.checkpoints or any(c < 1 for c in self.checkpoints):
            raise MatecInputError("checkpoints", f"must be positive, got {self.checkpoints}")
        if list(self.checkpoints) != sorted(set(self.checkpoints)):
            raise MatecInputError("checkpoints", f"must increase, got {self.checkpoints}")
        if not self.bound_time_limit > 0:
            raise MatecInputError("bound_time_limit", f"must be > 0, got {self.bound_time_limit}")

    @property
    def budget(self) -> int:
        """Evaluations per run (the last checkpoint)."""
        return self.checkpoints[-1]

    @property
    def runs(self) -> int:
        """Task-assignment runs."""
        return len(self.sets) * len(self.arms) * self.combinations * self.seeds

    @property
    def evaluations(self) -> int:
        """Evaluation requests of all task-assignment runs."""
        return self.runs * self.budget

    @property
    def plans(self) -> int:
        """Priority-rule plans (two per scenario)."""
        return 2 * len(self.priority_sets) * self.priority_combinations * self.priority_scenarios

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        data = asdict(self)
        data["arms"] = [str(a) for a in self.arms]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Protocol:
        """The protocol a ``to_dict`` wrote (other fields: an input error naming them)."""
        tuples = ("sets", "arms", "checkpoints", "priority_sets")
        try:
            values: dict[str, Any] = {k: tuple(v) if k in tuples else v for k, v in data.items()}
            return cls(**values)
        except (TypeError, ValueError) as exc:
            if isinstance(exc, MatecInputError):
                raise
            raise MatecInputError("protocol", f"not a protocol's fields ({exc})") from None

    def summary(self) -> str:
        """One line: what is run."""
        return (
            f"protocol {self.name}: {len(self.sets)} set(s) x {len(self.arms)} arms x "
            f"{self.combinations} task combination(s) x {self.seeds} seed(s) = {self.runs} runs "
            f"of {self.budget} evaluations (checkpoints {', '.join(map(str, self.checkpoints))}); "
            f"priority rules: {len(self.priority_sets)} set(s) x {self.priority_combinations} "
            f"combination(s) x {self.priority_scenarios} scenarios x 2 rules = {self.plans} plans"
        )


class ProtocolName(StrEnum):
    """The named protocols (the runner's ``--protocol`` choices)."""

    SMOKE = "smoke"
    REDUCED = "reduced"
    HOUR = "hour"
    PAPER = "paper"


ALL_ARMS = tuple(Arm)

PROTOCOLS: dict[ProtocolName, Protocol] = {
    ProtocolName.SMOKE: Protocol(
        name="smoke",
        description="a quick check of the whole pipeline on the 10 x 10 layout",
        sets=("small-10x10-5t-3a",),
        arms=ALL_ARMS,
        combinations=2,
        seeds=1,
        checkpoints=(10, 20),
        priority_sets=("small-10x10-5t-3a",),
        priority_combinations=2,
        priority_scenarios=4,
        bound_time_limit=10.0,
    ),
    ProtocolName.REDUCED: Protocol(
        name="reduced",
        description="the run committed under results/reduced",
        sets=("paper-21x47-36t-5a", "paper-21x47-100t-5a"),
        arms=ALL_ARMS,
        combinations=5,
        seeds=2,
        checkpoints=(20, 40, 100, 200),
        priority_sets=PAPER_SETS,
        priority_combinations=2,
        priority_scenarios=25,
    ),
    ProtocolName.HOUR: Protocol(
        name="hour",
        description="a longer local run: more sets, a longer budget curve",
        sets=(
            "paper-21x47-36t-5a",
            "paper-21x47-72t-8a",
            "paper-21x47-100t-5a",
            "paper-21x47-100t-10a",
        ),
        arms=ALL_ARMS,
        combinations=5,
        seeds=2,
        checkpoints=(20, 40, 100, 200, 400),
        priority_sets=PAPER_SETS,
        priority_combinations=2,
        priority_scenarios=50,
    ),
    ProtocolName.PAPER: Protocol(
        name="paper",
        description="the paper's nine sets and 30 combinations, on a cluster",
        sets=PAPER_SETS,
        arms=ALL_ARMS,
        combinations=30,
        seeds=1,
        checkpoints=(40, 100, 200, 500, 1000, 2000, 5000, 10000),
        priority_sets=PAPER_SETS,
        priority_combinations=30,
        priority_scenarios=50,
    ),
}
