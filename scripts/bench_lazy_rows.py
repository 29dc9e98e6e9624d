"""Lazy conflict rows for the staged G1 level, against the full model, in one run.

The lazy variant solves the MILP with the flow rows only, adds the vertex / swap rows its solution
violates and re-solves until none is violated (exact at the end; each round's value is a valid
lower bound). The full variant solves the model with every row once. Both on highspy directly,
at the deadlines the horizon search starts from (the planning schedule's containment), with the
planning schedule as the MIP start. Prints per round the seconds, value and rows added.

Usage: ``python scripts/bench_lazy_rows.py [--key A1:K2,K3|A2:K1|A3:K5,K4] [--max-rounds 8]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from matec.cli import run_reporting_errors
from matec.commands.arguments import parse_checked, positive_int, positive_seconds
from matec.instance import load_instance
from matec.milp import horizon as hz
from matec.milp import staged
from matec.milp.deadlines import DeadlineSearch, initial_deadlines, quick_start
from matec.milp.formulation import LinearModel, SolverSettings
from matec.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]


def base_model(lm: LinearModel, n_flow: int, limit: float) -> Any:
    """A highspy model of the G1 objective over the flow rows only."""
    import highspy

    n = lm.n_cols
    cost = np.zeros(n)
    for cols, vals in lm.finish.values():
        cost[cols] += vals
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("presolve", "off")
    h.setOptionValue("time_limit", limit)
    h.addVars(n, np.zeros(n), np.ones(n))
    h.changeColsCost(n, np.arange(n, dtype=np.int32), cost)
    h.changeColsIntegrality(
        n, np.arange(n, dtype=np.int32), np.array([highspy.HighsVarType.kInteger] * n)
    )
    for r in range(n_flow):
        s, e = lm.row_start[r], lm.row_start[r + 1]
        h.addRow(lm.row_lower[r], lm.row_upper[r], e - s, lm.row_index[s:e], lm.row_value[s:e])
    return h


def add_rows(h: Any, rows: list[list[int]]) -> None:
    """``sum x <= 1`` for each row."""
    import highspy

    for r in rows:
        h.addRow(-highspy.kHighsInf, 1.0, len(r), np.array(r, dtype=np.int32), np.ones(len(r)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instance", default=str(ROOT / "instances" / "paper-10x10-5t-3a.json"))
    parser.add_argument("--key", default="A1:K2,K3|A2:K1|A3:K5,K4")
    parser.add_argument("--max-rounds", type=positive_int, default=8)
    parser.add_argument("--time-limit", type=positive_seconds, default=120.0)
    args = parse_checked(parser)
    instance = load_instance(args.instance)
    scenario = Scenario.from_key(instance, args.key)
    settings = SolverSettings()
    search = DeadlineSearch(
        instance,
        scenario,
        "staged",
        settings,
        hz.HorizonBounds.of(instance, scenario, settings.relaxation),
    )
    quick_start(search)
    deadlines = search.full(initial_deadlines(search, {"G1": 1.0})[0])
    rows = staged.assemble(instance, scenario, max(deadlines.values()), deadlines, {})
    lm = staged.build_matrix(instance, scenario, max(deadlines.values()), deadlines=deadlines)
    conflicts = [list(r) for r in rows.vertex] + [list(r) for r in rows.swap]
    assert search.start is not None
    x0 = np.asarray(lm.encode(search.start), dtype=float)
    n = lm.n_cols
    print(f"{scenario.key}: deadlines {deadlines}, {rows.stats()}")

    h = base_model(lm, len(rows.flow), args.time_limit)
    add_rows(h, conflicts)
    began = time.perf_counter()
    h.setSolution(n, np.arange(n, dtype=np.int32), x0)
    h.run()
    full = time.perf_counter() - began
    print(f"full: {full:.1f} s, G1 {h.getInfo().objective_function_value:g}, {h.getModelStatus()}")

    h = base_model(lm, len(rows.flow), args.time_limit)
    added: set[int] = set()
    began = time.perf_counter()
    for rounds in range(1, args.max_rounds + 1):
        h.setSolution(n, np.arange(n, dtype=np.int32), x0)
        h.run()
        x = np.asarray(h.getSolution().col_value)
        violated = [i for i, r in enumerate(conflicts) if i not in added and x[r].sum() > 1.5]
        print(
            f"lazy round {rounds}: {time.perf_counter() - began:.1f} s, bound G1 "
            f"{h.getInfo().objective_function_value:g}, {len(violated)} rows violated"
        )
        if not violated:
            break
        added.update(violated)
        add_rows(h, [conflicts[i] for i in violated])
    print(
        f"lazy: {time.perf_counter() - began:.1f} s after {rounds} rounds, "
        f"{len(added)} of {len(conflicts)} conflict rows; full model {full:.1f} s"
    )


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_lazy_rows.py"))
