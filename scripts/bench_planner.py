"""Benchmark the heuristic planner: evaluations per second and G1..G4, energy rule vs arrival rule.

The paper's "priority rules" table: for each case (reference 10x10, and the 21x47 layout with
36/72/100 tasks and 5/8/10 AGVs) the same random scenarios are planned with both rules, side by
side in one run; optionally the gap to the MILP optimum of reference scenarios.

    .venv/bin/python scripts/bench_planner.py                    # 50 scenarios per case
    .venv/bin/python scripts/bench_planner.py --scenarios 5      # quick look
    .venv/bin/python scripts/bench_planner.py --milp 12          # + MILP gap on 12 reference ones
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from matec.assign.chromosome import random_sequences
from matec.cli import run_reporting_errors
from matec.commands.arguments import nonnegative_int, parse_checked, positive_int
from matec.heuristics.planner import plan, space_of
from matec.instance import Instance, load_instance
from matec.metrics import hypervolumes
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.validator import validate_schedule

ROOT = Path(__file__).resolve().parents[1]
CASES = ["paper-10x10-5t-3a"] + [
    f"paper-21x47-{t}t-{a}a" for a in (5, 8, 10) for t in (36, 72, 100)
]
RULES = ("arrival", "energy")


def random_scenarios(instance: Instance, count: int, rng: np.random.Generator) -> list[Scenario]:
    """``count`` uniformly random scenarios, every AGV busy."""
    ids = [k.id for k in instance.tasks]
    return [
        Scenario.from_lists(instance, random_sequences(ids, len(instance.agvs), 1, rng))
        for _ in range(count)
    ]


def bench_case(name: str, count: int, seed: int, check: bool) -> list[dict]:
    """Plan the same scenarios with both rules; one row per rule."""
    instance = load_instance(ROOT / "instances" / f"{name}.json")
    scenarios = random_scenarios(instance, count, np.random.default_rng(seed))
    space_of(instance)  # distance maps are built on first use: keep them out of the timing
    plan(instance, scenarios[0])
    rows, fronts = [], {}
    for rule in RULES:
        seconds, points, failed, invalid, conflicts, reorders, backouts = [], [], 0, 0, 0, 0, 0
        wasted_e = []
        for scenario in tqdm(scenarios, desc=f"{name} {rule}", leave=False):
            start = time.perf_counter()
            result = plan(instance, scenario, rule=rule)
            seconds.append(time.perf_counter() - start)
            if not result.ok:
                failed += 1
                continue
            if check and not validate_schedule(result.schedule, instance).ok:
                invalid += 1
            points.append(result.objectives.as_tuple())
            wasted_e.append(sum(result.wasted_energy.values()))
            conflicts += result.stats["conflicts"]
            reorders += result.stats["reorders"]
            backouts += result.stats["backouts"]
        mean = np.mean(points, axis=0) if points else [np.nan] * 4
        fronts[rule] = np.array(points, dtype=float).reshape(-1, 4)
        rows.append(
            {
                "case": name,
                "tasks": len(instance.tasks),
                "agvs": len(instance.agvs),
                "rule": rule,
                "scenarios": count,
                "failed": failed,
                "invalid": invalid,
                "mean_s": float(np.mean(seconds)),
                "max_s": float(np.max(seconds)),
                "evals_per_s": 1.0 / float(np.mean(seconds)),
                "G1": mean[0],
                "G2": mean[1],
                "G3": mean[2],
                "G4": mean[3],
                "wasted_J": float(np.mean(wasted_e)) if wasted_e else np.nan,
                "conflicts": conflicts / count,
                "reorders": reorders / count,
                "backouts": backouts / count,
            }
        )
    for row, hv in zip(rows, hypervolumes(fronts).values(), strict=True):
        row["HV"] = hv  # of all scenario points per rule, normalised over both rules' union
    return rows


def milp_gap(count: int, seed: int) -> pd.DataFrame | None:
    """Planner vs MILP optimum (lexicographic, G1 first) on random reference scenarios."""
    try:
        from matec.milp.solve import solve_scenario
    except ImportError:
        print("matec.milp.solve not available: no MILP gap")
        return None
    instance = load_instance(ROOT / "instances" / "paper-10x10-5t-3a.json")
    rows = []
    for scenario in tqdm(
        random_scenarios(instance, count, np.random.default_rng(seed)), desc="MILP gap"
    ):
        milp = solve_scenario(instance, scenario)
        row = {
            "scenario": scenario.key,
            "status": milp.status,
            "bound_G1": scenario_bound(instance, scenario).objectives.G1,
            "milp_G1": milp.objectives.G1 if milp.objectives else np.nan,
            "milp_G3": milp.objectives.G3 if milp.objectives else np.nan,
        }
        for rule in RULES:
            result = plan(instance, scenario, rule=rule)
            row[f"{rule}_G1"] = result.objectives.G1 if result.ok else np.nan
            row[f"{rule}_G3"] = result.objectives.G3 if result.ok else np.nan
        rows.append(row)
    return pd.DataFrame(rows)


def main() -> None:
    """Run the benchmark, print the tables, write CSV/JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenarios", type=positive_int, default=50, help="random scenarios per case"
    )
    parser.add_argument(
        "--seed", type=nonnegative_int, default=2026, help="seed of the scenario generator"
    )
    parser.add_argument("--cases", nargs="*", default=CASES, help="instance names (instances/)")
    parser.add_argument(
        "--milp",
        type=nonnegative_int,
        default=0,
        metavar="N",
        help="also compare N random reference scenarios with the MILP optimum",
    )
    parser.add_argument("--no-check", action="store_true", help="skip validating schedules")
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "out" / "bench_planner",
        help="folder for planner.csv, milp_gap.csv, summary.json",
    )
    args = parse_checked(parser, folders=("--out",))
    rows = []
    for i, name in enumerate(args.cases):
        if not (ROOT / "instances" / f"{name}.json").exists():
            print(f"skipping {name}: instances/{name}.json not found")
            continue
        rows += bench_case(name, args.scenarios, args.seed + i, not args.no_check)
    table = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "planner.csv", index=False)
    wide = table.pivot(
        index=["case"], columns="rule", values=["mean_s", "HV", "G1", "G2", "G3", "G4", "wasted_J"]
    )
    wide = wide.reindex([c for c in args.cases if c in set(table["case"])])
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(
            table[
                [
                    "case",
                    "rule",
                    "failed",
                    "invalid",
                    "mean_s",
                    "max_s",
                    "evals_per_s",
                    "HV",
                    "G1",
                    "G2",
                    "G3",
                    "G4",
                    "wasted_J",
                    "conflicts",
                    "reorders",
                    "backouts",
                ]
            ]
            .round(3)
            .to_string(index=False)
        )
        print("\nside by side (arrival = benchmark rule, energy = the paper's rule):")
        print(wide.round(3).to_string())
    summary = {"scenarios": args.scenarios, "seed": args.seed, "rows": rows}
    gap = milp_gap(args.milp, args.seed) if args.milp else None
    if gap is not None:
        gap.to_csv(args.out / "milp_gap.csv", index=False)
        optimal = gap[gap["status"] == "optimal"]
        stats = {}
        for rule in RULES:
            rel = (optimal[f"{rule}_G1"] - optimal["milp_G1"]) / optimal["milp_G1"]
            rel3 = (optimal[f"{rule}_G3"] - optimal["milp_G3"]) / optimal["milp_G3"]
            stats[rule] = {
                "mean_gap_pct": 100 * float(rel.mean()),
                "max_gap_pct": 100 * float(rel.max()),
                "equal_to_optimum": int((rel.abs() < 1e-9).sum()),
                "below_optimum": int((rel < -1e-9).sum()),
                "mean_G3_gap_pct": 100 * float(rel3.mean()),
            }
        print(
            f"\nG1 gap (and G3 gap) to the MILP's lexicographic optimum on {len(optimal)} "
            f"of {len(gap)} reference scenarios solved to optimality:"
        )
        print(pd.DataFrame(stats).T.round(3).to_string())
        summary["milp_gap"] = stats
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    print(f"\nwritten to {args.out}")


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_planner.py"))
