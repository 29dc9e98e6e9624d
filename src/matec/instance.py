"""The instance: warehouse grid, workstations, AGVs, tasks and parameters; JSON load/save/validate.

The JSON format (``"format": "matec-instance/1"``) is documented in the README and published as a
JSON Schema in ``instances/schema/``. :func:`load_instance` turns any problem with a file into one
:class:`~matec.errors.MatecInputError` naming the field and the reason.

One module on purpose (about 500 lines): the dataclasses, their bounds and the loader's checks
are the file format's definition, read together with the JSON Schema.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

from matec.aisles import label_pods
from matec.errors import MatecInputError
from matec.grid import GRID_CHARS, UNREACHABLE, Cell, CellKind, Grid

FORMAT = "matec-instance/1"
ENERGY_MODELS = ("per_second", "per_metre")

# Bounds on sizes and parameters (also in the JSON Schema and the README's "Limits"): beyond them
# the solvers' numbers overflow, or a single BFS over the grid takes more than seconds.
#: Largest number of grid cells (rows x columns).
MAX_GRID_CELLS = 250_000
#: Largest number of rows, and of columns.
MAX_GRID_SIDE = 5_000
#: Largest lift, station or release time in seconds.
MAX_SERVICE_SECONDS = 10_000
#: Largest energy rate in J per second (per metre under ``per_metre``).
MAX_ENERGY_RATE = 1_000_000
#: Largest number of tasks, of AGVs and of workstations.
MAX_TASKS = 10_000
MAX_AGVS = 1_000
MAX_WORKSTATIONS = 1_000


@dataclass(frozen=True)
class Parameters:
    """Service times (whole seconds), energy rates and modelling switches."""

    lift_time: int = 3
    station_time: int = 8
    release_time: int = 3
    energy_loaded: float = 500
    energy_unloaded: float = 200
    energy_model: str = "per_second"
    return_to_depot: bool = True
    allow_idle_agvs: bool = False

    @property
    def service_time(self) -> int:
        """Total dwell seconds of one task (lift + station + release)."""
        return self.lift_time + self.station_time + self.release_time


@dataclass(frozen=True)
class Workstation:
    """A picking station cell."""

    id: str
    cell: Cell


@dataclass(frozen=True)
class AGV:
    """A vehicle and its depot (start cell)."""

    id: str
    start: Cell


@dataclass(frozen=True)
class Task:
    """A pod to fetch, bring to a workstation and put back."""

    id: str
    pod: Cell


@dataclass(frozen=True)
class Instance:
    """A complete, validated problem instance."""

    name: str
    grid: Grid
    workstations: tuple[Workstation, ...]
    agvs: tuple[AGV, ...]
    tasks: tuple[Task, ...]
    parameters: Parameters = field(default_factory=Parameters)
    aisles: Mapping[Cell, str] | None = None
    description: str = ""

    def __post_init__(self) -> None:
        validate(self)

    # ----- look-ups -------------------------------------------------------------------------
    @cached_property
    def agv_index(self) -> dict[str, int]:
        """AGV id -> position in :attr:`agvs`."""
        return {a.id: i for i, a in enumerate(self.agvs)}

    @cached_property
    def task_index(self) -> dict[str, int]:
        """Task id -> position in :attr:`tasks`."""
        return {k.id: i for i, k in enumerate(self.tasks)}

    @cached_property
    def workstation_index(self) -> dict[str, int]:
        """Workstation id -> position in :attr:`workstations`."""
        return {w.id: i for i, w in enumerate(self.workstations)}

    def agv(self, agv_id: str) -> AGV:
        """The AGV with this id."""
        return self.agvs[self.agv_index[agv_id]]

    def task(self, task_id: str) -> Task:
        """The task with this id."""
        return self.tasks[self.task_index[task_id]]

    def workstation(self, workstation_id: str) -> Workstation:
        """The workstation with this id."""
        return self.workstations[self.workstation_index[workstation_id]]

    @cached_property
    def pod_aisles(self) -> dict[Cell, str]:
        """Aisle label of every pod: the file's labels where given, else computed from the grid."""
        if self.aisles is not None:
            return dict(self.aisles)
        return label_pods(self.grid)

    def aisle_of(self, task_id: str) -> str:
        """Aisle label of a task's pod (``"-"`` when the pod touches no aisle)."""
        return self.pod_aisles.get(self.task(task_id).pod, "-")

    @cached_property
    def content_hash(self) -> str:
        """SHA-256 of the canonical JSON form: the identity used by result stores."""
        text = json.dumps(instance_to_dict(self), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def with_parameters(self, **changes: Any) -> Instance:
        """A copy with some parameters changed (validated again)."""
        return replace(self, parameters=replace(self.parameters, **changes))


# ----- validation -----------------------------------------------------------------------------
def _check_cell_on_grid(grid: Grid, cell: Cell, where: str) -> None:
    if not grid.contains(cell):
        raise MatecInputError(
            where, f"cell {list(cell)} is off the {grid.height}x{grid.width} (rows x columns) grid"
        )


def _check_ids(items: tuple[Any, ...], where: str, seen: dict[str, str]) -> None:
    for i, item in enumerate(items):
        if (
            not isinstance(item.id, str)
            or not item.id
            or any(c in item.id for c in ":,|-")
            or not item.id.isprintable()
            or any(c.isspace() for c in item.id)
        ):
            raise MatecInputError(
                f"{where}[{i}].id",
                f"{item.id!r} is not a valid id (non-empty, printable, no spaces, no ':,|-')",
            )
        if item.id in seen:
            raise MatecInputError(
                f"{where}[{i}].id", f"duplicate id {item.id!r} (already used by {seen[item.id]})"
            )
        seen[item.id] = f"{where}[{i}]"


def _check_parameters(p: Parameters) -> None:
    for name in ("lift_time", "station_time", "release_time"):
        value = getattr(p, name)
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise MatecInputError(
                f"parameters.{name}",
                f"must be a positive whole number of seconds, got {_show(value)}",
            )
        if value > MAX_SERVICE_SECONDS:
            raise MatecInputError(
                f"parameters.{name}", f"must be at most {MAX_SERVICE_SECONDS} s, got {_show(value)}"
            )
    for name in ("energy_loaded", "energy_unloaded"):
        value = getattr(p, name)
        if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
            raise MatecInputError(
                f"parameters.{name}", f"must be a positive number, got {_show(value)}"
            )
        if not value <= MAX_ENERGY_RATE:  # exact for huge integers; also catches inf
            raise MatecInputError(
                f"parameters.{name}", f"must be at most {MAX_ENERGY_RATE} J/s, got {_show(value)}"
            )
    if p.energy_model not in ENERGY_MODELS:
        raise MatecInputError(
            "parameters.energy_model",
            f"must be one of {list(ENERGY_MODELS)}, got {_show(p.energy_model)}",
        )
    for name in ("return_to_depot", "allow_idle_agvs"):
        if not isinstance(getattr(p, name), bool):
            raise MatecInputError(f"parameters.{name}", "must be true or false")


def validate(inst: Instance) -> None:
    """Raise :class:`MatecInputError` for the first problem found in an instance."""
    grid = inst.grid
    if not isinstance(inst.name, str) or not inst.name:
        raise MatecInputError("name", "must be a non-empty string")
    if not inst.name.isprintable():  # it is printed everywhere: no terminal control sequences
        raise MatecInputError(
            "name",
            f"must be printable text (no control or format characters), got {_show(inst.name)}",
        )
    check_grid_size(grid.height, grid.width)
    _check_parameters(inst.parameters)
    seen: dict[str, str] = {}
    _check_ids(inst.workstations, "workstations", seen)
    _check_ids(inst.agvs, "agvs", seen)
    _check_ids(inst.tasks, "tasks", seen)
    for items, where, most in (
        (inst.workstations, "workstations", MAX_WORKSTATIONS),
        (inst.agvs, "agvs", MAX_AGVS),
        (inst.tasks, "tasks", MAX_TASKS),
    ):
        if len(items) > most:
            raise MatecInputError(where, f"at most {most} are supported, got {len(items)}")
    if not inst.workstations:
        raise MatecInputError("workstations", "at least one workstation is needed")
    if not inst.agvs:
        raise MatecInputError("agvs", "at least one AGV is needed")
    if not inst.tasks:
        raise MatecInputError("tasks", "at least one task is needed")
    for i, w in enumerate(inst.workstations):
        _check_cell_on_grid(grid, w.cell, f"workstations[{i}].cell")
        if grid.kind(w.cell) != CellKind.WORKSTATION:
            raise MatecInputError(
                f"workstations[{i}].cell",
                f"cell {list(w.cell)} is {grid.kind(w.cell).name.lower()}, not a 'W' cell",
            )
    listed = {w.cell for w in inst.workstations}
    for cell in grid.cells(CellKind.WORKSTATION):
        if cell not in listed:
            raise MatecInputError("grid", f"'W' cell {list(cell)} is not listed in workstations")
    if len(listed) != len(inst.workstations):
        raise MatecInputError("workstations", "two workstations share one cell")
    starts: dict[Cell, str] = {}
    for i, a in enumerate(inst.agvs):
        where = f"agvs[{i}].start"
        _check_cell_on_grid(grid, a.start, where)
        kind = grid.kind(a.start)
        if kind != CellKind.FREE:
            raise MatecInputError(
                where,
                f"cell {list(a.start)} is a {kind.name.lower()} cell; AGVs start on free cells",
            )
        if a.start in starts:
            raise MatecInputError(
                where, f"cell {list(a.start)} is also the start of {starts[a.start]}"
            )
        starts[a.start] = a.id
    pods: dict[Cell, str] = {}
    for i, k in enumerate(inst.tasks):
        where = f"tasks[{i}].pod"
        _check_cell_on_grid(grid, k.pod, where)
        if grid.kind(k.pod) != CellKind.STORAGE:
            raise MatecInputError(
                where, f"cell {list(k.pod)} is {grid.kind(k.pod).name.lower()}, not a storage cell"
            )
        if k.pod in pods:
            raise MatecInputError(where, f"pod {list(k.pod)} is also the pod of task {pods[k.pod]}")
        pods[k.pod] = k.id
    if inst.aisles is not None:
        for cell in inst.aisles:
            if not grid.contains(cell) or grid.kind(cell) != CellKind.STORAGE:
                raise MatecInputError("aisles", f"cell {list(cell)} is not a storage cell")
    _check_reachability(inst)
    if not inst.parameters.allow_idle_agvs and len(inst.tasks) < len(inst.agvs):
        raise MatecInputError(
            "parameters.allow_idle_agvs",
            f"{len(inst.agvs)} AGVs but only {len(inst.tasks)} tasks: every AGV needs a task "
            "unless allow_idle_agvs is true",
        )


def _check_reachability(inst: Instance) -> None:
    """Every pod and workstation must be reachable from every AGV start over free floor."""
    grid = inst.grid
    first = inst.agvs[0]
    dist = grid.distances_from(first.start)
    for i, a in enumerate(inst.agvs[1:], start=1):
        if dist[a.start[1], a.start[0]] == UNREACHABLE:
            raise MatecInputError(
                f"agvs[{i}].start", f"cell {list(a.start)} is not connected to {first.id}'s start"
            )
    for i, w in enumerate(inst.workstations):
        if dist[w.cell[1], w.cell[0]] == UNREACHABLE:
            raise MatecInputError(
                f"workstations[{i}].cell", f"workstation {w.id} is unreachable from the free cells"
            )
    for i, k in enumerate(inst.tasks):
        if dist[k.pod[1], k.pod[0]] == UNREACHABLE:
            raise MatecInputError(
                f"tasks[{i}].pod",
                f"pod {list(k.pod)} of task {k.id} is unreachable from the free cells",
            )


# ----- JSON -----------------------------------------------------------------------------------
_TOP_KEYS = {
    "format",
    "name",
    "description",
    "grid",
    "workstations",
    "agvs",
    "tasks",
    "aisles",
    "parameters",
}
_REQUIRED = ("format", "name", "grid", "workstations", "agvs", "tasks")


def _show(value: Any) -> str:
    """A short JSON rendering of a bad value for an error message (never raises)."""
    try:
        return json.dumps(value)[:60]
    except (RecursionError, ValueError, TypeError):
        return type(value).__name__


def _expect(value: Any, kind: type | tuple[type, ...], where: str, what: str) -> Any:
    if not isinstance(value, kind) or (
        isinstance(value, bool) and bool not in (kind if isinstance(kind, tuple) else (kind,))
    ):
        raise MatecInputError(where, f"must be {what}, got {_show(value)}")
    return value


def _check_text(value: Any, where: str) -> None:
    """Every string (keys included) must be valid Unicode text (no lone surrogates)."""
    stack = [(value, where)]
    while stack:
        item, here = stack.pop()
        if isinstance(item, str):
            try:
                item.encode("utf-8")
            except UnicodeEncodeError:
                raise MatecInputError(
                    here, "contains an invalid (lone surrogate) character"
                ) from None
        elif isinstance(item, list):
            stack.extend((v, f"{here}[{i}]") for i, v in enumerate(item))
        elif isinstance(item, dict):
            for k, v in item.items():
                stack.append((k, here))
                stack.append((v, f"{here}.{_key(k)}" if here else _key(k)))


def _parse_cell(value: Any, where: str) -> Cell:
    if (
        not isinstance(value, list)
        or len(value) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        raise MatecInputError(where, f"must be a cell [x, y] of two integers, got {_show(value)}")
    return (value[0], value[1])


def _key(key: str) -> str:
    """A key as it appears in a field path: bare when it is a plain name, else JSON-quoted."""
    return key if key.isidentifier() and key.isascii() else json.dumps(key)


def _check_keys(
    obj: Mapping[str, Any], allowed: set[str], required: tuple[str, ...], where: str
) -> None:
    for key in obj:
        if key not in allowed:
            prefix = f"{where}." if where else ""
            raise MatecInputError(
                f"{prefix}{_key(key)}", f"unknown key (allowed: {', '.join(sorted(allowed))})"
            )
    for key in required:
        if key not in obj:
            prefix = f"{where}." if where else ""
            raise MatecInputError(f"{prefix}{key}", "required key is missing")


def _parse_items(data: Any, where: str, cell_key: str, cls: type) -> tuple[Any, ...]:
    _expect(data, list, where, "a list")
    items = []
    for i, item in enumerate(data):
        here = f"{where}[{i}]"
        _expect(item, dict, here, "an object")
        _check_keys(item, {"id", cell_key}, ("id", cell_key), here)
        _expect(item["id"], str, f"{here}.id", "a string")
        items.append(cls(item["id"], _parse_cell(item[cell_key], f"{here}.{cell_key}")))
    return tuple(items)


def _parse_parameters(data: Any) -> Parameters:
    _expect(data, dict, "parameters", "an object")
    defaults = Parameters()
    allowed = set(defaults.__dataclass_fields__)
    _check_keys(data, allowed, (), "parameters")
    return replace(defaults, **data)


def _parse_aisles(data: Any) -> dict[Cell, str]:
    _expect(data, list, "aisles", 'a list of {"id", "pods"}')
    labels: dict[Cell, str] = {}
    for i, item in enumerate(data):
        here = f"aisles[{i}]"
        _expect(item, dict, here, "an object")
        _check_keys(item, {"id", "pods"}, ("id", "pods"), here)
        label = _expect(item["id"], str, f"{here}.id", "a string")
        for j, raw in enumerate(_expect(item["pods"], list, f"{here}.pods", "a list of cells")):
            cell = _parse_cell(raw, f"{here}.pods[{j}]")
            if cell in labels:
                raise MatecInputError(
                    f"{here}.pods[{j}]", f"pod {list(cell)} already has aisle {labels[cell]}"
                )
            labels[cell] = label
    return labels


def check_grid_size(rows: int, columns: int, where: str = "grid") -> None:
    """Refuse grids beyond :data:`MAX_GRID_SIDE` rows or columns or :data:`MAX_GRID_CELLS` cells."""
    if rows > MAX_GRID_SIDE or columns > MAX_GRID_SIDE or rows * columns > MAX_GRID_CELLS:
        raise MatecInputError(
            where,
            f"{rows}x{columns} (rows x columns) is too large: at most {MAX_GRID_SIDE:,} "
            f"rows and columns and {MAX_GRID_CELLS:,} cells are supported",
        )


def _parse_grid(data: Any) -> Grid:
    _expect(data, list, "grid", "a list of strings (rows)")
    if not data:
        raise MatecInputError("grid", "must have at least one row")
    check_grid_size(len(data), len(data[0]) if isinstance(data[0], str) else 0)
    for i, row in enumerate(data):
        _expect(row, str, f"grid[{i}]", "a string")
        bad = sorted(set(row) - GRID_CHARS)
        if bad:
            raise MatecInputError(f"grid[{i}]", f"unknown cell characters {bad}; allowed: . P W #")
        if len(row) != len(data[0]) or not row:
            raise MatecInputError(f"grid[{i}]", f"has length {len(row)}, row 0 has {len(data[0])}")
    return Grid(tuple(data))


def instance_from_dict(data: Any) -> Instance:
    """Parse and validate the JSON object of an instance."""
    _expect(data, dict, "instance", "a JSON object")
    _check_text(data, "")
    if "format" in data and data["format"] != FORMAT:  # before the keys: say what file it is
        other = data["format"] if isinstance(data["format"], str) else ""
        hint = " (a schedule, not an instance: check the order of the arguments)"
        raise MatecInputError(
            "format",
            f"must be {FORMAT!r}, got {_show(data['format'])}"
            + (hint if other.startswith("matec-schedule/") else ""),
        )
    _check_keys(data, _TOP_KEYS, _REQUIRED, "")
    name = _expect(data["name"], str, "name", "a string")
    description = _expect(data.get("description", ""), str, "description", "a string")
    return Instance(
        name=name,
        description=description,
        grid=_parse_grid(data["grid"]),
        workstations=_parse_items(data["workstations"], "workstations", "cell", Workstation),
        agvs=_parse_items(data["agvs"], "agvs", "start", AGV),
        tasks=_parse_items(data["tasks"], "tasks", "pod", Task),
        parameters=_parse_parameters(data.get("parameters", {})),
        aisles=_parse_aisles(data["aisles"]) if "aisles" in data else None,
    )


def instance_to_dict(inst: Instance) -> dict[str, Any]:
    """The JSON object of an instance (inverse of :func:`instance_from_dict`)."""
    data: dict[str, Any] = {"format": FORMAT, "name": inst.name}
    if inst.description:
        data["description"] = inst.description
    data["grid"] = list(inst.grid.rows)
    data["workstations"] = [{"id": w.id, "cell": list(w.cell)} for w in inst.workstations]
    data["agvs"] = [{"id": a.id, "start": list(a.start)} for a in inst.agvs]
    data["tasks"] = [{"id": k.id, "pod": list(k.pod)} for k in inst.tasks]
    if inst.aisles is not None:
        groups: dict[str, list[list[int]]] = {}
        for cell, label in sorted(inst.aisles.items()):
            groups.setdefault(label, []).append(list(cell))
        data["aisles"] = [{"id": label, "pods": pods} for label, pods in groups.items()]
    p = inst.parameters
    data["parameters"] = {name: getattr(p, name) for name in p.__dataclass_fields__}
    return data


def load_instance(path: str | Path) -> Instance:
    """Read, parse and validate an instance file (JSON)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise MatecInputError(str(path), f"cannot read file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise MatecInputError(str(path), "file is not UTF-8 text") from None
    return loads_instance(text, source=str(path))


def loads_instance(text: str, *, source: str = "instance") -> Instance:
    """Parse and validate the JSON text of an instance; ``source`` names it in errors."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MatecInputError(
            source, f"malformed JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from None
    except RecursionError:
        raise MatecInputError(source, "malformed JSON: nested too deeply") from None
    except ValueError as exc:  # e.g. an integer with more digits than Python converts
        raise MatecInputError(source, f"malformed JSON: {exc}") from None
    return instance_from_dict(data)


def dumps_instance(inst: Instance) -> str:
    """The instance as JSON text: one grid row and one item per line, stable for diffs."""
    data = instance_to_dict(inst)
    lines = ["{"]
    entries = []
    for key, value in data.items():
        if isinstance(value, list) and value and key != "aisles":
            inner = ",\n".join(f"    {json.dumps(v)}" for v in value)
            entries.append(f'  "{key}": [\n{inner}\n  ]')
        else:
            entries.append(f'  "{key}": {json.dumps(value)}')
    lines.append(",\n".join(entries))
    lines.append("}")
    return "\n".join(lines) + "\n"


def save_instance(inst: Instance, path: str | Path) -> None:
    """Write an instance file (JSON)."""
    Path(path).write_text(dumps_instance(inst), encoding="utf-8")
