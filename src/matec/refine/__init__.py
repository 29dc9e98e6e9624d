"""Two-stage Pareto refinement: the exact front from relaxation bounds plus per-scenario MILPs.

* :mod:`matec.refine.algorithm` — the paper's Algorithm 1 and the bound-and-prune variant;
* :mod:`matec.refine.branch` — branch-and-bound over assignments (no table of all scenarios);
* :mod:`matec.refine.evaluation` — what one scenario's solve returns (validated points);
* :mod:`matec.refine.execute` — executors (in-process, process pool, Dask) and the solve runner;
* :mod:`matec.refine.store` — the SQLite results store that makes runs resumable;
* :mod:`matec.refine.report` — tables, files and the picture of the front.

The names below are imported on first use, so that importing one submodule does not load them
all (and pandas with them).

See docs/refinement.md.
"""

from __future__ import annotations

import importlib
from typing import Any

_HOMES = {
    "METHODS": "algorithm",
    "FrontPoint": "algorithm",
    "Refinement": "algorithm",
    "algorithm1": "algorithm",
    "bound_and_prune": "algorithm",
    "bound_table": "algorithm",
    "refine": "algorithm",
    "solve_front": "algorithm",
    "Evaluation": "evaluation",
    "SolvedPoint": "evaluation",
    "milp_evaluate": "evaluation",
    "ExecutorSpec": "execute",
    "InlineExecutor": "execute",
    "SolveRunner": "execute",
    "open_executor": "execute",
    "ResultStore": "store",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str) -> Any:
    """Import the public names from their modules when first asked for."""
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"matec.refine.{_HOMES[name]}"), name)
