"""Task-assignment variants side by side on the paper's 21x47 sets: certified gaps, CSS and HV.

For each instance and seed every chosen run (algorithm x variant, same budget and evaluator) is
made once; then, per instance, the median over the seeds of

- the **certified gap** of each front to the instance's lower-bound set (:mod:`matec.bounds`,
  computed once per instance, not counted in any run's time): ``(best G_i on the front - bound_i) /
  bound_i`` for G1 and G2 (the bound's status, proven or a dual bound at a time limit, is printed);
- the coverage **C(hybrid, paper variant)** of the same algorithm (:func:`matec.metrics.coverage`,
  1 = every point of the paper's front is weakly dominated by a hybrid point), and in how many seeds
  it is 1;
- the paper's Table 2 / Table 3 layouts (mean HV with one normalisation per instance and seed over
  the runs' fronts, mean CSS C(row, column)).

``--exact-check`` instead runs the hybrid variants on small instances whose exact front the MILP
refinement can prove (the reference case, 21x47 subsets of a few tasks) and reports how many exact
vectors each front holds, after how many distinct evaluations all of them had been evaluated, and
how many of the scenarios that reach them in the exact front were evaluated at all (a scenario can
be found while the planner's route of it misses the exact vector).

    nice .venv/bin/python scripts/bench_assignment.py --budget 120s --seeds 1 2 3 4 5
    nice .venv/bin/python scripts/bench_assignment.py \\
        --instances instances/paper-21x47-36t-5a.json --budget 20s --out out/bench-assignment
    nice .venv/bin/python scripts/bench_assignment.py --exact-check --budget 300evals --seeds 1 2 3
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from matec.assign import (
    Budget,
    CachedEvaluator,
    HeuristicResult,
    make_evaluator,
    run_alns,
    run_nsga2,
)
from matec.assign.seeding import SeedSettings
from matec.assign.variants import Variant
from matec.cli import run_reporting_errors
from matec.commands.arguments import (
    nonnegative_int,
    parse_checked,
    positive_seconds,
    read_result_table,
    tasks_by_agvs,
)
from matec.errors import MatecInputError
from matec.instance import Instance, load_instance
from matec.metrics import coverage, coverage_table, hypervolumes

ROOT = Path(__file__).resolve().parents[1]
Run = Callable[..., HeuristicResult]
RUNS: dict[str, tuple[Run, Variant]] = {
    "NSGA-II_hybrid": (run_nsga2, Variant.HYBRID),
    "NSGA-II_imp": (run_nsga2, Variant.IMPROVED),
    "NSGA-II_bench": (run_nsga2, Variant.BENCHMARK),
    "ALNS_hybrid": (run_alns, Variant.HYBRID),
    "ALNS_imp": (run_alns, Variant.IMPROVED),
    "ALNS_bench": (run_alns, Variant.BENCHMARK),
    # ablation: the hybrid variant without re-planning the makespan side with promotion
    "NSGA-II_hybrid-nopromote": (run_nsga2, Variant.HYBRID),
    "ALNS_hybrid-nopromote": (run_alns, Variant.HYBRID),
    # the hybrid variant with its front's ends re-planned (matec.assign.replanning; not default)
    "NSGA-II_hybrid-replan": (run_nsga2, Variant.HYBRID),
    "ALNS_hybrid-replan": (run_alns, Variant.HYBRID),
    # the hybrid with the makespan chain (matec.assign.candidates) as its G2-side starts
    "NSGA-II_hybrid-chain": (run_nsga2, Variant.HYBRID),
    "ALNS_hybrid-chain": (run_alns, Variant.HYBRID),
    # the default hybrid, named as in the chain's measurements: its seeds followed by capped
    # min-max starts and wait balancing on the plain planner's waits
    "NSGA-II_hybrid-nochain": (run_nsga2, Variant.HYBRID),
    "ALNS_hybrid-nochain": (run_alns, Variant.HYBRID),
    # ablation: the hybrid without the capped min-max starts (matec.assign.minmax)
    "NSGA-II_hybrid-nocap": (run_nsga2, Variant.HYBRID),
    "ALNS_hybrid-nocap": (run_alns, Variant.HYBRID),
}
#: keyword arguments of a run beyond its variant
RUN_OPTIONS: dict[str, dict[str, object]] = {
    "NSGA-II_hybrid-nopromote": {"promote": False},
    "ALNS_hybrid-nopromote": {"promote": False},
    "NSGA-II_hybrid-replan": {"replan": True},
    "ALNS_hybrid-replan": {"replan": True},
    "NSGA-II_hybrid-chain": {"seeding": SeedSettings(chain=True)},
    "ALNS_hybrid-chain": {"seeding": SeedSettings(chain=True)},
    "NSGA-II_hybrid-nochain": {"seeding": SeedSettings(chain=False)},
    "ALNS_hybrid-nochain": {"seeding": SeedSettings(chain=False)},
    "NSGA-II_hybrid-nocap": {"seeding": SeedSettings(capped=False)},
    "ALNS_hybrid-nocap": {"seeding": SeedSettings(capped=False)},
}
REFERENCE = "reference"
COVERAGE_COLUMNS = ["instance", "seed", "hybrid", "paper", "C_hybrid_paper", "C_paper_hybrid"]
OBJECTIVES = ["G1", "G2", "G3", "G4"]
FRONT_COLUMNS = ["instance", "seed", "run", *OBJECTIVES]
DEFAULT_RUNS = ["NSGA-II_hybrid", "NSGA-II_imp", "ALNS_hybrid", "ALNS_imp"]


def algorithm_of(label: str) -> str:
    """``NSGA-II_hybrid`` -> ``NSGA-II``."""
    return label.rsplit("_", 1)[0]


def run_seed(
    instance: Instance,
    labels: list[str],
    budget: Budget,
    seed: int,
    evaluator_name: str,
    quiet: bool,
) -> dict[str, HeuristicResult]:
    """Every chosen run once for one seed, each with a fresh evaluator (no shared cache, so a
    time budget buys every run the same work)."""
    results = {}
    for label in labels:
        algorithm, variant = RUNS[label]
        evaluator: CachedEvaluator = make_evaluator(evaluator_name, instance)
        load = os.getloadavg()[0]  # the machine's 1-minute load as the run starts
        results[label] = algorithm(
            instance,
            evaluator,
            budget,
            seed=seed,
            variant=variant,
            quiet=quiet,
            **RUN_OPTIONS.get(label, {}),
        )
        results[label].stats["load"] = round(load, 1)
    return results


def gap_rows(
    instance: Instance,
    seed: int,
    results: dict[str, HeuristicResult],
    bound_set: object | None,
    settings: dict[str, str],
) -> list[dict]:
    """One row per run: the run's ``settings`` (budget, evaluator), front size, best G1..G4,
    certified gaps, the load (HV: :func:`refresh`)."""
    from matec.bounds import certified_gap

    rows = []
    for label, result in results.items():
        points = result.points()
        row = {
            "instance": instance.name,
            "T": len(instance.tasks),
            "V": len(instance.agvs),
            "seed": seed,
            "run": label,
            **settings,
            "points": len(points),
            "HV": 0.0,
            "evaluations": result.evaluations,
            "distinct": result.distinct,
            "seconds": round(result.seconds, 1),
            "load": result.stats.get("load", np.nan),
        }
        for i, g in enumerate(("G1", "G2", "G3", "G4")):
            row[f"best_{g}"] = float(points[:, i].min()) if len(points) else np.nan
        if bound_set is not None and len(points):
            widths = certified_gap(points, bound_set).ideal_widths
            row |= {f"gap_{g}": widths[g] for g in ("G1", "G2", "G3", "G4")}
            for g in ("G1", "G2"):
                bound = bound_set.ideal[g]  # type: ignore[attr-defined]
                row |= {f"bound_{g}": float(bound.value), f"bound_{g}_status": str(bound.status)}
        rows.append(row)
    return rows


def front_rows(instance: Instance, seed: int, results: dict[str, HeuristicResult]) -> list[dict]:
    """Every front point of every run (the resumable record: HV and CSS are recomputed from it)."""
    return [
        {
            "instance": instance.name,
            "seed": seed,
            "run": label,
            **dict(zip(OBJECTIVES, p, strict=True)),
        }
        for label, result in results.items()
        for p in result.points().tolist()
    ]


def fronts_of(
    runs: pd.DataFrame, fronts: pd.DataFrame, instance: str, seed: int
) -> dict[str, np.ndarray]:
    """The fronts of every run recorded for ``(instance, seed)`` (an empty front: no rows)."""
    labels = runs.loc[(runs["instance"] == instance) & (runs["seed"] == seed), "run"]
    mine = fronts[(fronts["instance"] == instance) & (fronts["seed"] == seed)]
    return {
        label: mine.loc[mine["run"] == label, OBJECTIVES].to_numpy(dtype=float).reshape(-1, 4)
        for label in labels
    }


def hybrid_coverage_rows(instance: str, seed: int, fronts: dict[str, np.ndarray]) -> list[dict]:
    """C(hybrid, paper variant) of the same algorithm and the reverse, per seed."""
    rows = []
    for label, mine in fronts.items():
        if RUNS[label][1] is not Variant.HYBRID:
            continue
        for other, paper in fronts.items():
            if RUNS[other][1] is Variant.HYBRID or algorithm_of(other) != algorithm_of(label):
                continue
            if len(paper) and len(mine):
                rows.append(
                    {
                        "instance": instance,
                        "seed": seed,
                        "hybrid": label,
                        "paper": other,
                        "C_hybrid_paper": coverage(mine, paper),
                        "C_paper_hybrid": coverage(paper, mine),
                    }
                )
    return rows


def gap_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Median certified G1 / G2 gap (%) per instance and run, runs side by side."""
    columns = [c for c in ("gap_G1", "gap_G2") if c in runs]
    wide = runs.pivot_table(index=["T", "V"], columns="run", values=columns, aggfunc="median")
    wide = (100 * wide).round(1)
    wide.columns = [f"{run} {col.removeprefix('gap_')} %" for col, run in wide.columns]
    return wide.sort_index(level=["T", "V"])


def coverage_summary(cov: pd.DataFrame) -> pd.DataFrame:
    """Per instance and pair: median C(hybrid, paper), seeds with C = 1, median C(paper, hybrid)."""
    grouped = cov.groupby(["instance", "hybrid", "paper"])
    return pd.DataFrame(
        {
            "median C(hybrid,paper)": grouped["C_hybrid_paper"].median().round(2),
            "seeds C=1": grouped["C_hybrid_paper"].apply(
                lambda c: f"{int((c >= 1).sum())}/{len(c)}"
            ),
            "median C(paper,hybrid)": grouped["C_paper_hybrid"].median().round(2),
        }
    ).reset_index()


def paper_tables(
    runs: pd.DataFrame, css: pd.DataFrame, labels: list[str]
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Mean HV (Table 2 layout) and mean C(row, column) (Table 3 layout)."""
    hv = runs.pivot_table(index=["T", "V"], columns="run", values="HV", aggfunc="mean")
    table2 = hv[labels].sort_index(level=["V", "T"]).round(3)
    ordered = css.sort_values(["V", "T"], kind="stable")
    table3 = ordered.groupby(["V", "T", "row"], sort=False)[labels].mean().round(2).reset_index()
    return table2, table3.rename(columns={"V": "AGVs", "T": "Tasks", "row": "Algorithms"})


def load_bounds(instance: Instance, time_limit: float) -> object:
    """The instance's lower-bound set (printed with how each ideal bound was obtained)."""
    from matec.bounds import lower_bound_set

    started = time.perf_counter()
    bounds = lower_bound_set(instance, time_limit=time_limit)
    shown = ", ".join(
        f"{g} {b.value:g} ({b.status})" for g, b in bounds.ideal.items() if g in ("G1", "G2")
    )
    print(
        f"  {instance.name}: lower bounds {shown}, {time.perf_counter() - started:.0f} s",
        flush=True,
    )
    return bounds


class Record:
    """The benchmark's rows so far: runs, coverages and fronts (``--out``'s three CSV files;
    ``--resume`` reads them back and skips every (instance, seed, run) already there)."""

    FILES = {"runs": "bench-runs.csv", "cov": "bench-coverage.csv", "fronts": "bench-fronts.csv"}

    def __init__(self, runs: pd.DataFrame, cov: pd.DataFrame, fronts: pd.DataFrame) -> None:
        self.runs, self.cov, self.fronts = runs, cov, fronts

    @classmethod
    def empty(cls) -> Record:
        return cls(
            pd.DataFrame(columns=["instance", "seed", "run"]),
            pd.DataFrame(columns=COVERAGE_COLUMNS),
            pd.DataFrame(columns=FRONT_COLUMNS),
        )

    @classmethod
    def read(cls, folder: Path) -> Record:
        """The rows in ``folder`` (none there: empty); a runs file needs its fronts file."""
        paths = {k: folder / name for k, name in cls.FILES.items()}
        if not paths["runs"].exists():
            return cls.empty()
        if not paths["fronts"].exists():
            raise SystemExit(
                f"--resume: {paths['runs']} has no {cls.FILES['fronts']} beside it (written by "
                "this script since runs are resumable); rerun without --resume into a new folder"
            )
        runs = read_result_table(paths["runs"], "--resume", ["instance", "seed", "run"])
        fronts = read_result_table(paths["fronts"], "--resume", FRONT_COLUMNS)
        cov = coverage_rows(paths["cov"], "--resume") if paths["cov"].exists() else cls.empty().cov
        return cls(runs, cov, fronts)

    def check_settings(self, settings: dict[str, str]) -> None:
        """Refuse to add runs made under other settings than the recorded ones (``--budget``,
        ``--evaluator``): their rows would sit in one median. Rows of files written before these
        columns existed carry no settings and are not checked."""
        for column, value in settings.items():
            if column not in self.runs:
                continue
            other = sorted({str(v) for v in self.runs[column].dropna()} - {value})
            if other:
                option = f"--{column}"
                raise MatecInputError(
                    option, f"the rows to resume were made with {column} {other[0]}, not {value}"
                )

    def done(self, instance: str, seed: int) -> set[str]:
        """The runs recorded for ``(instance, seed)``."""
        mine = self.runs[(self.runs["instance"] == instance) & (self.runs["seed"] == seed)]
        return set(mine["run"])

    def add(self, instance: Instance, seed: int, rows: list[dict], points: list[dict]) -> None:
        """New runs of one (instance, seed), then its HV and coverages recomputed over all of
        its recorded fronts."""
        name = instance.name
        self.runs = _joined(self.runs, pd.DataFrame(rows))
        self.fronts = _joined(self.fronts, pd.DataFrame(points, columns=FRONT_COLUMNS))
        fronts = fronts_of(self.runs, self.fronts, name, seed)
        hv = hypervolumes({k: v for k, v in fronts.items() if len(v)})
        mine = (self.runs["instance"] == name) & (self.runs["seed"] == seed)
        self.runs.loc[mine, "HV"] = [hv.get(r, 0.0) for r in self.runs.loc[mine, "run"]]
        kept = self.cov[~((self.cov["instance"] == name) & (self.cov["seed"] == seed))]
        new = pd.DataFrame(hybrid_coverage_rows(name, seed, fronts), columns=COVERAGE_COLUMNS)
        self.cov = _joined(kept, new)

    def css_parts(self, instances: list[Instance], labels: list[str]) -> list[pd.DataFrame]:
        """The Table 3 rows (C(row, column) over ``labels``) of every (instance, seed) whose
        fronts of all ``labels`` are recorded and non-empty."""
        parts = []
        for instance in instances:
            for seed in sorted(set(self.runs.loc[self.runs["instance"] == instance.name, "seed"])):
                fronts = fronts_of(self.runs, self.fronts, instance.name, seed)
                chosen = {k: fronts[k] for k in labels if k in fronts}
                if len(chosen) == len(labels) and all(len(f) for f in chosen.values()):
                    table = coverage_table(chosen).rename_axis("row").reset_index()
                    table.insert(0, "T", len(instance.tasks))
                    table.insert(0, "V", len(instance.agvs))
                    parts.append(table)
        return parts

    def write(self, folder: Path) -> None:
        """The three CSV files (written after every (instance, seed), so a stopped session
        keeps what it finished)."""
        folder.mkdir(parents=True, exist_ok=True)
        for key, name in self.FILES.items():
            getattr(self, key).to_csv(folder / name, index=False)


def _joined(old: pd.DataFrame, new: pd.DataFrame) -> pd.DataFrame:
    """``old`` then ``new`` (an empty side left out, so the columns' types stay)."""
    parts = [f for f in (old, new) if len(f)]
    return pd.concat(parts, ignore_index=True) if parts else new if len(new.columns) else old


def bench(args: argparse.Namespace) -> None:
    """The side-by-side benchmark on the chosen instances (``--resume``: only the runs that
    ``--out`` does not hold yet)."""
    budget = Budget.parse(args.budget)
    print(
        f"budget {budget} per run, seeds {args.seeds}, evaluator {args.evaluator}, runs "
        f"{', '.join(args.runs)}, {len(args.instances)} instance(s); gaps against matec.bounds "
        "(median over seeds); HV normalised per instance and seed over the runs' fronts"
    )
    settings = {"budget": str(budget), "evaluator": args.evaluator}
    record = Record.read(args.out) if args.resume else Record.empty()
    record.check_settings(settings)
    instances = []
    started = time.perf_counter()
    for path in args.instances:
        instance = load_instance(path)
        instances.append(instance)
        todo = {
            seed: [r for r in args.runs if r not in record.done(instance.name, seed)]
            for seed in args.seeds
        }
        skipped = sum(len(args.runs) - len(labels) for labels in todo.values())
        if skipped:
            print(f"  {instance.name}: {skipped} run(s) already in {args.out}, skipped")
        if not any(todo.values()):
            continue
        bound_set = None if args.no_bounds else load_bounds(instance, args.bound_time_limit)
        for seed, labels in todo.items():
            if not labels:
                continue
            results = run_seed(instance, labels, budget, seed, args.evaluator, args.quiet)
            record.add(
                instance,
                seed,
                gap_rows(instance, seed, results, bound_set, settings),
                front_rows(instance, seed, results),
            )
            if args.out:
                record.write(args.out)
            print(
                f"  {instance.name} seed {seed}: done, {time.perf_counter() - started:.0f} s "
                "so far",
                flush=True,
            )
    names = {i.name for i in instances}
    runs = record.runs[record.runs["instance"].isin(names) & record.runs["run"].isin(args.runs)]
    cov = record.cov[record.cov["instance"].isin(names)]
    css_parts = record.css_parts(instances, args.runs)
    with pd.option_context("display.width", 250, "display.max_columns", 40):
        if "gap_G1" in runs:
            print("\nmedian certified gap to the lower-bound set, % (lower is better)")
            print(gap_table(runs).to_string())
        if len(cov):
            print("\nC(hybrid, paper variant of the same algorithm)")
            print(coverage_summary(cov).to_string(index=False))
        if css_parts:
            table2, table3 = paper_tables(runs, pd.concat(css_parts, ignore_index=True), args.runs)
            print("\nTable 2 layout: mean HV (higher is better)")
            print(table2.to_string())
            print("\nTable 3 layout: mean CSS C(row, column)")
            print(table3.to_string(index=False))
        if len(runs):
            medians = runs.groupby("run")[["points", "evaluations", "seconds"]].median()
            print(f"\nmedian per run over all instances and seeds: {medians.to_dict()}")
    print(f"total {time.perf_counter() - started:.0f} s")
    if args.out:
        record.write(args.out)
        print(f"wrote {args.out}/{', '.join(Record.FILES.values())}")


def subset(text: str) -> str:
    """An argparse ``type=`` of ``--subsets``: ``reference`` or a size ``TxV``."""
    if text != REFERENCE:
        try:
            tasks_by_agvs(text)
        except argparse.ArgumentTypeError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is neither {REFERENCE!r} nor TxV (tasks x AGVs, e.g. 8x3)"
            ) from None
    return text


def exact_instances(subsets: list[str]) -> list[Instance]:
    """``reference`` (the paper's 10x10 case) and 21x47 task subsets ``TxV`` (the layout
    generator, seed 1)."""
    from matec.layouts import layout_instance, paper_layout

    instances = []
    for text in subsets:
        if text == REFERENCE:
            instances.append(load_instance(ROOT / "instances" / "paper-10x10-5t-3a.json"))
            continue
        n_tasks, n_agvs = tasks_by_agvs(text)
        name = f"paper-21x47-{n_tasks}t-{n_agvs}a-s1"
        instances.append(
            layout_instance(paper_layout(), name=name, n_tasks=n_tasks, n_agvs=n_agvs, seed=1)
        )
    return instances


def first_complete(
    evaluator: CachedEvaluator, result: HeuristicResult, exact: set[tuple[float, ...]]
) -> int | None:
    """The number of distinct evaluations (the planner's, then the exact polish's MILP solves)
    after which every exact vector had been evaluated."""
    polished = (result.stats.get("polish") or {}).get("solved", [])
    vectors = [tuple(e.vector().tolist()) if e.ok else None for e in evaluator.cache.values()]
    vectors += [tuple(s["vector"]) if s["vector"] else None for s in polished]
    missing = set(exact)
    for count, vector in enumerate(vectors, start=1):
        missing.discard(vector)
        if not missing:
            return count
    return None


def exact_check(args: argparse.Namespace) -> None:
    """Hybrid runs against exact fronts: are all exact vectors found, and after how much work."""
    from contextlib import nullcontext

    from matec.milp.formulation import SolverSettings
    from matec.refine.store import open_store
    from matec.validate import exact_front

    budget = Budget.parse(args.budget)
    settings = SolverSettings(time_limit=args.exact_time_limit)
    path = args.out / "bench-exact.csv" if args.out else None
    earlier = None  # the rows --append keeps, read before the work (not after it)
    if path is not None and args.append and path.exists():
        earlier = read_result_table(path, "--append", ["instance"])
    rows = []
    for instance in exact_instances(args.subsets):
        started = time.perf_counter()
        with open_store(args.store) if args.store else nullcontext() as store:
            front = exact_front(instance, settings=settings, store=store)
        exact = {tuple(float(v) for v in p) for p in front.points}
        print(
            f"  {instance.name}: exact front {len(exact)} vectors "
            f"({'proven' if front.proven else 'NOT proven'}), {time.perf_counter() - started:.0f}"
            " s",
            flush=True,
        )
        for label in [r for r in args.runs if RUNS[r][1] is Variant.HYBRID]:
            algorithm, variant = RUNS[label]
            for seed in args.seeds:
                evaluator = make_evaluator(args.evaluator, instance)
                result = algorithm(
                    instance, evaluator, budget, seed=seed, variant=variant, quiet=True
                )
                found = exact & {tuple(float(v) for v in p) for p in result.points()}
                polished = result.stats.get("polish")
                rows.append(
                    {
                        "instance": instance.name,
                        "run": label,
                        "seed": seed,
                        "exact_vectors": len(exact),
                        "found": len(found),
                        "exact_scenarios_evaluated": sum(
                            k in evaluator.cache for k in set(front.keys)
                        ),
                        "distinct_evaluations_to_all": first_complete(evaluator, result, exact),
                        "milp_polish_solves": len(polished["solved"]) if polished else 0,
                        "evaluations": result.evaluations,
                        "proven": front.proven,
                    }
                )
    table = pd.DataFrame(rows)
    print(table.to_string(index=False))
    if path is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        if earlier is not None:  # earlier instances kept, these replaced
            table = pd.concat([earlier[~earlier["instance"].isin(table["instance"])], table])
        table.to_csv(path, index=False)
        print(f"wrote {path} ({len(table)} rows)")


def bound_columns(runs: pd.DataFrame) -> pd.DataFrame:
    """The G1 / G2 bound per run row: stored, or (older files) ``best / (1 + gap)``."""
    runs = runs.copy()
    for g in ("G1", "G2"):
        derived = runs[f"best_{g}"] / (1 + runs[f"gap_{g}"])
        runs[f"bound_{g}"] = runs.get(f"bound_{g}", derived).fillna(derived)
    return runs


def markdown_tables(runs: pd.DataFrame, cov: pd.DataFrame) -> str:
    """The docs' tables: per algorithm and set, the median certified G1 / G2 gaps of hybrid and
    the paper's variants side by side, and in how many seeds C(hybrid, paper) = 1."""
    runs = bound_columns(runs)
    lines = []
    for algorithm in sorted({algorithm_of(r) for r in runs["run"]}, reverse=True):
        mine = runs[runs["run"].map(algorithm_of) == algorithm]
        labels = [r for r in RUNS if r in set(mine["run"])]
        hybrid = next((r for r in labels if RUNS[r][1] is Variant.HYBRID), None)
        papers = [r for r in labels if RUNS[r][1] is not Variant.HYBRID]
        if hybrid is None:
            continue
        head = ["T", "V", "seeds", "G1 bound", "G2 bound"]
        for g in ("G1", "G2"):
            head += [f"{g} gap {r.split('_')[1]}" for r in labels]
        head += [f"C({hybrid.split('_')[1]}, {r.split('_')[1]}) = 1" for r in papers]
        lines += [f"{algorithm}:", "", "| " + " | ".join(head) + " |"]
        lines.append("|" + "---:|" * len(head))
        for (t, v), group in mine.groupby(["T", "V"]):
            medians = group.groupby("run")[["gap_G1", "gap_G2"]].median()
            cells = [str(t), str(v), str(group["seed"].nunique())]
            cells += [f"{group[f'bound_{g}'].median():.0f}" for g in ("G1", "G2")]
            for g in ("G1", "G2"):
                best = medians[f"gap_{g}"].min()
                for r in labels:
                    value = medians.loc[r, f"gap_{g}"] if r in medians.index else np.nan
                    text = f"{100 * value:.1f} %"
                    cells.append(f"**{text}**" if value == best else text)
            name = group["instance"].iloc[0]
            for r in papers:
                c = cov[(cov["instance"] == name) & (cov["hybrid"] == hybrid) & (cov["paper"] == r)]
                cells.append(f"{int((c['C_hybrid_paper'] >= 1).sum())} of {len(c)}")
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def coverage_rows(path: Path, option: str = "--report") -> pd.DataFrame:
    """The coverage CSV beside a runs CSV; no rows (runs without a paper variant) when empty."""
    if path.exists() and not path.read_text(encoding="utf-8", errors="replace").strip():
        return pd.DataFrame(columns=COVERAGE_COLUMNS)
    return read_result_table(path, option, COVERAGE_COLUMNS, numbers=COVERAGE_COLUMNS[-2:])


def coverage_beside(runs: Path) -> Path:
    """The coverage CSV of a runs CSV: 'runs' replaced by 'coverage' in its name."""
    if "runs" not in runs.name:
        raise MatecInputError(
            "--report",
            f"{runs} has no 'runs' in its name, so no coverage file beside it (bench-runs.csv "
            "-> bench-coverage.csv); give the runs CSV",
        )
    return runs.with_name(runs.name.replace("runs", "coverage"))


def report(args: argparse.Namespace) -> None:
    """Print the docs' tables from the CSV files of earlier runs (``--out`` writes them joined)."""
    numbers = ["seed", "T", "V", "best_G1", "best_G2", "gap_G1", "gap_G2"]
    runs = pd.concat(
        [
            read_result_table(p, "--report", ["run", "instance"], numbers=numbers)
            for p in args.report
        ],
        ignore_index=True,
    )
    cov = pd.concat([coverage_rows(coverage_beside(p)) for p in args.report], ignore_index=True)
    tables = markdown_tables(runs, cov)
    if not tables.strip():
        hybrids = [r for r, (_, variant) in RUNS.items() if variant is Variant.HYBRID]
        raise MatecInputError(
            "--report",
            f"no rows of a hybrid run ({', '.join(hybrids)}) in "
            f"{', '.join(map(str, args.report))}: the tables compare those with the paper's",
        )
    print(tables)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        runs.to_csv(args.out / "bench-runs.csv", index=False)
        cov.to_csv(args.out / "bench-coverage.csv", index=False)
        print(f"wrote {args.out}/bench-runs.csv and bench-coverage.csv")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    shipped = sorted(str(p) for p in (ROOT / "instances").glob("paper-21x47-*.json"))
    parser.add_argument("--instances", nargs="+", default=shipped)
    parser.add_argument("--runs", nargs="+", default=DEFAULT_RUNS, choices=list(RUNS))
    parser.add_argument("--budget", default="120s", help="per run (default 120s)")
    parser.add_argument("--seeds", type=nonnegative_int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--evaluator", default="planner", choices=["relaxation", "planner"])
    parser.add_argument(
        "--bound-time-limit",
        type=positive_seconds,
        default=30.0,
        help="time limit of the lower-bound solves per instance (default 30)",
    )
    parser.add_argument("--no-bounds", action="store_true", help="skip the certified gaps")
    parser.add_argument(
        "--exact-check",
        action="store_true",
        help="hybrid runs against exact fronts instead (reference case + subsets)",
    )
    parser.add_argument(
        "--subsets",
        type=subset,
        nargs="+",
        default=[REFERENCE, "5x3", "6x3", "7x3", "8x3"],
        metavar="TxV",
        help="--exact-check: `reference` (the paper's 10x10 case) and 21x47 task subsets "
        "(default reference 5x3 6x3 7x3 8x3)",
    )
    parser.add_argument(
        "--exact-time-limit",
        type=positive_seconds,
        default=60.0,
        help="--exact-check: seconds per MILP solver call of the exact fronts (default 60)",
    )
    parser.add_argument(
        "--store",
        type=Path,
        help="--exact-check: results store (SQLite) of the exact fronts' solves, reused by later "
        "runs",
    )
    parser.add_argument("--out", type=Path, help="folder for the CSV files")
    parser.add_argument(
        "--append",
        action="store_true",
        help="--exact-check: keep the other instances' rows of an existing bench-exact.csv",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="with --out: keep its rows and make only the (instance, seed, run) not yet there",
    )
    parser.add_argument("--quiet", action="store_true")
    parser.add_argument(
        "--report",
        type=Path,
        nargs="+",
        metavar="RUNS_CSV",
        help="no runs: print the docs' tables from runs CSV files (bench-runs.csv of earlier "
        "runs; the coverage file beside each, 'runs' replaced by 'coverage' in its name)",
    )
    args = parse_checked(parser, files=("--store",), folders=("--out",))
    if args.resume and not args.out:
        parser.error("--resume needs --out (the folder whose rows are kept)")
    if args.report:
        report(args)
    elif args.exact_check:
        exact_check(args)
    else:
        bench(args)


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_assignment.py"))
