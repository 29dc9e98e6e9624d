"""Benchmark of the relaxation stage on the paper's 21x47 layout (default 8 tasks / 3 AGVs).

Prints, side by side in one run:

* bound evaluation: the numpy block evaluation of *all* scenarios (846,720 for 8/3) vs the
  pure-Python ``scenario_bound`` loop on a sample (scenarios per second, ratio); the sample is also
  checked against the numpy rows;
* the full ``scenario_table`` (keys included) and the moocore front of all bounds;
* enumeration: CP-SAT (``enumerate_all_solutions`` + solution callback, streamed; position model,
  and the MDTSP circuit model on fewer) vs the direct permutations x compositions generator
  (scenarios per second, ratio) on the first N scenarios (``--cpsat-count``; ``--full-cpsat``
  enumerates them all);
* a streaming front that keeps only the running non-dominated set (bounded memory);
* peak RSS (``resource.getrusage``) after each phase.

Usage: ``.venv/bin/python scripts/bench_relaxation.py [--tasks 8 --agvs 3 --seed 1]``.
"""

from __future__ import annotations

import argparse
import itertools
import resource
import sys
import time

import numpy as np

from matec.cli import run_reporting_errors
from matec.commands.arguments import nonnegative_int, parse_checked, positive_int
from matec.layouts import layout_instance, paper_layout
from matec.pareto import nondominated_mask
from matec.relaxation.bounds import scenario_bound
from matec.relaxation.enumerate import (
    count_for,
    enumerate_scenarios,
    iter_bound_blocks,
    scenario_table,
)
from matec.relaxation.vectorised import RelaxationCosts, decode
from matec.relaxation.workload import check_enumerable
from matec.travel import TravelGraph


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far, in MB (Linux reports KB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def numpy_bounds(instance, costs: RelaxationCosts, count: int) -> tuple[np.ndarray, list, float]:
    """All G1..G4 by numpy blocks; also the (perm, composition) of every row for look-ups."""
    out = np.empty((count, 4), dtype=np.float64)
    where = []
    row = 0
    start = time.perf_counter()
    for perms, comp, bounds in iter_bound_blocks(instance, costs=costs):
        g = bounds.objectives()
        out[row : row + len(g)] = g
        where.append((row, perms, comp))
        row += len(g)
    seconds = time.perf_counter() - start
    assert row == count, (row, count)
    return out, where, seconds


def streaming_front(instance, costs: RelaxationCosts) -> tuple[int, int, float]:
    """Front of all bounds keeping only the running front: (rows seen, front size, seconds)."""
    front = np.zeros((0, 4))
    seen = 0
    start = time.perf_counter()
    for _, _, bounds in iter_bound_blocks(instance, costs=costs):
        g = bounds.objectives()
        seen += len(g)
        merged = np.vstack([front, g])
        front = merged[nondominated_mask(merged)]
    return seen, len(front), time.perf_counter() - start


def python_loop(instance, sample: int, seed: int, count: int, where, costs):
    """``scenario_bound`` on ``sample`` random rows; returns (rows, objectives, seconds)."""
    rng = np.random.default_rng(seed)
    rows = np.sort(rng.choice(count, size=min(sample, count), replace=False))
    scenarios = []
    for r in rows:  # decode row -> scenario outside the timed part
        block = next(b for b in reversed(where) if b[0] <= r)
        scenarios.append(decode(costs, block[1][r - block[0]], block[2]))
    travel = TravelGraph(instance)
    travel.matrix(travel.key_cells())  # warm the BFS cache: time the arithmetic, not the BFS
    start = time.perf_counter()
    values = [scenario_bound(instance, s, travel).objectives.as_tuple() for s in scenarios]
    return rows, np.array(values, dtype=float), time.perf_counter() - start


def enumeration_rate(
    instance, method: str, limit: int | None, model: str = "position"
) -> tuple[int, float]:
    """Scenarios streamed by one enumerator in ``limit`` items (None: all) and the seconds."""
    start = time.perf_counter()
    stream = enumerate_scenarios(instance, method=method, cpsat_model=model)
    got = sum(1 for _ in itertools.islice(stream, limit))
    if hasattr(stream, "close"):
        stream.close()
    return got, time.perf_counter() - start


def row(name: str, ours: str, base: str, ratio: str) -> str:
    return f"{name:<34}{ours:>22}{base:>22}{ratio:>10}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=positive_int, default=8)
    parser.add_argument("--agvs", type=positive_int, default=3)
    parser.add_argument("--seed", type=nonnegative_int, default=1, help="task placement seed")
    parser.add_argument(
        "--sample", type=positive_int, default=20_000, help="rows for the Python loop"
    )
    parser.add_argument(
        "--cpsat-count",
        type=positive_int,
        default=100_000,
        help="scenarios to enumerate per enumerator (default 100000)",
    )
    parser.add_argument("--full-cpsat", action="store_true", help="enumerate every scenario")
    parser.add_argument(
        "--circuit-count",
        type=positive_int,
        default=20_000,
        help="scenarios for the (slower) CP-SAT circuit model",
    )
    parser.add_argument(
        "--repeat", type=positive_int, default=3, help="numpy runs (best is reported)"
    )
    args = parse_checked(parser)

    instance = layout_instance(
        paper_layout(),
        name=f"bench-21x47-{args.tasks}t-{args.agvs}a",
        n_tasks=args.tasks,
        n_agvs=args.agvs,
        seed=args.seed,
    )
    check_enumerable(
        instance,
        command="--tasks",
        instead="this benchmark enumerates every scenario; choose fewer tasks or AGVs",
    )
    count = count_for(instance)
    print(
        f"{instance.name}: {instance.grid.width}x{instance.grid.height} grid, "
        f"{args.tasks} tasks, {args.agvs} AGVs, {count:,} scenarios"
    )
    start = time.perf_counter()
    costs = RelaxationCosts.from_instance(instance)
    print(
        f"distance matrix ({args.tasks + args.agvs + len(instance.workstations)} key cells, "
        f"BFS): {time.perf_counter() - start:.3f} s; peak RSS {peak_rss_mb():.0f} MB"
    )

    seen, streamed_front, stream_seconds = streaming_front(instance, costs)
    rss_stream = peak_rss_mb()
    assert seen == count
    best = float("inf")
    for _ in range(args.repeat):
        values, where, seconds = numpy_bounds(instance, costs, count)
        best = min(best, seconds)
    rss_numpy = peak_rss_mb()
    rows, loop_values, loop_seconds = python_loop(
        instance, args.sample, args.seed, count, where, costs
    )
    assert np.array_equal(values[rows], loop_values), "numpy and scenario_bound disagree"
    numpy_rate, loop_rate = count / best, len(rows) / loop_seconds

    start = time.perf_counter()
    mask = nondominated_mask(values)
    front_seconds = time.perf_counter() - start
    start = time.perf_counter()
    table = scenario_table(instance)
    table_seconds = time.perf_counter() - start
    rss_table = peak_rss_mb()
    assert len(table) == count and streamed_front == int(mask.sum())
    del table

    limit = None if args.full_cpsat else min(args.cpsat_count, count)
    cp_n, cp_s = enumeration_rate(instance, "cpsat", limit)
    rss_cpsat = peak_rss_mb()
    dir_n, dir_s = enumeration_rate(instance, "direct", limit)
    circ_limit = min(limit or count, args.circuit_count)
    circ_n, circ_s = enumeration_rate(instance, "cpsat", circ_limit, model="circuit")
    assert cp_n == dir_n and circ_n == circ_limit

    print()
    print(row("", "ours", "baseline", "ratio"))
    print(
        row(
            "bound evaluation [scen/s]",
            f"numpy {numpy_rate:,.0f}",
            f"python loop {loop_rate:,.0f}",
            f"{numpy_rate / loop_rate:.0f}x",
        )
    )
    print(
        row("  time", f"{best:.3f} s (all {count:,})", f"{loop_seconds:.3f} s ({len(rows):,})", "")
    )
    print(row("  all rows by the baseline", f"{best:.3f} s", f"~{count / loop_rate:.1f} s", ""))
    print(
        row(
            "enumeration [scen/s]",
            f"cpsat {cp_n / cp_s:,.0f}",
            f"direct {dir_n / dir_s:,.0f}",
            f"{(cp_n / cp_s) / (dir_n / dir_s):.2f}x",
        )
    )
    print(row("  time", f"{cp_s:.2f} s ({cp_n:,})", f"{dir_s:.2f} s ({dir_n:,})", ""))
    print(
        row(
            "CP-SAT circuit model [scen/s]",
            f"circuit {circ_n / circ_s:,.0f}",
            f"direct {dir_n / dir_s:,.0f}",
            f"{(circ_n / circ_s) / (dir_n / dir_s):.2f}x",
        )
    )
    print(row("  time", f"{circ_s:.2f} s ({circ_n:,})", "", ""))
    print()
    print(
        f"numpy evaluation of all {count:,}: best of {args.repeat} = {best:.3f} s "
        f"(target < 2 s: {'met' if best < 2 else 'NOT met'}); "
        f"{len(rows):,} sampled rows equal scenario_bound exactly"
    )
    print(
        f"scenario_table with keys: {table_seconds:.2f} s; moocore front of all bounds: "
        f"{int(mask.sum()):,} non-dominated rows in {front_seconds:.3f} s"
    )
    print(
        f"streaming front (running front only, nothing stored): {streamed_front} rows from "
        f"{seen:,} in {stream_seconds:.2f} s, peak RSS {rss_stream:.0f} MB"
    )
    result_mb = values.nbytes / 2**20
    print(
        f"peak RSS: {rss_numpy:.0f} MB after numpy evaluation (incl. the {result_mb:.0f} MB "
        f"result array), {rss_table:.0f} MB after the keyed table, {rss_cpsat:.0f} MB after "
        "CP-SAT"
    )


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_relaxation.py"))
