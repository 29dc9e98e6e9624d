"""Where the limits of README "Limits" come from: throughput of the work they bound.

Prints, for this machine, side by side with the limit it supports:

* the MDTSP bound table (``scenario_table``) on 8 tasks / 3 AGVs of the 21x47 layout: scenarios
  per second, and the seconds the 5,000,000-scenario limit therefore costs;
* the workstation-capacity bound (``capacity_bounds``) on the reference case and on 5 tasks /
  3 AGVs of the 21x47 layout: combinations per second, and the seconds of the 20,000,000 limit;
* loading (``loads_instance``: parse, validate, reachability) of an open grid at the 250,000-cell
  limit, against a 62,500-cell one (the ratio shows it is linear in the cells).

Run: ``nice .venv/bin/python scripts/bench_limits.py`` (about a minute).
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

from matec.cli import run_reporting_errors
from matec.instance import MAX_GRID_CELLS, Instance, instance_to_dict, load_instance, loads_instance
from matec.relaxation.capacity import CAPACITY_WORK_LIMIT, StationCosts, capacity_bounds
from matec.relaxation.enumerate import scenario_table
from matec.relaxation.vectorised import encode
from matec.relaxation.workload import ENUMERATION_LIMIT, enumeration_work
from matec.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
INSTANCES = ROOT / "instances"


def _subset(n_tasks: int, n_agvs: int) -> Instance:
    big = load_instance(INSTANCES / "paper-21x47-36t-5a.json")
    return dataclasses.replace(
        big, name=f"21x47-{n_tasks}t-{n_agvs}a", tasks=big.tasks[:n_tasks], agvs=big.agvs[:n_agvs]
    )


def table_rate(instance: Instance) -> tuple[int, float]:
    """Scenarios and seconds of the MDTSP table."""
    started = time.perf_counter()
    table = scenario_table(instance)
    return len(table), time.perf_counter() - started


def capacity_rate(instance: Instance) -> tuple[int, float]:
    """Combinations and seconds of the capacity bounds of every scenario."""
    table = scenario_table(instance)
    costs = StationCosts.from_instance(instance)
    perms, counts = encode(costs.base, (Scenario.from_key(instance, k) for k in table["key"]))
    work = enumeration_work(instance)
    started = time.perf_counter()
    capacity_bounds(costs, perms, counts)
    return int(work.capacity_combinations or 0), time.perf_counter() - started


def load_seconds(side: int) -> float:
    """Seconds to load an open ``side x side`` grid with one task, AGV and workstation."""
    data = instance_to_dict(load_instance(INSTANCES / "tiny-6x6-3t-2a.json"))
    data["grid"] = ["W" + "." * (side - 1), ".P" + "." * (side - 2)] + ["." * side] * (side - 2)
    data["workstations"] = [{"id": "W1", "cell": [0, 0]}]
    data["tasks"] = [{"id": "K1", "pod": [1, 1]}]
    data["agvs"] = [{"id": "A1", "start": [side // 2, side // 2]}]
    text = json.dumps(data)
    started = time.perf_counter()
    loads_instance(text)
    return time.perf_counter() - started


def main() -> None:
    """Measure and print."""
    n, seconds = table_rate(_subset(8, 3))
    rate = n / seconds
    print(
        f"MDTSP table, 8 tasks / 3 AGVs: {n:,} scenarios in {seconds:.1f} s = {rate:,.0f}/s; "
        f"limit {ENUMERATION_LIMIT:,} scenarios = {ENUMERATION_LIMIT / rate:.1f} s"
    )
    for instance in (load_instance(INSTANCES / "paper-10x10-5t-3a.json"), _subset(5, 3)):
        combos, seconds = capacity_rate(instance)
        rate = combos / seconds
        print(
            f"capacity bound, {instance.name}: {combos:,} combinations in {seconds:.1f} s = "
            f"{rate:,.0f}/s; limit {CAPACITY_WORK_LIMIT:,} = {CAPACITY_WORK_LIMIT / rate:.0f} s"
        )
    side = int(MAX_GRID_CELLS**0.5)
    small, large = load_seconds(side // 2), load_seconds(side)
    print(
        f"load an open grid: {(side // 2) ** 2:,} cells {small:.2f} s, {side**2:,} cells (the "
        f"limit) {large:.2f} s, ratio {large / small:.1f} for 4x the cells"
    )


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="bench_limits.py"))
