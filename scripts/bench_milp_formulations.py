"""Benchmark the MILP formulations on the reference case's fixed scenarios: `paper` vs `staged`.

For a seeded sample of scenarios: the staged model is solved for G1 by the solve layer (which
certifies the deadlines: every schedule at least as good finishes each AGV by them). At those same
deadlines every variant is then built and solved once for G1 through the same HiGHS session
(`matec.milp.solvers.SolverSession`), so the rows compare like with like: model size (variables,
constraints), build and solve seconds, and the optimum, which must be equal. Variants:

* ``staged``            the leg-layered network (models/staged.md)
* ``paper``             the corrected paper model, pruned per leg of the sequence (the default)
* ``paper-depot``       the same model, pruned by the distances to the depot only
* ``paper-none``        the paper's full space-time network up to the deadlines (``--full``)

Usage: ``python scripts/bench_milp_formulations.py [--n 5] [--seed 1] [--full] [--out F.csv]``
"""

from __future__ import annotations

import argparse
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
    sample_indices,
)
from matec.instance import load_instance
from matec.milp.formulation import SolverSettings, get_builder
from matec.milp.handles import ObjectiveTerms, model_size
from matec.milp.solve import solve_scenario
from matec.milp.solvers import SolverSession
from matec.relaxation.enumerate import enumerate_scenarios

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = {
    "staged": ("staged", {}),
    "paper": ("paper", {}),
    "paper-depot": ("paper", {"prune": "depot"}),
    "paper-none": ("paper", {"prune": "none"}),
}


def run_variant(
    instance, scenario, name: str, deadlines: dict[str, int], settings: SolverSettings
) -> dict:
    """Build and solve one variant for G1 at fixed deadlines; sizes, seconds, value."""
    formulation, options = VARIANTS[name]
    start = time.perf_counter()
    built = get_builder(formulation)(
        instance, scenario, max(deadlines.values()), deadlines=deadlines, **options
    )
    terms = ObjectiveTerms(built)
    terms.set_objective({"G1": 1.0})
    build = time.perf_counter() - start
    outcome = SolverSession(built.model, settings).solve()
    return {
        "variant": name,
        **model_size(built.model),
        "build_s": build,
        "solve_s": outcome.seconds,
        "status": outcome.status,
        "G1": outcome.objective,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instance", default=str(ROOT / "instances" / "paper-10x10-5t-3a.json"))
    parser.add_argument("--n", type=positive_int, default=5, help="scenarios in the sample")
    parser.add_argument("--seed", type=nonnegative_int, default=1)
    parser.add_argument(
        "--time-limit", type=positive_seconds, default=120.0, help="seconds per solver call"
    )
    parser.add_argument("--full", action="store_true", help="also the unpruned paper network")
    parser.add_argument("--out", default="milp_formulation_bench.csv")
    args = parse_checked(parser, files=("--out",))
    instance = load_instance(args.instance)
    scenarios = list(enumerate_scenarios(instance, method="direct"))
    sample = [scenarios[i] for i in sorted(sample_indices(len(scenarios), args.n, args.seed))]
    settings = SolverSettings(time_limit=args.time_limit)
    names = [n for n in VARIANTS if args.full or n != "paper-none"]
    rows = []
    for scenario in tqdm(sample, desc="scenarios"):
        certified = solve_scenario(
            instance, scenario, formulation="staged", objective="G1", settings=settings
        )
        deadlines = certified.proof["deadlines"]
        for name in names:
            row = run_variant(instance, scenario, name, deadlines, settings)
            rows.append({"scenario": scenario.key, "horizon": max(deadlines.values()), **row})
    table = pd.DataFrame(rows)
    table["total_s"] = table["build_s"] + table["solve_s"]
    table.to_csv(args.out, index=False)
    pd.set_option("display.width", 200)
    print(table.round(3).to_string(index=False))
    wide = table.pivot(index="scenario", columns="variant", values=["total_s", "G1", "variables"])
    ratios = pd.DataFrame(
        {
            f"{n}/staged time": wide["total_s"][n] / wide["total_s"]["staged"]
            for n in names
            if n != "staged"
        }
    )
    proven = table[table["status"] == "optimal"]
    ratios["same optimum"] = [
        proven[proven["scenario"] == k]["G1"].round(6).nunique() == 1 for k in wide.index
    ]  # among the variants that proved theirs
    ratios["proven"] = [int((proven["scenario"] == k).sum()) for k in wide.index]
    print("\nper scenario: build + solve time of each variant / staged")
    print(ratios.round(2).to_string())
    summary = table.groupby("variant")[
        ["variables", "constraints", "build_s", "solve_s", "total_s"]
    ].median()
    print("\nmedians over the sample")
    print(summary.loc[names].round(3).to_string())
    median = ratios["paper/staged time"].median()
    print(f"\nmedian ratio paper/staged (build + solve): {median:.2f}")


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_milp_formulations.py"))
