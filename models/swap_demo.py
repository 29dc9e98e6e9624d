"""Teaching demo for models/walkthrough.md: switch one constraint off and watch the validator.

Builds the ``staged`` (or ``paper``) MILP of one fixed scenario with the formulation's own builder,
optionally deactivates constraint components by name (Pyomo's ``Component.deactivate()``; the
builders are not changed), minimises G1 (total running time) with HiGHS (the project's solver
session), extracts the schedule and hands it to the project's validator. Writes the schedule and
an HTML replay.

    .venv/bin/python models/swap_demo.py                    # both constraints: valid, G1 = 53
    .venv/bin/python models/swap_demo.py --without swap     # G1 = 51, validator: swap_conflict

Open ``out/swap-demo/replay.html`` in a browser and step to the second the validator names.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from matec.instance import Instance, load_instance
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.schedule import Schedule, save_schedule
from matec.validator import ValidationReport, validate_schedule

HERE = Path(__file__).resolve().parent
INSTANCE = HERE / "swap-demo-9x3.json"
SCENARIO = "A1:K1|A2:K2"
SLACK = 6  # seconds of horizon beyond the relaxation's latest finish (enough here: see walkthrough)


@dataclass
class DemoResult:
    """What one solve of the demo gives."""

    schedule: Schedule
    report: ValidationReport
    horizon: int
    dropped: tuple[str, ...]


def solve_without(
    instance: Instance,
    scenario: Scenario,
    dropped: Sequence[str] = (),
    *,
    formulation: str = "staged",
    horizon: int | None = None,
) -> DemoResult:
    """Minimise G1 with the named constraint components deactivated; validate the result."""
    import pyomo.environ as pyo

    from matec.milp.formulation import SolverSettings, get_builder
    from matec.milp.solvers import SolverSession

    if horizon is None:
        horizon = int(scenario_bound(instance, scenario).objectives.G2) + SLACK
    built = get_builder(formulation)(instance, scenario, horizon)
    model = built.model
    for name in dropped:
        component = model.component(name)
        if component is None:
            known = sorted(c.name for c in model.component_objects(pyo.Constraint))
            raise SystemExit(f"no constraint {name!r} in the {formulation} model; it has {known}")
        component.deactivate()
    model.total_time = pyo.Objective(expr=pyo.quicksum(built.finish.values()), sense=pyo.minimize)
    outcome = SolverSession(model, SolverSettings()).solve()  # HiGHS via Pyomo, values loaded
    if outcome.status != "optimal":
        raise SystemExit(
            f"no schedule: HiGHS says {outcome.status!r} ({outcome.message}) for "
            f"the time grid 0..{horizon}"
        )
    schedule = built.extract()
    report = validate_schedule(schedule, instance)
    schedule.objectives = report.objectives
    return DemoResult(schedule, report, horizon, tuple(dropped))


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--instance", type=Path, default=INSTANCE, help="instance file")
    parser.add_argument("--scenario", default=SCENARIO, help=f"scenario key (default {SCENARIO})")
    parser.add_argument("--formulation", choices=("staged", "paper"), default="staged")
    parser.add_argument(
        "--without",
        action="append",
        default=[],
        metavar="CONSTRAINT",
        help="deactivate this constraint component (repeatable), e.g. swap "
        "(staged) or eq18_swap (paper)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("out") / "swap-demo",
        help="folder for schedule.json and replay.html",
    )
    args = parser.parse_args(argv)
    from matec.replay import write_schedule_html

    instance = load_instance(args.instance)
    scenario = Scenario.from_key(instance, args.scenario)
    result = solve_without(instance, scenario, args.without, formulation=args.formulation)
    dropped = ", ".join(result.dropped) or "none"
    print(
        f"{instance.name}, scenario {scenario.key}, {args.formulation} model, horizon "
        f"{result.horizon}, constraints switched off: {dropped}"
    )
    print(result.report.summary())
    args.out.mkdir(parents=True, exist_ok=True)
    save_schedule(result.schedule, args.out / "schedule.json")
    write_schedule_html(result.schedule, instance, args.out / "replay.html")
    print(f"wrote {args.out / 'schedule.json'} and {args.out / 'replay.html'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
