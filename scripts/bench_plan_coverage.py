"""How often does `matec plan` find a schedule on generated scenarios that have one?

For N seeds of each chosen profile of :func:`matec.search.generate.generate_case`, the exact
joint-state search says whether the scenario has a schedule (and its lexicographic optimum);
then the planner alone (:func:`matec.heuristics.planner.plan`, rule ``energy``) and the planner
with its fallbacks (:func:`matec.heuristics.fallback.plan_with_fallbacks`, what `matec plan`
runs) plan it. Every schedule goes through the validator. Prints one row per profile: scenarios,
how many have a schedule, the success rate of both on those, which method of the fallback chain
produced the schedule, the seconds (median, max), and the checks that must be 0: a planned value
below the optimum (G1, G2 or G3), a claim of infeasibility on a scenario that has a schedule, a
schedule on one the search proves infeasible. Rows per scenario go to ``--out``.

    nice .venv/bin/python scripts/bench_plan_coverage.py --cases 2000     # about 5 min
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from matec.cli import run_reporting_errors
from matec.commands.arguments import nonnegative_int, parse_checked, positive_int
from matec.heuristics.fallback import plan_with_fallbacks
from matec.heuristics.planner import plan
from matec.outputs import make_folder
from matec.search.generate import Profile, generate_case
from matec.search.joint import SearchStatus, search_scenario
from matec.validator import validate_schedule


def _timed(function, *args):  # noqa: ANN001, ANN202 - any planner
    start = time.perf_counter()
    result = function(*args)
    return result, time.perf_counter() - start


def bench_seed(seed: int, profile: Profile) -> dict:
    """One row: the search's answer, the planner's and the fallback chain's."""
    case = generate_case(seed, profile=profile)
    instance, scenario = case.instance, case.scenario
    exact = search_scenario(instance, scenario)
    alone, alone_s = _timed(plan, instance, scenario)
    chained, chained_s = _timed(plan_with_fallbacks, instance, scenario)
    row = {
        "profile": profile.value,
        "seed": seed,
        "family": case.family.value,
        "agvs": len(instance.agvs),
        "tasks": len(instance.tasks),
        "has_schedule": exact.status == SearchStatus.OPTIMAL,
        "search_s": exact.seconds,
        "plan_ok": alone.ok and validate_schedule(alone.schedule, instance).ok,
        "plan_s": alone_s,
        "fallbacks_ok": False,
        "fallbacks_s": chained_s,
        "method": "-",
        "claims_infeasible": chained.proven_infeasible,
        "below_optimum": False,
    }
    if chained.ok:
        report = validate_schedule(chained.schedule, instance)
        row["fallbacks_ok"] = report.ok
        meta = chained.schedule.meta
        row["method"] = (
            "planner"
            if alone.ok
            else meta.get("method", "planner: other rule or earliest workstation")
        )
        if exact.objectives is not None:
            got = report.objectives.as_dict()
            floors = single_optima(instance, scenario, exact)
            row["below_optimum"] = any(got[n] < floors[n] for n in floors)
            row["excess_G1"] = got["G1"] - floors["G1"]
    return row


def single_optima(instance, scenario, exact) -> dict[str, float]:  # noqa: ANN001
    """The least G1, G2 and G3 of any schedule: G1 is the lexicographic optimum's first level,
    G2 and G3 need their own searches (a planned schedule may beat the lex optimum's G2 or G3
    by paying in G1). G4 is left out: its search labels the whole joint graph."""
    floors = {"G1": exact.objectives.G1}
    for name in ("G2", "G3"):
        floors[name] = getattr(search_scenario(instance, scenario, objective=name).objectives, name)
    return floors


def summarise(table: pd.DataFrame) -> pd.DataFrame:
    """One row per profile (see the module docstring)."""
    out = []
    for profile, rows in table.groupby("profile", sort=False):
        have = rows[rows.has_schedule]
        methods = have[have.fallbacks_ok].method.value_counts()
        out.append(
            {
                "profile": profile,
                "scenarios": len(rows),
                "with_schedule": len(have),
                "plan_success": f"{have.plan_ok.mean():.2%}",
                "matec_plan_success": f"{have.fallbacks_ok.mean():.2%}",
                "failed": int((~have.fallbacks_ok).sum()),
                "by_planner": int(methods.get("planner", 0)),
                "by_fallback": int(len(have[have.fallbacks_ok]) - methods.get("planner", 0)),
                "plan_median_s": rows.plan_s.median(),
                "plan_max_s": rows.plan_s.max(),
                "matec_plan_median_s": rows.fallbacks_s.median(),
                "matec_plan_max_s": rows.fallbacks_s.max(),
                "below_optimum": int(rows.below_optimum.sum()),
                "false_infeasible": int((rows.has_schedule & rows.claims_infeasible).sum()),
                "schedule_on_infeasible": int((~rows.has_schedule & rows.fallbacks_ok).sum()),
            }
        )
    return pd.DataFrame(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", type=positive_int, default=2000, help="seeds per profile")
    parser.add_argument("--first-seed", type=nonnegative_int, default=0)
    parser.add_argument(
        "--profiles", nargs="+", choices=[p.value for p in Profile], default=["small", "hard"]
    )
    parser.add_argument("--out", default="out/bench_plan_coverage", help="output folder")
    args = parse_checked(parser, folders=("--out",))
    folder = Path(make_folder(args.out, "--out"))
    seeds = range(args.first_seed, args.first_seed + args.cases)
    rows = [
        bench_seed(seed, Profile(profile))
        for profile in args.profiles
        for seed in tqdm(seeds, desc=f"{profile} scenarios")
    ]
    table = pd.DataFrame(rows)
    table.to_csv(folder / "plan_coverage.csv", index=False)
    summary = summarise(table)
    summary.to_csv(folder / "plan_coverage_summary.csv", index=False)
    print(f"{args.cases} generated scenarios per profile (seeds {seeds.start}..{seeds.stop - 1})")
    print(summary.to_string(index=False))
    found = table[table.has_schedule & table.fallbacks_ok]
    print("\nwho found the schedule (scenarios with one):")
    print(found.groupby(["profile", "method"], sort=False).size().to_string())
    failed = table[table.has_schedule & ~table.fallbacks_ok]
    if len(failed):
        print("failed on:", ", ".join(f"{r.profile}:{r.seed}" for r in failed.itertuples()))
    print(f"rows: {folder / 'plan_coverage.csv'}")


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_plan_coverage.py"))
