"""Where one scenario's exact solve spends its time: every conflict-based search and MILP solve.

``python scripts/trace_solve.py "A1:K5,K1|A2:K3|A3:K2,K4" --front --variant capsfirst`` solves
the scenario's G1..G4 front (without ``--front``: its lexicographic optimum) under a variant of
``scripts/bench_milp_tuning.py`` and prints one row per call in order: when it started, what
it was (``cbs``, ``cbs_budget`` or ``milp``), its wall seconds, status, expanded nodes and
columns, whether a search ran beside a solve, then the wall time and the optimum or front.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_milp_tuning import FRONT_SWITCHES, LEX_SWITCHES, VARIANTS, variant_switched
from matec.cli import run_reporting_errors
from matec.commands.arguments import parse_checked, positive_seconds
from matec.instance import load_instance
from matec.milp import deadlines as deadlines_module
from matec.milp.formulation import SolverSettings
from matec.milp.solve import solve_scenario, solve_scenario_front
from matec.scenario import Scenario
from matec.search import cbs as cbs_module
from matec.search import cbs_budget as cbs_budget_module

ROOT = Path(__file__).resolve().parent.parent


def traced(rows: list[dict[str, Any]], started: float) -> list[tuple[Any, str, Any]]:
    """Wrap the searches and the MILP solve so that each call appends a row; returns what to
    restore (module, name, original)."""
    saved: list[tuple[Any, str, Any]] = [
        (cbs_module, "cbs_scenario", cbs_module.cbs_scenario),
        (cbs_budget_module, "cbs_budget", cbs_budget_module.cbs_budget),
        (deadlines_module.DeadlineSearch, "solve", deadlines_module.DeadlineSearch.solve),
    ]

    def search(kind: str, plain: Any) -> Any:
        def run(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            found = plain(*args, **kwargs)
            budget = kwargs.get("budget") or kwargs.get("within")
            rows.append(
                {
                    "at_s": round(start - started, 2),
                    "call": kind,
                    "wall_s": round(time.perf_counter() - start, 2),
                    "status": str(found.status),
                    "nodes": found.nodes,
                    "columns": None,
                    "beside": budget is not None and budget.stop is not None,
                }
            )
            return found

        return run

    def solve(self: Any, handle: Any, weights: dict[str, float]) -> Any:
        start = time.perf_counter()
        outcome = saved[2][2](self, handle, weights)
        rows.append(
            {
                "at_s": round(start - started, 2),
                "call": "milp",
                "wall_s": round(time.perf_counter() - start, 2),
                "status": str(outcome.status),
                "nodes": None,
                "columns": int(handle.size()["variables"]),
                "beside": False,
            }
        )
        return outcome

    cbs_module.cbs_scenario = search("cbs", saved[0][2])
    cbs_budget_module.cbs_budget = search("cbs_budget", saved[1][2])
    deadlines_module.DeadlineSearch.solve = solve  # type: ignore[method-assign]
    return saved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", help='scenario key, e.g. "A1:K5,K1|A2:K3|A3:K2,K4"')
    parser.add_argument("--instance", default=str(ROOT / "instances" / "paper-10x10-5t-3a.json"))
    parser.add_argument("--front", action="store_true", help="the G1..G4 front, not lex")
    parser.add_argument("--variant", default="base", choices=sorted(VARIANTS))
    parser.add_argument("--time-limit", type=positive_seconds, default=60.0)
    args = parse_checked(parser)
    instance = load_instance(args.instance)
    scenario = Scenario.from_key(instance, args.scenario)
    settings = SolverSettings(time_limit=args.time_limit)
    switches = FRONT_SWITCHES if args.front else LEX_SWITCHES
    rows: list[dict[str, Any]] = []
    with variant_switched(args.variant, switches, VARIANTS[args.variant][0]):
        started = time.perf_counter()
        saved = traced(rows, started)
        try:
            if args.front:
                results = solve_scenario_front(instance, scenario, settings=settings)
            else:
                results = [solve_scenario(instance, scenario, settings=settings)]
        finally:
            for owner, name, plain in saved:
                setattr(owner, name, plain)
        wall = time.perf_counter() - started
    print(pd.DataFrame(rows).to_string(index=False))
    values = [r.objectives.as_dict() for r in results if r.objectives is not None]
    print(f"\nwall {wall:.1f} s, {results[0].status}: {values}")


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="trace_solve.py"))
