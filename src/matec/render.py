"""Pictures that teach: the warehouse, a schedule's routes and fronts (PNG).

* :func:`draw_instance` — the grid with pods, aisle labels, workstations, depots and task pods.
* :func:`draw_schedule` — the same picture with every AGV's route, one colour per AGV; legs driven
  with a pod on board are drawn solid and thick, empty legs dashed and thin.
* :func:`draw_fronts` — several fronts overlaid, one panel per pair of objectives.

The HTML replay of a schedule is :mod:`matec.replay`; both share the AGV colours and the
per-second facts of a route defined here. The pictures draw whatever the schedule says, even when
it breaks the rules (that is how a student sees two AGVs pass through each other).
PNG output uses matplotlib's object API (no pyplot, no display needed).
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from numpy.typing import ArrayLike

from matec.aisles import find_aisles
from matec.display import number
from matec.grid import CellKind
from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES
from matec.schedule import AGVRoute, Schedule, _loaded_intervals
from matec.validator import validate_schedule

# One colour per AGV (matplotlib's tab10, then tab20's light tones); shared by PNG and HTML.
AGV_COLOURS = (
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#9467bd",
    "#ff7f0e",
    "#17becf",
    "#e377c2",
    "#8c564b",
    "#bcbd22",
    "#7f7f7f",
    "#aec7e8",
    "#ff9896",
    "#98df8a",
    "#c5b0d5",
    "#ffbb78",
    "#9edae5",
)
KIND_COLOURS = {
    CellKind.FREE: "#ffffff",
    CellKind.STORAGE: "#e8d9b5",
    CellKind.WORKSTATION: "#9ecae1",
    CellKind.OBSTACLE: "#404040",
}
TASK_POD_COLOUR = "#c9a227"


def literal_text(draw: Callable[..., Path]) -> Callable[..., Path]:
    """Run a drawing function with every text drawn as given: ``$...$`` in a name or id is not
    mathtext, a backslash is not TeX."""

    @functools.wraps(draw)
    def drawing(*args: Any, **kwargs: Any) -> Path:
        with matplotlib.rc_context({"text.usetex": False, "text.parse_math": False}):
            return draw(*args, **kwargs)

    return drawing


def agv_colour(index: int) -> str:
    """The colour of the index-th AGV (cycles after 16)."""
    return AGV_COLOURS[index % len(AGV_COLOURS)]


# ----- per-second facts of a route ------------------------------------------------------------
def loaded_flags(route: AGVRoute, instance: Instance) -> list[bool]:
    """For every second t = 0..finish: does the AGV carry a pod during second t?"""
    intervals = _loaded_intervals(route, instance)
    return [any(a <= t < b for a, b in intervals) for t in range(route.finish + 1)]


def phase_labels(route: AGVRoute, instance: Instance) -> list[str]:
    """For every second t = 0..finish: what the AGV is doing (dwell or the leg it drives)."""
    p = instance.parameters
    dwell = {"lift": p.lift_time, "station": p.station_time, "release": p.release_time}
    events = sorted(route.events, key=lambda e: e.t)
    labels = []
    for t in range(route.finish + 1):
        current = next((e for e in events if e.t <= t < e.t + dwell[e.kind]), None)
        upcoming = next((e for e in events if e.t > t), None)
        if current is not None:
            labels.append(
                {
                    "lift": f"lifting {current.task}",
                    "station": f"picking {current.task} at {current.station}",
                    "release": f"releasing {current.task}",
                }[current.kind]
            )
        elif upcoming is not None:
            labels.append(
                {
                    "lift": f"to pod of {upcoming.task}",
                    "station": f"to {upcoming.station} with {upcoming.task}",
                    "release": f"back to pod with {upcoming.task}",
                }[upcoming.kind]
            )
        elif t < route.finish:
            labels.append("to depot")
        else:
            labels.append("done")
    return labels


# ----- PNG: warehouse, routes, fronts ---------------------------------------------------------
def _cell_size_inches(instance: Instance) -> float:
    longest = max(instance.grid.width, instance.grid.height)
    return min(0.5, 12.0 / longest)


def _warehouse_axes(instance: Instance, *, extra_width: float = 0.0) -> tuple[Figure, Any]:
    """A figure with the grid drawn: cell kinds, aisle labels, workstations, depots, task pods."""
    grid = instance.grid
    size = _cell_size_inches(instance)
    fig = Figure(figsize=(grid.width * size + 1.2 + extra_width, grid.height * size + 1.0))
    ax = fig.add_subplot(1, 1, 1)
    font = max(5.0, min(9.0, 18 * size))
    for y, row in enumerate(grid.rows):
        for x, char in enumerate(row):
            ax.add_patch(
                Rectangle(
                    (x, y),
                    1,
                    1,
                    facecolor=KIND_COLOURS[CellKind(char)],
                    edgecolor="#cccccc",
                    linewidth=0.4,
                )
            )
    for k in instance.tasks:
        x, y = k.pod
        ax.add_patch(
            Rectangle(
                (x + 0.06, y + 0.06),
                0.88,
                0.88,
                facecolor=TASK_POD_COLOUR,
                edgecolor="#7a5c00",
                linewidth=0.8,
            )
        )
        ax.text(x + 0.5, y + 0.5, k.id, ha="center", va="center", fontsize=font, weight="bold")
    for w in instance.workstations:
        ax.text(
            w.cell[0] + 0.5,
            w.cell[1] + 0.5,
            w.id,
            ha="center",
            va="center",
            fontsize=font,
            color="#08306b",
            weight="bold",
        )
    for aisle in find_aisles(grid):
        xs = [c[0] for c in aisle.cells]
        ys = [c[1] for c in aisle.cells]
        ax.text(
            float(np.mean(xs)) + 0.5,
            float(np.mean(ys)) + 0.5,
            aisle.label,
            ha="center",
            va="center",
            fontsize=font * 0.85,
            color="#6a6a6a",
            style="italic",
            rotation=90 if aisle.direction == "vertical" else 0,
        )
    for i, a in enumerate(instance.agvs):
        x, y = a.start
        ax.add_patch(
            Rectangle(
                (x + 0.1, y + 0.1),
                0.8,
                0.8,
                facecolor="none",
                edgecolor=agv_colour(i),
                linewidth=2.0,
            )
        )
        ax.text(
            x + 0.5,
            y + 0.5,
            a.id,
            ha="center",
            va="center",
            fontsize=font * 0.9,
            color=agv_colour(i),
            weight="bold",
        )
    ax.set_xlim(0, grid.width)
    ax.set_ylim(grid.height, 0)  # y grows downwards, as in the instance file
    ax.set_aspect("equal")
    step = 1 if max(grid.width, grid.height) <= 20 else 5
    ax.set_xticks(
        np.arange(0, grid.width, step) + 0.5, [str(v) for v in range(0, grid.width, step)]
    )
    ax.set_yticks(
        np.arange(0, grid.height, step) + 0.5, [str(v) for v in range(0, grid.height, step)]
    )
    ax.tick_params(labelsize=font * 0.8, length=0)
    ax.set_xlabel("x", fontsize=font)
    ax.set_ylabel("y", fontsize=font)
    return fig, ax


@literal_text
def draw_instance(instance: Instance, path: str | Path) -> Path:
    """Write a PNG of the warehouse: cell kinds, aisle labels, workstations, depots, task pods."""
    fig, ax = _warehouse_axes(instance)
    p = instance.parameters
    ax.set_title(
        f"{instance.name}: {len(instance.tasks)} tasks, {len(instance.agvs)} AGVs "
        f"(lift {p.lift_time} s, station {p.station_time} s, release {p.release_time} s)",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    return Path(path)


def _route_segments(
    route: AGVRoute, instance: Instance, offset: float
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The route as polylines, one per run of seconds with the same load status."""
    loaded = loaded_flags(route, instance)
    points = np.array(route.positions, dtype=float) + 0.5 + offset
    runs: dict[bool, list[np.ndarray]] = {True: [], False: []}
    t = 0
    for is_loaded, group in itertools.groupby(range(route.finish), key=lambda s: loaded[s]):
        seconds = len(list(group))
        run = points[t : t + seconds + 1]
        if len(np.unique(run, axis=0)) > 1:  # the AGV moved during this run
            runs[is_loaded].append(run)
        t += seconds
    return runs[True], runs[False]


def _task_list(tasks: Sequence[str], shown: int = 5) -> str:
    """``K1,K2,K3`` or, for long lists, ``K1,K2,K3,K4,K5,... (12 tasks)``."""
    if not tasks:
        return "-"
    if len(tasks) <= shown:
        return ",".join(tasks)
    return ",".join(tasks[:shown]) + f",... ({len(tasks)} tasks)"


def schedule_title(schedule: Schedule, instance: Instance) -> str:
    """The picture's title: the instance and G1..G4 recomputed by the validator (never the
    values the file states: a tampered file showed its own), and INVALID when it breaks a rule."""
    report = validate_schedule(schedule, instance)
    values = "  ".join(f"{k}={number(v)}" for k, v in report.objectives.as_dict().items())
    verdict = "" if report.ok else "  INVALID"
    return f"{schedule.instance or instance.name}  {values}{verdict}"


@literal_text
def draw_schedule(schedule: Schedule, instance: Instance, path: str | Path) -> Path:
    """Write a PNG of the warehouse with every AGV's route (solid = loaded, dashed = empty),
    titled by :func:`schedule_title`."""
    fig, ax = _warehouse_axes(instance, extra_width=2.5)
    index = {a.id: i for i, a in enumerate(instance.agvs)}
    n = max(1, len(schedule.agvs))
    for j, route in enumerate(schedule.agvs):
        if not route.positions:
            continue
        i = index.get(route.id, j)
        colour = agv_colour(i)
        offset = (j - (n - 1) / 2) * min(0.12, 0.5 / n)  # keep overlapping routes apart
        loaded, empty = _route_segments(route, instance, offset)
        ax.add_collection(
            LineCollection(
                loaded,
                colors=colour,
                linewidths=3.0,
                alpha=0.9,
                capstyle="round",
                joinstyle="round",
            )
        )
        ax.add_collection(
            LineCollection(empty, colors=colour, linewidths=1.4, alpha=0.9, linestyles=(0, (3, 2)))
        )
        label = f"{route.id}: {_task_list(route.tasks)} (finish {route.finish} s)"
        ax.plot([], [], color=colour, linewidth=3.0, label=label)
    ax.plot([], [], color="black", linewidth=3.0, label="loaded (pod on board)")
    ax.plot([], [], color="black", linewidth=1.4, linestyle=(0, (3, 2)), label="empty")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    ax.set_title(schedule_title(schedule, instance), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    return Path(path)


FRONT_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


@literal_text
def draw_fronts(
    fronts: Mapping[str, ArrayLike],
    path: str | Path,
    *,
    objectives: Sequence[str] = OBJECTIVE_NAMES,
    exact: str | None = None,
    title: str = "",
) -> Path:
    """Write a PNG with fronts overlaid: one scatter panel per pair of objectives.

    ``fronts`` maps a label to an ``(n, len(objectives))`` array of points; the front named by
    ``exact`` (if any) is drawn as large hollow circles so that heuristic points inside them are
    visibly exact.
    """
    pairs = list(itertools.combinations(range(len(objectives)), 2))
    if not pairs:
        raise ValueError("need at least two objectives to draw fronts")
    cols = min(3, len(pairs))
    rows = (len(pairs) + cols - 1) // cols
    fig = Figure(figsize=(4.0 * cols, 3.4 * rows + 0.6))
    axes = [fig.add_subplot(rows, cols, k + 1) for k in range(len(pairs))]
    arrays = {
        label: np.asarray(points, dtype=float).reshape(-1, len(objectives))
        for label, points in fronts.items()
    }
    for ax, (a, b) in zip(axes, pairs, strict=True):
        others = [label for label in arrays if label != exact]
        for label, points in arrays.items():
            k = others.index(label) if label in others else 0
            if label == exact:
                ax.scatter(
                    points[:, a],
                    points[:, b],
                    s=140,
                    facecolors="none",
                    edgecolors="black",
                    linewidths=1.5,
                    label=label,
                    zorder=1,
                )
            else:
                ax.scatter(
                    points[:, a],
                    points[:, b],
                    s=28,
                    marker=FRONT_MARKERS[k % 8],
                    color=AGV_COLOURS[k % len(AGV_COLOURS)],
                    alpha=0.75,
                    label=label,
                    zorder=2,
                )
        ax.set_xlabel(objectives[a])
        ax.set_ylabel(objectives[b])
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return Path(path)
