"""Improved vs benchmark NSGA-II and ALNS on the paper's 21x47 sets: HV and CSS tables.

The layout follows the paper's Table 2 (mean HV per instance, one column per algorithm) and
Table 3 (CSS C(row, column) per instance). For each instance and seed the four fronts are compared
with one shared normalisation (ideal/nadir of their union, reference point 1.1, see
:mod:`matec.metrics`); the tables give the mean over the seeds. The paper ran 20 minutes per run and
30 task sets per size; this is a reduced budget (evaluation count, so it is reproducible) on the
one task set per size that ``instances/`` ships, with several seeds instead.

    .venv/bin/python scripts/bench_assignment.py --budget 2000evals --seeds 1 2 3
    .venv/bin/python scripts/bench_assignment.py --evaluator planner --budget 300evals
"""

from __future__ import annotations

import argparse
import importlib.util
import time
from pathlib import Path

import pandas as pd

from matec.assign import Budget, CachedEvaluator, make_evaluator, run_alns, run_nsga2
from matec.instance import Instance, load_instance
from matec.metrics import coverage_table, hypervolumes

ROOT = Path(__file__).resolve().parents[1]
ALGORITHMS = {
    "ALNS_bench": (run_alns, "benchmark"),
    "ALNS_imp": (run_alns, "improved"),
    "NSGA-II_bench": (run_nsga2, "benchmark"),
    "NSGA-II_imp": (run_nsga2, "improved"),
}


def choose_evaluator(name: str) -> str:
    """``auto``: the planner (the paper's choice) when it is built, else the relaxation."""
    if name != "auto":
        return name
    try:
        found = importlib.util.find_spec("matec.heuristics.planner") is not None
    except ModuleNotFoundError:
        found = False
    return "planner" if found else "relaxation"


def run_instance(instance: Instance, evaluator: CachedEvaluator, budget: Budget,
                 seeds: list[int], quiet: bool) -> tuple[list[dict], list[pd.DataFrame]]:
    """All four algorithms for every seed; HV rows and CSS tables per seed."""
    hv_rows, css_tables = [], []
    for seed in seeds:
        fronts, runs = {}, {}
        for label, (algorithm, variant) in ALGORITHMS.items():
            result = algorithm(instance, evaluator, budget, seed=seed, variant=variant,
                               quiet=quiet)
            fronts[label], runs[label] = result.points(), result
        hv = hypervolumes(fronts)
        for label, result in runs.items():
            hv_rows.append({"instance": instance.name, "T": len(instance.tasks),
                            "V": len(instance.agvs), "seed": seed, "algorithm": label,
                            "HV": hv[label], "points": len(result.front),
                            "seconds": round(result.seconds, 2)})
        css = coverage_table(fronts)
        css.insert(0, "seed", seed)
        css_tables.append(css)
    return hv_rows, css_tables


def table2(hv: pd.DataFrame) -> pd.DataFrame:
    """Mean HV per (|T|, |V|) and algorithm, the paper's Table 2 layout."""
    wide = hv.pivot_table(index=["T", "V"], columns="algorithm", values="HV", aggfunc="mean")
    return wide[list(ALGORITHMS)].sort_index(level=["V", "T"]).round(3)


def table3(css: pd.DataFrame) -> pd.DataFrame:
    """Mean C(row, column) per instance, the paper's Table 3 layout."""
    ordered = css.sort_values(["V", "T"], kind="stable")  # rows keep the algorithm order
    mean = ordered.groupby(["V", "T", "row"], sort=False)[list(ALGORITHMS)].mean().round(2)
    return mean.reset_index().rename(columns={"V": "AGVs", "T": "Tasks", "row": "Algorithms"})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    shipped = sorted(str(p) for p in (ROOT / "instances").glob("paper-21x47-*.json"))
    parser.add_argument("--instances", nargs="*", default=shipped)
    parser.add_argument("--budget", default="2000evals", help="per run (default 2000evals)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--evaluator", default="auto",
                        choices=["auto", "relaxation", "planner", "milp"])
    parser.add_argument("--out", type=Path, help="folder for bench-hv.csv and bench-css.csv")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args()
    evaluator_name = choose_evaluator(args.evaluator)
    budget = Budget.parse(args.budget)
    print(f"budget {budget} per run, seeds {args.seeds}, evaluator {evaluator_name}, "
          f"{len(args.instances)} instance(s); HV normalised per instance and seed over the union "
          "of the four fronts, reference point 1.1 per objective (G1..G4)")
    hv_rows: list[dict] = []
    css_parts: list[pd.DataFrame] = []
    started = time.perf_counter()
    for path in args.instances:
        instance = load_instance(path)
        evaluator = make_evaluator(evaluator_name, instance)  # cache shared by the four runs
        rows, tables = run_instance(instance, evaluator, budget, args.seeds, args.quiet)
        hv_rows += rows
        for table in tables:
            table = table.rename_axis("row").reset_index()
            table.insert(0, "T", len(instance.tasks))
            table.insert(0, "V", len(instance.agvs))
            css_parts.append(table)
        print(f"  {instance.name}: done ({evaluator.distinct} distinct scenarios evaluated, "
              f"{time.perf_counter() - started:.0f} s so far)", flush=True)
    hv = pd.DataFrame(hv_rows)
    css = pd.concat(css_parts, ignore_index=True)
    print("\nTable 2 layout: mean HV (higher is better)")
    print(table2(hv).to_string())
    print("\nTable 3 layout: mean CSS C(row, column) (share of column's front covered by row's)")
    print(table3(css).to_string(index=False))
    print(f"\nmean front size per algorithm: "
          f"{hv.groupby('algorithm')['points'].mean().round(1).to_dict()}")
    print(f"total {time.perf_counter() - started:.0f} s")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        hv.to_csv(args.out / "bench-hv.csv", index=False)
        css.to_csv(args.out / "bench-css.csv", index=False)
        print(f"wrote {args.out}/bench-hv.csv and bench-css.csv")


if __name__ == "__main__":
    main()
