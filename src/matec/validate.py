"""Heuristic fronts against the exact front: how good are NSGA-II and ALNS, and their routes?

:func:`validate_heuristics` does, for one instance small enough for the MILP:

1. the **exact front** by the two-stage refinement (:func:`matec.refine.algorithm.solve_front`,
   bound-and-prune; its results store is shared with ``matec solve``, so a front solved before is
   loaded, not solved again);
2. each chosen **heuristic** (algorithm x variant, same budget and seed), planner evaluator;
3. per heuristic: hypervolume (one normalisation for every front of the comparison, see
   :mod:`matec.metrics`), the HV ratio to the exact front, the coverages C(H, E) and C(E, H),
   and how many exact vectors the heuristic found;
4. the **route gap**: every scenario on a heuristic front is solved again with the MILP
   (lexicographic, same store), and the planner's objectives are compared with the optimum of
   the same scenario: ``gap_Gi = (planner Gi - MILP Gi) / MILP Gi``. The lexicographic optimum
   minimises G1 first, so ``gap_G1 < 0`` would mean the planner beat the MILP (a bug in one of
   them); such rows are flagged ``planner_better_G1``.

What "exact" means (``mode``): ``"lex"`` (default, like ``matec solve``) is the non-dominated set of
the scenarios' lexicographic optima; ``"front"`` solves each scenario's own non-dominated set and is
the exact front of the whole problem. With ``"lex"`` a heuristic point may fall outside the exact
front's dominated region (C(H, E) > 0 is then possible), because a planner schedule may trade G1
for G2 within one scenario.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from matec.assign.variants import VALIDATED_VARIANTS, Variant
from matec.errors import MatecError, MatecInputError
from matec.instance import Instance
from matec.metrics import coverage, hypervolumes
from matec.objectives import OBJECTIVE_NAMES
from matec.outputs import make_folder
from matec.vocabulary import EXACT_SCENARIO_LIMIT

G = list(OBJECTIVE_NAMES)
ALGORITHMS = ("nsga2", "alns")
VARIANTS = tuple(Variant)  # the vocabulary; validated by default: the paper's two
EXACT = "exact"
MATCH_TOLERANCE = 1e-6


@dataclass
class ExactFront:
    """The exact front of an instance as the refinement found it."""

    points: np.ndarray  # (n, 4) distinct vectors, sorted
    keys: list[str]  # one scenario reaching each vector
    mode: str
    proven: bool
    counts: dict[str, int | None]
    wall: float
    evaluations: dict[str, Any] = field(default_factory=dict)  # key -> refine Evaluation


@dataclass
class Validation:
    """Everything :func:`validate_heuristics` found, ready to print and write."""

    instance: str
    exact: ExactFront
    runs: dict[str, Any]  # label -> matec.assign.front.HeuristicResult
    gaps: pd.DataFrame  # one row per (label, scenario) of a heuristic front
    table: pd.DataFrame  # one row per front (exact first)
    settings: dict[str, Any] = field(default_factory=dict)

    def fronts(self) -> dict[str, np.ndarray]:
        """Every front by label, the exact one first."""
        return {EXACT: self.exact.points, **{k: r.points() for k, r in self.runs.items()}}

    def summary(self) -> str:
        """The console report: settings, the table and the proof status."""
        shown = self.table.copy()
        with pd.option_context(
            "display.width", 200, "display.max_columns", 30, "display.float_format", "{:.4g}".format
        ):
            body = shown.to_string(index=False)
        e = self.exact
        proof = (
            "exact front proven"
            if e.proven
            else "exact front NOT proven (some MILP solves hit a limit)"
        )
        lines = [
            f"{self.instance}: exact front ({e.mode}) has {len(e.points)} vectors; {proof}; "
            f"{e.counts.get('new_solves', 0)} new MILP solves, {e.counts.get('reused', 0)} "
            f"from the store, {e.wall:.1f} s",
            "settings: " + ", ".join(f"{k} {v}" for k, v in self.settings.items()),
            body,
        ]
        bad = int(self.gaps["planner_better_G1"].sum()) if len(self.gaps) else 0
        if bad:
            lines.append(
                f"WARNING: on {bad} scenario(s) the planner beat the MILP's G1 optimum: "
                "a bug in the planner or the MILP (see route_gaps.csv)"
            )
        lines.append(
            "HV: one normalisation over all fronts of this table (matec.metrics); "
            "C(H,E) = share of exact points weakly dominated by the heuristic, "
            "C(E,H) the reverse; route gap = planner vs MILP on the same scenarios"
        )
        return "\n".join(lines)

    def write(self, out: str | Path, *, picture: bool = True) -> list[Path]:
        """Write validation.csv, route_gaps.csv, fronts.csv and fronts.png to a folder."""
        from matec.render import draw_fronts

        folder = make_folder(out, "--out")
        written = [folder / "validation.csv", folder / "route_gaps.csv", folder / "fronts.csv"]
        self.table.to_csv(written[0], index=False)
        self.gaps.to_csv(written[1], index=False)
        fronts_frame(self).to_csv(written[2], index=False)
        if picture:
            written.append(
                draw_fronts(
                    self.fronts(),
                    folder / "fronts.png",
                    exact=EXACT,
                    title=f"{self.instance}: heuristic fronts vs the exact front",
                )
            )
        return written


# ----- pieces -----------------------------------------------------------------------------------
def exact_front(
    instance: Instance,
    *,
    mode: str = "lex",
    settings: Any = None,
    store: Any = None,
    workers: int = 0,
    evaluate: Any = None,
    quiet: bool = True,
    fresh: bool = False,
) -> ExactFront:
    """The exact front by bound-and-prune refinement (results store reused when given).

    ``evaluate`` is the per-scenario solve (default the MILP, :func:`matec.refine.milp_evaluate`).
    """
    import sys

    from tqdm import tqdm

    from matec.refine.algorithm import solve_front
    from matec.refine.evaluation import milp_evaluate

    bar = tqdm(
        total=0,
        desc="exact front (MILP solves)",
        unit="solve",
        disable=quiet,
        file=sys.stderr,
        leave=False,
    )

    def on_total(total: int) -> None:
        bar.total = total
        bar.refresh()

    try:
        result = solve_front(
            instance,
            method="prune",
            mode=mode,
            settings=settings,
            workers=workers,
            store=store,
            evaluate=evaluate or milp_evaluate,
            fresh=fresh,
            on_result=lambda _: bar.update(1),
            on_total=on_total,
        )
    finally:
        bar.close()
    if not result.front:
        failed = [e for e in result.evaluations.values() if e.message]
        reason = failed[0].message.splitlines()[0] if failed else "no scenario has a schedule"
        raise MatecError(
            f"the exact front of {instance.name} is empty ({len(failed)} of "
            f"{len(result.evaluations)} MILP solves failed; first: {reason})"
        )
    by_vector: dict[tuple[float, ...], str] = {}
    for point in result.front:
        by_vector.setdefault(point.objectives.as_tuple(), point.key)
    vectors = sorted(by_vector)
    points = np.array(vectors, dtype=float).reshape(-1, len(G))
    return ExactFront(
        points,
        [by_vector[v] for v in vectors],
        mode,
        result.exact,
        result.counts(),
        result.wall,
        dict(result.evaluations),
    )


def run_heuristics(
    instance: Instance,
    algorithms: Sequence[str],
    variants: Sequence[str],
    budget: str,
    seed: int,
    *,
    evaluator: str = "planner",
    rule: str = "energy",
    quiet: bool = True,
) -> dict[str, Any]:
    """Run every algorithm x variant once with its own evaluator cache; label -> result."""
    from matec.assign import make_evaluator, run_alns, run_nsga2

    runners: dict[str, Callable[..., Any]] = {"nsga2": run_nsga2, "alns": run_alns}
    options = {"rule": rule} if evaluator == "planner" else {}
    runs = {}
    for algorithm, variant in itertools.product(algorithms, variants):
        cached = make_evaluator(evaluator, instance, **options)
        runs[f"{algorithm}-{variant}"] = runners[algorithm](
            instance, cached, budget, seed=seed, variant=variant, quiet=quiet
        )
    return runs


def milp_optima(
    instance: Instance,
    keys: Sequence[str],
    *,
    settings: Any = None,
    store: Any = None,
    evaluate: Any = None,
    workers: int = 0,
    fresh: bool = False,
    known: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The lexicographic MILP solve of each scenario (via the results store); key -> Evaluation.

    ``known`` lexicographic solves (e.g. the exact front's) are used as they are.
    """
    from matec.refine.evaluation import milp_evaluate
    from matec.refine.execute import ExecutorSpec, SolveRunner, open_executor

    known = known or {}
    found: dict[str, Any] = {k: known[k] for k in dict.fromkeys(keys) if k in known}
    queue = [k for k in dict.fromkeys(keys) if k not in found]
    with open_executor(ExecutorSpec(workers)) as (executor, parallelism):
        runner = SolveRunner(
            instance,
            executor,
            max_in_flight=parallelism,
            evaluate=evaluate or milp_evaluate,
            mode="lex",
            settings=settings,
            store=store,
            fresh=fresh,
        )
        runner.drive(
            lambda: queue.pop(0) if queue else None,
            lambda evaluation: found.__setitem__(evaluation.key, evaluation),
        )
    return found


def route_gaps(runs: dict[str, Any], optima: dict[str, Any]) -> pd.DataFrame:
    """Planner vs MILP on every scenario of every heuristic front (see the module docstring)."""
    rows = []
    for label, run in runs.items():
        for e in run.front:
            if e.objectives is None:
                continue
            optimum = optima.get(e.key)
            milp = optimum.points[0].objectives if optimum is not None and optimum.points else None
            row: dict[str, Any] = {
                "front": label,
                "key": e.key,
                "milp_status": optimum.status if optimum else "missing",
            }
            for g in G:
                planned = getattr(e.objectives, g)
                best = getattr(milp, g) if milp is not None else np.nan
                row[f"planner_{g}"] = planned
                row[f"milp_{g}"] = best
                row[f"gap_{g}"] = (planned - best) / best if best else np.nan
            row["planner_better_G1"] = bool(milp is not None and row["gap_G1"] < -MATCH_TOLERANCE)
            row["route_optimal"] = bool(
                milp is not None
                and all(abs(row[f"planner_{g}"] - row[f"milp_{g}"]) <= MATCH_TOLERANCE for g in G)
            )
            rows.append(row)
    columns = [
        "front",
        "key",
        "milp_status",
        *(f"{p}_{g}" for p in ("planner", "milp", "gap") for g in G),
        "planner_better_G1",
        "route_optimal",
    ]
    return pd.DataFrame(rows, columns=columns)


def exact_points_found(front: np.ndarray, exact: np.ndarray) -> int:
    """How many exact vectors appear (within tolerance) in a heuristic front."""
    if len(front) == 0 or len(exact) == 0:
        return 0
    close = np.abs(exact[:, None, :] - front[None, :, :]) <= MATCH_TOLERANCE * np.maximum(
        1.0, np.abs(exact[:, None, :])
    )
    return int(close.all(axis=2).any(axis=1).sum())


def comparison_table(exact: ExactFront, runs: dict[str, Any], gaps: pd.DataFrame) -> pd.DataFrame:
    """One row per front: size, HV, HV ratio, coverages, exact points found, route gaps."""
    fronts = {EXACT: exact.points, **{k: r.points() for k, r in runs.items()}}
    hv = hypervolumes({k: v for k, v in fronts.items() if len(v)})
    rows = [
        {
            "front": EXACT,
            "points": len(exact.points),
            "HV": hv[EXACT],
            "HV_ratio": 1.0,
            "C(H,E)": np.nan,
            "C(E,H)": np.nan,
            "exact_found": len(exact.points),
            "gap_G1_mean": 0.0,
            "gap_G1_max": 0.0,
            "gap_G3_mean": 0.0,
            "route_optimal": np.nan,
            "evaluations": exact.counts.get("candidates_solved", 0),
            "seconds": exact.wall,
        }
    ]
    for label, run in runs.items():
        points = run.points()
        mine = gaps[gaps["front"] == label]
        rows.append(
            {
                "front": label,
                "points": len(points),
                "HV": hv.get(label, 0.0),
                "HV_ratio": hv.get(label, 0.0) / hv[EXACT] if hv[EXACT] > 0 else np.nan,
                "C(H,E)": coverage(points, exact.points) if len(exact.points) else np.nan,
                "C(E,H)": coverage(exact.points, points) if len(points) else np.nan,
                "exact_found": exact_points_found(points, exact.points),
                "gap_G1_mean": mine["gap_G1"].mean(),
                "gap_G1_max": mine["gap_G1"].max(),
                "gap_G3_mean": mine["gap_G3"].mean(),
                "route_optimal": int(mine["route_optimal"].sum()),
                "evaluations": run.evaluations,
                "seconds": run.seconds,
            }
        )
    return pd.DataFrame(rows)


def fronts_frame(validation: Validation) -> pd.DataFrame:
    """Every point of every front: front label, scenario key, G1..G4."""
    rows = [
        {"front": EXACT, "key": k, **dict(zip(G, p, strict=True))}
        for k, p in zip(validation.exact.keys, validation.exact.points, strict=True)
    ]
    for label, run in validation.runs.items():
        rows += [
            {"front": label, "key": e.key, **e.objectives.as_dict()}
            for e in run.front
            if e.objectives is not None
        ]
    return pd.DataFrame(rows, columns=["front", "key", *G])


def parse_choices(text: str | Sequence[str], allowed: Sequence[str], field_name: str) -> list[str]:
    """``"nsga2,alns"`` -> ``["nsga2", "alns"]``, checked against the allowed names."""
    items = [t.strip() for t in (text.split(",") if isinstance(text, str) else text) if t.strip()]
    bad = [t for t in items if t not in allowed]
    if not items or bad:
        raise MatecInputError(
            field_name, f"must be a comma-separated subset of {','.join(allowed)}, got {text!r}"
        )
    return list(dict.fromkeys(items))


# ----- the whole validation ---------------------------------------------------------------------
def validate_heuristics(
    instance: Instance,
    *,
    algorithms: Sequence[str] = ALGORITHMS,
    variants: Sequence[str] = VALIDATED_VARIANTS,
    budget: str = "300evals",
    seed: int = 1,
    evaluator: str = "planner",
    rule: str = "energy",
    mode: str = "lex",
    settings: Any = None,
    store: Any = None,
    workers: int = 0,
    quiet: bool = True,
    evaluate: Any = None,
    fresh: bool = False,
) -> Validation:
    """Exact front, heuristic fronts, metrics and route gaps of one instance (module docstring).

    ``evaluate`` replaces the MILP as the per-scenario solve (tests; default the MILP);
    ``fresh`` ignores stored solves (new ones are still stored).
    """
    algorithms = parse_choices(algorithms, ALGORITHMS, "algorithm")
    variants = parse_choices(variants, VARIANTS, "variant")
    started = time.perf_counter()
    exact = exact_front(
        instance,
        mode=mode,
        settings=settings,
        store=store,
        workers=workers,
        evaluate=evaluate,
        quiet=quiet,
        fresh=fresh,
    )
    runs = run_heuristics(
        instance, algorithms, variants, budget, seed, evaluator=evaluator, rule=rule, quiet=quiet
    )
    keys = [e.key for run in runs.values() for e in run.front if e.objectives is not None]
    optima = milp_optima(
        instance,
        keys,
        settings=settings,
        store=store,
        evaluate=evaluate,
        workers=workers,
        fresh=fresh,
        known=exact.evaluations if mode == "lex" else None,
    )
    gaps = route_gaps(runs, optima)
    table = comparison_table(exact, runs, gaps)
    return Validation(
        instance.name,
        exact,
        runs,
        gaps,
        table,
        {
            "budget": budget,
            "seed": seed,
            "evaluator": evaluator,
            "rule": rule,
            "mode": mode,
            "wall": f"{time.perf_counter() - started:.1f}s",
        },
    )


# ----- beyond the exact front: heuristic fronts against the lower-bound set ---------------------
def exact_front_affordable(instance: Instance) -> bool:
    """True when the instance has few enough scenarios for the exact front."""
    from matec.relaxation.enumerate import count_for

    return count_for(instance) <= EXACT_SCENARIO_LIMIT


def validated_points(instance: Instance, run: Any) -> np.ndarray:
    """G1..G4 of a heuristic front, each schedule validated and its objectives recomputed."""
    from matec.validator import validate_schedule

    rows = []
    for e in run.front:
        if e.schedule is None:
            continue
        report = validate_schedule(e.schedule, instance)
        if not report.ok:
            raise MatecError(f"a {run.algorithm} schedule of {e.key} fails validation: {report}")
        rows.append(report.objectives.as_tuple())
    return np.array(rows, dtype=float).reshape(-1, len(G))


@dataclass
class BoundValidation:
    """Heuristic fronts with their certified gaps against the lower-bound set."""

    instance: str
    bounds: Any  # matec.bounds.BoundSet
    fronts: dict[str, np.ndarray]  # label -> validated G1..G4 rows
    gaps: dict[str, Any]  # label -> matec.bounds.CertifiedGap
    table: pd.DataFrame  # one row per front
    settings: dict[str, Any] = field(default_factory=dict)
    reason: str = "--against bounds"  # why the bound set is the reference

    def summary(self) -> str:
        """The console report."""
        with pd.option_context(
            "display.width", 200, "display.max_columns", 30, "display.float_format", "{:.4g}".format
        ):
            body = self.table.to_string(index=False)
        proof = (
            "every bound a proven relaxation optimum"
            if self.bounds.proven
            else "some bounds are dual bounds at the time limit"
        )
        ideal = "  ".join(f"{g}>={v:g}" for g, v in zip(G, self.bounds.ideal_point, strict=True))
        return "\n".join(
            [
                f"{self.instance}: {self.reason}; heuristic fronts against the "
                f"lower-bound set ({proof}; {self.bounds.seconds:.1f} s)",
                f"ideal-point bound: {ideal}",
                "settings: " + ", ".join(f"{k} {v}" for k, v in self.settings.items()),
                body,
                "gap_Gi = (front's best Gi - bound) / bound; largest_weighted_gap = the widest "
                "interval [b(w), min_F w·z] over the weighted grid, relative to b(w) "
                "(docs/bounds.md)",
            ]
        )

    def write(self, out: str | Path, *, picture: bool = True) -> list[Path]:
        """validation.csv, fronts.csv, bounds.json, bounds.csv, certified_gaps.csv, fronts.png."""
        from matec.bounds.plot import draw_fronts_over_bounds

        folder = make_folder(out, "--out")
        written = [folder / "validation.csv", folder / "fronts.csv", folder / "certified_gaps.csv"]
        self.table.to_csv(written[0], index=False)
        rows = [
            {"front": label, **dict(zip(G, p, strict=True))}
            for label, points in self.fronts.items()
            for p in points
        ]
        pd.DataFrame(rows, columns=["front", *G]).to_csv(written[1], index=False)
        pd.concat(
            [gap.table.assign(front=label) for label, gap in self.gaps.items()], ignore_index=True
        ).to_csv(written[2], index=False)
        written += self.bounds.write(folder)
        if picture:
            written.append(
                draw_fronts_over_bounds(
                    self.fronts,
                    self.bounds,
                    folder / "fronts.png",
                    title=f"{self.instance}: heuristic fronts over the lower-bound set",
                )
            )
        return written


def validate_against_bounds(
    instance: Instance,
    *,
    algorithms: Sequence[str] = ALGORITHMS,
    variants: Sequence[str] = VARIANTS,
    budget: str = "300evals",
    seed: int = 1,
    rule: str = "energy",
    bound_time_limit: float = 40.0,
    quiet: bool = True,
    reason: str = "--against bounds",
) -> BoundValidation:
    """Heuristic fronts (planner evaluator) and their certified gaps (docs/bounds.md);
    ``reason``: why the bound set is the reference (the report's first line)."""
    from matec.bounds import certified_gap, lower_bound_set

    algorithms = parse_choices(algorithms, ALGORITHMS, "algorithm")
    variants = parse_choices(variants, VARIANTS, "variant")
    started = time.perf_counter()
    bounds = lower_bound_set(instance, time_limit=bound_time_limit)
    runs = run_heuristics(
        instance, algorithms, variants, budget, seed, evaluator="planner", rule=rule, quiet=quiet
    )
    fronts = {label: validated_points(instance, run) for label, run in runs.items()}
    gaps = {label: certified_gap(points, bounds) for label, points in fronts.items() if len(points)}
    rows = []
    for label, run in runs.items():
        gap = gaps.get(label)
        rows.append(
            {
                "front": label,
                "points": len(fronts[label]),
                **{
                    f"best_{g}": fronts[label][:, i].min() if len(fronts[label]) else np.nan
                    for i, g in enumerate(G)
                },
                **{f"gap_{g}": gap.ideal_widths[g] if gap else np.nan for g in G},
                "largest_weighted_gap": gap.largest_width if gap else np.nan,
                "evaluations": run.evaluations,
                "seconds": run.seconds,
            }
        )
    return BoundValidation(
        instance.name,
        bounds,
        fronts,
        gaps,
        pd.DataFrame(rows),
        {
            "budget": budget,
            "seed": seed,
            "rule": rule,
            "bound_time_limit": bound_time_limit,
            "wall": f"{time.perf_counter() - started:.1f}s",
        },
        reason,
    )
