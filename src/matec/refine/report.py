"""The refinement's report: console tables, CSV/JSON files and the picture of the front.

Files written to the output folder:

* ``front.csv`` — one row per front point: scenario key, G1..G4, status, proven, schedule file;
* ``front-<i>.json`` — the schedule of front point *i* (format ``matec-schedule/1``, validated);
* ``all_scenarios.csv`` — every scenario: bounds, role (P_init / C_add / pruned), solve status,
  achieved point (lexicographic mode; the number of points in front mode), on the front or not;
* ``points.csv`` — every achieved point of every solved scenario;
* ``summary.json`` — the counts, method, settings and wall time;
* ``front.png`` — pairwise scatter plots of G1..G4: lower bounds, achieved points, front;
* ``.matec-outputs.json`` — the files written and their SHA-256: a later run removes a stale
  ``front-<i>.json`` only when it is listed there unchanged, never a file it did not write.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd

from matec.display import big_count, count
from matec.objectives import OBJECTIVE_NAMES
from matec.outputs import Manifest, make_folder
from matec.refine.algorithm import Refinement
from matec.render import literal_text

G = list(OBJECTIVE_NAMES)
PAPER_COUNTS = {
    "scenarios": 720,
    "p_init": 22,
    "c_add": 42,
    "candidates_solved": 64,
    "front_points": 16,
}
PAPER_COLUMN = "paper (its own 10x10 layout)"
COUNT_LABELS = {
    "scenarios": "scenarios |S|",
    "p_init": "|P_init| (non-dominated bounds)",
    "c_add": "|C_add| (bounds not weakly dominated by E_init)",
    "pruned": "pruned (bound-and-prune)",
    "candidates_solved": "candidates solved",
    "front_points": "|P_final| (front points)",
    "front_vectors": "distinct front vectors",
    "new_solves": "MILP solves this run",
    "reused": "results reused from the store",
    "rejected": "stored results that failed re-validation",
    "failed": "failed solves",
    "unproven": "solves not proven (time limit / error)",
    "nodes_explored": "search nodes explored (bnb)",
    "nodes_pruned": "search nodes pruned (bnb)",
    "nodes_open": "search nodes left open (bnb)",
    "leaves_held": "leaves held for a running solve (bnb)",
    "leaves_solved": "leaves evaluated (bnb)",
    "peak_open": "most open nodes at once (bnb)",
}
#: Counts that do not apply to a method (shown as "-").
NOT_APPLICABLE = {
    "algorithm1": ("pruned",),
    "prune": ("c_add",),
    "bnb": ("p_init", "c_add", "pruned"),
}


def front_frame(result: Refinement) -> pd.DataFrame:
    """The front as a table: scenario key, G1..G4, status, proven."""
    rows = [
        {
            "point": i + 1,
            "key": p.key,
            **p.objectives.as_dict(),
            "status": p.status,
            "proven": p.proven,
            "schedule": f"front-{i + 1}.json",
        }
        for i, p in enumerate(result.front)
    ]
    columns = ["point", "key", *G, "status", "proven", "schedule"]
    return _integral(pd.DataFrame(rows, columns=columns))


def _integral(frame: pd.DataFrame) -> pd.DataFrame:
    """Show whole-number objective columns as integers (seconds, and joules with integer rates)."""
    for g in G:
        column = frame[g]
        if len(column) and column.notna().all() and (column % 1 == 0).all():
            frame[g] = column.astype("int64")
    return frame


def scenarios_frame(result: Refinement) -> pd.DataFrame:
    """Every scenario with its bound, role, solve outcome and front membership."""
    table = result.bounds.rename(columns={g: f"LB_{g}" for g in G}).copy()
    p_init, c_add, pruned = set(result.p_init), set(result.c_add), set(result.pruned)
    on_front = {p.key for p in result.front}
    ev = result.evaluations
    table["in_P_init"] = table["key"].isin(p_init)
    table["in_C_add"] = table["key"].isin(c_add)
    table["pruned"] = table["key"].isin(pruned)
    table["solved"] = table["key"].isin(ev)
    table["status"] = [ev[k].status if k in ev else "" for k in table["key"]]
    table["n_points"] = [len(ev[k].points) if k in ev else 0 for k in table["key"]]
    for g in G:
        table[g] = [
            getattr(ev[k].points[0].objectives, g) if k in ev and len(ev[k].points) == 1 else None
            for k in table["key"]
        ]
    table["on_front"] = table["key"].isin(on_front)
    table["from_store"] = [bool(ev[k].from_store) if k in ev else False for k in table["key"]]
    table["wall_s"] = [round(ev[k].wall, 3) if k in ev else None for k in table["key"]]
    table["message"] = [
        ev[k].message.splitlines()[0] if k in ev and ev[k].message else "" for k in table["key"]
    ]
    return table


def points_frame(result: Refinement) -> pd.DataFrame:
    """Every achieved point of every solved scenario."""
    front = {(p.key, p.objectives.as_tuple()) for p in result.front}
    rows = [
        {
            "key": k,
            **p.objectives.as_dict(),
            "status": p.status,
            "on_front": (k, p.objectives.as_tuple()) in front,
        }
        for k, e in result.evaluations.items()
        for p in e.points
    ]
    return _integral(pd.DataFrame(rows, columns=["key", *G, "status", "on_front"]))


def counts_frame(result: Refinement, *, with_paper: bool = True) -> pd.DataFrame:
    """Our counts, with the paper's (its own 10x10 layout) beside them."""
    counts = result.counts()
    not_applicable = NOT_APPLICABLE.get(result.method, ())
    rows = [
        {
            "count": COUNT_LABELS[name],
            "ours": "-"
            if name in not_applicable
            else big_count(value)
            if isinstance(value, int) and value >= 10**9
            else value,
            PAPER_COLUMN: PAPER_COUNTS.get(name, ""),
        }
        for name, value in counts.items()
    ]
    frame = pd.DataFrame(rows, columns=["count", "ours", PAPER_COLUMN])
    return frame if with_paper else frame.drop(columns=[PAPER_COLUMN])


def proof_lines(result: Refinement) -> list[str]:
    """Which points are proven, and whether the front as a whole is."""
    unproven_points = [i + 1 for i, p in enumerate(result.front) if not p.proven]
    lines = []
    if result.exact:
        scope = "per-scenario lexicographic optima" if result.mode == "lex" else "whole problem"
        lines.append(f"every solve was conclusive: the front is exact ({scope})")
    elif not result.complete:
        summary = result.extra.get("summary", {})
        gap = summary.get("gap")
        lines.append(
            "NOT PROVEN: the time budget stopped the search with "
            f"{len(summary.get('lower_bound_set', []))} open lower bound(s) "
            f"(summary.json: lower_bound_set); "
            + (
                "gap unknown: no point found"
                if gap is None
                else f"gap {100 * gap:.2f}%: every point of the exact front is within a "
                "factor 1 + gap of a point found"
            )
        )
    if result.unresolved:
        lines.append(
            f"NOT PROVEN: {len(result.unresolved)} solve(s) ended without proof "
            "(time limit or error); see all_scenarios.csv"
        )
    if unproven_points:
        lines.append(
            f"front points not proven optimal (time-limited incumbents): {unproven_points}"
        )
    return lines


def format_report(result: Refinement, *, paper_reference: bool = True) -> str:
    """The console report: the front, the counts beside the paper's, proof status, wall time."""
    front = front_frame(result).drop(columns=["schedule"])
    with pd.option_context(
        "display.width", 200, "display.max_rows", 500, "display.max_colwidth", 60
    ):
        n_vectors = len(result.distinct_vectors)
        head = (
            f"front ({count(len(result.front), 'point')}, {count(n_vectors, 'distinct vector')}):"
        )
        parts = [
            head,
            front.to_string(index=False) if len(front) else "  (empty)",
            "",
            counts_frame(result, with_paper=paper_reference).to_string(index=False),
            "",
        ]
    parts += proof_lines(result)
    order = f" ({result.order} order)" if result.order else ""
    parts.append(
        f"method {result.method}{order}, {result.relaxation} lower bounds, "
        f"per-scenario objective {result.mode}, wall time {result.wall:.2f} s"
    )
    return "\n".join(parts)


def write_outputs(
    result: Refinement,
    out: str | Path,
    *,
    extra: dict[str, Any] | None = None,
    picture: bool = True,
) -> list[Path]:
    """Write every file of the report to ``out``; returns the paths written."""
    out = make_folder(out, "--out")
    manifest = Manifest(out)
    written = []
    frames = (
        ("front.csv", front_frame(result)),
        ("all_scenarios.csv", scenarios_frame(result)),
        ("points.csv", points_frame(result)),
    )
    for name, frame in frames:
        frame.to_csv(out / name, index=False)
        written.append(out / name)
    for i, point in enumerate(result.front):
        if point.schedule is not None:
            path = out / f"front-{i + 1}.json"
            path.write_text(json.dumps(point.schedule, indent=1) + "\n", encoding="utf-8")
            written.append(path)
    summary = {
        "method": result.method,
        "order": result.order,
        "mode": result.mode,
        "relaxation": result.relaxation,
        "counts": result.counts(),
        "paper_counts": PAPER_COUNTS,
        "exact": result.exact,
        "unresolved": result.unresolved,
        "wall_seconds": round(result.wall, 3),
        **result.extra.get("summary", {}),
        **(extra or {}),
    }
    text = json.dumps(summary, indent=1, default=str) + "\n"
    (out / "summary.json").write_text(text, encoding="utf-8")
    written.append(out / "summary.json")
    if picture:
        written.append(draw_front(result, out / "front.png"))
    manifest.remove_stale("front-*.json", keep=[p.name for p in written])
    manifest.record(written)
    return written


@literal_text
def draw_front(result: Refinement, path: str | Path) -> Path:
    """Pairwise scatter of G1..G4: all lower bounds, achieved points, front highlighted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pairs = [(a, b) for i, a in enumerate(G) for b in G[i + 1 :]]
    bounds = result.bounds[G].drop_duplicates()  # copies overlap: plot each vector once
    points, front = points_frame(result), front_frame(result)
    fig, axes = plt.subplots(2, 3, figsize=(13, 8))
    for ax, (a, b) in zip(axes.flat, pairs, strict=True):
        ax.scatter(bounds[a], bounds[b], s=6, c="#c8c8c8", label="lower bounds (all)")
        if len(points):
            ax.scatter(points[a], points[b], s=14, c="#4a7ab7", label="achieved (solved)")
        if len(front):
            ax.scatter(
                front[a],
                front[b],
                s=40,
                c="#d62728",
                edgecolors="black",
                linewidths=0.5,
                label="Pareto front",
                zorder=3,
            )
        ax.set_xlabel(f"{a} ({'s' if a in ('G1', 'G2') else 'J'})")
        ax.set_ylabel(f"{b} ({'s' if b in ('G1', 'G2') else 'J'})")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=8, loc="best")
    fig.suptitle(f"Pareto front: {len(result.front)} points ({result.method}, {result.mode})")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
