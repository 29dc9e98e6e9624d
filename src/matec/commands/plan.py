"""``matec plan``: collision-free routes for one scenario (space-time A*, priority rule)."""

from __future__ import annotations

import argparse

from matec.commands.arguments import input_path, nonempty_text, output_path
from matec.commands.progress import heartbeat
from matec.display import count, number
from matec.heuristics.priority import RULES
from matec.instance import load_instance
from matec.scenario import Scenario
from matec.vocabulary import WORKSTATION_CHOICES


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``matec plan``."""
    parser = sub.add_parser(
        "plan",
        help="route a scenario with the heuristic planner (space-time A*, priority rule)",
        description="Plan collision-free routes for one scenario with the modified space-time A* "
        "and a priority rule; validate the schedule, print G1..G4 and each AGV's wasted time "
        "and energy against its collision-free route. When the planner finds no route, the "
        "other rules, prioritized planning and (small scenarios) the exact joint-state search "
        "are tried; 'infeasible' is printed only with a proof.",
    )
    parser.add_argument("instance", type=input_path, help="instance JSON file")
    parser.add_argument(
        "--scenario",
        metavar="KEY",
        type=nonempty_text,
        help="task lists per AGV, e.g. 'A1:K2,K5|A2:K1|A3:K3,K4' (default: "
        "round-robin, task i to AGV i mod #AGVs)",
    )
    parser.add_argument(
        "--rule",
        choices=sorted(RULES),
        default="energy",
        help="priority rule when routes conflict (default: energy)",
    )
    parser.add_argument(
        "--workstation",
        choices=WORKSTATION_CHOICES,
        default="nearest",
        help="workstation of each task: the nearest one, or the one reached "
        "earliest given the other AGVs (default: nearest)",
    )
    parser.add_argument(
        "--out", type=output_path, metavar="SCHEDULE.json", help="write the schedule file here"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Plan, validate, print the summary; exit 1 if no valid schedule was found."""
    import pandas as pd

    from matec.heuristics.fallback import plan_with_fallbacks
    from matec.heuristics.planner import PlannerOptions
    from matec.outputs import check_file
    from matec.schedule import save_schedule
    from matec.validator import validate_schedule

    instance = load_instance(args.instance)
    if args.out:
        check_file(args.out, "--out")
    if args.scenario:
        scenario = Scenario.from_key(instance, args.scenario)
    else:
        scenario = Scenario.round_robin(instance)
        print(f"no --scenario given: using the round-robin assignment {scenario.key}")
    with heartbeat(
        f"planning {count(len(instance.tasks), 'task')} for {count(len(instance.agvs), 'AGV')}"
    ):
        result = plan_with_fallbacks(
            instance, scenario, rule=args.rule, options=PlannerOptions(workstation=args.workstation)
        )
    if not result.ok or result.schedule is None:
        verdict = "infeasible" if result.proven_infeasible else "planner failed"
        print(f"{verdict}: {result.message}")
        return 1
    report = validate_schedule(result.schedule, instance)
    print(f"scenario {scenario.key}  rule {args.rule}  {result.message}")
    print(report.summary())
    table = pd.DataFrame(
        {
            "time_s": report.agv_times,
            "energy_J": report.agv_energies,
            "wasted_time_s": result.wasted_time,
            "wasted_energy_J": result.wasted_energy,
        }
    )
    table.index.name = "AGV"
    print(table.to_string(float_format=number))
    stats = result.stats
    if stats:
        print(
            f"conflicts {stats['conflicts']}, reorders {stats['reorders']}, in-aisle "
            f"back-outs {stats['backouts']}, deadlocks {stats['deadlocks']}, A* searches "
            f"{stats['searches']}"
        )
    if args.out:
        save_schedule(result.schedule, args.out)
        print(f"schedule written to {args.out}")
    return 0 if report.ok else 1
