"""The planner evaluation (plan + validate), an older source tree against this one, in one run.

The evaluation NSGA-II and ALNS call per scenario (:class:`matec.assign.evaluators.
PlannerEvaluator`: :func:`matec.heuristics.planner.plan`, then
:func:`matec.validator.validate_schedule`) is timed on the same seeded random scenarios in two
source trees: ``--before`` (a git commit of this repository, exported with ``git archive`` into a
temporary folder, or a path to a source tree) and this tree. Each round runs the workload once
per tree in a fresh interpreter whose ``PYTHONPATH`` is that tree's ``src``, the order
alternating between rounds; the first scenario of each run is planned once untimed (distance maps
are built on first use). It prints, per instance, the median seconds per evaluation of each tree
(plan, validate, both; wall clock, and CPU seconds of the process, which a busy machine disturbs
less) with the ratios before / after and the machine's 1-minute load average before and after
the instance, and exits non-zero unless both trees write byte-identical schedule JSON, the same
validator verdicts and the same planner statistics for every scenario.

The default ``--before`` is the original planner: 47e7055, the last commit before the first
speed-up (e71cbc7); tests/data/planner_golden.json holds fingerprints of its schedules.

    .venv/bin/python scripts/bench_planner_speed.py                  # 100t/10a and 36t/5a
    .venv/bin/python scripts/bench_planner_speed.py --scenarios 4 --rounds 1   # quick look
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

import pandas as pd

from matec.cli import run_reporting_errors
from matec.commands.arguments import nonnegative_int, parse_checked, positive_int, source_tree
from matec.errors import MatecInputError

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "47e7055"  # the original planner and validator, before every speed-up
CASES = ["paper-21x47-100t-10a", "paper-21x47-36t-5a"]

WORKLOAD = r"""
import hashlib, json, sys, time
import numpy as np
from matec.assign.chromosome import random_sequences
from matec.heuristics.planner import plan
from matec.instance import load_instance
from matec.scenario import Scenario
from matec.schedule import schedule_to_dict
try:
    from matec.validator import validate_schedule
except ImportError:  # a tree from before the validator had its own module
    from matec.schedule import validate_schedule

instance = load_instance(sys.argv[1])
n, seed = int(sys.argv[2]), int(sys.argv[3])
rng = np.random.default_rng(seed)
ids = [k.id for k in instance.tasks]
scenarios = [Scenario.round_robin(instance)] + [
    Scenario.from_lists(instance, random_sequences(ids, len(instance.agvs), 1, rng))
    for _ in range(n - 1)]
plan(instance, scenarios[0])
out = {"plan": 0.0, "validate": 0.0, "plan_cpu": 0.0, "validate_cpu": 0.0, "runs": []}
for scenario in scenarios:
    start, cpu = time.perf_counter(), time.process_time()
    result = plan(instance, scenario)
    out["plan"] += time.perf_counter() - start
    out["plan_cpu"] += time.process_time() - cpu
    if result.schedule is None:
        out["runs"].append([scenario.key, result.message, None, None, result.stats])
        continue
    start, cpu = time.perf_counter(), time.process_time()
    report = validate_schedule(result.schedule, instance)
    out["validate"] += time.perf_counter() - start
    out["validate_cpu"] += time.process_time() - cpu
    text = json.dumps(schedule_to_dict(result.schedule), sort_keys=True)
    verdict = [report.ok, [str(v) for v in report.violations], report.objectives.as_tuple()]
    out["runs"].append([scenario.key, result.message, hashlib.sha256(text.encode()).hexdigest(),
                        verdict, result.stats])
print(json.dumps(out))
"""


def export_commit(commit: str, into: Path) -> Path:
    """``src/`` of ``commit`` of this repository, unpacked under ``into``; returns the tree."""
    done = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "src"], capture_output=True)
    if done.returncode:  # neither a source tree nor a commit: say what git said, no traceback
        said = done.stderr.decode(errors="replace").strip().splitlines()
        raise MatecInputError(
            "--before",
            f"{commit!r} is neither a source tree (no src/matec) nor a commit of this repository"
            + (f" (git: {said[-1]})" if said else ""),
        )
    archive = done.stdout
    with tarfile.open(fileobj=BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")
    return into


def before_tree(before: str, into: Path) -> Path:
    """``--before`` as a source tree: the path itself when it is one, else the commit's ``src/``
    unpacked under ``into`` (:func:`export_commit`)."""
    path = Path(before)
    return path if (path / "src" / "matec").is_dir() else export_commit(before, into)


def run_tree(tree: Path, instance: Path, n: int, seed: int) -> dict:
    """One run of the workload with ``tree/src`` first on the import path."""
    env = {**os.environ, "PYTHONPATH": str(tree.resolve() / "src")}
    done = subprocess.run(
        [sys.executable, "-c", WORKLOAD, str(instance), str(n), str(seed)],
        env=env,
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        sys.exit(f"the workload failed in {tree}:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def bench_case(name: str, trees: dict[str, Path], args: argparse.Namespace) -> tuple[dict, bool]:
    """Median seconds per evaluation in each tree; True when both wrote the same schedules."""
    instance = ROOT / "instances" / f"{name}.json"
    load = os.getloadavg()[0]
    runs: dict[str, list[dict]] = {side: [] for side in trees}
    for r in range(args.rounds):
        order = list(trees) if r % 2 == 0 else list(reversed(trees))
        for side in order:
            runs[side].append(run_tree(trees[side], instance, args.scenarios, args.seed))
            last = runs[side][-1]
            print(
                f"{name} round {r + 1}/{args.rounds} {side}: plan {last['plan']:.2f} s, "
                f"validate {last['validate']:.2f} s",
                file=sys.stderr,
            )
    row: dict = {"case": name, "scenarios": args.scenarios, "load_before": load}
    for side in trees:
        for part in ("plan", "validate"):
            row[f"{side}_{part}_s"] = (
                statistics.median(run[part] for run in runs[side]) / args.scenarios
            )
        row[f"{side}_eval_s"] = (
            statistics.median(run["plan"] + run["validate"] for run in runs[side]) / args.scenarios
        )
        row[f"{side}_eval_cpu_s"] = (
            statistics.median(run["plan_cpu"] + run["validate_cpu"] for run in runs[side])
            / args.scenarios
        )
    for part in ("plan", "validate", "eval", "eval_cpu"):
        row[f"{part} before/after"] = row[f"before_{part}_s"] / row[f"after_{part}_s"]
    row["load_after"] = os.getloadavg()[0]
    same = all(run["runs"] == runs["before"][0]["runs"] for side in trees for run in runs[side])
    row["same_schedules"] = same
    row["planned"] = sum(1 for run in runs["after"][0]["runs"] if run[2] is not None)
    digest = hashlib.sha256(json.dumps(runs["after"][0]["runs"]).encode()).hexdigest()[:12]
    row["fingerprint"] = digest
    return row, same


def markdown(table: pd.DataFrame) -> str:
    """The table as docs/heuristics.md shows it: ms per evaluation, ratios, load."""
    lines = [
        "| instance | scenarios | before ms (plan + validate) | after ms | before / after "
        "(wall) | before / after (CPU) | plan | validate | load 1 min |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in table.to_dict("records"):
        lines.append(
            f"| {row['case']} | {row['scenarios']} | {1000 * row['before_eval_s']:.1f} | "
            f"{1000 * row['after_eval_s']:.1f} | **{row['eval before/after']:.2f}** | "
            f"{row['eval_cpu before/after']:.2f} | {row['plan before/after']:.2f} | "
            f"{row['validate before/after']:.2f} | "
            f"{row['load_before']:.1f} -> {row['load_after']:.1f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Parse the arguments, run both trees per instance, print and write the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--before",
        default=BASELINE,
        help="a commit of this repository, or a path to an older source tree",
    )
    parser.add_argument("--after", type=Path, default=ROOT, help="the newer source tree")
    parser.add_argument("--cases", nargs="*", default=CASES, help="instance names (instances/)")
    parser.add_argument(
        "--scenarios",
        type=positive_int,
        default=12,
        help="scenarios per instance (round robin + seeded random ones)",
    )
    parser.add_argument("--seed", type=nonnegative_int, default=2026)
    parser.add_argument("--rounds", type=positive_int, default=3)
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "out" / "bench_planner_speed",
        help="folder for planner_speed.csv",
    )
    args = parse_checked(parser, argv, folders=("--out",))
    if args.scenarios < 1 or args.rounds < 1:
        parser.error("--scenarios and --rounds must be at least 1")
    after = source_tree(args.after, "--after")
    with tempfile.TemporaryDirectory(prefix="matec-before-") as tmp:
        trees = {"before": before_tree(args.before, Path(tmp)), "after": after}
        rows, all_same = [], True
        for name in args.cases:
            row, same = bench_case(name, trees, args)
            rows.append(row)
            all_same &= same
    table = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "planner_speed.csv", index=False)
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(table.round(4).to_string(index=False))
    print(f"identical schedules, verdicts and planner statistics in both trees: {all_same}")
    print(markdown(table))
    print(f"written to {args.out}")
    if not all_same:
        sys.exit(1)


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_planner_speed.py"))
