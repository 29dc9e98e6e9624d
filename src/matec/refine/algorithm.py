"""The two-stage Pareto refinement (the paper's Algorithm 1) and the bound-and-prune variant.

Both work on the table of *all* scenarios with their relaxation lower bounds and on a
:class:`~matec.refine.execute.SolveRunner` that solves the full problem for one fixed scenario.

Algorithm 1 (paper, "Pareto Front Identification via Enumerative MDTSP-based Refinement"):

1. all scenarios S and their lower-bound vectors LB(s);
2. P_init = the scenarios whose LB is non-dominated (copies of equal vectors are all kept: two
   scenarios with the same bound are different schedules and may end far apart);
3. E_init = the full-problem solve of every scenario of P_init;
4. C_add = every scenario outside P_init whose LB is *not weakly dominated* by a point of E_init;
5. E_add = the solves of C_add;  P_final = the non-dominated points of E_init + E_add.

Reading of step 4: the paper says "not dominated". We prune with *weak* dominance (e <= LB in every
objective), which is what makes the result exact: every point z of a scenario satisfies
z >= LB(s) >= e, so z is dominated by or equal to the achieved point e and cannot add a new
non-dominated vector. Strict dominance would solve a few more scenarios for nothing.

Bound-and-prune: one queue of all scenarios in *bound order* (default ``"sum"``: the sum of the
bounds, each objective normalised to [0, 1] over all scenarios; ``"lex"``: lexicographic G1, G2,
G3, G4; ties by table order). A free solver slot takes the next scenario whose LB is not weakly
dominated by any true point found so far; everything weakly dominated is dropped for good. On
resume, stored results of any scenarios are taken first (they cost nothing and prune the queue).
By the same argument the set of non-dominated *vectors* equals Algorithm 1's (and that of solving
every scenario), for any order and any number of workers; only the number of solves changes.

The front is exact as a set of objective vectors. Its rows name the solved scenario(s) that reach
each vector; a pruned scenario reaching an equal vector is not listed (its point adds nothing).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES, Objectives
from matec.pareto import nondominated_mask, weakly_dominated_mask
from matec.refine.evaluation import Evaluate, Evaluation, SolvedPoint, milp_evaluate
from matec.refine.execute import ExecutorSpec, RunStats, SolveRunner, open_executor
from matec.refine.store import ResultStore
from matec.vocabulary import AUTO_ENUMERATION_LIMIT, Method, Relaxation, parse

METHODS = tuple(m.value for m in Method if m is not Method.AUTO)
ORDERS = ("sum", "lex")
G = list(OBJECTIVE_NAMES)


def resolve_method(instance: Instance, method: str) -> Method:
    """``auto`` -> Algorithm 1 where the scenario table is small, branch-and-bound otherwise."""
    from matec.relaxation.enumerate import count_for

    chosen = parse(Method, method, "method")
    if chosen != Method.AUTO:
        return chosen
    return Method.ALGORITHM1 if count_for(instance) <= AUTO_ENUMERATION_LIMIT else Method.BNB


# ----- the table of all scenarios --------------------------------------------------------------


def bound_table(instance: Instance, relaxation: str = "auto") -> pd.DataFrame:
    """All scenarios of the instance with their lower bounds: columns key, G1..G4.

    ``relaxation``: ``"mdtsp"`` is the paper's collision-free relaxation
    (:func:`matec.relaxation.enumerate.scenario_table`); ``"capacity"`` adds the workstations'
    capacity (:mod:`matec.relaxation.capacity`, never lower, often much closer to the true
    points); ``"auto"`` takes ``capacity`` where it is affordable and ``mdtsp`` elsewhere.
    The table's ``attrs["relaxation"]`` says which one was used.
    """
    from matec.relaxation.capacity import tighten_table
    from matec.relaxation.enumerate import scenario_table

    relaxation = parse(Relaxation, relaxation, "relaxation")
    table = scenario_table(instance)[["key", *G]].reset_index(drop=True)
    return tighten_table(instance, table, relaxation)


# ----- results ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class FrontPoint:
    """One row of the final front: a scenario, its achieved point, and whether it is proven."""

    key: str
    objectives: Objectives
    status: str
    schedule: dict | None

    @property
    def proven(self) -> bool:
        """True when the MILP proved the point optimal for its scenario."""
        return self.status == "optimal"


@dataclass
class Refinement:
    """Everything a refinement run found, ready for the report."""

    method: str
    mode: str
    bounds: pd.DataFrame  # key, G1..G4 of every scenario
    p_init: list[str]
    c_add: list[str]  # Algorithm 1 only
    pruned: list[str]  # bound-and-prune only
    evaluations: dict[str, Evaluation]
    front: list[FrontPoint]
    stats: RunStats
    wall: float
    order: str = ""
    extra: dict = field(default_factory=dict)
    complete: bool = True  # False when a time budget stopped the search before the end

    @property
    def relaxation(self) -> str:
        """Which lower bounds the table holds (:func:`bound_table`), ``"given"`` if unknown."""
        return str(self.bounds.attrs.get("relaxation", "given"))

    @property
    def solved_keys(self) -> list[str]:
        """Scenarios evaluated with the full problem (new solves and store hits)."""
        return list(self.evaluations)

    @property
    def distinct_vectors(self) -> set[tuple[float, ...]]:
        """The front as a set of objective vectors (what is exact)."""
        return {p.objectives.as_tuple() for p in self.front}

    @property
    def unresolved(self) -> list[str]:
        """Evaluated scenarios whose solve is not conclusive (time limit without proof, error)."""
        return [k for k, e in self.evaluations.items() if not e.proven]

    @property
    def exact(self) -> bool:
        """True when the search ran to the end and every needed solve was conclusive."""
        return self.complete and not self.unresolved

    def counts(self) -> dict[str, int | None]:
        """The paper's counts plus what the run did (``None``: does not apply to the method)."""
        return {
            "scenarios": len(self.bounds),
            "p_init": len(self.p_init),
            "c_add": len(self.c_add),
            "pruned": len(self.pruned),
            "candidates_solved": len(self.evaluations),
            "front_points": len(self.front),
            "front_vectors": len(self.distinct_vectors),
            "new_solves": self.stats.solved,
            "reused": self.stats.reused,
            "rejected": self.stats.rejected,
            "failed": self.stats.failed,
            "unproven": len(self.unresolved),
            **self.extra.get("counts", {}),
        }


# ----- building blocks -------------------------------------------------------------------------
def init_mask(bounds: pd.DataFrame) -> np.ndarray:
    """P_init: scenarios whose lower-bound vector is non-dominated (equal copies kept)."""
    return nondominated_mask(bounds[G].to_numpy(float), keep_duplicates=True)


def achieved_matrix(evaluations: Iterable[Evaluation]) -> np.ndarray:
    """All achieved true points of the given evaluations, one row each."""
    rows = [p.objectives.as_tuple() for e in evaluations for p in e.points]
    return np.array(rows, dtype=float).reshape(-1, len(G))


def final_front(evaluations: dict[str, Evaluation]) -> list[FrontPoint]:
    """P_final: the non-dominated achieved points (all scenarios that reach each vector)."""
    pairs: list[tuple[str, SolvedPoint]] = [
        (k, p) for k, e in evaluations.items() for p in e.points
    ]
    if not pairs:
        return []
    matrix = np.array([p.objectives.as_tuple() for _, p in pairs], dtype=float)
    mask = nondominated_mask(matrix, keep_duplicates=True)
    front = [
        FrontPoint(k, p.objectives, p.status, p.schedule)
        for (k, p), keep in zip(pairs, mask, strict=True)
        if keep
    ]
    return sorted(front, key=lambda f: (f.objectives.as_tuple(), f.key))


def copy_rank(values: np.ndarray) -> np.ndarray:
    """Per row: how many earlier rows have the same vector (0 for the first of each)."""
    _, inverse = np.unique(values, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    order = np.argsort(inverse, kind="stable")
    sorted_groups = inverse[order]
    starts = np.r_[0, np.flatnonzero(np.diff(sorted_groups)) + 1]
    lengths = np.diff(np.r_[starts, len(order)])
    ranks = np.empty(len(values), dtype=np.int64)
    ranks[order] = np.arange(len(order)) - np.repeat(starts, lengths)
    return ranks


def candidate_order(bounds: pd.DataFrame, order: str = "sum") -> np.ndarray:
    """Row indices of ``bounds`` in the bound-and-prune evaluation order.

    Sort keys, most significant first: P_init before the rest (tier), then the first scenario of
    each distinct bound vector before its copies (rank), then the bounds — ``"sum"``: sum of the
    bounds normalised to [0, 1] per objective, ``"lex"``: G1, G2, G3, G4 — then table order.
    """
    if order not in ORDERS:
        raise ValueError(f"order must be one of {ORDERS}, got {order!r}")
    values = bounds[G].to_numpy(float)
    if len(values) == 0:
        return np.zeros(0, dtype=np.int64)
    rows = np.arange(len(values))
    tier = (~init_mask(bounds)).astype(np.int64)
    rank = copy_rank(values)
    if order == "lex":
        by_bound = [values[:, j] for j in reversed(range(values.shape[1]))]
    else:
        low, high = values.min(axis=0), values.max(axis=0)
        span = np.where(high > low, high - low, 1.0)
        by_bound = [((values - low) / span).sum(axis=1)]
    return np.lexsort([rows, *by_bound, rank, tier])  # last key is the primary one


def _picker(keys: Sequence[str]) -> Callable[[], str | None]:
    iterator = iter(keys)
    return lambda: next(iterator, None)


# ----- the two methods -------------------------------------------------------------------------
def algorithm1(bounds: pd.DataFrame, runner: SolveRunner) -> Refinement:
    """The paper's Algorithm 1 (weak-dominance reading of its screening step)."""
    start = time.perf_counter()
    keys = bounds["key"].to_numpy()
    in_init = init_mask(bounds)
    p_init = list(keys[in_init])
    evaluations: dict[str, Evaluation] = {}

    def store(e: Evaluation) -> None:
        evaluations[e.key] = e

    runner.announce_total(len(p_init))
    runner.drive(_picker(p_init), store)
    achieved = achieved_matrix(evaluations.values())
    covered = weakly_dominated_mask(bounds[G].to_numpy(float), achieved)
    c_add = list(keys[~in_init & ~covered])
    runner.announce_total(len(p_init) + len(c_add))
    runner.drive(_picker(c_add), store)
    return Refinement(
        "algorithm1",
        runner.mode,
        bounds,
        p_init,
        c_add,
        [],
        evaluations,
        final_front(evaluations),
        runner.stats,
        time.perf_counter() - start,
    )


def bound_and_prune(
    bounds: pd.DataFrame, runner: SolveRunner, order: str = "sum", *, stored_first: bool = True
) -> Refinement:
    """Solve in bound order, dropping every candidate weakly dominated by a true point so far.

    P_init comes first (see :func:`candidate_order`) and no other scenario starts before every
    P_init result is in: then every scenario solved here is one Algorithm 1 solves as well, so
    the method never needs more MILP solves than Algorithm 1, in parallel too.

    ``stored_first``: take every stored result of the store first (a resumed run uses all it
    has). ``False`` uses the store only as a cache in the normal order, so that
    ``len(result.evaluations)`` is the number of solves the method needs (benchmarks).
    """
    start = time.perf_counter()
    keys = bounds["key"].tolist()
    values = bounds[G].to_numpy(float)
    in_init = init_mask(bounds)
    ordered = candidate_order(bounds, order).tolist()
    queue = iter(ordered)
    covered = np.zeros(len(keys), dtype=bool)  # LB weakly dominated by a true point found
    taken = np.zeros(len(keys), dtype=bool)  # picked for solving, or served from the store
    pending_init = {keys[i] for i in np.flatnonzero(in_init)}  # P_init not yet reported/pruned
    held: list[int] = []  # a non-P_init candidate waiting for the last P_init results
    evaluations: dict[str, Evaluation] = {}
    pruned: list[str] = []

    def pick() -> str | None:
        while True:
            i = held.pop() if held else next(queue, None)
            if i is None:
                return None
            if taken[i]:
                continue
            if covered[i]:
                pruned.append(keys[i])
                pending_init.discard(keys[i])
                continue
            if not in_init[i] and pending_init:
                held.append(i)  # barrier: every P_init result first
                return None
            taken[i] = True
            return keys[i]

    def store(e: Evaluation) -> None:
        evaluations[e.key] = e
        pending_init.discard(e.key)
        points = achieved_matrix([e])
        if len(points):
            open_rows = ~covered & ~taken
            covered[open_rows] = weakly_dominated_mask(values[open_rows], points)
        runner.announce_total(len(evaluations) + int((~covered & ~taken).sum()))

    runner.announce_total(len(keys))
    stored = set(runner.stored_keys) if stored_first else set()
    resume_first = [keys[i] for i in ordered if keys[i] in stored]
    row_of = {k: i for i, k in enumerate(keys)}
    for key in resume_first:  # stored results cost nothing: let them prune first (resume)
        taken[row_of[key]] = True
    runner.drive(_picker(resume_first), store)
    runner.drive(pick, store)
    return Refinement(
        "prune",
        runner.mode,
        bounds,
        [keys[i] for i in np.flatnonzero(in_init)],
        [],
        pruned,
        evaluations,
        final_front(evaluations),
        runner.stats,
        time.perf_counter() - start,
        order,
    )


def refine(
    bounds: pd.DataFrame,
    runner: SolveRunner,
    method: str = "algorithm1",
    order: str = "sum",
    *,
    stored_first: bool = True,
) -> Refinement:
    """Run one of the two table methods (Algorithm 1, bound-and-prune) on a bound table."""
    if method == "algorithm1":
        return algorithm1(bounds, runner)
    if method == "prune":
        return bound_and_prune(bounds, runner, order, stored_first=stored_first)
    raise ValueError(f"method must be one of {METHODS}, got {method!r}")


def solve_front(
    instance: Instance,
    *,
    method: str = "algorithm1",
    order: str = "sum",
    mode: str = "lex",
    settings: Any = None,
    workers: int = 0,
    scheduler: str | None = None,
    store: ResultStore | str | Path | None = None,
    fresh: bool = False,
    evaluate: Evaluate = milp_evaluate,
    bounds: pd.DataFrame | None = None,
    stored_first: bool = True,
    on_result: Callable[[Evaluation], None] | None = None,
    on_total: Callable[[int], None] | None = None,
    relaxation: str = "auto",
    time_budget: float | None = None,
    on_progress: Callable[[Any], None] | None = None,
) -> Refinement:
    """The whole refinement of one instance: bounds, executor, store, method — in one call.

    ``workers=0`` solves in this process; ``workers=N`` uses a local process pool; ``scheduler``
    a Dask cluster. ``store`` (a path or an open :class:`ResultStore`) makes the run resumable.
    ``method`` is one of :class:`Method` (``auto`` resolved by :func:`resolve_method`).
    ``bnb`` (:mod:`matec.refine.branch`) builds no bound table: ``relaxation`` is used at its
    leaves, ``time_budget`` (seconds) makes it stop early, ``on_progress`` receives its
    :class:`~matec.refine.branch.SearchStats`.
    """
    started = time.perf_counter()
    method = resolve_method(instance, method)
    options = RunnerOptions(
        mode=mode,
        settings=settings,
        workers=workers,
        scheduler=scheduler,
        store=store,
        fresh=fresh,
        evaluate=evaluate,
        on_result=on_result,
        on_total=on_total,
    )
    if method == Method.BNB:
        return _solve_bnb(
            instance,
            options,
            stored_first=stored_first,
            relaxation=relaxation,
            time_budget=time_budget,
            on_progress=on_progress,
            started=started,
        )
    bounds = bound_table(instance, relaxation) if bounds is None else bounds
    with _runner(instance, options) as runner:
        result = refine(bounds, runner, method, order, stored_first=stored_first)
    result.wall = time.perf_counter() - started
    return result


@dataclass(frozen=True, kw_only=True)
class RunnerOptions:
    """How the MILP solves of a refinement run: mode, settings, executor, store, callbacks."""

    mode: str
    settings: Any
    workers: int
    scheduler: str | None
    store: ResultStore | str | Path | None
    fresh: bool
    evaluate: Evaluate
    on_result: Callable[[Evaluation], None] | None
    on_total: Callable[[int], None] | None


@contextmanager
def _runner(instance: Instance, options: RunnerOptions) -> Iterator[SolveRunner]:
    """A :class:`SolveRunner` on the chosen executor and store; both closed afterwards (a store
    given as an open :class:`ResultStore` stays open: the caller owns it)."""
    store = options.store
    opened = ResultStore(store) if isinstance(store, str | Path) else store
    try:
        with open_executor(ExecutorSpec(options.workers, options.scheduler)) as (
            executor,
            parallelism,
        ):
            yield SolveRunner(
                instance,
                executor,
                max_in_flight=parallelism,
                evaluate=options.evaluate,
                mode=options.mode,
                settings=options.settings,
                store=opened,
                fresh=options.fresh,
                on_result=options.on_result,
                on_total=options.on_total,
            )
    finally:
        if opened is not None and opened is not store:
            opened.close()


def _solve_bnb(
    instance: Instance,
    options: RunnerOptions,
    *,
    stored_first: bool,
    relaxation: str,
    time_budget: float | None,
    on_progress: Callable[[Any], None] | None,
    started: float,
) -> Refinement:
    """:func:`solve_front` for the branch-and-bound method."""
    from matec.refine.branch import search_refinement

    result: Refinement | None = None
    try:
        with _runner(instance, options) as runner:
            result = search_refinement(
                instance,
                runner,
                relaxation=relaxation,
                time_budget=time_budget,
                stored_first=stored_first,
                on_progress=on_progress,
            )
            if result.extra["summary"]["solves_stopped_by_time_budget"]:
                raise _StopWorkers  # leaving the context this way terminates the running solves
    except _StopWorkers:
        pass
    assert result is not None
    result.wall = time.perf_counter() - started
    return result


class _StopWorkers(Exception):  # noqa: N818 - a signal, not an error
    """Raised inside the executor's context to stop solves the time budget abandoned."""
