"""The schedule: its dataclasses, its file format and its objectives recomputed from positions.

A schedule gives, per AGV, its cell at every second from 0 to its finish and its service events
(format ``matec-schedule/1``, see PROBLEM.md and the README). The judge of every solver and
planner, :func:`matec.validator.validate_schedule`, lives in its own module.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from matec.errors import MatecInputError
from matec.grid import Cell
from matec.instance import Instance
from matec.objectives import OBJECTIVE_NAMES, Objectives

FORMAT = "matec-schedule/1"
EVENT_KINDS = ("lift", "station", "release")
OBJECTIVE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Event:
    """The start of a service dwell."""

    t: int
    kind: str  # lift | station | release
    task: str
    station: str | None = None


@dataclass
class AGVRoute:
    """One AGV's part of a schedule."""

    id: str
    tasks: tuple[str, ...]
    positions: list[Cell]
    events: list[Event]

    @property
    def finish(self) -> int:
        """Running time: the last second of the position list."""
        return len(self.positions) - 1


@dataclass
class Schedule:
    """A complete timed plan for all AGVs of an instance."""

    instance: str
    agvs: list[AGVRoute]
    objectives: Objectives | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def route(self, agv_id: str) -> AGVRoute:
        """The route of one AGV."""
        return next(r for r in self.agvs if r.id == agv_id)

    def with_objectives(self, instance: Instance) -> Schedule:
        """A copy of this schedule carrying its objectives recomputed from the positions."""
        return self.with_values(compute_objectives(self, instance))

    def values(self) -> Objectives:
        """The objectives this schedule carries (a ``ValueError`` when it carries none)."""
        if self.objectives is None:
            raise ValueError(f"schedule of {self.instance!r} carries no objectives")
        return self.objectives

    def with_values(self, objectives: Objectives, **meta: Any) -> Schedule:
        """A copy of this schedule carrying ``objectives`` (and ``meta`` added to its meta)."""
        return replace(self, objectives=objectives, meta={**self.meta, **meta})


# ----- file I/O -------------------------------------------------------------------------------
def schedule_to_dict(schedule: Schedule) -> dict[str, Any]:
    """The JSON object of a schedule."""
    data: dict[str, Any] = {"format": FORMAT, "instance": schedule.instance, "agvs": []}
    for r in schedule.agvs:
        events = []
        for e in r.events:
            item: dict[str, Any] = {"t": e.t, "kind": e.kind, "task": e.task}
            if e.station is not None:
                item["station"] = e.station
            events.append(item)
        data["agvs"].append(
            {
                "id": r.id,
                "tasks": list(r.tasks),
                "positions": [list(c) for c in r.positions],
                "events": events,
            }
        )
    if schedule.objectives is not None:
        data["objectives"] = schedule.objectives.as_dict()
    if schedule.meta:
        data["meta"] = schedule.meta
    return data


def _cell(value: Any, where: str) -> Cell:
    if not (
        isinstance(value, list)
        and len(value) == 2
        and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        raise MatecInputError(where, f"must be a cell [x, y], got {json.dumps(value)[:40]}")
    return (value[0], value[1])


def _int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _event(e: Any, where: str) -> Event:
    if (
        not isinstance(e, dict)
        or not _int(e.get("t"))
        or not isinstance(e.get("task"), str)
        or e.get("kind") not in EVENT_KINDS
    ):
        raise MatecInputError(where, "needs integer t, kind lift|station|release, task")
    for key in e:
        if key not in {"t", "kind", "task", "station"}:
            raise MatecInputError(f"{where}.{key}", "unknown key")
    station = e.get("station")
    if station is not None and not isinstance(station, str):
        raise MatecInputError(f"{where}.station", "must be a workstation id (string)")
    return Event(e["t"], e["kind"], e["task"], station)


def _route(item: Any, where: str) -> AGVRoute:
    if not isinstance(item, dict) or not {"id", "tasks", "positions", "events"} <= set(item):
        raise MatecInputError(where, "must be an object with id, tasks, positions, events")
    if not isinstance(item["id"], str):
        raise MatecInputError(f"{where}.id", "must be a string")
    for key in ("tasks", "positions", "events"):
        if not isinstance(item[key], list):
            raise MatecInputError(f"{where}.{key}", "must be a list")
    if not all(isinstance(k, str) for k in item["tasks"]):
        raise MatecInputError(f"{where}.tasks", "must be a list of task ids (strings)")
    positions = [_cell(p, f"{where}.positions[{t}]") for t, p in enumerate(item["positions"])]
    events = [_event(e, f"{where}.events[{j}]") for j, e in enumerate(item["events"])]
    return AGVRoute(item["id"], tuple(item["tasks"]), positions, events)


def schedule_from_dict(data: Any) -> Schedule:
    """Parse the JSON object of a schedule (structure only; rules are the validator's job)."""
    if not isinstance(data, dict):
        raise MatecInputError("schedule", "must be a JSON object")
    if data.get("format") != FORMAT:  # before the keys: an instance file said "name: unknown key"
        other = data.get("format")
        hint = (
            " (an instance, not a schedule: check the order of the arguments)"
            if isinstance(other, str) and other.startswith("matec-instance/")
            else ""
        )
        raise MatecInputError("format", f"must be {FORMAT!r}{hint}")
    for key in data:
        if key not in {"format", "instance", "agvs", "objectives", "meta"}:
            raise MatecInputError(key, "unknown key")
    if not isinstance(data.get("instance", ""), str):
        raise MatecInputError("instance", "must be the instance name (string)")
    if not isinstance(data.get("agvs"), list):
        raise MatecInputError("agvs", "must be a list")
    routes = [_route(item, f"agvs[{i}]") for i, item in enumerate(data["agvs"])]
    objectives = None
    if "objectives" in data:
        raw = data["objectives"]
        if not isinstance(raw, dict) or not all(_number(raw.get(n)) for n in OBJECTIVE_NAMES):
            raise MatecInputError("objectives", f"must give numbers {', '.join(OBJECTIVE_NAMES)}")
        objectives = Objectives.from_dict(raw)
    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        raise MatecInputError("meta", "must be an object")
    return Schedule(data.get("instance", ""), routes, objectives, dict(meta))


def save_schedule(schedule: Schedule, path: str | Path) -> None:
    """Write a schedule file (one AGV position list per line)."""
    Path(path).write_text(json.dumps(schedule_to_dict(schedule), indent=1) + "\n", encoding="utf-8")


def load_schedule(path: str | Path) -> Schedule:
    """Read a schedule file."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise MatecInputError(str(path), f"cannot read file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise MatecInputError(str(path), "file is not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise MatecInputError(
            str(path), f"malformed JSON at line {exc.lineno}: {exc.msg}"
        ) from None
    except (RecursionError, ValueError) as exc:
        raise MatecInputError(str(path), f"malformed JSON: {exc}") from None
    return schedule_from_dict(data)


# ----- objectives from positions --------------------------------------------------------------
def _loaded_intervals(route: AGVRoute, instance: Instance) -> list[tuple[int, int]]:
    """Half-open second ranges ``[lift end, release end)`` during which the AGV carries a pod."""
    p = instance.parameters
    lifts = {e.task: e.t for e in route.events if e.kind == "lift"}
    releases = {e.task: e.t for e in route.events if e.kind == "release"}
    return [(lifts[k] + p.lift_time, releases[k] + p.release_time) for k in lifts if k in releases]


def agv_energy(route: AGVRoute, instance: Instance) -> float:
    """Energy of one AGV from t = 0 to its finish under the instance's energy model.

    Second ``s`` (from ``positions[s]`` to ``positions[s + 1]``) is loaded when it lies in a
    ``[lift end, release end)`` interval; ``per_metre`` charges only the seconds with a move.
    """
    p = instance.parameters
    seconds = route.finish
    if seconds <= 0:
        return 0.0
    loaded = np.zeros(seconds, dtype=bool)
    for a, b in _loaded_intervals(route, instance):
        loaded[min(max(a, 0), seconds) : min(max(b, 0), seconds)] = True
    charged = np.ones(seconds, dtype=bool)
    if p.energy_model == "per_metre":
        cells = np.asarray(route.positions)
        charged = (cells[1:] != cells[:-1]).any(axis=1)
    n_loaded = int(np.count_nonzero(loaded & charged))
    n_unloaded = int(np.count_nonzero(~loaded & charged))
    return float(p.energy_loaded * n_loaded + p.energy_unloaded * n_unloaded)


def compute_objectives(schedule: Schedule, instance: Instance) -> Objectives:
    """G1..G4 recomputed from the positions and events."""
    routes = schedule.agvs
    return Objectives.from_agvs(
        [r.finish for r in routes], [agv_energy(r, instance) for r in routes]
    )
