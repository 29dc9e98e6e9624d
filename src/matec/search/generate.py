"""Small hard instances: the cases a student draws on paper, where conflicts decide everything.

:func:`generate_case` draws one instance with one scenario from a seed (or any ``random.Random``,
e.g. Hypothesis's): a layout family, 2-3 AGVs, 1-3 tasks, one or two workstations, both energy
models, ``return_to_depot`` on or off, idle AGVs where allowed, short dwells. The families:

* ``corridor``: one 1-wide corridor with or without bays (free pockets beside it), pods and
  workstations in bays or at the dead ends;
* ``crossing``: two 1-wide rows joined by a workstation cell (the only short way, which no
  AGV may drive through) and, sometimes, a long way round;
* ``room``: a small open floor with obstacles and pods along the walls;
* :class:`Profile` ``small`` keeps to 2 AGVs and 1-2 tasks (the default test run), ``hard``
  has up to 3 AGVs and 3 tasks;
* every family may put an AGV's depot in front of a pod (the pod "behind" the depot), start
  AGVs next to each other's pods and give one workstation to three AGVs.

:func:`workstation_crossing` and :func:`corridor_of_three` are the two named cases: a 6x3 grid
with no schedule for the crossing assignment, and three AGVs sharing a 1-wide corridor;
:func:`dead_end_workstation` and :func:`pod_behind_depot` add one workstation at a dead end for
three AGVs and a pod whose only way out is a depot. :func:`congestion_cases` collects them by name
(the congestion case set of ``scripts/bench_milp_tuning.py``).
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from matec.errors import MatecInputError
from matec.grid import Cell, Grid
from matec.instance import AGV, ENERGY_MODELS, Instance, Parameters, Task, Workstation
from matec.scenario import Scenario


class Profile(StrEnum):
    """How big generated cases get."""

    SMALL = "small"  # 2 AGVs, 1-2 tasks: every MILP proves these within seconds
    HARD = "hard"  # 2-3 AGVs, 1-3 tasks: one workstation for three AGVs, crowded corridors


class Family(StrEnum):
    """Layout families of :func:`generate_case`."""

    CORRIDOR = "corridor"
    CROSSING = "crossing"
    ROOM = "room"


@dataclass(frozen=True)
class GeneratedCase:
    """One generated instance with the scenario to solve."""

    instance: Instance
    scenario: Scenario
    family: Family
    seed: int | None = None

    def __post_init__(self) -> None:
        self.scenario.check(self.instance)


def make_instance(
    name: str,
    rows: list[str],
    stations: dict[str, Cell],
    starts: dict[str, Cell],
    pods: dict[str, Cell],
    **parameters: Any,
) -> Instance:
    """An instance from rows, workstation cells, depots and pods (short dwells by default)."""
    params = {"lift_time": 1, "station_time": 2, "release_time": 1, **parameters}
    return Instance(
        name,
        Grid.from_rows(rows),
        tuple(Workstation(w, c) for w, c in stations.items()),
        tuple(AGV(a, c) for a, c in starts.items()),
        tuple(Task(k, c) for k, c in pods.items()),
        Parameters(**params),
    )


def workstation_crossing() -> tuple[Instance, Scenario]:
    """6x3: rows 0 and 2 are joined by a long way round (column 5) and by the workstation W1
    (1, 1). A1 (row 0) serves the pod at the end of row 2, A2 (row 2) the pod at the end of row 0:
    without driving through W1 the two must pass each other on a path with no pocket, so no
    schedule exists."""
    instance = make_instance(
        "workstation-crossing-6x3",
        ["P.....", "#W###.", "P....."],
        {"W1": (1, 1)},
        {"A1": (2, 0), "A2": (2, 2)},
        {"K1": (0, 2), "K2": (0, 0)},
    )
    return instance, Scenario.from_key(instance, "A1:K1|A2:K2")


def corridor_of_three() -> tuple[Instance, Scenario]:
    """Three AGVs side by side in one 1-wide corridor, one task each: A1 must get past A2 and A3
    to the right end, A3 past both to the left end, and the only pockets are the bay in front of
    the one workstation and (for A2, unloaded) the pod it serves."""
    instance = make_instance(
        "corridor-of-three-7x3",
        ["P.....P", "#P#.###", "###W###"],
        {"W1": (3, 2)},
        {"A1": (2, 0), "A2": (3, 0), "A3": (4, 0)},
        {"K1": (6, 0), "K2": (0, 0), "K3": (1, 1)},
    )
    return instance, Scenario.from_key(instance, "A1:K1|A2:K3|A3:K2")


def dead_end_workstation() -> tuple[Instance, Scenario]:
    """7x2: one workstation at the dead end of a 1-wide corridor, shared by three AGVs whose pods
    stand in bays below it; every AGV must drive past the others to the end and back."""
    instance = make_instance(
        "dead-end-workstation-7x2",
        ["W......", "#P#P#P#"],
        {"W1": (0, 0)},
        {"A1": (2, 0), "A2": (4, 0), "A3": (6, 0)},
        {"K1": (1, 1), "K2": (3, 1), "K3": (5, 1)},
    )
    return instance, Scenario.from_key(instance, "A1:K1|A2:K2|A3:K3")


def pod_behind_depot() -> tuple[Instance, Scenario]:
    """7x2: K1 stands at the dead end behind A1's depot and is A2's task, so A1 must clear the
    corridor (into the one free bay or ahead of A2) before A2 can reach it."""
    instance = make_instance(
        "pod-behind-depot-7x2",
        ["P.....W", "##.#P##"],
        {"W1": (6, 0)},
        {"A1": (1, 0), "A2": (3, 0)},
        {"K1": (0, 0), "K2": (4, 1)},
    )
    return instance, Scenario.from_key(instance, "A1:K2|A2:K1")


def congestion_cases() -> dict[str, tuple[Instance, Scenario]]:
    """The named congestion cases (instance and scenario), in a fixed order."""
    makers = (corridor_of_three, dead_end_workstation, pod_behind_depot, workstation_crossing)
    return {maker.__name__.replace("_", "-"): maker() for maker in makers}


# ----- the families -------------------------------------------------------------------------
def _corridor(rng: random.Random) -> list[list[str]]:
    width = rng.randint(5, 7)
    rows = [["#"] * width for _ in range(3)]
    rows[1] = ["."] * width
    for x in range(width):
        for y in (0, 2):
            if rng.random() < 0.3:
                rows[y][x] = "."  # a bay
    for x in (0, width - 1):
        rows[1][x] = rng.choice(".P.")  # dead end, or a pod at the end
    return rows


def _crossing(rng: random.Random) -> list[list[str]]:
    width = rng.randint(5, 7)
    rows = [["."] * width, ["#"] * width, ["."] * width]
    rows[1][rng.randint(1, width - 2)] = "W"
    if rng.random() < 0.6:
        rows[1][rng.choice((0, width - 1))] = "."  # the long way round
    for y in (0, 2):
        if rng.random() < 0.7:
            rows[y][rng.choice((0, width - 1))] = "P"
    return rows


def _room(rng: random.Random) -> list[list[str]]:
    width, height = rng.randint(3, 5), rng.randint(3, 4)
    rows = [["."] * width for _ in range(height)]
    for _ in range(rng.randint(0, 2)):
        rows[rng.randrange(height)][rng.randrange(width)] = "#"
    return rows


_FAMILIES = {Family.CORRIDOR: _corridor, Family.CROSSING: _crossing, Family.ROOM: _room}


def _cells(rows: list[list[str]], char: str) -> list[Cell]:
    return [(x, y) for y, row in enumerate(rows) for x, c in enumerate(row) if c == char]


def _neighbours(rows: list[list[str]], cell: Cell) -> list[Cell]:
    x, y = cell
    out = []
    for nx, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
        if 0 <= ny < len(rows) and 0 <= nx < len(rows[0]):
            out.append((nx, ny))
    return out


def _place(
    rng: random.Random, rows: list[list[str]], char: str, count: int, near: str | None = None
) -> None:
    """Turn ``count`` free cells into ``char``, preferring cells next to ``near`` cells."""
    for _ in range(count):
        free = _cells(rows, ".")
        if not free:
            return
        if near is not None:
            close = [c for c in free if any(rows[y][x] == near for x, y in _neighbours(rows, c))]
            free = close if close and rng.random() < 0.7 else free
        x, y = rng.choice(free)
        rows[y][x] = char


def _parameters(rng: random.Random, n_agvs: int, n_tasks: int) -> dict[str, object]:
    return {
        "lift_time": rng.randint(1, 2),
        "station_time": rng.randint(1, 3),
        "release_time": rng.randint(1, 2),
        "energy_model": rng.choice(ENERGY_MODELS),
        "return_to_depot": rng.random() < 0.6,
        "allow_idle_agvs": n_tasks < n_agvs or rng.random() < 0.3,
    }


def _depots(rng: random.Random, rows: list[list[str]], pods: list[Cell], count: int) -> list[Cell]:
    """Depots on free cells, often right in front of a pod (the pod then lies behind it)."""
    free = _cells(rows, ".")
    rng.shuffle(free)
    in_front = [c for c in free if any(n in pods for n in _neighbours(rows, c))]
    chosen: list[Cell] = []
    for c in in_front:
        if len(chosen) < count and rng.random() < 0.5:
            chosen.append(c)
    for c in free:
        if len(chosen) < count and c not in chosen:
            chosen.append(c)
    return chosen


def _draw(rng: random.Random, family: Family, profile: Profile) -> tuple[Instance, Scenario]:
    rows = _FAMILIES[family](rng)
    if not _cells(rows, "W"):
        _place(rng, rows, "W", 1 if rng.random() < 0.75 else 2, near=None)
    elif rng.random() < 0.2:
        _place(rng, rows, "W", 1)
    if profile == Profile.SMALL:
        n_agvs, n_tasks = 2, rng.choice((1, 2, 2))
    else:
        n_agvs = rng.choice((2, 2, 3))
        n_tasks = rng.choice((1, 2, 2, 3)) if n_agvs == 2 else rng.choice((2, 3, 3))
    have = len(_cells(rows, "P"))
    _place(rng, rows, "P", max(0, n_tasks - have), near="#")
    pods = _cells(rows, "P")
    rng.shuffle(pods)
    pods = pods[:n_tasks]
    depots = _depots(rng, rows, pods, n_agvs)
    if len(pods) < 1 or len(depots) < n_agvs:
        raise MatecInputError("generator", "layout too small")
    params = _parameters(rng, n_agvs, len(pods))
    stations = {f"W{i + 1}": c for i, c in enumerate(_cells(rows, "W"))}
    instance = make_instance(
        f"gen-{family.value}",
        ["".join(r) for r in rows],
        stations,
        {f"A{i + 1}": c for i, c in enumerate(depots)},
        {f"K{i + 1}": c for i, c in enumerate(pods)},
        **params,
    )
    return instance, _scenario(rng, instance)


def _scenario(rng: random.Random, instance: Instance) -> Scenario:
    agvs = [a.id for a in instance.agvs]
    tasks = [k.id for k in instance.tasks]
    rng.shuffle(tasks)
    lists: dict[str, list[str]] = {a: [] for a in agvs}
    if instance.parameters.allow_idle_agvs:
        for k in tasks:
            lists[rng.choice(agvs)].append(k)
    else:
        for a, k in zip(agvs, tasks, strict=False):
            lists[a].append(k)
        for k in tasks[len(agvs) :]:
            lists[rng.choice(agvs)].append(k)
    return Scenario.from_lists(instance, [lists[a] for a in agvs])


def generate_case(
    source: int | random.Random,
    *,
    family: Family | None = None,
    profile: Profile = Profile.HARD,
    attempts: int = 50,
) -> GeneratedCase:
    """One small hard instance and scenario, reproducible from ``source`` (a seed or a Random).

    Draws are retried (up to ``attempts`` times) until the instance is valid (every pod and
    workstation reachable); raises :class:`~matec.errors.MatecInputError` if none is.
    """
    rng = source if isinstance(source, random.Random) else random.Random(source)
    seed = source if isinstance(source, int) else None
    for _ in range(attempts):
        chosen = family or rng.choice(list(Family))
        try:
            instance, scenario = _draw(rng, chosen, profile)
        except MatecInputError:
            continue
        return GeneratedCase(instance, scenario, chosen, seed)
    raise MatecInputError("generator", f"no valid instance in {attempts} draws")
