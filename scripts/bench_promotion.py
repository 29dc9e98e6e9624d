"""Who waits in the planner, and what planning the makespan-critical AGV first gains (G2).

Per 21x47 set (default: the six with 8 and 10 AGVs): the balanced scenarios the hybrid's G2
side works on (``matec relax --routing`` for G1 + 30 G2, then wait-balancing rounds,
:mod:`matec.assign.balancing`), each planned side by side in one run by

* the paper's planner (energy rule, nearest workstation),
* the same with the makespan priority rule (:class:`~matec.heuristics.priority.MakespanRule`),
* re-planning with the critical AGV promoted (:func:`~matec.heuristics.promotion.plan_promoted`,
  the settings of the hybrid's makespan phase),

every schedule validated and G2 recomputed by the validator; plus the waits of the plain plan:
the critical AGV's (its planned minus its collision-free time), the mean over all AGVs, and the
relaxation's G2 of the scenario. Rows go to a CSV (default ``docs/data/promotion_bench.csv``)
and the markdown table is printed (``--from-csv``: only print it).

    nice .venv/bin/python scripts/bench_promotion.py [--instances 36t-8a,100t-10a] [--rounds 4]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import pandas as pd

from matec.assign import make_evaluator
from matec.assign.balancing import BalanceSettings, balance_by_waits
from matec.assign.makespan import MakespanSettings
from matec.cli import run_reporting_errors
from matec.commands.arguments import (
    parse_checked,
    positive_int,
    positive_seconds,
    read_result_table,
    refuse_given,
)
from matec.heuristics.planner import PlanResult, plan
from matec.heuristics.promotion import plan_promoted
from matec.instance import Instance
from matec.paper_sets import PAPER_SETS, load_paper_set, parse_paper_sets
from matec.relaxation.bounds import scenario_bound
from matec.relaxation.routing import solve_relaxation
from matec.relaxation.vectorised import RelaxationCosts
from matec.scenario import Scenario
from matec.validator import validate_schedule

ROOT = Path(__file__).resolve().parents[1]
SETS = [name for name in PAPER_SETS if not name.endswith("-5a")]
CSV = ROOT / "docs" / "data" / "promotion_bench.csv"
#: the options of a run (refused with --from-csv, which only prints)
RUN_OPTIONS = ("--instances", "--rounds", "--routing-seconds")
#: the CSV's numeric columns the table reads
NUMBERS = (
    "relaxation_G2",
    "energy_G2",
    "makespan_rule_G2",
    "promoted_G2",
    "critical_wait",
    "mean_wait",
    "plain_seconds",
    "promoted_seconds",
)


def balanced_scenarios(instance: Instance, rounds: int, seconds: float) -> list[Scenario]:
    """The G1 + 30 G2 routing scenario and its wait-balancing rounds (plain planner waits)."""
    first = solve_relaxation(instance, weights={"G1": 1.0, "G2": 30.0}, time_limit=seconds)
    costs = RelaxationCosts.from_instance(instance)
    evaluator = make_evaluator("planner", instance)
    made = balance_by_waits(
        costs,
        evaluator(first.scenario),
        lambda s: evaluator(Scenario(costs.agv_ids, s)),
        allow_idle=instance.parameters.allow_idle_agvs,
        settings=BalanceSettings(rounds=rounds),
    )
    return [first.scenario, *(Scenario(costs.agv_ids, e.sequences) for e in made)]


def validated_g2(instance: Instance, result: PlanResult) -> float:
    """G2 recomputed by the validator (the script stops on an invalid schedule)."""
    if not result.ok or result.schedule is None:
        raise SystemExit(f"{instance.name}: the planner failed: {result.message}")
    report = validate_schedule(result.schedule, instance)
    if not report.ok:
        raise SystemExit(f"{instance.name}: invalid schedule: {report.summary()}")
    return report.objectives.G2


def rows_of(name: str, rounds: int, seconds: float) -> list[dict]:
    """One row per balanced scenario of a set."""
    instance = load_paper_set(ROOT, name)
    promotion = MakespanSettings().promotion
    rows = []
    for i, scenario in enumerate(balanced_scenarios(instance, rounds, seconds)):
        relaxed = [a.time for a in scenario_bound(instance, scenario).agvs]
        started = time.perf_counter()
        plain = plan(instance, scenario)
        plain_seconds = time.perf_counter() - started
        started = time.perf_counter()
        promoted = plan_promoted(instance, scenario, settings=promotion)
        promoted_seconds = time.perf_counter() - started
        assert plain.schedule is not None
        finish = [route.finish for route in plain.schedule.agvs]
        critical = max(range(len(finish)), key=finish.__getitem__)
        waits = [f - r for f, r in zip(finish, relaxed, strict=True)]
        rows.append(
            {
                "set": name,
                "scenario": i,
                "relaxation_G2": max(relaxed),
                "energy_G2": validated_g2(instance, plain),
                "makespan_rule_G2": validated_g2(
                    instance, plan(instance, scenario, rule="makespan")
                ),
                "promoted_G2": validated_g2(instance, promoted),
                "critical_wait": waits[critical],
                "mean_wait": sum(waits) / len(waits),
                "plain_seconds": round(plain_seconds, 2),
                "promoted_seconds": round(promoted_seconds, 2),
            }
        )
    return rows


def markdown(frame: pd.DataFrame) -> str:
    """Per set: medians over its balanced scenarios, and the best G2 of each planner."""
    lines = [
        "| set | scenarios | relaxation G2 | critical AGV's wait | mean wait | G2 energy rule "
        "| G2 makespan rule | G2 promoted | best G2 energy / promoted "
        "| plan time promoted / plain |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, group in frame.groupby("set", sort=False):
        med = group.median(numeric_only=True)
        lines.append(
            f"| {name} | {len(group)} | {med.relaxation_G2:.0f} | {med.critical_wait:.0f} s "
            f"| {med.mean_wait:.0f} s | {med.energy_G2:.0f} | {med.makespan_rule_G2:.0f} "
            f"| {med.promoted_G2:.0f} "
            f"| {group.energy_G2.min():.0f} / {group.promoted_G2.min():.0f} "
            f"| {group.promoted_seconds.sum() / group.plain_seconds.sum():.1f} |"
        )
    return "\n".join(lines)


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", default=",".join(SETS), help="comma-separated sets")
    parser.add_argument(
        "--rounds", type=positive_int, default=4, help="wait-balancing rounds (default 4)"
    )
    parser.add_argument(
        "--routing-seconds",
        type=positive_seconds,
        default=10.0,
        help="OR-Tools time of the first scenario",
    )
    parser.add_argument("--csv", type=Path, default=CSV, help="the CSV to write")
    parser.add_argument("--from-csv", action="store_true", help="only print the table")
    args = parse_checked(parser, files=("--csv",))
    if args.from_csv:  # the options of a run would be ignored
        refuse_given(parser, args, RUN_OPTIONS, "is an option of a run, not of --from-csv")
    else:
        rows: list[dict] = []
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        for name in parse_paper_sets(args.instances):
            print(f"{name} ...", flush=True)
            rows += rows_of(name, args.rounds, args.routing_seconds)
            pd.DataFrame(rows).to_csv(args.csv, index=False)  # after every set: Ctrl-C keeps them
        print(f"wrote {args.csv}")
    print(markdown(read_result_table(args.csv, "--csv", ["set"], numbers=NUMBERS)))


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_promotion.py"))
