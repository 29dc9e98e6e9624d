"""The G2 route-configuration bound with and without ng-route pricing and subset-row cuts,
side by side.

Per 21x47 set, :func:`matec.bounds.configuration.configuration_bound` for G2 three times with the
same budget and the same start (the average bound, ``ceil(G1 bound / AGVs)`` with the G1 bound of
``docs/data/bounds_bench.csv``, as the bound set starts it): over 2-cycle-free q-routes only
("plain"), with the ng-route bisection after that threshold ("ng"), and with the subset-row
bisection after the ng one ("ng+cuts"; docs/bounds.md; ``--variants`` picks some); the bound,
whether its bisection closed, the limits tried, the columns, the seconds, the load average.
Rows go to a CSV (default ``docs/data/ngroutes_bench.csv``; rows of the same set and budget
(and variants) replace the old ones; written after every set) and a markdown table is printed
(``--from-csv``: only print it).

    nice .venv/bin/python scripts/bench_ngroutes.py [--instances 72t-10a,100t-8a] [--seconds 37]
        [--variants plain,ng,ng+cuts]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from matec.bounds.arcs import ArcCosts
from matec.bounds.configuration import configuration_bound
from matec.cli import run_reporting_errors
from matec.commands.arguments import (
    parse_checked,
    positive_seconds,
    read_result_table,
    refuse_given,
)
from matec.errors import MatecInputError
from matec.paper_sets import load_paper_set, parse_paper_sets

ROOT = Path(__file__).resolve().parents[1]
BOUNDS = ROOT / "docs" / "data" / "bounds_bench.csv"
CSV = ROOT / "docs" / "data" / "ngroutes_bench.csv"
#: the columns of the CSV, in its order
COLUMNS = (
    "set",
    "budget",
    "variant",
    "start",
    "bound",
    "closed",
    "limits",
    "columns",
    "seconds",
    "load",
)


VARIANTS = ("plain", "ng", "ng+cuts")


def bench_set(
    name: str, seconds: float, g1_bounds: dict[str, float], variants: Sequence[str] = VARIANTS
) -> list[dict]:
    """The variants' rows of one set."""
    instance = load_paper_set(ROOT, name)
    arcs = ArcCosts.from_instance(instance)
    lower = math.ceil(g1_bounds[name] / len(instance.agvs) - 1e-9)
    rows = []
    for variant in variants:
        found = configuration_bound(
            arcs,
            1.0,
            0.0,
            lower=lower,
            seconds=seconds,
            ng_routes=variant != "plain",
            subset_rows=variant == "ng+cuts",
        )
        rows.append(
            {
                "set": name,
                "budget": seconds,
                "variant": variant,
                "start": lower,
                "bound": found.value,
                "closed": found.proven_optimal,
                "limits": found.steps,
                "columns": found.columns,
                "seconds": round(found.seconds, 1),
                "load": round(os.getloadavg()[0], 1),
            }
        )
        print(rows[-1], file=sys.stderr, flush=True)
    return rows


def markdown(frame: pd.DataFrame) -> str:
    """Per set: each variant's bound, closure and seconds (- where a row predates the variant),
    and the load."""
    variants = VARIANTS
    head = " | ".join(f"{v} bound | closed | s" for v in variants)
    lines = [
        f"| set | budget (s) | start | {head} | load |",
        "|---|---|---|" + "---|---|---|" * len(variants) + "---|",
    ]
    for (name, budget), rows in frame.groupby(["set", "budget"], sort=False):
        cells, loads = [], []
        for variant in variants:
            row = rows[rows["variant"] == variant]
            if row.empty:
                cells.append("- | - | -")
                continue
            r = row.iloc[0]
            cells.append(f"{r.bound:g} | {'yes' if r.closed else 'no'} | {r.seconds:g}")
            loads.append(f"{r.load:g}")
        start = rows.iloc[0].start
        lines.append(
            f"| {name} | {budget:g} | {start:g} | {' | '.join(cells)} | {'-'.join(loads)} |"
        )
    return "\n".join(lines)


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--instances", default="72t-10a,100t-8a", help="comma-separated sets, e.g. 72t-10a"
    )
    parser.add_argument(
        "--seconds",
        type=positive_seconds,
        default=37.0,
        help="budget of each bound (default 37: about what the bound set leaves G2 on 72t-10a)",
    )
    parser.add_argument(
        "--variants",
        default=",".join(VARIANTS),
        help=f"comma-separated variants among {', '.join(VARIANTS)} (default all)",
    )
    parser.add_argument("--csv", type=Path, default=CSV, help="the CSV to update")
    parser.add_argument("--from-csv", action="store_true", help="only print the CSV's table")
    args = parse_checked(parser, files=("--csv",))
    # the CSV this run updates, read before any work: a file that is no table of this script
    # is one line now, not a traceback after every set was computed
    old = read_result_table(args.csv, "--csv", COLUMNS) if args.csv.exists() else None
    if args.from_csv:  # the options of a run would be ignored
        run_options = ("--instances", "--seconds", "--variants")
        refuse_given(parser, args, run_options, "is an option of a run, not of --from-csv")
    else:
        names = parse_paper_sets(args.instances)
        variants = [v.strip() for v in args.variants.split(",") if v.strip()]
        unknown = [v for v in variants if v not in VARIANTS]
        if unknown or not variants:
            raise MatecInputError(
                "--variants",
                f"unknown {', '.join(unknown) or '(none given)'} (choose among "
                f"{', '.join(VARIANTS)})",
            )
        known = read_result_table(BOUNDS, "--csv", ["set", "objective", "bound"])
        g1 = known[known["objective"] == "G1"].set_index("set")["bound"].to_dict()
        rows: list[dict] = []
        for name in names:
            rows += bench_set(name, args.seconds, g1, variants)
            new = pd.DataFrame(rows, columns=list(COLUMNS))
            if old is not None:
                same = (
                    old["set"].isin(new["set"])
                    & (old["budget"] == args.seconds)
                    & old["variant"].isin(variants)
                )
                new = pd.concat([old[~same], new], ignore_index=True)
            args.csv.parent.mkdir(parents=True, exist_ok=True)
            new.to_csv(args.csv, index=False)  # after every set: Ctrl-C keeps the sets done
    print(markdown(read_result_table(args.csv, "--csv", COLUMNS)))


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_ngroutes.py"))
