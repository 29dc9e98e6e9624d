"""Write the reference case's fixed-scenario models of both formulations as ``.lp`` files.

The files under ``models/`` are the teaching face of the MILP: open one next to
``models/paper.md`` or ``models/staged.md`` and find every row by its name (``eq17_vertex(...)``,
``vertex(...)``). Each model minimises G1 with per-AGV deadlines = relaxation bound + ``--slack``
seconds, so the files stay small; the solve layer grows the deadlines as needed
(``matec.milp.solve``).

    .venv/bin/python scripts/export_models.py            # default scenarios, slack 2
    .venv/bin/python scripts/export_models.py --slack 4 --scenario "A1:K1|A2:K2,K3|A3:K4,K5"
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from matec.cli import run_reporting_errors
from matec.commands.arguments import nonnegative_int, parse_checked
from matec.instance import load_instance
from matec.milp.formulation import FORMULATIONS, get_builder
from matec.milp.handles import ObjectiveTerms, model_size
from matec.milp.solvers import export_model
from matec.outputs import folder_name, make_folder
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SCENARIOS = ("A1:K1|A2:K2,K3|A3:K4,K5", "A1:K1,K2|A2:K3|A3:K4,K5")


def slug(key: str) -> str:
    """A file-name form of a scenario key: ``A1-K1_A2-K2.K3_A3-K4.K5``, made one safe name by
    :func:`matec.outputs.folder_name` (ids may hold '/': ``A1:K/../../x`` wrote outside --out)."""
    return folder_name(key.replace(":", "-").replace(",", ".").replace("|", "_"))


def shown_path(path: Path) -> str:
    """``path`` as the table shows it: relative to the repository when it lies in it
    (``models/...``), else absolute (a folder outside it was a ValueError traceback)."""
    path = path.resolve()
    return path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else path.as_posix()


def export(instance_path: Path, keys: list[str], slack: int, out_dir: Path) -> pd.DataFrame:
    """Build, name and write one ``.lp`` per formulation and scenario; a table of sizes."""
    instance = load_instance(instance_path)
    rows = []
    for key in keys:
        scenario = Scenario.from_key(instance, key)
        bound = scenario_bound(instance, scenario)
        deadlines = {b.agv: b.time + slack for b in bound.agvs}
        for formulation in FORMULATIONS:
            built = get_builder(formulation)(
                instance, scenario, max(deadlines.values()), deadlines=deadlines
            )
            ObjectiveTerms(built).set_objective({"G1": 1.0})
            path = out_dir / f"{folder_name(instance.name)}_{formulation}_{slug(key)}.lp"
            export_model(built.model, path)
            rows.append(
                {
                    "formulation": formulation,
                    "scenario": key,
                    "slack": slack,
                    **model_size(built.model),
                    "file": shown_path(path),
                    "kB": round(path.stat().st_size / 1024),
                }
            )
    return pd.DataFrame(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--instance", type=Path, default=ROOT / "instances" / "paper-10x10-5t-3a.json"
    )
    parser.add_argument("--scenario", action="append", help="scenario key (repeatable)")
    parser.add_argument(
        "--slack", type=nonnegative_int, default=2, help="deadline = bound + slack (s)"
    )
    parser.add_argument("--out", type=Path, default=ROOT / "models")
    args = parse_checked(parser, folders=("--out",))
    make_folder(args.out, "--out")  # a folder not there yet was an error after the models
    table = export(args.instance, args.scenario or list(DEFAULT_SCENARIOS), args.slack, args.out)
    print(table.to_string(index=False))
    table.to_csv(args.out / "exports.csv", index=False)


if __name__ == "__main__":
    sys.exit(run_reporting_errors(main, prog="export_models.py"))
