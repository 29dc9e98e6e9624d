"""Regenerate the nine instances of the paper's 21 m x 47 m warehouse (byte for byte).

|T| in {36, 72, 100} tasks x |V| in {5, 8, 10} AGVs, the paper's default parameters, depots on the
top line, three workstations on the bottom line. One seed for all nine files: the task draw is
nested (the 36 tasks are the first 36 of the 72, which are the first 72 of the 100) and the task
set of a |T| is the same for every |V|.

    .venv/bin/python scripts/make_instances.py [--out instances] [--seed 2025]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from matec.cli import run_reporting_errors
from matec.commands.arguments import parse_checked
from matec.instance import dumps_instance
from matec.layouts import layout_instance, paper_layout

TASK_COUNTS = (36, 72, 100)
AGV_COUNTS = (5, 8, 10)
SEED = 2025


def instance_name(n_tasks: int, n_agvs: int) -> str:
    """File stem of one of the nine instances, e.g. ``paper-21x47-36t-5a``."""
    return f"paper-21x47-{n_tasks}t-{n_agvs}a"


def write_instances(out: Path, seed: int = SEED) -> list[Path]:
    """Write the nine instance files into ``out``; returns their paths."""
    layout = paper_layout()
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for n_tasks in TASK_COUNTS:
        for n_agvs in AGV_COUNTS:
            name = instance_name(n_tasks, n_agvs)
            description = (
                f"The paper's RMFS ({layout.height} x {layout.width} cells of 1 m): 6 x 5 storage "
                f"blocks of 2 x 7 pods, horizontal 1-wide aisles, 3 m cross-aisles, "
                f"{len(layout.workstation_cells())} workstations 2 m below the nearest pods, "
                f"{n_agvs} AGVs on the top depot line, {n_tasks} tasks spread over the blocks "
                f"(seed {seed}; made by scripts/make_instances.py)."
            )
            inst = layout_instance(
                layout,
                name=name,
                n_tasks=n_tasks,
                n_agvs=n_agvs,
                seed=seed,
                description=description,
            )
            path = out / f"{name}.json"
            path.write_text(dumps_instance(inst), encoding="utf-8")
            paths.append(path)
    return paths


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default_out = Path(__file__).resolve().parents[1] / "instances"
    parser.add_argument(
        "--out",
        type=Path,
        default=default_out,
        help="folder to write into (default: the repository's instances/)",
    )
    parser.add_argument(
        "--seed", type=int, default=SEED, help="task-draw seed (default %(default)s)"
    )
    args = parse_checked(parser, folders=("--out",))
    for path in write_instances(args.out, args.seed):
        print(f"wrote {path}")


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="make_instances.py"))
