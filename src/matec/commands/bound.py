"""``matec bound INSTANCE``: certified lower bounds on G1..G4 over all assignments and schedules."""

from __future__ import annotations

import argparse
import sys

from matec.commands.arguments import input_path, output_folder, positive_seconds

DEFAULT_TIME_LIMIT = 40.0  # as matec.bounds.boundset.DEFAULT_TIME_LIMIT (kept import-free here)
#: the files ``matec bound`` writes into its output folder
BOUND_WRITES = ("bounds.json", "bounds.csv")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``matec bound``."""
    parser = sub.add_parser(
        "bound",
        help="certified lower bounds on G1..G4 (any instance size)",
        description="Lower bounds on every objective and on weighted sums of them, valid for "
        "every assignment and every collision-free schedule: an exact routing relaxation (HiGHS "
        "MILP with cycle and depot cuts), the workstations' capacity, and at small sizes every "
        "scenario's relaxation. Each value says how it was obtained (proven optimum of its "
        "relaxation, or a dual bound at the time limit). Proofs: docs/bounds.md. Writes "
        "bounds.json and bounds.csv.",
    )
    parser.add_argument("instance", type=input_path, help="instance JSON file")
    parser.add_argument(
        "--out",
        type=output_folder(*BOUND_WRITES),
        metavar="DIR",
        help="output folder (default out/<instance name>/bound)",
    )
    parser.add_argument(
        "--time-limit",
        type=positive_seconds,
        default=DEFAULT_TIME_LIMIT,
        metavar="S",
        help=f"seconds for the routing relaxation (default {DEFAULT_TIME_LIMIT:g}; the G4"
        " route-configuration bound gets a quarter of it, the G2 one at least a quarter and"
        " what the routing left of 1.4 times it); when it runs out the solver's dual bound"
        " is used and marked as such",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compute, print and write the bound set."""
    from matec.bounds import lower_bound_set
    from matec.bounds.boundset import BoundSetInterrupted
    from matec.commands.progress import heartbeat
    from matec.errors import ExitCode
    from matec.instance import load_instance
    from matec.outputs import default_folder, make_folder

    instance = load_instance(args.instance)
    out = make_folder(args.out or default_folder(instance.name, "bound"), "--out", BOUND_WRITES)
    state = {"round": 0, "bound": 0.0}

    def seen(round_: int, bound: float) -> None:
        state.update(round=round_, bound=bound)

    try:
        with heartbeat(
            "lower-bound set",
            detail=lambda: f"routing relaxation round {state['round']}, G1 >= {state['bound']:g}",
        ):
            bounds = lower_bound_set(instance, time_limit=args.time_limit, on_round=seen)
    except BoundSetInterrupted as stop:  # the bounds proven so far are printed, not written
        print(format_kept_bounds(stop.bounds))
        print(
            f"matec bound: interrupted: {len(stop.bounds)} bound(s) proven so far printed; "
            f"nothing written to {out}/ (an incomplete set)",
            file=sys.stderr,
        )
        return ExitCode.INTERRUPTED
    print(format_bound_set(bounds))
    paths = bounds.write(out)
    print(f"wrote {', '.join(p.name for p in paths)} to {out}/")
    return 0


def format_kept_bounds(kept) -> str:  # noqa: ANN001 - a list of matec.bounds.Bound
    """The bounds an interrupted set had proven, one line each (the best per objective first)."""
    import pandas as pd

    rows = [
        {
            "objective": next(g for g, w in b.weights.items() if w),
            "bound": b.value,
            "method": str(b.method),
            "status": str(b.status),
            "detail": b.detail,
        }
        for b in kept
    ]
    if not rows:
        return "no bound was proven before the interrupt"
    table = pd.DataFrame(rows).sort_values(["objective", "bound"], ascending=[True, False])
    with pd.option_context("display.width", 200, "display.max_colwidth", 60):
        return "lower bounds proven before the interrupt:\n" + table.to_string(
            index=False, float_format=lambda v: f"{v:.6g}"
        )


def format_bound_set(bounds) -> str:  # noqa: ANN001 - a matec.bounds.BoundSet
    """The console table: ideal point, then the weighted grid."""
    import pandas as pd

    table = bounds.table()
    ideal = table[table["kind"] == "ideal"][["trade_off", "bound", "method", "status", "detail"]]
    ideal = ideal.rename(columns={"trade_off": "objective"})
    shares = [c for c in table.columns if c.startswith("share_")]
    grid = table[table["kind"] == "weighted"][["trade_off", *shares, "bound", "method", "status"]]
    grid = grid.rename(columns={c: c.removeprefix("share_") for c in shares})
    proof = (
        "every relaxation solved to proven optimality"
        if bounds.proven
        else "some values are dual bounds at the time limit (see status)"
    )
    with pd.option_context(
        "display.width", 200, "display.max_columns", 20, "display.max_colwidth", 60
    ):
        return "\n".join(
            [
                f"{bounds.instance}: lower-bound set in {bounds.seconds:.1f} s; {proof}",
                "ideal point (each objective alone):",
                ideal.to_string(index=False, float_format=lambda v: f"{v:.6g}"),
                "weighted sums: sum_i share_i * G_i / scale_i >= bound, scale = the ideal point",
                grid.to_string(index=False, float_format=lambda v: f"{v:.4g}"),
            ]
        )
