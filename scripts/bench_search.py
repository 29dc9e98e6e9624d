"""Benchmark the joint-state search against the MILP on generated small hard scenarios.

For N seeds of :func:`matec.search.generate.generate_case`: the exact search (lex G1, G3, G2,
G4), the MILP of each chosen formulation (HiGHS, ``--time-limit`` per solver call) and the
planner (:func:`matec.heuristics.planner.plan`, then with its fallbacks), side by side in one
run. Prints per solver the median and max seconds and the count without a proven answer
(optimum or infeasibility) within ``--budget`` seconds, checks every proven MILP optimum against
the search's, and the planner's success rate on the scenarios that have a schedule. Per
formulation it counts who proved the answer (``proof["closed_by"]``: the MILP alone, the MILP's
schedule with the joint-state search's bound, or the search's schedule, :mod:`matec.milp.certify`).
One CSV row per scenario and solver goes to ``--out``; rows are also appended to
``bench_search_rows.jsonl`` as each scenario ends, and ``--from-rows`` summarises such a file
(an interrupted run).

    .venv/bin/python scripts/bench_search.py --cases 150            # about 5 min
    .venv/bin/python scripts/bench_search.py --cases 20 --formulations staged paper
    .venv/bin/python scripts/bench_search.py --cases 2000 --formulations staged paper \
        --time-limit 10                                   # the slow test's 2,000 scenarios
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from matec.cli import run_reporting_errors
from matec.commands.arguments import (
    nonnegative_int,
    parse_checked,
    positive_int,
    positive_seconds,
    read_result_table,
    refuse_given,
)
from matec.heuristics.fallback import plan_with_fallbacks
from matec.heuristics.planner import plan
from matec.milp.certify import ClosedBy
from matec.milp.formulation import SolverSettings
from matec.milp.solve import solve_scenario
from matec.outputs import make_folder
from matec.search.generate import Profile, generate_case
from matec.search.joint import SearchStatus, search_scenario
from matec.validator import validate_schedule

LEX = ("G1", "G3", "G2", "G4")
PROVEN = ("optimal", "infeasible")


def bench_seed(
    seed: int, profile: Profile, formulations: list[str], settings: SolverSettings
) -> list[dict]:
    """One row per solver (search, each formulation, planner, planner with fallbacks)."""
    case = generate_case(seed, profile=profile)
    instance, scenario = case.instance, case.scenario
    base = {
        "seed": seed,
        "family": case.family.value,
        "agvs": len(instance.agvs),
        "tasks": len(instance.tasks),
        "energy_model": instance.parameters.energy_model,
        "return_to_depot": instance.parameters.return_to_depot,
    }
    exact = search_scenario(instance, scenario)
    best = (
        tuple(getattr(exact.objectives, n) for n in LEX)
        if exact.status == SearchStatus.OPTIMAL
        else None
    )
    rows = [
        {
            **base,
            "solver": "search",
            "status": exact.status.value,
            "seconds": exact.seconds,
            "states": exact.states,
            "agrees": True,
            **(exact.objectives.as_dict() if exact.objectives else {}),
        }
    ]
    for formulation in formulations:
        result = solve_scenario(instance, scenario, formulation=formulation, settings=settings)
        seconds = result.stats.get("total_seconds", 0.0)
        got = (
            tuple(getattr(result.objectives, n) for n in LEX)
            if result.objectives is not None
            else None
        )
        if result.status == "optimal":
            agrees = got == best
        elif result.status == "infeasible":
            agrees = exact.status == SearchStatus.INFEASIBLE
        else:
            agrees = got is None or (best is not None and got >= best)
        stalled = result.proof.get("milp_values")  # the MILP's own best, when the search closed
        if stalled is not None and best is not None:
            agrees = agrees and tuple(stalled[n] for n in LEX) >= best
        rows.append(
            {
                **base,
                "solver": formulation,
                "status": result.status,
                "seconds": seconds,
                "gap": result.gap,
                "closed_by": result.proof.get(
                    "closed_by", "before_milp" if result.status == "infeasible" else "-"
                ),
                "agrees": agrees,
                **(result.objectives.as_dict() if result.objectives else {}),
            }
        )
    for name, planner in (("plan", plan), ("plan+fallbacks", plan_with_fallbacks)):
        start = time.perf_counter()
        planned = planner(instance, scenario)
        seconds = time.perf_counter() - start
        valid = planned.ok and validate_schedule(planned.schedule, instance).ok
        never_below = not valid or best is None or (best[0] <= planned.schedule.objectives.G1)
        rows.append(
            {
                **base,
                "solver": name,
                "status": "feasible" if valid else "failed",
                "seconds": seconds,
                "agrees": never_below,
                "proven_infeasible": planned.proven_infeasible,
            }
        )
    return rows


def summarise(table: pd.DataFrame, budget: float) -> pd.DataFrame:
    """Per solver: scenarios, median / max seconds, unproven within the budget, disagreements."""
    out = []
    has_schedule = set(table[(table.solver == "search") & (table.status == "optimal")].seed)
    for solver, rows in table.groupby("solver", sort=False):
        exact = solver not in ("plan", "plan+fallbacks")
        proven = rows.status.isin(PROVEN) & (rows.seconds <= budget)
        line = {
            "solver": solver,
            "scenarios": len(rows),
            "median_s": rows.seconds.median(),
            "max_s": rows.seconds.max(),
            "disagreements": int((~rows.agrees).sum()),
        }
        if exact:
            line["unproven_within_budget"] = int((~proven).sum())
            line["infeasible"] = int((rows.status == "infeasible").sum())
            if solver != "search":
                closed = rows.closed_by.value_counts()
                for who in ClosedBy:
                    line[f"closed_by_{who.value}"] = int(closed.get(who.value, 0))
        else:
            with_schedule = rows[rows.seed.isin(has_schedule)]
            line["success_on_feasible"] = f"{(with_schedule.status == 'feasible').mean():.1%}"
        out.append(line)
    return pd.DataFrame(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", type=positive_int, default=150)
    parser.add_argument("--first-seed", type=nonnegative_int, default=0)
    parser.add_argument("--profile", choices=[p.value for p in Profile], default="hard")
    parser.add_argument(
        "--formulations", nargs="+", choices=("staged", "paper"), default=["staged"]
    )
    parser.add_argument(
        "--time-limit",
        type=positive_seconds,
        default=20.0,
        help="seconds per MILP solver call (default 20)",
    )
    parser.add_argument(
        "--budget",
        type=positive_seconds,
        default=60.0,
        help="a proven answer counts when it came within this many seconds",
    )
    parser.add_argument("--out", default="out/bench_search", help="output folder")
    parser.add_argument(
        "--from-rows",
        metavar="JSONL",
        help="only summarise the rows a (possibly interrupted) run wrote to its "
        "bench_search_rows.jsonl",
    )
    args = parse_checked(parser, folders=("--out",))
    if args.from_rows:  # the options of a run would be ignored (--budget is the summary's)
        run_options = ("--cases", "--first-seed", "--profile", "--formulations", "--time-limit")
        refuse_given(
            parser, args, (*run_options, "--out"), "is an option of a run, not of --from-rows"
        )
        columns = ["seed", "solver", "status", "seconds", "agrees"]
        table = read_result_table(args.from_rows, "--from-rows", columns, json_lines=True)
        print(f"{table.seed.nunique()} scenarios (seeds {table.seed.min()}..{table.seed.max()})")
        print(summarise(table, args.budget).to_string(index=False))
        return
    folder = make_folder(args.out, "--out")
    settings = SolverSettings(time_limit=args.time_limit)
    rows: list[dict] = []
    seeds = range(args.first_seed, args.first_seed + args.cases)
    partial = Path(folder) / "bench_search_rows.jsonl"  # one line per scenario as it ends
    with partial.open("w") as progress:
        for seed in tqdm(seeds, desc="scenarios"):
            found = bench_seed(seed, Profile(args.profile), args.formulations, settings)
            rows += found
            progress.write("".join(json.dumps(r, default=str) + "\n" for r in found))
            progress.flush()
    table = pd.DataFrame(rows)
    table.to_csv(Path(folder) / "bench_search.csv", index=False)
    summary = summarise(table, args.budget)
    summary.to_csv(Path(folder) / "bench_search_summary.csv", index=False)
    print(
        f"{args.cases} generated scenarios (profile {args.profile}, seeds {seeds.start}.."
        f"{seeds.stop - 1}); MILP time limit {args.time_limit:g} s per solver call, proven "
        f"answers counted within {args.budget:g} s"
    )
    print(summary.to_string(index=False))
    print(f"rows: {Path(folder) / 'bench_search.csv'}")


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_search.py"))
