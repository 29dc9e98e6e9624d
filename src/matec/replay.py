"""The HTML replay of a schedule: one self-contained page, nothing loaded from the network.

:func:`schedule_html` builds a page (inline SVG, CSS and a small script) that replays a schedule
second by second: play/pause, a time slider, the AGVs as coloured circles (a dark ring and a pod
badge while loaded), the current second, each AGV's phase, and the validator's findings at the
current second. ``page.html#t=12`` (or ``?t=12``) opens it at second 12, and
``window.matecShow(12)`` jumps there from a script. The page draws whatever the schedule says,
even when it breaks the rules, and shows the violations it finds. Every field read from a file is
escaped for the context it lands in (HTML text, attributes, the script's JSON data block).
"""

from __future__ import annotations

import html
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from matec.aisles import find_aisles
from matec.display import number
from matec.grid import Cell, CellKind
from matec.instance import Instance
from matec.render import (
    KIND_COLOURS,
    TASK_POD_COLOUR,
    agv_colour,
    loaded_flags,
    phase_labels,
)
from matec.schedule import Schedule
from matec.validator import validate_schedule

HTML_CELL = 32  # pixels per grid cell in the HTML replay
HTML_ORIGIN = 20  # pixels left of / above the grid for the axis numbers


@dataclass(frozen=True)
class _SvgGeometry:
    cell: int = HTML_CELL
    origin: int = HTML_ORIGIN

    def centre(self, cell: Cell) -> tuple[float, float]:
        """Pixel centre of a grid cell."""
        return (
            self.origin + (cell[0] + 0.5) * self.cell,
            self.origin + (cell[1] + 0.5) * self.cell,
        )


def _svg_grid(instance: Instance, geo: _SvgGeometry) -> list[str]:
    """SVG elements of the static warehouse."""
    grid, c, o = instance.grid, geo.cell, geo.origin
    out = []
    for y, row in enumerate(grid.rows):
        for x, char in enumerate(row):
            out.append(
                f'<rect class="cell kind-{CellKind(char).name.lower()}" x="{o + x * c}" '
                f'y="{o + y * c}" width="{c}" height="{c}" '
                f'fill="{KIND_COLOURS[CellKind(char)]}"/>'
            )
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
        px, py = geo.centre(k.pod)
        out.append(
            f'<rect class="task-pod" x="{px - 0.42 * c:.1f}" y="{py - 0.42 * c:.1f}" '
            f'width="{0.84 * c:.1f}" height="{0.84 * c:.1f}" fill="{TASK_POD_COLOUR}"/>'
        )
        out.append(f'<text class="label" x="{px:.1f}" y="{py + 4:.1f}">{html.escape(k.id)}</text>')
    for w in instance.workstations:
        wx, wy = geo.centre(w.cell)
        out.append(
            f'<text class="label ws" x="{wx:.1f}" y="{wy + 4:.1f}">{html.escape(w.id)}</text>'
        )
    for i, a in enumerate(instance.agvs):
        dx, dy = geo.centre(a.start)
        out.append(
            f'<rect class="depot" x="{dx - 0.4 * c:.1f}" y="{dy - 0.4 * c:.1f}" '
            f'width="{0.8 * c:.1f}" height="{0.8 * c:.1f}" fill="none" '
            f'stroke="{agv_colour(i)}" stroke-dasharray="3 2"/>'
        )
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
            f'<text class="agv-label" x="{x:.1f}" y="{y + 4:.1f}">{ident}</text></g>'
        )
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
        "agvs": [
            {
                "id": r.id,
                "tasks": list(r.tasks),
                "finish": r.finish,
                "positions": [list(c) for c in r.positions],
                "loaded": [int(v) for v in loaded_flags(r, instance)],
                "phase": phase_labels(r, instance),
            }
            for r in routes
        ],
        "violations": [
            {"kind": v.kind, "t": v.t, "agv": v.agv, "message": str(v)} for v in report.violations
        ],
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
            f"</span> {ident}</td><td></td><td></td><td></td>"
            f"<td>{html.escape(','.join(agv['tasks']) or '-')} "
            f"(finish {agv['finish']} s)</td></tr>"
        )
    return '<table id="status">' + "".join(rows) + "</table>"


SCRIPT_DATA_ESCAPES = {
    "<": "\\u003c",
    ">": "\\u003e",
    "&": "\\u0026",
    "\u2028": "\\u2028",
    "\u2029": "\\u2029",
}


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
    svg = (
        f'<svg id="warehouse" xmlns="http://www.w3.org/2000/svg" width="{width}" '
        f'height="{height}" viewBox="0 0 {width} {height}" data-cell="{geo.cell}" '
        f'data-origin="{geo.origin}" data-t="0">'
        + "".join(_svg_grid(instance, geo) + _svg_agvs(schedule, instance, geo))
        + "</svg>"
    )
    objectives = "  ".join(f"{k}={number(v)}" for k, v in data["objectives"].items())
    n_bad = len(data["violations"])
    verdict = (
        "valid schedule"
        if data["valid"]
        else f"INVALID schedule: {n_bad} violation(s), listed at their second"
    )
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
<input id="slider" type="range" min="0" max="{data["horizon"]}" step="1" value="0">
<span id="clock">t = 0 s</span>
<label>speed <select id="speed"><option value="1">1 s/s</option><option value="2" selected>2 s/s
</option><option value="5">5 s/s</option><option value="10">10 s/s</option></select></label>
</div>
<div><b>{title}</b> &mdash; horizon {data["horizon"]} s &mdash; recomputed {objectives}
&mdash; <span id="verdict" class="{"ok" if data["valid"] else "bad"}">{html.escape(verdict)}</span>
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
