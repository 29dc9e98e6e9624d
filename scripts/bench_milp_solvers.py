"""Benchmark the staged MILP on the reference case's fixed scenarios, side by side in one run.

For a seeded sample of scenarios it measures, per scenario:

* ``lex``     : the default lexicographic solve (direct highspy backend, presolve off), wall time
                including network + model build, and the model size;
* ``pyomo``   : the same lexicographic solve through Pyomo's persistent HiGHS interface;
* ``presolve``: the G1 level with HiGHS presolve on vs off (direct backend);
* ``cpsat`` / ``scip``: the G1 level read from the MPS export by OR-Tools CP-SAT (and SCIP when
                pyscipopt is installed) vs HiGHS on the same (Pyomo) model.

It prints one table per scenario and a summary of medians and ratios; raw rows go to a CSV.
Usage: ``python scripts/bench_milp_solvers.py [--n 20] [--seed 1] [--time-limit 30] [--out F.csv]``
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from matec.cli import run_reporting_errors
from matec.commands.arguments import nonnegative_int, parse_checked, positive_int, positive_seconds
from matec.instance import load_instance
from matec.milp.formulation import SolverSettings
from matec.milp.solve import solve_scenario
from matec.relaxation.enumerate import enumerate_scenarios

ROOT = Path(__file__).resolve().parents[1]


def timed(instance, scenario, objective: str, settings: SolverSettings) -> dict:  # noqa: ANN001
    """Solve and report wall time, status, G1 and model size."""
    start = time.perf_counter()
    result = solve_scenario(instance, scenario, objective=objective, settings=settings)
    wall = time.perf_counter() - start
    s = result.stats
    return {
        "wall": wall,
        "status": result.status,
        "G1": result.objectives.G1 if result.objectives else None,
        "G3": result.objectives.G3 if result.objectives else None,
        "variables": s.get("variables"),
        "constraints": s.get("constraints"),
        "build": s.get("build_seconds"),
        "solve": s.get("solve_seconds"),
    }


def has_scip() -> bool:
    try:
        import pyscipopt  # noqa: F401
    except ImportError:
        return False
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instance", default=str(ROOT / "instances" / "paper-10x10-5t-3a.json"))
    parser.add_argument("--n", type=positive_int, default=20, help="scenarios in the sample")
    parser.add_argument("--seed", type=nonnegative_int, default=1)
    parser.add_argument(
        "--time-limit", type=positive_seconds, default=30.0, help="seconds per solver call"
    )
    parser.add_argument(
        "--skip", default="", help="comma list of variants to skip (pyomo,presolve,cpsat,scip)"
    )
    parser.add_argument("--out", default="milp_solver_bench.csv")
    args = parse_checked(parser, files=("--out",))
    skip = set(filter(None, args.skip.split(",")))
    instance = load_instance(args.instance)
    scenarios = list(enumerate_scenarios(instance, method="direct"))
    rng = np.random.default_rng(args.seed)
    sample = [
        scenarios[i] for i in rng.choice(len(scenarios), min(args.n, len(scenarios)), replace=False)
    ]
    base = SolverSettings(time_limit=args.time_limit)
    variants = {
        "lex": ("lex", base),
        "pyomo": ("lex", SolverSettings(time_limit=args.time_limit, backend="pyomo")),
        "G1_off": ("G1", base),
        "presolve": ("G1", SolverSettings(time_limit=args.time_limit, presolve="on")),
        "highs_pyomo_G1": ("G1", SolverSettings(time_limit=args.time_limit, backend="pyomo")),
        "cpsat": ("G1", SolverSettings(time_limit=args.time_limit, solver="cpsat")),
    }
    if has_scip():
        variants["scip"] = ("G1", SolverSettings(time_limit=args.time_limit, solver="scip"))
    else:
        print("SCIP: pyscipopt not installed, skipped")
    variants = {k: v for k, v in variants.items() if k not in skip}
    rows = []
    for scenario in tqdm(sample, desc="scenarios"):
        for name, (objective, settings) in variants.items():
            row = {
                "scenario": scenario.key,
                "variant": name,
                **timed(instance, scenario, objective, settings),
            }
            rows.append(row)
    table = pd.DataFrame(rows)
    table.to_csv(args.out, index=False)
    wide = table.pivot(index="scenario", columns="variant", values="wall")
    print(wide.round(3).to_string())
    lex = table[table.variant == "lex"]
    print(
        f"\nmodel size (lex, final model): variables median {lex.variables.median():.0f} "
        f"[{lex.variables.min()}..{lex.variables.max()}], constraints median "
        f"{lex.constraints.median():.0f}"
    )
    print(
        f"lexicographic solve incl. build, direct backend: median {lex.wall.median():.3f} s "
        f"(target < 0.5 s), mean {lex.wall.mean():.3f} s, max {lex.wall.max():.3f} s"
    )
    print(
        f"build vs solve (lex): median build {lex.build.median():.3f} s, median solve "
        f"{lex.solve.median():.3f} s, build > solve in {(lex.build > lex.solve).sum()} of "
        f"{len(lex)} scenarios"
    )
    print(
        f"statuses: {dict(table.groupby('variant').status.agg(lambda s: (s == 'optimal').sum()))}"
        " optimal"
    )

    def ratio(a: str, b: str) -> None:
        if a in wide and b in wide:
            r = (wide[a] / wide[b]).dropna()
            print(
                f"  {a:>15} / {b:<8}: median ratio {statistics.median(r):.2f} "
                f"(min {r.min():.2f}, max {r.max():.2f})"
            )

    print("wall-time ratios (>1: the first is slower)")
    ratio("pyomo", "lex")
    ratio("presolve", "G1_off")
    ratio("highs_pyomo_G1", "G1_off")
    ratio("cpsat", "highs_pyomo_G1")
    ratio("scip", "highs_pyomo_G1")
    g1 = table[table.variant.isin(["G1_off", "cpsat", "scip", "presolve"])].pivot(
        index="scenario", columns="variant", values="G1"
    )
    same = (g1.nunique(axis=1) == 1).sum()
    print(f"same G1 optimum across HiGHS/CP-SAT/SCIP/presolve: {same} of {len(g1)} scenarios")
    print(f"raw rows: {args.out}")


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_milp_solvers.py"))
