"""Benchmark of the two-stage refinement.

1. The reference case (instances/paper-10x10-5t-3a.json): wall time of the whole refinement and
   the number of MILP solves of Algorithm 1 vs bound-and-prune (both orders), with the capacity
   bounds and with the paper's MDTSP bounds, side by side, each from scratch (a fresh store),
   plus a check that all fronts are equal.
2. The paper's 21 x 47 layout with growing task subsets (tasks x AGVs, default 5/3, 6/3, 7/3, 8/3,
   tasks spread by a seed): `matec solve --method prune` in a child process under a time cap per
   size (default 600 s), to find the largest instance whose exact front is found in time.

3. Branch-and-bound beside bound-and-prune (``--bnb-sizes``, default 8x3,9x3): both as
   `matec solve` child processes from scratch on the same 21 x 47 subsets, wall time, MILP solves,
   search nodes, peak memory (``resource.getrusage`` max RSS of the main process and of its worker
   processes), whether the fronts agree, and the ratio. Bound-and-prune is not run where its table
   would exceed ``--prune-max`` scenarios (9 x 3: 10.2 M rows, over 2 GB).

Usage:  .venv/bin/python scripts/bench_refine.py [--workers 2] [--cap 600] [--sizes 5x3,6x3,8x3]
        [--store PATH] [--skip-reference] [--skip-layout] [--skip-bnb] [--bnb-sizes 8x3,9x3]
        [--out out/bench_refine]
Writes reference.csv, layout.csv, bnb.csv and bench.json to --out.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from matec.cli import run_reporting_errors
from matec.commands.arguments import (
    local_count,
    nonnegative_int,
    parse_checked,
    positive_int,
    positive_seconds,
    size_list,
)
from matec.errors import ExitCode

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "instances" / "paper-10x10-5t-3a.json"
VARIANTS = (("algorithm1", "sum"), ("prune", "sum"), ("prune", "lex"))
# `matec solve` wrote its files: proven (0), or not proven (3; summary.json says why)
FINISHED = (ExitCode.OK, ExitCode.UNPROVEN)


def bench_reference(
    workers: int, store: Path | None, relaxations: tuple[str, ...] = ("capacity", "mdtsp")
) -> pd.DataFrame:
    """Each method x lower bound on the reference case: wall time, MILP solves needed, front.

    ``relaxations``: the bound tables compared side by side (``capacity``: ours, ``mdtsp``: the
    paper's relaxation); the MILP is the same in all runs.

    ``store=None``: every method from scratch (a fresh temporary store each), so the wall times
    compare. With a store, results are shared and kept between runs: the number of MILP solves
    each method *needs* (``milp_solves``) is still exact, the wall time only counts new solves.
    """
    from matec.instance import load_instance
    from matec.refine.algorithm import bound_table, solve_front

    instance = load_instance(REFERENCE)
    rows, fronts = [], {}
    runs = [(r, m, o) for r in relaxations for m, o in VARIANTS]
    for relaxation, method, order in runs:
        with tempfile.TemporaryDirectory() as tmp:
            started = time.perf_counter()
            bounds = bound_table(instance, relaxation)
            result = solve_front(
                instance,
                method=method,
                order=order,
                workers=workers,
                store=store or Path(tmp) / "r.sqlite",
                bounds=bounds,
                stored_first=False,
            )
            wall = time.perf_counter() - started
        counts = result.counts()
        fronts[(relaxation, method, order)] = result.distinct_vectors
        solved = max(result.stats.solved, 1)
        rows.append(
            {
                "bounds": relaxation,
                "method": method,
                "order": order if method == "prune" else "-",
                "workers": workers,
                "wall_s": round(wall, 2),
                "milp_solves": counts["candidates_solved"],
                "new": counts["new_solves"],
                "reused": counts["reused"],
                "mean_solve_s": round(result.stats.solve_seconds / solved, 2),
                "p_init": counts["p_init"],
                "c_add": counts["c_add"],
                "front_points": counts["front_points"],
                "front_vectors": counts["front_vectors"],
                "exact": result.exact,
            }
        )
        print(pd.DataFrame(rows[-1:]).to_string(index=False), flush=True)
    table = pd.DataFrame(rows)
    base = fronts[runs[0]]
    table["same_front_as_first"] = [fronts[v] == base for v in runs]
    first = table.groupby("bounds", sort=False)["milp_solves"].transform("first")
    table["solves_vs_algorithm1"] = (first / table["milp_solves"]).round(2)
    return table


def layout_instance_file(n_tasks: int, n_agvs: int, seed: int, folder: Path) -> Path:
    """A task subset of the paper's 21x47 layout, written as an instance file."""
    from matec.instance import save_instance
    from matec.layouts import layout_instance, paper_layout

    name = f"paper-21x47-{n_tasks}t-{n_agvs}a-s{seed}"
    instance = layout_instance(paper_layout(), name=name, n_tasks=n_tasks, n_agvs=n_agvs, seed=seed)
    path = folder / f"{name}.json"
    save_instance(instance, path)
    return path


def run_solve(
    path: Path, out: Path, method: str, workers: int, timeout: float, fresh: bool
) -> tuple[float, dict]:
    """`matec solve` in a child process; (wall seconds, summary or {} when it did not finish)."""
    command = [
        sys.executable,
        "-m",
        "matec.cli",
        "solve",
        str(path),
        "--method",
        method,
        "--workers",
        str(workers),
        "--out",
        str(out),
        "--no-picture",
    ]
    started = time.perf_counter()
    try:
        proc = subprocess.run(
            [*command, *(["--fresh"] if fresh else [])],
            capture_output=True,
            text=True,
            timeout=max(timeout, 1.0),
        )
    except subprocess.TimeoutExpired:
        return timeout, {}
    wall = time.perf_counter() - started
    if proc.returncode not in FINISHED:
        print(proc.stderr[-1500:], file=sys.stderr)
        return wall, {}
    return wall, json.loads((out / "summary.json").read_text())


# `matec solve` in a child that reports its peak memory (its own and its worker processes')
MEASURED_SOLVE = """
import json, os, resource, sys
from matec.cli import main
code = main(sys.argv[1:])
usage = {"main_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
         "workers_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}
with open(os.environ["MATEC_BENCH_USAGE"], "w") as file:
    json.dump(usage, file)
sys.exit(code)
"""


def measured_solve(
    path: Path, out: Path, method: str, workers: int, timeout: float, options: tuple[str, ...] = ()
) -> tuple[float, dict, dict]:
    """`matec solve --fresh` in a child; (wall seconds, summary or {}, peak memory in MB)."""
    out.mkdir(parents=True, exist_ok=True)
    usage_file = out / "usage.json"
    command = [
        sys.executable,
        "-c",
        MEASURED_SOLVE,
        "solve",
        str(path),
        "--method",
        method,
        "--workers",
        str(workers),
        "--out",
        str(out),
        "--no-picture",
        "--fresh",
        *options,
    ]
    started = time.perf_counter()
    try:
        proc = subprocess.run(
            command,
            capture_output=True,
            text=True,
            timeout=max(timeout, 1.0),
            env={**os.environ, "MATEC_BENCH_USAGE": str(usage_file)},
        )
    except subprocess.TimeoutExpired:
        return timeout, {}, {}
    wall = time.perf_counter() - started
    if proc.returncode not in FINISHED:
        print(proc.stderr[-1500:], file=sys.stderr)
        return wall, {}, {}
    usage = json.loads(usage_file.read_text()) if usage_file.exists() else {}
    return wall, json.loads((out / "summary.json").read_text()), usage


def front_of(out: Path) -> set[tuple[float, ...]]:
    """The distinct vectors of a run's front.csv."""
    front = pd.read_csv(out / "front.csv")[["G1", "G2", "G3", "G4"]]
    return set(map(tuple, front.to_numpy(float)))


def bench_bnb(
    sizes: list[tuple[int, int]], cap: float, workers: int, seed: int, folder: Path, prune_max: int
) -> pd.DataFrame:
    """Bound-and-prune and branch-and-bound side by side per size (same instance, from scratch)."""
    from matec.relaxation.enumerate import scenario_count

    rows = []
    for n_tasks, n_agvs in sizes:
        path = layout_instance_file(n_tasks, n_agvs, seed, folder)
        scenarios = scenario_count(n_tasks, n_agvs)
        row: dict = {"tasks": n_tasks, "agvs": n_agvs, "scenarios": scenarios}
        runs = {}
        for method in ("prune", "bnb"):
            if method == "prune" and scenarios > prune_max:
                row["prune_note"] = f"not run: table of {scenarios:,} scenarios"
                continue
            out = folder / f"{path.stem}-{method}"
            # bnb gets the cap as its time budget (then the running solves finish): it reports
            # its front and gap instead of being killed
            options = ("--time-budget", f"{cap:g}") if method == "bnb" else ()
            wall, summary, usage = measured_solve(
                path, out, method, workers, cap + (600 if options else 0), options
            )
            counts = summary.get("counts", {})
            runs[method] = out if summary else None
            row.update(
                {
                    f"{method}_wall_s": round(wall, 1),
                    f"{method}_exact": summary.get("exact", False),
                    f"{method}_solves": counts.get("new_solves"),
                    f"{method}_main_mb": round(usage.get("main_mb", 0)),
                    f"{method}_workers_mb": round(usage.get("workers_mb", 0)),
                }
            )
            if method == "bnb":
                row.update(
                    {
                        "bnb_nodes": counts.get("nodes_explored"),
                        "bnb_peak_open": counts.get("peak_open"),
                        "bnb_gap": summary.get("gap"),
                    }
                )
        if runs.get("prune") and runs.get("bnb"):
            row["same_front"] = front_of(runs["prune"]) == front_of(runs["bnb"])
            row["speedup"] = round(row["prune_wall_s"] / max(row["bnb_wall_s"], 1e-9), 2)
        rows.append(row)
        print(pd.DataFrame(rows[-1:]).to_string(index=False), flush=True)
    return pd.DataFrame(rows)


def bench_layout(
    sizes: list[tuple[int, int]], cap: float, workers: int, seed: int, folder: Path, compare: bool
) -> pd.DataFrame:
    """Bound-and-prune per size under a time cap; optionally Algorithm 1's solve count too.

    Algorithm 1 runs on the same store after bound-and-prune (so it only solves what prune did
    not), within what is left of the cap; its count of needed solves is exact either way.
    """
    rows = []
    for n_tasks, n_agvs in sizes:
        path = layout_instance_file(n_tasks, n_agvs, seed, folder)
        out = folder / path.stem
        wall, summary = run_solve(path, out, "prune", workers, cap, fresh=True)
        counts = summary.get("counts", {})
        row = {
            "tasks": n_tasks,
            "agvs": n_agvs,
            "seed": seed,
            "scenarios": counts.get("scenarios"),
            "prune_wall_s": round(wall, 1),
            "finished": bool(summary),
            "exact": summary.get("exact", False),
            "prune_solves": counts.get("new_solves"),
            "pruned": counts.get("pruned"),
            "front_vectors": counts.get("front_vectors"),
            "algorithm1_solves": None,
            "algorithm1_same_front": None,
        }
        if summary and compare and cap - wall > 5:
            front = pd.read_csv(out / "front.csv")[["G1", "G2", "G3", "G4"]]
            a1_out = folder / f"{path.stem}-algorithm1"
            a1_out.mkdir(exist_ok=True)
            (a1_out / "results.sqlite").write_bytes((out / "results.sqlite").read_bytes())
            _, a1 = run_solve(path, a1_out, "algorithm1", workers, cap - wall, fresh=False)
            if a1:
                a1_front = pd.read_csv(a1_out / "front.csv")[["G1", "G2", "G3", "G4"]]
                row["algorithm1_solves"] = a1["counts"]["candidates_solved"]
                row["algorithm1_same_front"] = set(map(tuple, a1_front.to_numpy())) == set(
                    map(tuple, front.to_numpy())
                )
        rows.append(row)
        print(pd.DataFrame(rows[-1:]).to_string(index=False), flush=True)
        if not summary:
            break  # larger sizes will not finish either
    return pd.DataFrame(rows)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--workers", type=local_count(0), default=os.cpu_count() or 1)
    parser.add_argument(
        "--cap", type=positive_seconds, default=600.0, help="seconds per layout size"
    )
    parser.add_argument(
        "--sizes",
        type=size_list,
        default="5x3,6x3,7x3,8x3",
        help="tasks x AGVs, comma-separated",
    )
    parser.add_argument("--seed", type=nonnegative_int, default=1)
    parser.add_argument(
        "--store",
        help="share a results store between the reference runs "
        "(counts stay exact; wall times then only count new solves)",
    )
    parser.add_argument(
        "--relaxations",
        default="capacity,mdtsp",
        help="reference part: lower bounds side by side (capacity, mdtsp)",
    )
    parser.add_argument("--skip-reference", action="store_true")
    parser.add_argument("--skip-layout", action="store_true")
    parser.add_argument("--skip-bnb", action="store_true")
    parser.add_argument(
        "--bnb-sizes",
        type=size_list,
        default="8x3,9x3",
        help="branch-and-bound vs bound-and-prune: tasks x AGVs, comma-separated",
    )
    parser.add_argument(
        "--prune-max",
        type=positive_int,
        default=2_000_000,
        help="bnb part: run bound-and-prune only up to this many scenarios",
    )
    parser.add_argument(
        "--no-algorithm1", action="store_true", help="layout part: skip Algorithm 1's solve count"
    )
    parser.add_argument("--out", default=str(ROOT / "out" / "bench_refine"))
    args = parse_checked(parser, files=("--store",), folders=("--out",))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report: dict = {"workers": args.workers, "cpus": os.cpu_count()}
    if not args.skip_reference:
        table = bench_reference(
            args.workers,
            Path(args.store) if args.store else None,
            tuple(args.relaxations.split(",")),
        )
        table.to_csv(out / "reference.csv", index=False)
        scope = "shared store " + args.store if args.store else "each from scratch"
        print(f"reference case (paper-10x10-5t-3a), {scope}:")
        print(table.to_string(index=False))
        for relaxation, part in table.groupby("bounds", sort=False):
            a1 = int(part["milp_solves"].iloc[0])
            best = int(part["milp_solves"].iloc[1:].min())
            print(
                f"{relaxation} bounds: MILP solves Algorithm 1 {a1}, bound-and-prune {best} "
                f"({a1 / max(best, 1):.1f}x fewer), wall {part['wall_s'].min():.1f}-"
                f"{part['wall_s'].max():.1f} s"
            )
        print()
        report["reference"] = table.to_dict(orient="records")
    if not args.skip_layout:
        sizes = args.sizes
        print(f"21x47 layout, bound-and-prune, cap {args.cap:g} s per size:")
        table = bench_layout(sizes, args.cap, args.workers, args.seed, out, not args.no_algorithm1)
        table.to_csv(out / "layout.csv", index=False)
        done = table[table["finished"] & table["exact"]]
        largest = (
            f"{int(done.iloc[-1]['tasks'])} tasks / {int(done.iloc[-1]['agvs'])} AGVs"
            if len(done)
            else "none"
        )
        print(f"largest exact front within {args.cap:g} s: {largest}")
        report["layout"] = table.to_dict(orient="records")
        report["largest_exact"] = largest
    if not args.skip_bnb:
        sizes = args.bnb_sizes
        print(f"21x47 layout, bound-and-prune vs branch-and-bound, cap {args.cap:g} s per run:")
        table = bench_bnb(sizes, args.cap, args.workers, args.seed, out, args.prune_max)
        table.to_csv(out / "bnb.csv", index=False)
        print(table.to_string(index=False))
        done = table[table.get("bnb_exact", pd.Series(False, index=table.index)).astype(bool)]
        largest = (
            f"{int(done.iloc[-1]['tasks'])} tasks / {int(done.iloc[-1]['agvs'])} AGVs"
            if len(done)
            else "none"
        )
        print(f"largest exact front by branch-and-bound within {args.cap:g} s: {largest}")
        report["bnb"] = table.to_dict(orient="records")
        report["bnb_largest_exact"] = largest
    (out / "bench.json").write_text(json.dumps(report, indent=1, default=str) + "\n")
    print(f"wrote {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_refine.py"))
