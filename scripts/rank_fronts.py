"""Rank every scenario of an instance by how hard its exact front is likely to be (cheaply).

The predictor of a scenario is the start schedule's relative distance to the relaxation,
``sum_n (start_n - bound_n) / bound_n`` over G1..G4: ``start`` the improved planning schedule
every front starts from (:func:`matec.milp.deadlines.quick_start`), ``bound`` the capacity
relaxation (:class:`matec.milp.horizon.HorizonBounds`). When it is 0 the start attains the bound
in every objective: it is the ideal point, the front is that one point and the first zone proves
it. The larger it is, the more zones the front search has to solve and the more room the
certificate has to ask for widened models. A heuristic ranking only (nothing here is a bound).

Writes one row per scenario (key, bound and start G1..G4, predictor, seconds) to ``--out``,
hardest first, and checks the ranking against a front sweep's measured rows (``--sweep-csv``,
variant ``base``): the Spearman correlation of the predictor with the wall time and, per
predictor class, how many measured fronts are over the sweep's target or unproven.

Usage: ``python scripts/rank_fronts.py [--out docs/data/front_rank.csv]
[--sweep-csv docs/data/front_sweep.csv]`` (``--check-only``: only the check, from ``--out``)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from matec.cli import run_reporting_errors
from matec.commands.arguments import parse_checked, read_result_table
from matec.errors import MatecInputError
from matec.instance import Instance, load_instance
from matec.milp import horizon as hz
from matec.milp.deadlines import DeadlineSearch, quick_start
from matec.milp.formulation import SolverSettings
from matec.objectives import OBJECTIVE_NAMES
from matec.relaxation.enumerate import enumerate_scenarios
from matec.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
RANK_CSV = ROOT / "docs" / "data" / "front_rank.csv"
SWEEP_CSV = ROOT / "docs" / "data" / "front_sweep.csv"
REFERENCE = ROOT / "instances" / "paper-10x10-5t-3a.json"
#: the sweep's target (seconds); kept equal to ``bench_milp_tuning.SWEEP_TARGET``
TARGET = 20.0
#: predictor classes of the check (upper edges)
CLASSES = (0.0, 0.02, 0.05, float("inf"))


def scenario_row(instance: Instance, scenario: Scenario) -> dict:
    """The bound, the start and the predictor of one scenario (no start: predictor inf)."""
    started = time.perf_counter()
    hb = hz.HorizonBounds.of(instance, scenario)
    search = DeadlineSearch(instance, scenario, "staged", SolverSettings(), hb)
    quick_start(search)
    bound = hb.objectives.as_dict()
    row: dict = {"scenario": scenario.key}
    row.update({f"bound_{n}": bound[n] for n in OBJECTIVE_NAMES})
    if search.start is None:
        row.update({f"start_{n}": None for n in OBJECTIVE_NAMES})
        row["predictor"] = float("inf")
    else:
        start = search.start.values().as_dict()
        row.update({f"start_{n}": start[n] for n in OBJECTIVE_NAMES})
        row["predictor"] = sum(
            (start[n] - bound[n]) / max(1.0, abs(bound[n])) for n in OBJECTIVE_NAMES
        )
    row["seconds"] = round(time.perf_counter() - started, 3)
    return row


def rank_table(instance: Instance) -> pd.DataFrame:
    """Every scenario of the instance with its predictor, hardest first (ties by key)."""
    rows = [
        scenario_row(instance, s)
        for s in tqdm(list(enumerate_scenarios(instance, method="direct")), desc="scenarios")
    ]
    table = pd.DataFrame(rows)
    return table.sort_values(["predictor", "scenario"], ascending=[False, True], kind="stable")


def check_ranking(rank: pd.DataFrame, sweep: pd.DataFrame) -> str:
    """The predictor against the measured fronts (variant ``base``), as Markdown."""
    base = (
        sweep[sweep.variant == "base"]
        .groupby("scenario", as_index=False)
        .agg(wall=("wall", "median"), status=("status", "first"))
    )
    both = rank.merge(base, on="scenario")
    hard = (both.wall > TARGET) | (both.status != "optimal")
    rho = both.predictor.corr(np.log(both.wall), method="spearman")
    lines = [
        f"{len(both)} measured fronts; Spearman correlation of the predictor with the wall "
        f"time {rho:.2f}.",
        "",
        f"| predictor | scenarios | measured | over {TARGET:g} s or unproven | max s |",
        "|---|---|---|---|---|",
    ]
    low = -float("inf")
    for high in CLASSES:
        label = "0" if high == 0.0 else f"({low:g}, {high:g}]"
        in_rank = (rank.predictor > low) & (rank.predictor <= high)
        in_both = (both.predictor > low) & (both.predictor <= high)
        walls = both.wall[in_both]
        worst = f"{walls.max():.1f}" if len(walls) else "-"
        lines.append(
            f"| {label} | {int(in_rank.sum())} | {int(in_both.sum())} | "
            f"{int((hard & in_both).sum())} | {worst} |"
        )
        low = high
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--instance", help="the instance ranked (default the reference case; not with --check-only)"
    )
    parser.add_argument("--out", default=str(RANK_CSV))
    parser.add_argument(
        "--sweep-csv",
        help=f"the measured fronts checked against (default {SWEEP_CSV.relative_to(ROOT)}, "
        "skipped when absent)",
    )
    parser.add_argument("--check-only", action="store_true", help="only the check, from --out")
    args = parse_checked(parser, files=("--out",))
    if args.check_only and args.instance is not None:
        raise MatecInputError("--instance", "is read only without --check-only (it ranks anew)")
    # read before the ranking: a --sweep-csv given but missing was skipped without a word
    sweep_csv = args.sweep_csv or (SWEEP_CSV if SWEEP_CSV.exists() else None)
    columns = ("scenario", "variant", "wall", "status")
    sweep = None if sweep_csv is None else read_result_table(sweep_csv, "--sweep-csv", columns)
    if args.check_only:
        rank = read_result_table(args.out, "--out", ("scenario", "predictor"))
    else:
        rank = rank_table(load_instance(args.instance or REFERENCE))
        rank.to_csv(args.out, index=False)
    if sweep is not None:
        print(check_ranking(rank, sweep))
    print(f"rows: {args.out}")


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="rank_fronts.py"))
