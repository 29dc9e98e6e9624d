"""Two-stage Pareto refinement: the exact front from relaxation bounds plus per-scenario MILPs.

* :mod:`matec.refine.algorithm` — the paper's Algorithm 1 and the bound-and-prune variant;
* :mod:`matec.refine.evaluation` — what one scenario's solve returns (validated points);
* :mod:`matec.refine.execute` — executors (in-process, process pool, Dask) and the solve runner;
* :mod:`matec.refine.store` — the SQLite results store that makes runs resumable;
* :mod:`matec.refine.report` — tables, files and the picture of the front.

See docs/refinement.md.
"""

from matec.refine.algorithm import (
    METHODS,
    FrontPoint,
    Refinement,
    algorithm1,
    bound_and_prune,
    bound_table,
    refine,
    solve_front,
)
from matec.refine.evaluation import Evaluation, SolvedPoint, milp_evaluate
from matec.refine.execute import ExecutorSpec, InlineExecutor, SolveRunner, open_executor
from matec.refine.store import ResultStore

__all__ = [
    "METHODS",
    "Evaluation",
    "ExecutorSpec",
    "FrontPoint",
    "InlineExecutor",
    "Refinement",
    "ResultStore",
    "SolveRunner",
    "SolvedPoint",
    "algorithm1",
    "bound_and_prune",
    "bound_table",
    "milp_evaluate",
    "open_executor",
    "refine",
    "solve_front",
]
