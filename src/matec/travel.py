"""Travel graph: distances under the movement rule, nearest workstations, and the legs of a route.

Movement rule (one semantics everywhere): AGVs walk on free cells; a storage or workstation cell is
entered only as the origin or destination of the current *leg*. The legs of serving task k are

1. ``to_pod``      unloaded, from the depot or the previous pod to pod(k), then ``lift_time`` dwell;
2. ``to_station``  loaded, pod(k) -> a workstation, then ``station_time`` dwell;
3. ``back_to_pod`` loaded, workstation -> pod(k), then ``release_time`` dwell;

and, with ``return_to_depot``, a final unloaded ``to_depot`` leg. So an unloaded AGV may touch only
the pod it comes from and the pod it goes to, a loaded one only the pod it carries: "own pod cells
only", per AGV and load status.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from matec.errors import MatecInputError
from matec.grid import UNREACHABLE, Cell
from matec.instance import Instance, Workstation

LEG_KINDS = ("to_pod", "to_station", "back_to_pod", "to_depot")


@dataclass(frozen=True)
class Leg:
    """One stretch of travel between two dwells."""

    kind: str
    origin: Cell
    destination: Cell
    loaded: bool
    task: str | None
    dwell: int  # seconds of service at the destination (0 for the depot)
    station: str | None = None  # workstation id of a to_station / back_to_pod leg


class TravelGraph:
    """Shortest distances between cells of one instance (cached per source cell)."""

    def __init__(self, instance: Instance) -> None:
        self.instance = instance
        self.grid = instance.grid
        self._from = lru_cache(maxsize=None)(self.grid.distances_from)

    def distances_from(self, cell: Cell) -> np.ndarray:
        """Distance array ``[y, x]`` from a cell (cached; do not modify)."""
        return self._from(cell)

    def distance(self, a: Cell, b: Cell) -> int:
        """Shortest number of moves from ``a`` to ``b`` (raises if unreachable)."""
        d = int(self._from(a)[b[1], b[0]])
        if d == UNREACHABLE:
            raise MatecInputError("instance", f"cell {list(b)} is unreachable from {list(a)}")
        return d

    def matrix(self, cells: list[Cell]) -> np.ndarray:
        """All-pairs distance matrix between the given cells."""
        return np.array([[self.distance(a, b) for b in cells] for a in cells], dtype=np.int64)

    def key_cells(self) -> list[Cell]:
        """The cells that matter: AGV starts, then task pods, then workstations (instance order)."""
        inst = self.instance
        return (
            [a.start for a in inst.agvs]
            + [k.pod for k in inst.tasks]
            + [w.cell for w in inst.workstations]
        )

    def nearest_workstation(self, pod: Cell) -> Workstation:
        """The workstation with the shortest round trip from the pod (ties: instance order)."""
        return min(self.instance.workstations, key=lambda w: self.distance(pod, w.cell))

    def legs(
        self, agv_id: str, tasks: tuple[str, ...], stations: dict[str, str] | None = None
    ) -> list[Leg]:
        """The legs of an AGV's route through its tasks (nearest workstation unless given)."""
        inst = self.instance
        p = inst.parameters
        here = inst.agv(agv_id).start
        legs: list[Leg] = []
        for task_id in tasks:
            pod = inst.task(task_id).pod
            station_id = (stations or {}).get(task_id) or self.nearest_workstation(pod).id
            station = inst.workstation(station_id).cell
            legs.append(Leg("to_pod", here, pod, False, task_id, p.lift_time))
            legs.append(Leg("to_station", pod, station, True, task_id, p.station_time, station_id))
            legs.append(Leg("back_to_pod", station, pod, True, task_id, p.release_time, station_id))
            here = pod
        if p.return_to_depot and tasks:
            legs.append(Leg("to_depot", here, inst.agv(agv_id).start, False, None, 0))
        return legs
