"""Fingerprints of whole planning runs, written by one source tree and checked against another.

A fingerprint is the SHA-256 of everything :func:`matec.heuristics.planner.plan` returns for one
scenario: every route (positions second by second, events), G1..G4, the per-AGV waste, the search
statistics and the message. ``--write`` stores the fingerprints of the cases below, computed by the
source tree first on the import path, in a JSON file; ``tests/test_planner_golden.py`` plans the
same cases with this tree and compares. The committed file was written by the planner before its
speed-ups (the commit is stored in the file), so a speed-up that changes any schedule fails.

    git worktree add /tmp/original 47e7055
    PYTHONPATH=/tmp/original/src python scripts/planner_golden.py --write \
        --commit 47e7055 --out tests/data/planner_golden.json

Only the public planner API is used (it is the same in both trees).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from matec.assign.chromosome import random_sequences
from matec.cli import run_reporting_errors
from matec.commands.arguments import parse_checked
from matec.heuristics.planner import PlannerOptions, PlanResult, plan
from matec.instance import Instance, load_instance
from matec.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Case:
    """One instance planned on ``scenarios`` seeded scenarios with one rule and options."""

    instance: str
    scenarios: int
    rule: str = "energy"
    workstation: str = "nearest"
    max_group: int = 4

    @property
    def name(self) -> str:
        """A readable key of the case."""
        return f"{self.instance}/{self.rule}/{self.workstation}/g{self.max_group}"


QUICK = [
    Case("paper-21x47-100t-10a", 4),
    Case("paper-21x47-100t-10a", 3, rule="arrival"),
    Case("paper-21x47-72t-8a", 3),
    Case("paper-21x47-36t-5a", 3),
    Case("paper-21x47-36t-10a", 3, workstation="earliest"),
    Case("paper-10x10-5t-3a", 6),
    Case("paper-10x10-5t-3a", 4, rule="fixed"),
    Case("tiny-6x6-3t-2a", 4),
]
FULL = [
    Case(name, 12, rule)
    for name in (
        "paper-21x47-100t-10a",
        "paper-21x47-100t-8a",
        "paper-21x47-100t-5a",
        "paper-21x47-72t-10a",
        "paper-21x47-72t-8a",
        "paper-21x47-72t-5a",
        "paper-21x47-36t-10a",
        "paper-21x47-36t-8a",
        "paper-21x47-36t-5a",
        "paper-10x10-5t-3a",
    )
    for rule in ("energy", "arrival")
] + [
    Case("paper-21x47-100t-10a", 6, workstation="earliest"),
    Case("paper-21x47-72t-10a", 6, max_group=2),
    Case("paper-21x47-36t-8a", 6, rule="fixed"),
]
SEED = 2026


def scenarios_of(case: Case, instance: Instance) -> list[Scenario]:
    """The round robin scenario and ``case.scenarios - 1`` seeded random ones."""
    rng = np.random.default_rng(SEED)
    ids = [k.id for k in instance.tasks]
    return [Scenario.round_robin(instance)] + [
        Scenario.from_lists(instance, random_sequences(ids, len(instance.agvs), 1, rng))
        for _ in range(case.scenarios - 1)
    ]


def plan_case(case: Case, instance: Instance, scenario: Scenario) -> PlanResult:
    """The planner on one scenario with the case's rule and options."""
    options = PlannerOptions(workstation=case.workstation, max_group=case.max_group)
    return plan(instance, scenario, rule=case.rule, options=options)


def fingerprint(result: PlanResult) -> str:
    """SHA-256 of a whole planning result."""
    routes = None
    if result.schedule is not None:
        routes = [
            [
                route.id,
                list(route.tasks),
                [list(p) for p in route.positions],
                [[e.t, e.kind, e.task, e.station] for e in route.events],
            ]
            for route in result.schedule.agvs
        ]
    record = {
        "ok": result.ok,
        "message": result.message,
        "objectives": None if result.objectives is None else list(result.objectives.as_tuple()),
        "routes": routes,
        "wasted_time": result.wasted_time,
        "wasted_energy": result.wasted_energy,
        "stats": result.stats,
    }
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()


def fingerprints(cases: list[Case]) -> dict[str, list[str]]:
    """Per case, the fingerprint of each of its scenarios."""
    out = {}
    for case in cases:
        instance = load_instance(ROOT / "instances" / f"{case.instance}.json")
        out[case.name] = [
            fingerprint(plan_case(case, instance, s)) for s in scenarios_of(case, instance)
        ]
    return out


def main(argv: list[str] | None = None) -> None:
    """Write the fingerprints of the quick and the full case lists."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", action="store_true", help="compute and write the file")
    parser.add_argument("--commit", required=True, help="the commit of the tree on the path")
    parser.add_argument("--out", type=Path, default=ROOT / "tests" / "data" / "planner_golden.json")
    args = parse_checked(parser, argv, files=("--out",))
    if not args.write:
        parser.error("nothing to do without --write")
    data = {
        "commit": args.commit,
        "seed": SEED,
        "quick": fingerprints(QUICK),
        "full": fingerprints(FULL),
    }
    args.out.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(
        f"{sum(map(len, data['quick'].values())) + sum(map(len, data['full'].values()))} "
        f"fingerprints written to {args.out}"
    )


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="planner_golden.py"))
