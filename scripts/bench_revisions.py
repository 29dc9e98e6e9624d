"""Two source trees of matec side by side on one workload: did a change make anything slower?

Usage::

    git worktree add /tmp/before <commit>
    python scripts/bench_revisions.py --before /tmp/before --after . [--n 12] [--rounds 3]

The workload is the same in both trees and uses only the stable public functions: the
lexicographic MILP solve of ``--n`` seeded scenarios of the reference case
(``matec.milp.solve.solve_scenario``, default settings) and the planner on the same scenarios
(``matec.heuristics.planner.plan``). Each round runs the workload once per tree, in a fresh
interpreter whose ``PYTHONPATH`` is that tree's ``src`` (the order alternates between rounds, so
a machine that gets busier does not favour one side). It prints, per part, the median over rounds
of each tree's total seconds and the ratio before / after (> 1: the change is faster), and checks
that both trees find the same optima.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

import pandas as pd

from matec.cli import run_reporting_errors
from matec.commands.arguments import (
    nonnegative_int,
    parse_checked,
    positive_int,
    sample_indices,
    source_tree,
)
from matec.errors import MatecError
from matec.instance import load_instance
from matec.relaxation.enumerate import count_for

ROOT = Path(__file__).resolve().parents[1]

WORKLOAD = r"""
import json, sys, time
import numpy as np
from matec.instance import load_instance
from matec.relaxation.enumerate import enumerate_scenarios
from matec.milp.solve import solve_scenario
from matec.heuristics.planner import plan

instance = load_instance(sys.argv[1])
n, seed = int(sys.argv[2]), int(sys.argv[3])
scenarios = list(enumerate_scenarios(instance, method="direct"))
picked = np.random.default_rng(seed).choice(len(scenarios), size=n, replace=False)
chosen = [scenarios[int(i)] for i in sorted(picked)]
out = {"milp": 0.0, "plan": 0.0, "optima": []}
for scenario in chosen:
    start = time.perf_counter()
    result = solve_scenario(instance, scenario)
    out["milp"] += time.perf_counter() - start
    values = result.objectives.as_tuple() if result.objectives is not None else None
    out["optima"].append([scenario.key, result.status, values])
    start = time.perf_counter()
    plan(instance, scenario)
    out["plan"] += time.perf_counter() - start
print(json.dumps(out))
"""


def run_tree(tree: Path, instance: Path, n: int, seed: int) -> dict:
    """One run of the workload with ``tree/src`` first on the import path."""
    env = {**os.environ, "PYTHONPATH": str(tree.resolve() / "src")}
    done = subprocess.run(
        [sys.executable, "-c", WORKLOAD, str(instance), str(n), str(seed)],
        env=env,
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:  # was a CalledProcessError traceback
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        raise MatecError(f"the workload failed in the tree {tree}: {last}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    """Parse the arguments, run the rounds, print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", type=Path, required=True, help="the older source tree")
    parser.add_argument("--after", type=Path, default=ROOT, help="the newer source tree")
    parser.add_argument(
        "--instance", type=Path, default=ROOT / "instances" / "paper-10x10-5t-3a.json"
    )
    parser.add_argument("--n", type=positive_int, default=12, help="scenarios in the workload")
    parser.add_argument("--seed", type=nonnegative_int, default=7)
    parser.add_argument("--rounds", type=positive_int, default=3)
    args = parse_checked(parser, argv)
    trees = {
        "before": source_tree(args.before, "--before"),
        "after": source_tree(args.after, "--after"),
    }
    instance = load_instance(args.instance)  # a bad file or --n: one line before any run
    sample_indices(count_for(instance), args.n, args.seed)
    runs: dict[str, list[dict]] = {"before": [], "after": []}
    for r in range(args.rounds):
        order = ("before", "after") if r % 2 == 0 else ("after", "before")
        for side in order:
            runs[side].append(run_tree(trees[side], args.instance, args.n, args.seed))
            print(
                f"round {r + 1}/{args.rounds} {side}: milp {runs[side][-1]['milp']:.2f} s, "
                f"plan {runs[side][-1]['plan']:.2f} s",
                file=sys.stderr,
            )
    rows = []
    for part in ("milp", "plan"):
        before = statistics.median(run[part] for run in runs["before"])
        after = statistics.median(run[part] for run in runs["after"])
        rows.append(
            {
                "part": part,
                "before_s": round(before, 3),
                "after_s": round(after, 3),
                "before/after": round(before / after, 2) if after else float("nan"),
            }
        )
    print(pd.DataFrame(rows).to_string(index=False))
    same = runs["before"][0]["optima"] == runs["after"][0]["optima"]
    print(f"same statuses and optima on all {args.n} scenarios: {same}")
    if not same:
        sys.exit(1)


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_revisions.py"))
