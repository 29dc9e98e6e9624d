"""The conflict-based search's speed: fixed searches, an older source tree against this one.

Each search runs to a fixed node budget (or to its proof), so both trees do the same work when
they compute the same thing: this benchmark prints per search the nodes, the status, the bound
and the CPU seconds of the searching thread (a busy machine disturbs them less than wall time),
per tree, and the ratio this / before; then the total. It exits non-zero when the two trees
differ in any search's status, bound or nodes (a speed-up must not change the search).

Each tree runs in its own interpreter (``--before``: a git commit of this repository, exported
with ``git archive`` into a temporary folder, or a path to a source tree), alternating which
goes first, ``--repeat`` times (the least CPU seconds per search are kept); ``--out`` writes
the printed table as a CSV too (with a last row ``total``):

    .venv/bin/python scripts/bench_cbs_speed.py --before c7ca3ea --repeat 2 --out speed.csv
"""

from __future__ import annotations

import argparse
import json
import os
import runpy
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd

from matec.cli import run_reporting_errors
from matec.commands.arguments import output_path, parse_checked, positive_int

ROOT = Path(__file__).resolve().parents[1]
INSTANCE = ROOT / "instances" / "paper-10x10-5t-3a.json"
#: (scenario, search options): the G1 and (G1, G3) searches of the slow lexicographic scenarios
#: and capped (G1, G3) searches of a front's zones (``G2 <= finish_by``)
SEARCHES: list[tuple[str, dict]] = [
    ("A1:K1,K3|A2:K5|A3:K2,K4", {"max_nodes": 400}),
    ("A1:K1,K3|A2:K5|A3:K2,K4", {"max_nodes": 300, "with_g3": True}),
    ("A1:K4,K3|A2:K2,K5|A3:K1", {"max_nodes": 400}),
    ("A1:K5,K2|A2:K4|A3:K3,K1", {"max_nodes": 100, "with_g3": True}),
    ("A1:K3,K2|A2:K4,K1|A3:K5", {"max_nodes": 800, "with_g3": True, "finish_by": 89}),
    ("A1:K3,K2|A2:K4,K1|A3:K5", {"max_nodes": 800, "with_g3": True, "finish_by": 86}),
]


def run_searches() -> list[dict]:
    """Every search of :data:`SEARCHES` with the ``matec`` first on the import path (the
    child's work): nodes, status, bound, CPU seconds of this thread."""
    import time

    from matec.instance import load_instance
    from matec.scenario import Scenario
    from matec.search.cbs import cbs_scenario, forget_searches

    instance = load_instance(INSTANCE)
    rows = []
    for key, options in SEARCHES:
        forget_searches()  # every search starts without the automata and results of another
        scenario = Scenario.from_key(instance, key)
        started = time.thread_time()
        found = cbs_scenario(instance, scenario, **options)
        rows.append(
            {
                "search": f"{key} {options}",
                "status": str(found.status),
                "bound": found.bound_g1,
                "nodes": found.nodes,
                "cpu_s": time.thread_time() - started,
            }
        )
    return rows


def run_tree(tree: Path) -> list[dict]:
    """:func:`run_searches` in a fresh interpreter with ``tree/src`` first on the import path."""
    env = {**os.environ, "PYTHONPATH": str(tree.resolve() / "src")}
    done = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), "--child"],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise RuntimeError(f"the searches of {tree} failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def compare(runs: dict[str, list[list[dict]]]) -> tuple[pd.DataFrame, list[str]]:
    """Per search the least CPU seconds of each tree and the ratio; the searches whose status,
    bound or nodes differ between the trees (or between runs of one tree)."""
    table = []
    differ = []
    for i, (key, options) in enumerate(SEARCHES):
        outcomes = {
            tree: {(r[i]["status"], r[i]["bound"], r[i]["nodes"]) for r in rows}
            for tree, rows in runs.items()
        }
        if len(set().union(*outcomes.values())) != 1:
            differ.append(f"{key} {options}: {outcomes}")
        row = {"search": f"{key} {options}"}
        first = runs["before"][0][i]
        row |= {"status": first["status"], "bound": first["bound"], "nodes": first["nodes"]}
        for tree, rows in runs.items():
            row[f"{tree}_cpu_s"] = round(min(r[i]["cpu_s"] for r in rows), 3)
        row["ratio"] = round(row["this_cpu_s"] / max(row["before_cpu_s"], 1e-9), 3)
        table.append(row)
    return pd.DataFrame(table), differ


def main(argv: list[str] | None = None) -> int:
    """Run both trees alternately; print per search both trees' CPU seconds and the ratio."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", help="a commit, or an older source tree (required)")
    parser.add_argument("--repeat", type=positive_int, default=1, help="runs of each tree")
    parser.add_argument("--out", type=output_path, help="also write the table to this CSV")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parse_checked(parser, argv, files=("--out",))
    if args.child:
        print(json.dumps(run_searches()))
        return 0
    if args.before is None:
        parser.error("--before is required (a commit, or an older source tree)")
    with tempfile.TemporaryDirectory(prefix="matec-before-") as tmp:
        planner_bench = runpy.run_path(str(Path(__file__).with_name("bench_planner_speed.py")))
        before = planner_bench["before_tree"](args.before, Path(tmp))
        runs: dict[str, list[list[dict]]] = {"before": [], "this": []}
        for r in range(args.repeat):
            order = [("before", before), ("this", ROOT)]
            for name, tree in order if r % 2 == 0 else order[::-1]:
                print(f"run {r + 1}/{args.repeat}: {name}", file=sys.stderr, flush=True)
                runs[name].append(run_tree(tree))
    table, differ = compare(runs)
    with pd.option_context("display.width", 200, "display.max_colwidth", 90):
        print(table.to_string(index=False))
    total_before, total_this = table["before_cpu_s"].sum(), table["this_cpu_s"].sum()
    print(
        f"total CPU s: before {total_before:.2f}, this {total_this:.2f}, "
        f"ratio {total_this / max(total_before, 1e-9):.3f}"
    )
    if args.out is not None:
        total = {"search": "total", "before_cpu_s": total_before, "this_cpu_s": total_this}
        total["ratio"] = round(total_this / max(total_before, 1e-9), 3)
        pd.concat([table, pd.DataFrame([total])]).to_csv(args.out, index=False)
    for line in differ:
        print(f"DIFFERENT: {line}", file=sys.stderr)
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_cbs_speed.py"))
