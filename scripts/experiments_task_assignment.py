"""The paper's Tables "task assignment HV" and "CSS": NSGA-II and ALNS, improved vs benchmark.

For every instance (default: the nine 21x47 sets) and every seed, the four algorithms
(ALNS_benchmark, ALNS_improved, NSGA-II_benchmark, NSGA-II_improved) run once each with the planner
evaluator (energy rule) and the same ``--budget``; each front is written to
``fronts/<instance>/seed<k>/<algorithm>.csv``. The tables are then computed *from those files*
(:func:`summarise`), so every number in them can be recomputed from the run's output:

* HV: for each (instance, seed) the four fronts share one normalisation (matec.metrics: ideal and
  nadir of their union, reference 1.1); the table gives the mean over seeds;
* CSS: ``C(row, column)`` (the share of the column's points weakly dominated by a point of the
  row's front, the paper's equation), mean over seeds.

The paper ran 30 task combinations x 20 minutes per set; ``--combinations N`` adds task sets drawn
on the same layout (combination 1 is the shipped file, combination c > 1 is the paper layout with
task seed 2025 + c - 1), ``--seeds`` runs several seeds per combination. Writes ``runs.csv``
(one row per run), ``hv_table.csv/.md``, ``css_table.csv/.md`` and ``css_runs.csv`` to ``--out``.

    .venv/bin/python scripts/experiments_task_assignment.py [--budget 40evals] [--seeds 1]
        [--combinations 1] [--instances ...] [--out out/experiments/task_assignment]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from experiments_priority_rules import ROOT, markdown_table, select_instances
from matec.instance import Instance, load_instance
from matec.metrics import coverage_table, hypervolumes
from matec.objectives import OBJECTIVE_NAMES
from matec.outputs import folder_name

G = list(OBJECTIVE_NAMES)
# Paper order of the columns: (label, algorithm, variant).
ALGORITHMS = (
    ("ALNS_benchmark", "alns", "benchmark"),
    ("ALNS_improved", "alns", "improved"),
    ("NSGA-II_benchmark", "nsga2", "benchmark"),
    ("NSGA-II_improved", "nsga2", "improved"),
)
LABELS = [label for label, _, _ in ALGORITHMS]
TASK_SEED = 2025
# The paper's task-assignment HV table: (|T|, |V|) -> HV in the order of LABELS (its own scale).
PAPER_HV = {
    (36, 5): (0.102, 0.106, 0.118, 0.117),
    (72, 5): (1.991, 2.939, 4.479, 5.073),
    (100, 5): (5.128, 9.706, 9.740, 13.532),
    (36, 8): (0.195, 0.229, 0.331, 0.701),
    (72, 8): (1.057, 1.448, 1.683, 1.862),
    (100, 8): (3.380, 5.084, 5.940, 6.720),
    (36, 10): (0.430, 0.440, 0.550, 0.620),
    (72, 10): (8.704, 10.002, 12.484, 12.655),
    (100, 10): (2.212, 3.016, 3.902, 4.226),
}

_ = np.nan
# The paper's CSS table: (|T|, |V|) -> rows C(row, .) in the order of LABELS (diagonal empty).
PAPER_CSS = {
    (36, 5): (
        (_, 0.85, 0.44, 0.70),
        (0.92, _, 0.91, 0.83),
        (0.80, 0.85, _, 1.0),
        (0.80, 0.83, 0.86, _),
    ),
    (72, 5): ((_, 0.38, 0, 0), (1.0, _, 0, 0), (1.0, 1.0, _, 0.88), (1.0, 1.0, 1.0, _)),
    (100, 5): ((_, 0.01, 0, 0), (1.0, _, 0.18, 0), (1.0, 0.93, _, 0.30), (1.0, 1.0, 1.0, _)),
    (36, 8): ((_, 0.57, 0, 0), (1.0, _, 0, 0), (0.75, 0.53, _, 0), (1.0, 1.0, 1.0, _)),
    (72, 8): ((_, 0.63, 0, 0), (1.0, _, 0.07, 0.04), (1.0, 0.93, _, 0.91), (0.99, 1.0, 0.98, _)),
    (100, 8): ((_, 0.12, 0, 0), (1.0, _, 0.03, 0.02), (1.0, 0.93, _, 0.76), (1.0, 1.0, 0.98, _)),
    (36, 10): ((_, 0.52, 0, 0), (1.0, _, 0.01, 0), (1.0, 1.0, _, 0.75), (1.0, 1.0, 1.0, _)),
    (72, 10): ((_, 0.46, 0, 0), (1.0, _, 0, 0.04), (1.0, 1.0, _, 0.90), (1.0, 1.0, 0.98, _)),
    (100, 10): ((_, 0.22, 0, 0), (1.0, _, 0, 0), (1.0, 1.0, _, 0.89), (1.0, 1.0, 0.98, _)),
}


def combinations(path: Path, count: int) -> Iterator[tuple[int, Instance]]:
    """The shipped instance, then ``count - 1`` task sets drawn on the paper layout."""
    from matec.layouts import layout_instance, paper_layout

    base = load_instance(path)
    yield 1, base
    for c in range(2, count + 1):
        yield (
            c,
            layout_instance(
                paper_layout(),
                name=f"{base.name}-c{c}",
                n_tasks=len(base.tasks),
                n_agvs=len(base.agvs),
                seed=TASK_SEED + c - 1,
                parameters=base.parameters,
            ),
        )


def front_file(out: Path, instance: str, seed: int, label: str) -> Path:
    """Where one run's front is written."""
    return out / "fronts" / folder_name(instance) / f"seed{seed}" / f"{label}.csv"


def run(
    paths: Sequence[Path], budget: str, seeds: Sequence[int], n_combinations: int, out: Path
) -> pd.DataFrame:
    """Every algorithm on every (instance, combination, seed); write the fronts and runs.csv."""
    from matec.assign import make_evaluator, run_alns, run_nsga2

    runners = {"alns": run_alns, "nsga2": run_nsga2}
    rows = []
    total = len(paths) * n_combinations * len(seeds) * len(ALGORITHMS)
    bar = tqdm(total=total, desc="task assignment", unit="run", file=sys.stderr)
    for path in paths:
        base = load_instance(path)
        for combination, instance in combinations(path, n_combinations):
            for seed in seeds:
                for label, algorithm, variant in ALGORITHMS:
                    evaluator = make_evaluator("planner", instance, rule="energy")
                    result = runners[algorithm](
                        instance, evaluator, budget, seed=seed, variant=variant
                    )
                    target = front_file(out, instance.name, seed, label)
                    target.parent.mkdir(parents=True, exist_ok=True)
                    result.table().to_csv(target, index=False)
                    rows.append(
                        {
                            "set": base.name,
                            "instance": instance.name,
                            "combination": combination,
                            "tasks": len(instance.tasks),
                            "agvs": len(instance.agvs),
                            "seed": seed,
                            "algorithm": label,
                            "points": len(result.front),
                            "evaluations": result.evaluations,
                            "distinct": result.distinct,
                            "seconds": result.seconds,
                            "front_file": str(target.relative_to(out)),
                        }
                    )
                    bar.update(1)
    bar.close()
    frame = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out / "runs.csv", index=False)
    return frame


def read_fronts(out: Path, group: pd.DataFrame) -> dict[str, np.ndarray]:
    """The four fronts of one (instance, seed) from their CSV files, in the paper's order."""
    by_label = dict(zip(group["algorithm"], group["front_file"], strict=True))
    return {label: pd.read_csv(out / by_label[label])[G].to_numpy(float) for label in LABELS}


def summarise(out: Path) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """HV per run, the HV table, CSS per run and the CSS table, all from the files in ``out``."""
    runs = pd.read_csv(out / "runs.csv")
    hv_rows, css_rows = [], []
    for (name, seed), group in runs.groupby(["instance", "seed"], sort=False):
        fronts = read_fronts(out, group)
        first = group.iloc[0]
        keys = {
            "set": first["set"],
            "instance": name,
            "tasks": first["tasks"],
            "agvs": first["agvs"],
            "seed": seed,
        }
        present = {k: v for k, v in fronts.items() if len(v)}
        hv = hypervolumes(present) if present else {}
        hv_rows += [{**keys, "algorithm": label, "HV": hv.get(label, 0.0)} for label in LABELS]
        css = coverage_table(fronts) if all(len(v) for v in fronts.values()) else None
        for row_label in LABELS:
            for col_label in LABELS:
                value = np.nan if css is None else css.loc[row_label, col_label]
                css_rows.append({**keys, "row": row_label, "column": col_label, "C": value})
    hv_runs, css_runs = pd.DataFrame(hv_rows), pd.DataFrame(css_rows)
    hv_table = (
        hv_runs.groupby(["set", "tasks", "agvs", "algorithm"], sort=False)["HV"]
        .mean()
        .unstack("algorithm")[LABELS]
        .reset_index()
    )
    hv_table.insert(0, "T", hv_table.pop("tasks"))
    hv_table.insert(1, "V", hv_table.pop("agvs"))
    for i, label in enumerate(LABELS):
        hv_table[f"paper_{label}"] = [
            PAPER_HV.get((int(t), int(v)), (np.nan,) * 4)[i]
            for t, v in zip(hv_table["T"], hv_table["V"], strict=True)
        ]
    css_table = (
        css_runs.groupby(["set", "agvs", "tasks", "row", "column"], sort=False)["C"]
        .mean()
        .unstack("column")[LABELS]
        .reset_index()
        .rename(columns={"agvs": "AGVs", "tasks": "Tasks", "row": "Algorithm"})
    )
    for j, label in enumerate(LABELS):
        css_table[f"paper_{label}"] = [
            PAPER_CSS[(int(t), int(v))][LABELS.index(row)][j]
            if (int(t), int(v)) in PAPER_CSS
            else np.nan
            for t, v, row in zip(
                css_table["Tasks"], css_table["AGVs"], css_table["Algorithm"], strict=True
            )
        ]
    return hv_runs, hv_table, css_runs, css_table


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--instances",
        help="comma-separated instance names or paths (default: the nine paper-21x47 sets)",
    )
    parser.add_argument(
        "--budget",
        default="40evals",
        help="per run: evaluations (reproducible, e.g. 40evals) or wall time "
        "(e.g. 20s); paper: 20 minutes; default 40evals",
    )
    parser.add_argument("--seeds", type=int, default=1, help="seeds 1..N per combination")
    parser.add_argument(
        "--combinations",
        type=int,
        default=1,
        help="task sets per instance (paper: 30; default 1 = the shipped file)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "out" / "experiments" / "task_assignment",
        help="output folder",
    )
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.combinations < 1:
        parser.error("--seeds and --combinations must be at least 1")
    started = time.perf_counter()
    runs = run(
        select_instances(args.instances),
        args.budget,
        list(range(1, args.seeds + 1)),
        args.combinations,
        args.out,
    )
    hv_runs, hv_table, css_runs, css_table = summarise(args.out)
    hv_runs.to_csv(args.out / "hv_runs.csv", index=False)
    css_runs.to_csv(args.out / "css_runs.csv", index=False)
    hv_table.to_csv(args.out / "hv_table.csv", index=False)
    css_table.to_csv(args.out / "css_table.csv", index=False)
    header = (
        f"Task assignment: budget {args.budget} per run, {args.seeds} seed(s), "
        f"{args.combinations} task combination(s) per set, planner evaluator (energy rule), "
        f"{time.perf_counter() - started:.0f} s wall for {len(runs)} runs.\n\n"
    )
    (args.out / "hv_table.md").write_text(header + markdown_table(hv_table), encoding="utf-8")
    (args.out / "css_table.md").write_text(
        header + markdown_table(css_table, digits=2), encoding="utf-8"
    )
    print(
        header
        + "HV (mean over seeds and combinations; normalised per run group):\n"
        + markdown_table(hv_table)
        + "\nCSS C(row, column):\n"
        + markdown_table(css_table, digits=2)
    )
    print(
        f"wrote runs.csv, hv_runs.csv, hv_table.*, css_runs.csv, css_table.* and fronts/ to "
        f"{args.out}/"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
