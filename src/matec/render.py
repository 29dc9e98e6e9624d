"""Pictures that teach: the warehouse, a schedule's routes, fronts (PNG) and an HTML replay.

* :func:`draw_instance` — the grid with pods, aisle labels, workstations, depots and task pods.
* :func:`draw_schedule` — the same picture with every AGV's route, one colour per AGV; legs driven
  with a pod on board are drawn solid and thick, empty legs dashed and thin.
* :func:`draw_fronts` — several fronts overlaid, one panel per pair of objectives.
* :func:`schedule_html` — a self-contained HTML page (inline SVG, CSS and a small script; nothing
  loaded from the network) that replays a schedule second by second: play/pause, a time slider, the
  AGVs as coloured circles (a dark ring and a pod badge while loaded), the current second, each
  AGV's phase, and the validator's findings at the current second. ``page.html#t=12`` (or
  ``?t=12``) opens it at second 12, and ``window.matecShow(12)`` jumps there from a script.

The pictures draw whatever the schedule says, even when it breaks the rules (that is how a student
sees two AGVs pass through each other); :func:`schedule_html` shows the violations it finds.
PNG output uses matplotlib's object API (no pyplot, no display needed).
"""

from __future__ import annotations

import functools
import html
import itertools
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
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
from matec.grid import Cell, CellKind
from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES
from matec.schedule import AGVRoute, Schedule, _loaded_intervals, validate_schedule

# One colour per AGV (matplotlib's tab10, then tab20's light tones); shared by PNG and HTML.
AGV_COLOURS = (
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#e377c2", "#8c564b",
    "#bcbd22", "#7f7f7f", "#aec7e8", "#ff9896", "#98df8a", "#c5b0d5", "#ffbb78", "#9edae5",
)
KIND_COLOURS = {
    CellKind.FREE: "#ffffff",
    CellKind.STORAGE: "#e8d9b5",
    CellKind.WORKSTATION: "#9ecae1",
    CellKind.OBSTACLE: "#404040",
}
TASK_POD_COLOUR = "#c9a227"
HTML_CELL = 32  # pixels per grid cell in the HTML replay
HTML_ORIGIN = 20  # pixels left of / above the grid for the axis numbers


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
            labels.append({"lift": f"lifting {current.task}",
                           "station": f"picking {current.task} at {current.station}",
                           "release": f"releasing {current.task}"}[current.kind])
        elif upcoming is not None:
            labels.append({"lift": f"to pod of {upcoming.task}",
                           "station": f"to {upcoming.station} with {upcoming.task}",
                           "release": f"back to pod with {upcoming.task}"}[upcoming.kind])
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
            ax.add_patch(Rectangle((x, y), 1, 1, facecolor=KIND_COLOURS[CellKind(char)],
                                   edgecolor="#cccccc", linewidth=0.4))
    for k in instance.tasks:
        x, y = k.pod
        ax.add_patch(Rectangle((x + 0.06, y + 0.06), 0.88, 0.88, facecolor=TASK_POD_COLOUR,
                               edgecolor="#7a5c00", linewidth=0.8))
        ax.text(x + 0.5, y + 0.5, k.id, ha="center", va="center", fontsize=font, weight="bold")
    for w in instance.workstations:
        ax.text(w.cell[0] + 0.5, w.cell[1] + 0.5, w.id, ha="center", va="center", fontsize=font,
                color="#08306b", weight="bold")
    for aisle in find_aisles(grid):
        xs = [c[0] for c in aisle.cells]
        ys = [c[1] for c in aisle.cells]
        ax.text(np.mean(xs) + 0.5, np.mean(ys) + 0.5, aisle.label, ha="center", va="center",
                fontsize=font * 0.85, color="#6a6a6a", style="italic",
                rotation=90 if aisle.direction == "vertical" else 0)
    for i, a in enumerate(instance.agvs):
        x, y = a.start
        ax.add_patch(Rectangle((x + 0.1, y + 0.1), 0.8, 0.8, facecolor="none",
                               edgecolor=agv_colour(i), linewidth=2.0))
        ax.text(x + 0.5, y + 0.5, a.id, ha="center", va="center", fontsize=font * 0.9,
                color=agv_colour(i), weight="bold")
    ax.set_xlim(0, grid.width)
    ax.set_ylim(grid.height, 0)  # y grows downwards, as in the instance file
    ax.set_aspect("equal")
    step = 1 if max(grid.width, grid.height) <= 20 else 5
    ax.set_xticks(np.arange(0, grid.width, step) + 0.5,
                  [str(v) for v in range(0, grid.width, step)])
    ax.set_yticks(np.arange(0, grid.height, step) + 0.5,
                  [str(v) for v in range(0, grid.height, step)])
    ax.tick_params(labelsize=font * 0.8, length=0)
    ax.set_xlabel("x", fontsize=font)
    ax.set_ylabel("y", fontsize=font)
    return fig, ax


@literal_text
def draw_instance(instance: Instance, path: str | Path) -> Path:
    """Write a PNG of the warehouse: cell kinds, aisle labels, workstations, depots, task pods."""
    fig, ax = _warehouse_axes(instance)
    p = instance.parameters
    ax.set_title(f"{instance.name}: {len(instance.tasks)} tasks, {len(instance.agvs)} AGVs "
                 f"(lift {p.lift_time} s, station {p.station_time} s, release {p.release_time} s)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    return Path(path)


def _route_segments(route: AGVRoute, instance: Instance, offset: float
                    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The route as polylines, one per run of seconds with the same load status."""
    loaded = loaded_flags(route, instance)
    points = np.array(route.positions, dtype=float) + 0.5 + offset
    runs: dict[bool, list[np.ndarray]] = {True: [], False: []}
    t = 0
    for is_loaded, group in itertools.groupby(range(route.finish), key=lambda s: loaded[s]):
        seconds = len(list(group))
        run = points[t:t + seconds + 1]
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


@literal_text
def draw_schedule(schedule: Schedule, instance: Instance, path: str | Path) -> Path:
    """Write a PNG of the warehouse with every AGV's route (solid = loaded, dashed = empty)."""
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
        ax.add_collection(LineCollection(loaded, colors=colour, linewidths=3.0, alpha=0.9,
                                         capstyle="round", joinstyle="round"))
        ax.add_collection(LineCollection(empty, colors=colour, linewidths=1.4, alpha=0.9,
                                         linestyles=(0, (3, 2))))
        label = f"{route.id}: {_task_list(route.tasks)} (finish {route.finish} s)"
        ax.plot([], [], color=colour, linewidth=3.0, label=label)
    ax.plot([], [], color="black", linewidth=3.0, label="loaded (pod on board)")
    ax.plot([], [], color="black", linewidth=1.4, linestyle=(0, (3, 2)), label="empty")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    title = f"{schedule.instance or instance.name}"
    if schedule.objectives is not None:
        title += "  " + "  ".join(f"{k}={number(v)}"
                                  for k, v in schedule.objectives.as_dict().items())
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    return Path(path)


FRONT_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


@literal_text
def draw_fronts(fronts: Mapping[str, ArrayLike], path: str | Path, *,
                objectives: Sequence[str] = OBJECTIVE_NAMES, exact: str | None = None,
                title: str = "") -> Path:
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
    arrays = {label: np.asarray(points, dtype=float).reshape(-1, len(objectives))
              for label, points in fronts.items()}
    for ax, (a, b) in zip(axes, pairs, strict=True):
        others = [label for label in arrays if label != exact]
        for label, points in arrays.items():
            k = others.index(label) if label in others else 0
            if label == exact:
                ax.scatter(points[:, a], points[:, b], s=140, facecolors="none",
                           edgecolors="black", linewidths=1.5, label=label, zorder=1)
            else:
                ax.scatter(points[:, a], points[:, b], s=28, marker=FRONT_MARKERS[k % 8],
                           color=AGV_COLOURS[k % len(AGV_COLOURS)], alpha=0.75, label=label,
                           zorder=2)
        ax.set_xlabel(objectives[a])
        ax.set_ylabel(objectives[b])
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return Path(path)


# ----- HTML replay ----------------------------------------------------------------------------
@dataclass(frozen=True)
class _SvgGeometry:
    cell: int = HTML_CELL
    origin: int = HTML_ORIGIN

    def centre(self, cell: Cell) -> tuple[float, float]:
        """Pixel centre of a grid cell."""
        return (self.origin + (cell[0] + 0.5) * self.cell,
                self.origin + (cell[1] + 0.5) * self.cell)


def _svg_grid(instance: Instance, geo: _SvgGeometry) -> list[str]:
    """SVG elements of the static warehouse."""
    grid, c, o = instance.grid, geo.cell, geo.origin
    out = []
    for y, row in enumerate(grid.rows):
        for x, char in enumerate(row):
            out.append(f'<rect class="cell kind-{CellKind(char).name.lower()}" x="{o + x * c}" '
                       f'y="{o + y * c}" width="{c}" height="{c}" '
                       f'fill="{KIND_COLOURS[CellKind(char)]}"/>')
    for x in range(grid.width):
        out.append(f'<text class="axis" x="{o + (x + 0.5) * c}" y="{o - 6}">{x}</text>')
    for y in range(grid.height):
        out.append(f'<text class="axis" x="{o - 10}" y="{o + (y + 0.5) * c + 4}">{y}</text>')
    for aisle in find_aisles(grid):
        cx = o + (np.mean([p[0] for p in aisle.cells]) + 0.5) * c
        cy = o + (np.mean([p[1] for p in aisle.cells]) + 0.5) * c
        vertical = aisle.direction == "vertical"
        turn = f' transform="rotate(-90 {cx:.1f} {cy:.1f})"' if vertical else ""
        out.append(f'<text class="aisle" x="{cx:.1f}" y="{cy + 3:.1f}"{turn}>{aisle.label}</text>')
    for k in instance.tasks:
        x, y = geo.centre(k.pod)
        out.append(f'<rect class="task-pod" x="{x - 0.42 * c:.1f}" y="{y - 0.42 * c:.1f}" '
                   f'width="{0.84 * c:.1f}" height="{0.84 * c:.1f}" fill="{TASK_POD_COLOUR}"/>')
        out.append(f'<text class="label" x="{x:.1f}" y="{y + 4:.1f}">{html.escape(k.id)}</text>')
    for w in instance.workstations:
        x, y = geo.centre(w.cell)
        out.append(f'<text class="label ws" x="{x:.1f}" y="{y + 4:.1f}">{html.escape(w.id)}</text>')
    for i, a in enumerate(instance.agvs):
        x, y = geo.centre(a.start)
        out.append(f'<rect class="depot" x="{x - 0.4 * c:.1f}" y="{y - 0.4 * c:.1f}" '
                   f'width="{0.8 * c:.1f}" height="{0.8 * c:.1f}" fill="none" '
                   f'stroke="{agv_colour(i)}" stroke-dasharray="3 2"/>')
    return out


def _svg_agvs(schedule: Schedule, instance: Instance, geo: _SvgGeometry) -> list[str]:
    """SVG elements of the AGVs: a faint trail of each route and the moving circle."""
    index = {a.id: i for i, a in enumerate(instance.agvs)}
    out = []
    r = 0.38 * geo.cell
    for j, route in enumerate(schedule.agvs):
        if not route.positions:
            continue
        colour = agv_colour(index.get(route.id, j))
        trail = " ".join(f"{x:.1f},{y:.1f}" for x, y in map(geo.centre, route.positions))
        out.append(f'<polyline class="trail" points="{trail}" stroke="{colour}"/>')
    for j, route in enumerate(schedule.agvs):
        if not route.positions:
            continue
        colour = agv_colour(index.get(route.id, j))
        x, y = geo.centre(route.positions[0])
        ident = html.escape(route.id)
        out.append(
            f'<g class="agv" id="agv-{ident}" data-agv="{ident}">'
            f'<circle class="body" cx="{x:.1f}" cy="{y:.1f}" r="{r:.1f}" fill="{colour}"/>'
            f'<rect class="pod" x="{x + 0.1 * geo.cell:.1f}" y="{y - 0.5 * geo.cell:.1f}" '
            f'width="{0.32 * geo.cell:.1f}" height="{0.32 * geo.cell:.1f}" '
            f'fill="{TASK_POD_COLOUR}"/>'
            f'<text class="agv-label" x="{x:.1f}" y="{y + 4:.1f}">{ident}</text></g>')
    return out


def _replay_data(schedule: Schedule, instance: Instance, geo: _SvgGeometry) -> dict[str, Any]:
    """Everything the replay script needs: per AGV and second the cell, load status and phase."""
    report = validate_schedule(schedule, instance)
    routes = [r for r in schedule.agvs if r.positions]
    return {
        "instance": schedule.instance or instance.name,
        "cell": geo.cell,
        "origin": geo.origin,
        "horizon": max((r.finish for r in routes), default=0),
        "agvs": [{"id": r.id, "tasks": list(r.tasks), "finish": r.finish,
                  "positions": [list(c) for c in r.positions],
                  "loaded": [int(v) for v in loaded_flags(r, instance)],
                  "phase": phase_labels(r, instance)} for r in routes],
        "violations": [{"kind": v.kind, "t": v.t, "agv": v.agv, "message": str(v)}
                       for v in report.violations],
        "objectives": report.objectives.as_dict(),
        "valid": report.ok,
    }


_CSS = """
body { margin: 0; font: 13px/1.35 system-ui, sans-serif; color: #222; background: #fafafa; }
svg#warehouse { display: block; background: #fafafa; }
.cell { stroke: #d0d0d0; stroke-width: 1; }
.axis { font-size: 10px; fill: #888; text-anchor: middle; }
.aisle { font-size: 9px; fill: #999; font-style: italic; text-anchor: middle; }
.label { font-size: 11px; font-weight: bold; text-anchor: middle; fill: #333; }
.label.ws { fill: #08306b; }
.trail { fill: none; stroke-width: 2; stroke-opacity: 0.22; stroke-linejoin: round; }
.agv .body { stroke: #ffffff; stroke-width: 2; }
.agv.loaded .body { stroke: #222; stroke-width: 4; }
.agv .pod { visibility: hidden; stroke: #7a5c00; stroke-width: 1; }
.agv.loaded .pod { visibility: visible; }
.agv-label { font-size: 10px; font-weight: bold; fill: #fff; text-anchor: middle;
             pointer-events: none; }
#panel { padding: 6px 10px; }
#controls { display: flex; gap: 10px; align-items: center; margin-bottom: 6px; }
#slider { width: 320px; }
#clock { font-weight: bold; min-width: 7em; }
table#status { border-collapse: collapse; }
table#status td, table#status th { padding: 1px 8px; text-align: left; }
.swatch { display: inline-block; width: 10px; height: 10px; border-radius: 5px; }
#violations { color: #b00020; margin: 4px 0; padding-left: 18px; }
#verdict.bad { color: #b00020; font-weight: bold; }
"""

# The replay script: reads the embedded JSON, positions the AGVs for a (possibly fractional) second.
_SCRIPT = """
(function () {
  "use strict";
  var data = JSON.parse(document.getElementById("matec-data").textContent);
  var svg = document.getElementById("warehouse");
  var slider = document.getElementById("slider");
  var clock = document.getElementById("clock");
  var button = document.getElementById("play");
  var speed = document.getElementById("speed");
  var list = document.getElementById("violations");
  var playing = false, now = 0, last = null;

  function centre(cell) {
    return [data.origin + (cell[0] + 0.5) * data.cell, data.origin + (cell[1] + 0.5) * data.cell];
  }
  function place(agv, t) {
    var k = Math.min(Math.floor(t), agv.finish), k2 = Math.min(k + 1, agv.finish), f = t - k;
    if (t >= agv.finish) { f = 0; }
    var a = centre(agv.positions[k]), b = centre(agv.positions[k2]);
    var x = a[0] + (b[0] - a[0]) * f, y = a[1] + (b[1] - a[1]) * f;
    var g = document.getElementById("agv-" + agv.id);
    var loaded = k < agv.finish && agv.loaded[k] === 1;
    g.querySelector(".body").setAttribute("cx", x.toFixed(1));
    g.querySelector(".body").setAttribute("cy", y.toFixed(1));
    g.querySelector(".agv-label").setAttribute("x", x.toFixed(1));
    g.querySelector(".agv-label").setAttribute("y", (y + 4).toFixed(1));
    g.querySelector(".pod").setAttribute("x", (x + 0.1 * data.cell).toFixed(1));
    g.querySelector(".pod").setAttribute("y", (y - 0.5 * data.cell).toFixed(1));
    g.setAttribute("class", loaded ? "agv loaded" : "agv");
    g.setAttribute("data-x", String(agv.positions[k][0]));
    g.setAttribute("data-y", String(agv.positions[k][1]));
    g.setAttribute("data-loaded", loaded ? "1" : "0");
    g.setAttribute("data-phase", agv.phase[k]);
    var row = document.getElementById("status-" + agv.id);
    row.children[1].textContent = "[" + agv.positions[k].join(", ") + "]";
    row.children[2].textContent = loaded ? "loaded" : "empty";
    row.children[3].textContent = agv.phase[k];
  }
  function show(t) {
    t = Math.max(0, Math.min(Number(t) || 0, data.horizon));
    now = t;
    data.agvs.forEach(function (agv) { place(agv, t); });
    var second = Math.floor(t);
    slider.value = String(second);
    clock.textContent = "t = " + second + " s";
    svg.setAttribute("data-t", String(second));
    list.innerHTML = "";
    data.violations.forEach(function (v) {
      if (v.t === second) {
        var li = document.createElement("li"); li.textContent = v.message; list.appendChild(li);
      }
    });
    return second;
  }
  function frame(stamp) {
    if (!playing) { return; }
    if (last !== null) { now += (stamp - last) / 1000 * Number(speed.value); }
    last = stamp;
    if (now >= data.horizon) { show(data.horizon); toggle(false); return; }
    show(now);
    window.requestAnimationFrame(frame);
  }
  function toggle(on) {
    playing = (on === undefined) ? !playing : on;
    button.textContent = playing ? "Pause" : "Play";
    last = null;
    if (playing) {
      if (now >= data.horizon) { now = 0; }
      window.requestAnimationFrame(frame);
    }
  }
  button.addEventListener("click", function () { toggle(); });
  slider.addEventListener("input", function () { toggle(false); show(Number(slider.value)); });
  document.addEventListener("keydown", function (e) {
    if (e.key === " ") { e.preventDefault(); toggle(); }
    if (e.key === "ArrowRight") { toggle(false); show(Math.floor(now) + 1); }
    if (e.key === "ArrowLeft") { toggle(false); show(Math.ceil(now) - 1); }
  });
  function requested() {
    var m = /[#?&]t=([0-9.]+)/.exec(window.location.hash + window.location.search);
    return m ? Number(m[1]) : 0;
  }
  window.addEventListener("hashchange", function () { toggle(false); show(requested()); });
  window.matecShow = function (t) { toggle(false); return show(t); };
  window.matecPlay = function () { toggle(true); };
  show(requested());
  document.body.setAttribute("data-matec-ready", "1");
})();
"""

_ERROR_TRAP = """
window.addEventListener("error", function (e) {
  document.documentElement.setAttribute("data-matec-error", String(e.message || e));
});
"""


def _status_table(data: dict[str, Any], instance: Instance) -> str:
    index = {a.id: i for i, a in enumerate(instance.agvs)}
    rows = ["<tr><th>AGV</th><th>cell</th><th>load</th><th>doing</th><th>tasks</th></tr>"]
    for j, agv in enumerate(data["agvs"]):
        ident = html.escape(agv["id"])
        colour = agv_colour(index.get(agv["id"], j))
        rows.append(
            f'<tr id="status-{ident}"><td><span class="swatch" style="background:{colour}">'
            f'</span> {ident}</td><td></td><td></td><td></td>'
            f'<td>{html.escape(",".join(agv["tasks"]) or "-")} '
            f'(finish {agv["finish"]} s)</td></tr>')
    return '<table id="status">' + "".join(rows) + "</table>"


SCRIPT_DATA_ESCAPES = {"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "\u2028": "\\u2028",
                       "\u2029": "\\u2029"}


def script_json(data: Any) -> str:
    """JSON that is inert inside ``<script>``: no ``<``, ``>`` or ``&`` at all (so neither
    ``</script>`` nor ``<!--`` can end or disturb the block) and no U+2028/2029."""
    text = json.dumps(data, separators=(",", ":"))
    for char, escape in SCRIPT_DATA_ESCAPES.items():
        text = text.replace(char, escape)
    return text


def schedule_html(schedule: Schedule, instance: Instance) -> str:
    """A self-contained HTML page replaying the schedule (no external files or network)."""
    geo = _SvgGeometry()
    data = _replay_data(schedule, instance, geo)
    width = geo.origin + instance.grid.width * geo.cell + 4
    height = geo.origin + instance.grid.height * geo.cell + 4
    svg = (f'<svg id="warehouse" xmlns="http://www.w3.org/2000/svg" width="{width}" '
           f'height="{height}" viewBox="0 0 {width} {height}" data-cell="{geo.cell}" '
           f'data-origin="{geo.origin}" data-t="0">'
           + "".join(_svg_grid(instance, geo) + _svg_agvs(schedule, instance, geo)) + "</svg>")
    objectives = "  ".join(f"{k}={number(v)}" for k, v in data["objectives"].items())
    n_bad = len(data["violations"])
    verdict = ("valid schedule" if data["valid"] else
               f"INVALID schedule: {n_bad} violation(s), listed at their second")
    payload = script_json(data)
    title = html.escape(f"matec replay: {data['instance']}")
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>{_CSS}</style>
<script>{_ERROR_TRAP}</script>
</head>
<body>
{svg}
<div id="panel">
<div id="controls">
<button id="play" type="button">Play</button>
<input id="slider" type="range" min="0" max="{data['horizon']}" step="1" value="0">
<span id="clock">t = 0 s</span>
<label>speed <select id="speed"><option value="1">1 s/s</option><option value="2" selected>2 s/s
</option><option value="5">5 s/s</option><option value="10">10 s/s</option></select></label>
</div>
<div><b>{title}</b> &mdash; horizon {data['horizon']} s &mdash; recomputed {objectives}
&mdash; <span id="verdict" class="{'ok' if data['valid'] else 'bad'}">{html.escape(verdict)}</span>
</div>
{_status_table(data, instance)}
<ul id="violations"></ul>
<div style="color:#777">Space: play/pause, arrows: one second. Open with <code>#t=12</code> to
start at second 12. A dark ring and a pod badge mark an AGV carrying a pod.</div>
</div>
<script type="application/json" id="matec-data">{payload}</script>
<script>{_SCRIPT}</script>
</body>
</html>
"""


def write_schedule_html(schedule: Schedule, instance: Instance, path: str | Path) -> Path:
    """Write :func:`schedule_html` to a file."""
    Path(path).write_text(schedule_html(schedule, instance), encoding="utf-8")
    return Path(path)
