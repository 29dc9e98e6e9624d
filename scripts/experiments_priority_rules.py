"""The paper's Table "priority rules": the planner with the benchmark rule vs the proposed rule.

For every instance (default: the nine 21x47 sets in instances/), draw ``--scenarios`` random
scenarios (a random task order cut into one non-empty list per AGV; seeded), plan each with the
``arrival`` rule (the paper's benchmark: the AGV that arrives first at a conflict goes first) and
the ``energy`` rule (the paper's proposal: the priority order with the least wasted energy), check
every schedule with the validator and take G1..G4 from the validator's recomputation.

Per instance, the hypervolume of each rule's point set uses one normalisation shared by the two
rules (matec.metrics: ideal/nadir of their union, reference 1.1), over the scenarios that *both*
rules planned. The paper averages 50 combinations per set; we report one set of ``--scenarios``
draws per instance. Writes to ``--out``:

* ``runs.csv``    one row per (instance, scenario, rule): key, ok, G1..G4, wasted energy, seconds;
* ``table.csv`` / ``table.md``  the summary, computed from ``runs.csv`` by :func:`summarise`.

    .venv/bin/python scripts/experiments_priority_rules.py [--scenarios 50] [--seed 1]
        [--instances paper-21x47-36t-5a,...] [--out out/experiments/priority_rules]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from matec.instance import Instance, load_instance
from matec.metrics import hypervolumes
from matec.objectives import OBJECTIVE_NAMES
from matec.scenario import Scenario
from matec.validator import validate_schedule

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_INSTANCES = tuple(f"paper-21x47-{t}t-{v}a" for v in (5, 8, 10) for t in (36, 72, 100))
RULES = {"benchmark": "arrival", "proposed": "energy"}
G = list(OBJECTIVE_NAMES)
# The paper's Table (priority rules): (|T|, |V|) -> (benchmark HV, proposed HV); its own scale.
PAPER = {
    (36, 5): (3.550, 3.556),
    (72, 5): (33.580, 33.640),
    (100, 5): (90.642, 90.778),
    (36, 8): (0.786, 0.790),
    (72, 8): (10.000, 10.040),
    (100, 8): (31.788, 31.892),
    (36, 10): (0.700, 0.702),
    (72, 10): (6.256, 6.276),
    (100, 10): (16.040, 16.122),
}


def markdown_table(frame: pd.DataFrame, digits: int = 4) -> str:
    """A pipe table of a data frame (numbers with ``digits`` significant digits)."""

    def cell(value: object) -> str:
        if isinstance(value, float | np.floating):
            return "-" if np.isnan(value) else f"{value:.{digits}g}"
        return str(value)

    head = "| " + " | ".join(map(str, frame.columns)) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    body = ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([head, rule, *body]) + "\n"


def select_instances(names: str | None) -> list[Path]:
    """Instance files by comma-separated names (or paths); default the nine 21x47 sets."""
    chosen = names.split(",") if names else list(DEFAULT_INSTANCES)
    paths = []
    for name in chosen:
        path = Path(name) if name.endswith(".json") else ROOT / "instances" / f"{name}.json"
        if not path.exists():
            raise SystemExit(f"no instance file {path}")
        paths.append(path)
    return paths


def random_scenario(instance: Instance, rng: np.random.Generator) -> Scenario:
    """A random task order cut into one non-empty list per AGV (at random cut points)."""
    tasks = [k.id for k in instance.tasks]
    order = [tasks[i] for i in rng.permutation(len(tasks))]
    n = len(instance.agvs)
    cuts = np.sort(rng.choice(np.arange(1, len(tasks)), size=n - 1, replace=False))
    return Scenario.from_lists(instance, [list(part) for part in np.split(order, cuts)])


def plan_row(instance: Instance, scenario: Scenario, rule: str) -> dict[str, object]:
    """Plan one scenario with one rule; objectives from the validator, never from the planner."""
    from matec.heuristics.planner import plan

    started = time.perf_counter()
    result = plan(instance, scenario, rule=rule)
    seconds = time.perf_counter() - started
    row: dict[str, object] = {
        "ok": False,
        **{g: np.nan for g in G},
        "wasted_energy": np.nan,
        "seconds": seconds,
        "message": result.message[:120],
    }
    if result.ok and result.schedule is not None:
        report = validate_schedule(result.schedule, instance)
        if not report.ok:
            raise AssertionError(f"planner wrote an invalid schedule: {report.summary()[:300]}")
        row.update(
            ok=True,
            **report.objectives.as_dict(),
            wasted_energy=float(sum(result.wasted_energy.values())),
        )
    return row


def run(paths: Sequence[Path], scenarios: int, seed: int, out: Path) -> pd.DataFrame:
    """Plan every drawn scenario of every instance with both rules; write and return runs.csv."""
    rows = []
    bar = tqdm(
        total=len(paths) * scenarios, desc="priority rules", unit="scenario", file=sys.stderr
    )
    for path in paths:
        instance = load_instance(path)
        rng = np.random.default_rng(seed)
        for index in range(scenarios):
            scenario = random_scenario(instance, rng)
            for rule_label, rule in RULES.items():
                rows.append(
                    {
                        "instance": instance.name,
                        "tasks": len(instance.tasks),
                        "agvs": len(instance.agvs),
                        "scenario": index,
                        "key": scenario.key,
                        "rule": rule_label,
                        **plan_row(instance, scenario, rule),
                    }
                )
            bar.update(1)
    bar.close()
    frame = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out / "runs.csv", index=False)
    return frame


def summarise(runs: pd.DataFrame) -> pd.DataFrame:
    """The table from runs.csv: per instance, HV and mean objectives of each rule (paired)."""
    rows = []
    for (name, tasks, agvs), group in runs.groupby(["instance", "tasks", "agvs"], sort=False):
        both = group.groupby("scenario")["ok"].transform("all")
        paired = group[both]
        points = {label: paired[paired["rule"] == label][G].to_numpy(float) for label in RULES}
        hv = hypervolumes(points) if len(paired) else {label: np.nan for label in RULES}
        row: dict[str, object] = {
            "T": tasks,
            "V": agvs,
            "instance": name,
            "scenarios": int(group["scenario"].nunique()),
            "planned_by_both": int(paired["scenario"].nunique()),
        }
        for label in RULES:
            mine = paired[paired["rule"] == label]
            row[f"HV_{label}"] = hv[label]
            row[f"G1_{label}"] = mine["G1"].mean()
            row[f"G3_{label}"] = mine["G3"].mean()
            row[f"wasted_J_{label}"] = mine["wasted_energy"].mean()
        paper = PAPER.get((int(tasks), int(agvs)), (np.nan, np.nan))
        row["paper_HV_benchmark"], row["paper_HV_proposed"] = paper
        rows.append(row)
    return pd.DataFrame(rows)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--instances",
        help="comma-separated instance names or paths (default: the nine paper-21x47 sets)",
    )
    parser.add_argument(
        "--scenarios",
        type=int,
        default=50,
        help="random scenarios per instance (default 50, as in the paper)",
    )
    parser.add_argument("--seed", type=int, default=1, help="seed of the scenario draws")
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "out" / "experiments" / "priority_rules",
        help="output folder",
    )
    args = parser.parse_args(argv)
    if args.scenarios < 1:
        parser.error("--scenarios must be at least 1")
    started = time.perf_counter()
    runs = run(select_instances(args.instances), args.scenarios, args.seed, args.out)
    table = summarise(pd.read_csv(args.out / "runs.csv"))
    table.to_csv(args.out / "table.csv", index=False)
    header = (
        f"Priority rules: {args.scenarios} random scenarios per instance, seed {args.seed}, "
        f"{time.perf_counter() - started:.0f} s wall. HV normalised per instance over both "
        "rules (paper's HV: its own scale).\n\n"
    )
    (args.out / "table.md").write_text(header + markdown_table(table), encoding="utf-8")
    print(header + markdown_table(table))
    print(f"wrote runs.csv, table.csv, table.md to {args.out}/ ({len(runs)} plans)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
