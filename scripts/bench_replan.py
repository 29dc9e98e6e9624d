"""What the re-planning pass (:mod:`matec.heuristics.replan`) removes of the planner's waits.

Per 21x47 set (default: the four whose gaps are mostly waits), the scenarios the best values come
from: ``matec relax --routing`` for G1 (target G1) and for G1 + 30 G2 (target G2); each planned
by the plain planner and by the planner with the critical AGV promoted
(:func:`~matec.heuristics.promotion.plan_promoted`), then re-planned by the pass with
``--seconds`` of budget; side by side in one run: G1/G2 before and after, the pass's seconds,
re-plans tried and kept, and each set's collision-free G1/G2 of the scenario (the waits left
are after minus that). Every schedule is checked by the validator and its objectives
recomputed. Rows go to a CSV (default ``docs/data/replan_bench.csv``); the markdown table is
printed with the load average (``--from-csv``: only print it).

    nice .venv/bin/python scripts/bench_replan.py [--instances 36t-10a,72t-10a] [--seconds 20]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import pandas as pd

from matec.cli import run_reporting_errors
from matec.commands.arguments import (
    parse_checked,
    positive_seconds,
    read_result_table,
    refuse_given,
)
from matec.heuristics.planner import PlanResult, plan
from matec.heuristics.promotion import plan_promoted
from matec.heuristics.replan import ReplanSettings, replan
from matec.paper_sets import load_paper_set, parse_paper_sets
from matec.relaxation.bounds import scenario_bound
from matec.relaxation.routing import solve_relaxation
from matec.schedule import Schedule
from matec.validator import validate_schedule

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SETS = "36t-10a,72t-10a,100t-8a,100t-10a"
CSV = ROOT / "docs" / "data" / "replan_bench.csv"
SCENARIOS = {"G1": {"G1": 1.0}, "G2": {"G1": 1.0, "G2": 30.0}}
#: the options of a run (refused with --from-csv, which only prints)
RUN_OPTIONS = ("--instances", "--seconds", "--routing-seconds")
#: the CSV's numeric columns, as the table reads them
NUMBERS = (
    "relaxed_G1",
    "relaxed_G2",
    "G1_before",
    "G2_before",
    "G1_after",
    "G2_after",
    "seconds",
    "replans",
    "accepted",
    "load",
)


def valid(schedule: Schedule | None, instance: object, what: str) -> tuple[float, float]:
    """(G1, G2) recomputed by the validator; exits when the schedule is invalid."""
    assert schedule is not None
    report = validate_schedule(schedule, instance)  # type: ignore[arg-type]
    if not report.ok:
        raise SystemExit(f"{what}: invalid schedule: {report.summary()}")
    return report.objectives.G1, report.objectives.G2


def bench_set(name: str, seconds: float, routing_seconds: float) -> list[dict]:
    """Rows of one set: per target, per planner, before and after the pass."""
    instance = load_paper_set(ROOT, name)
    rows = []
    for target, weights in SCENARIOS.items():
        scenario = solve_relaxation(instance, weights=weights, time_limit=routing_seconds).scenario
        relaxed = scenario_bound(instance, scenario).objectives
        plans: dict[str, PlanResult] = {
            "plan": plan(instance, scenario),
            "promoted plan": plan_promoted(instance, scenario),
        }
        for planner, result in plans.items():
            what = f"{name} {target} {planner}"
            if not result.ok:
                print(f"{what}: {result.message}", file=sys.stderr)
                continue
            g1, g2 = valid(result.schedule, instance, what)
            assert result.schedule is not None
            done = replan(
                instance, result.schedule, ReplanSettings(objective=target, seconds=seconds)
            )
            a1, a2 = valid(done.schedule, instance, f"{what} + re-plan")
            rows.append(
                {
                    "set": name,
                    "target": target,
                    "planner": planner,
                    "relaxed_G1": relaxed.G1,
                    "relaxed_G2": relaxed.G2,
                    "G1_before": g1,
                    "G2_before": g2,
                    "G1_after": a1,
                    "G2_after": a2,
                    "seconds": round(done.seconds, 1),
                    "replans": done.replans,
                    "accepted": done.accepted,
                    "load": round(os.getloadavg()[0], 1),
                }
            )
            print(f"{what}: {rows[-1]}", file=sys.stderr, flush=True)
    return rows


def markdown(frame: pd.DataFrame) -> str:
    """Per set, target and planner: before -> after, the waits removed and the pass's cost."""
    lines = [
        "| set | target | planner | G1 before -> after | G2 before -> after | waits on target "
        "before -> after | s | re-plans (kept) | load |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in frame.itertuples():
        relaxed = r.relaxed_G1 if r.target == "G1" else r.relaxed_G2
        before = r.G1_before if r.target == "G1" else r.G2_before
        after = r.G1_after if r.target == "G1" else r.G2_after
        lines.append(
            f"| {r.set} | {r.target} | {r.planner} | {r.G1_before:g} -> {r.G1_after:g} | "
            f"{r.G2_before:g} -> {r.G2_after:g} | {before - relaxed:g} -> {after - relaxed:g} | "
            f"{r.seconds:g} | {r.replans} ({r.accepted}) | {r.load:g} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--instances",
        default=DEFAULT_SETS,
        help=f"comma-separated sets (default {DEFAULT_SETS})",
    )
    parser.add_argument(
        "--seconds",
        type=positive_seconds,
        default=20.0,
        help="budget of each pass (default 20)",
    )
    parser.add_argument(
        "--routing-seconds",
        type=positive_seconds,
        default=10.0,
        help="OR-Tools time per routing run (default 10)",
    )
    parser.add_argument("--csv", type=Path, default=CSV, help="the CSV to write")
    parser.add_argument("--from-csv", action="store_true", help="only print the table of the CSV")
    args = parse_checked(parser, files=("--csv",))
    if args.from_csv:  # the options of a run would be ignored
        refuse_given(parser, args, RUN_OPTIONS, "is an option of a run, not of --from-csv")
    else:
        rows: list[dict] = []
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        for name in parse_paper_sets(args.instances):
            rows += bench_set(name, args.seconds, args.routing_seconds)
            pd.DataFrame(rows).to_csv(args.csv, index=False)  # after every set: Ctrl-C keeps them
    table = read_result_table(args.csv, "--csv", ("set", "target", "planner"), numbers=NUMBERS)
    print(markdown(table), end="")


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_replan.py"))
