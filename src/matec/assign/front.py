"""What both task-assignment algorithms share: the budget, the archive, the search bookkeeping
and the result (front table, CSV and schedule files).

Budgets: ``"500evals"`` counts evaluation *requests* (cache hits included, see
:class:`~matec.assign.evaluators.CachedEvaluator`), so a run with an evaluation budget and a seed is
reproducible; ``"60s"`` (or ``"2m"``) is wall time and is not.
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from matec.assign.evaluators import CachedEvaluator, Evaluation
from matec.display import safe
from matec.errors import MatecInputError
from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES
from matec.outputs import Manifest, make_folder
from matec.scenario import Scenario
from matec.schedule import save_schedule

_BUDGET = re.compile(r"^\s*(\d+(?:\.\d+)?)\s*(evals?|s|m|h)\s*$")
_SECONDS = {"s": 1, "m": 60, "h": 3600}
#: Largest budgets: one week of wall time (as every time limit), a billion evaluation requests
MAX_BUDGET_SECONDS = 7 * 24 * 3600
MAX_BUDGET_EVALUATIONS = 10**9


@dataclass(frozen=True)
class Budget:
    """How long a search may run: ``kind`` is ``"evals"`` or ``"seconds"``."""

    kind: str
    amount: float

    @classmethod
    def parse(cls, text: str) -> Budget:
        """Read ``500evals``, ``60s``, ``2m`` or ``1h``."""
        match = _BUDGET.match(str(text))
        if not match or float(match.group(1)) <= 0:
            raise MatecInputError("budget", f"must look like 500evals or 60s, got {text!r}")
        value, unit = float(match.group(1)), match.group(2)
        if unit.startswith("eval"):
            if value != int(value):
                raise MatecInputError("budget", "an evaluation budget is a whole number")
            if value > MAX_BUDGET_EVALUATIONS:
                raise MatecInputError(
                    "budget", f"at most {MAX_BUDGET_EVALUATIONS:,} evaluations, got {text!r}"
                )
            return cls("evals", int(value))
        seconds = value * _SECONDS[unit]
        if seconds > MAX_BUDGET_SECONDS:
            raise MatecInputError(
                "budget", f"at most one week ({MAX_BUDGET_SECONDS} s), got {text!r}"
            )
        return cls("seconds", seconds)

    def __str__(self) -> str:
        return f"{int(self.amount)}evals" if self.kind == "evals" else f"{self.amount:g}s"


class Archive:
    """All non-dominated evaluations found so far (one per objective vector, first one kept)."""

    def __init__(self) -> None:
        self._items: list[Evaluation] = []
        self._points = np.zeros((0, len(OBJECTIVE_NAMES)))

    def add(self, evaluation: Evaluation) -> bool:
        """Insert unless weakly dominated by a member; drop members it dominates. True if added."""
        if not evaluation.ok:
            return False
        point = evaluation.vector()
        if len(self._points) and (self._points <= point).all(axis=1).any():
            return False
        keep: np.ndarray = ~np.all(point <= self._points, axis=1)
        self._items = [e for e, k in zip(self._items, keep.tolist(), strict=True) if k]
        self._items.append(evaluation)
        self._points = np.vstack([self._points[keep], point])
        return True

    def __len__(self) -> int:
        return len(self._items)

    def items(self) -> list[Evaluation]:
        """Members sorted by (G1, G2, G3, G4, key)."""
        return sorted(self._items, key=lambda e: (*e.vector(), e.key))

    def points(self) -> np.ndarray:
        """The members' objective vectors, sorted like :meth:`items`."""
        return np.array([e.vector() for e in self.items()]).reshape(-1, len(OBJECTIVE_NAMES))


class BudgetSpent(Exception):
    """Raised inside a search when the budget runs out (caught by the algorithm's driver)."""


class SearchInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM) during an evaluation, with the archive found up to then: a caller
    that does not handle it sees a KeyboardInterrupt; ``matec heuristic`` writes the front."""

    def __init__(self, search: SearchRun) -> None:
        super().__init__()
        self.front = search.archive.items()
        self.evaluations = search.spent
        self.seconds = search.seconds


class SearchRun:
    """Evaluations through the cache, under a budget, into the archive, with a progress bar."""

    def __init__(
        self,
        instance: Instance,
        evaluator: CachedEvaluator,
        budget: Budget,
        *,
        quiet: bool = True,
        label: str = "search",
        reserve: float = 0.0,
    ) -> None:
        self.instance = instance
        self.evaluator = evaluator
        self.budget = budget
        self.reserve = reserve  # share of the budget kept for a last phase (release_reserve)
        self.archive = Archive()
        self.start = time.perf_counter()
        self.spent = 0
        self.restarts = 0
        self.last_added = False  # did the last evaluation enter the archive?
        timed = "{l_bar}{bar}| {n:.0f}/{total:.0f} s [{elapsed}<{remaining}{postfix}]"
        self._bar = tqdm(
            total=budget.amount,
            desc=label,
            disable=quiet,
            leave=False,
            unit="eval",
            bar_format=None if budget.kind == "evals" else timed,
        )
        self._shown = 0.0

    @property
    def budget_seconds(self) -> float | None:
        """The time budget in seconds, None under an evaluation budget."""
        return None if self.budget.kind == "evals" else float(self.budget.amount)

    @property
    def seconds(self) -> float:
        """Wall time since the start."""
        return time.perf_counter() - self.start

    def limit(self) -> float:
        """The budget available now: the whole budget less the reserve not yet released."""
        if self.budget.kind == "evals":
            return self.budget.amount - round(self.reserve * self.budget.amount)
        return self.budget.amount * (1 - self.reserve)

    def exhausted(self) -> bool:
        """True once the budget (less the reserve) is spent."""
        if self.budget.kind == "evals":
            return self.spent >= self.limit()
        return self.seconds >= self.limit()

    def release_reserve(self, keep: float = 0.0) -> None:
        """Make the reserved share of the budget available but ``keep`` (the last phase, or
        the next to last one, begins)."""
        self.reserve = min(self.reserve, keep)

    def remaining_seconds(self) -> float | None:
        """Seconds left under a time budget, None under an evaluation budget."""
        if self.budget.kind == "evals":
            return None
        return max(0.0, self.limit() - self.seconds)

    def unspent(self) -> float:
        """Budget left: evaluations, or seconds under a time budget."""
        if self.budget.kind == "evals":
            return max(0.0, self.limit() - self.spent)
        return round(self.remaining_seconds() or 0.0, 1)

    def evaluate(self, sequences: tuple[tuple[str, ...], ...]) -> Evaluation:
        """Evaluate one solution; raises :class:`BudgetSpent` if there is no budget left."""
        scenario = Scenario(tuple(a.id for a in self.instance.agvs), sequences)
        return self.evaluate_with(self.evaluator, scenario)

    def evaluate_by(
        self, evaluator: Callable[[Scenario], Evaluation]
    ) -> Callable[[tuple[tuple[str, ...], ...]], Evaluation]:
        """:meth:`evaluate` with another evaluator (same budget, same archive)."""
        agvs = tuple(a.id for a in self.instance.agvs)
        return lambda sequences: self.evaluate_with(evaluator, Scenario(agvs, sequences))

    def evaluate_with(
        self, evaluator: Callable[[Scenario], Evaluation], scenario: Scenario
    ) -> Evaluation:
        """Evaluate a scenario with a given evaluator, counted against the same budget and
        entered into the same archive (and counted by the search's own evaluator, so a recording
        one sees it); raises :class:`BudgetSpent` if there is no budget left."""
        if self.exhausted():
            raise BudgetSpent
        try:
            evaluation = evaluator(scenario)
        except KeyboardInterrupt:
            self.close()
            raise SearchInterrupted(self) from None
        if evaluator is not self.evaluator:
            self.evaluator.count_foreign(evaluation)
        self.spent += 1
        self.last_added = self.archive.add(evaluation)
        self._tick()
        return evaluation

    def _tick(self) -> None:
        evals = self.budget.kind == "evals"
        progress = self.spent if evals else min(self.seconds, self.budget.amount)
        if progress - self._shown >= (1 if self.budget.kind == "evals" else 0.2):
            self._bar.update(progress - self._shown)
            self._bar.set_postfix(front=len(self.archive), refresh=False)
            self._shown = progress

    def close(self) -> None:
        """Close the progress bar."""
        self._bar.close()


@dataclass
class HeuristicResult:
    """The outcome of one run: the archive's front and how it was obtained."""

    instance: str
    algorithm: str
    variant: str
    evaluator: str
    seed: int
    budget: str
    front: list[Evaluation]
    evaluations: int
    distinct: int
    seconds: float
    stats: dict[str, Any] = field(default_factory=dict)

    def points(self) -> np.ndarray:
        """The front's (G1, G2, G3, G4) rows."""
        return np.array([e.vector() for e in self.front]).reshape(-1, len(OBJECTIVE_NAMES))

    @property
    def bounds_only(self) -> bool:
        """True when the values are relaxation lower bounds, not points of schedules."""
        return self.evaluator == "relaxation"

    def columns(self) -> list[str]:
        """G1..G4, or LB_G1..LB_G4 when the values are lower bounds."""
        return [f"LB_{n}" if self.bounds_only else n for n in OBJECTIVE_NAMES]

    def table(self) -> pd.DataFrame:
        """One row per front point: key, G1..G4 (LB_G1.. for bounds) and the status."""
        rows = [
            {
                "key": e.key,
                **dict(zip(self.columns(), e.objectives.as_tuple(), strict=True)),
                "status": e.status,
            }
            for e in self.front
            if e.objectives
        ]
        return pd.DataFrame(rows, columns=["key", *self.columns(), "status"])

    def summary(self) -> str:
        """What ran and what it found; says when values are bounds or not proven."""
        what = (
            "relaxation lower bound(s) of the scenarios found (bounds, not schedules: "
            "use --evaluator planner for schedules)"
            if self.bounds_only
            else "front point(s)"
        )
        line = (
            f"{self.algorithm} ({self.variant}) with the {self.evaluator} evaluator on "
            f"{safe(self.instance)}: {len(self.front)} {what} after {self.evaluations} "
            f"evaluations ({self.distinct} distinct scenarios), {self.seconds:.1f} s, seed "
            f"{self.seed}, budget {self.budget}"
        )
        polish = self.stats.get("polish")
        if polish:
            added = sum(bool(s["added"]) for s in polish["solved"])
            line += (
                f"\nexact polish: {len(polish['solved'])} MILP solve(s) of the scenarios found "
                f"(counted in the evaluations), {added} entered the front; "
                f"{polish['pruned']} scenario(s) skipped by their lower bound"
            )
        limited = sum(e.status == "time_limit" for e in self.front)
        if limited:
            line += (
                f"\n{limited} of these point(s) come from MILP solves that hit the time "
                "limit: the better of the planner's and the MILP's schedule, not proven "
                "optimal for its scenario"
            )
        return line

    def write(self, out: str | Path) -> list[Path]:
        """Write ``front.csv``, ``run.json`` and ``front-<i>.json`` per point with a schedule;
        stale ``front-<i>.json`` of an earlier run are removed only if this tool wrote them."""
        folder = make_folder(out, "--out")
        manifest = Manifest(folder)
        table = self.table()
        table.insert(0, "point", range(1, len(table) + 1))
        table["schedule"] = [
            f"front-{i}.json" if e.schedule is not None else ""
            for i, e in enumerate(self.front, start=1)
        ]
        written = [folder / "front.csv"]
        table.to_csv(written[0], index=False)
        for i, e in enumerate(self.front, start=1):
            if e.schedule is not None:
                e.schedule.meta = {
                    **e.schedule.meta,
                    "scenario": e.key,
                    "algorithm": self.algorithm,
                }
                save_schedule(e.schedule, folder / f"front-{i}.json")
                written.append(folder / f"front-{i}.json")
        meta = {k: v for k, v in self.__dict__.items() if k != "front"}
        (folder / "run.json").write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")
        written.append(folder / "run.json")
        manifest.remove_stale("front-*.json", keep=[p.name for p in written])
        manifest.record(written)
        return written
