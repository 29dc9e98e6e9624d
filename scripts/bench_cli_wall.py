"""One ``matec`` command line from the shell, an older source tree against this one, in one run.

Issue #16's target is the wall-clock time of a command as a user types it: start-up, imports,
the solve, the output. This benchmark runs the command in a fresh interpreter per run, once with
``--before`` first on the import path (a git commit of this repository, exported with
``git archive`` into a temporary folder, or a path to a source tree) and once with this tree,
alternating which goes first, ``--repeat`` times. Per run it prints the wall seconds, the CPU
seconds of the child (user + system: a busy machine disturbs them less), the command's own
``total_seconds`` and ``solve_seconds`` (HiGHS), the objectives and the 1-minute load average;
then per tree the medians and the ratios after / before. It exits non-zero when the two trees
print different objectives (``matec solve``: front points and distinct vectors) or a status
other than optimal (``matec solve``: other than an exact front).

The default command is the hardest lexicographic reference scenario (issue #16: "< 5 s"):

    .venv/bin/python scripts/bench_cli_wall.py --before f56cfe5 --repeat 3
    .venv/bin/python scripts/bench_cli_wall.py --before f56cfe5 -- solve instances/x.json
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import runpy
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from matec.cli import run_reporting_errors
from matec.commands.arguments import parse_checked, positive_int, source_tree

ROOT = Path(__file__).resolve().parents[1]
#: what a proven run prints as its status: `matec milp`'s status, `matec solve`'s exact front
PROVEN = ("optimal", "exact")
HARDEST = [
    "milp",
    str(ROOT / "instances" / "paper-10x10-5t-3a.json"),
    "--scenario",
    "A1:K2,K3|A2:K1|A3:K5,K4",
]


def run_once(tree: Path, command: list[str]) -> dict:
    """One run of ``matec command`` with ``tree/src`` first on the import path, in the current
    folder (relative paths of the command mean what they mean to the user who typed it)."""
    env = {**os.environ, "PYTHONPATH": str(tree.resolve() / "src")}
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "matec.cli", *command],
        env=env,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = done.stdout

    def field(name: str) -> float | None:
        found = re.search(rf"{name}=([0-9.]+)", out)
        return float(found.group(1)) if found else None

    status, objectives = outcome(out, done.returncode)
    return {
        "wall": wall,
        "cpu": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
        "total": field("total_seconds"),
        "highs": field("solve_seconds"),
        "status": status,
        "objectives": objectives,
        "load": load,
    }


def outcome(out: str, returncode: int) -> tuple[str, str]:
    """The status and the objectives a run printed: ``matec milp``'s ``status`` and
    ``objectives`` lines, or ``matec solve``'s "the front is exact" and its front's sizes (the
    exit code where neither is printed)."""
    status = re.search(r"^status\s+(\S+)", out, re.MULTILINE) or re.search(
        r"the front is (exact)", out
    )
    objectives = re.search(r"^objectives\s+(.+)$", out, re.MULTILINE) or re.search(
        r"(\|P_final\| \(front points\)\s+\d+).*?(distinct front vectors\s+\d+)",
        out,
        re.DOTALL,
    )
    return (
        status.group(1) if status else f"exit {returncode}",
        " ".join(" ".join(objectives.groups()).split()) if objectives else "",
    )


def median(rows: list[dict], key: str) -> float:
    """The median of ``key`` over the rows that have it (nan when none has)."""
    values = [r[key] for r in rows if r[key] is not None]
    return statistics.median(values) if values else float("nan")


def ratio(after: float, before: float) -> float:
    """``after / before``; nan when ``before`` is 0 (a command that printed 0.000 s)."""
    return after / before if before else float("nan")


def main(argv: list[str] | None = None) -> int:
    """Run both trees alternately, print every run and the medians with their ratios."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", required=True, help="a commit, or an older source tree")
    parser.add_argument("--after", type=Path, default=ROOT, help="the newer source tree")
    parser.add_argument("--repeat", type=positive_int, default=3, help="runs of each tree")
    parser.add_argument("command", nargs="*", help="the matec arguments (after --)")
    args = parse_checked(parser, argv)
    after = source_tree(args.after, "--after")
    command = args.command or HARDEST
    rows: dict[str, list[dict]] = {"before": [], "after": []}
    with tempfile.TemporaryDirectory(prefix="matec-before-") as tmp:
        planner_bench = runpy.run_path(str(Path(__file__).with_name("bench_planner_speed.py")))
        trees = {"before": planner_bench["before_tree"](args.before, Path(tmp)), "after": after}
        print(f"matec {' '.join(command)}")
        for i in range(args.repeat):
            for name in ("before", "after") if i % 2 == 0 else ("after", "before"):
                row = run_once(trees[name], command)
                rows[name].append(row)
                total, highs = row["total"] or float("nan"), row["highs"] or float("nan")
                print(
                    f"{name:6s} wall {row['wall']:6.2f}  cpu {row['cpu']:6.2f}  total "
                    f"{total:6.2f}  highs {highs:5.2f}  load {row['load']:4.1f}  "
                    f"{row['status']}  {row['objectives']}"
                )
    print(f"\nmedians over {args.repeat} runs each (after / before):")
    for key in ("wall", "cpu", "total", "highs"):
        b, a = median(rows["before"], key), median(rows["after"], key)
        print(f"  {key:5s} before {b:6.2f}  after {a:6.2f}  ratio {ratio(a, b):5.2f}")
    loads = [r["load"] for runs in rows.values() for r in runs]
    print(f"  load {min(loads):.1f} .. {max(loads):.1f}")
    results = {(r["status"], r["objectives"]) for runs in rows.values() for r in runs}
    same = len(results) == 1 and next(iter(results))[0] in PROVEN
    print("the same proven result in every run" if same else f"DIFFERENT results: {results}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_cli_wall.py"))
