"""Text about an instance for people: a one-line summary, the ASCII picture and its key."""

from __future__ import annotations

from matec.display import count, safe
from matec.instance import Instance

DEPOT_MARKS = "123456789"
TASK_MARKS = "abcdefghijklmnopqrstuvwxyz"
MORE_DEPOTS, MORE_TASKS = "@", "*"  # every depot / task past the marks above
LEGEND = (
    f"legend: . free  P pod  W workstation  # obstacle  1-9 AGV depot ({MORE_DEPOTS} after "
    f"9)  a-z task pod ({MORE_TASKS} after z; the key gives each one's cell)"
)


def grid_size(inst: Instance) -> str:
    """``21x47 grid`` in the instance names' order: rows x columns."""
    return f"{inst.grid.height}x{inst.grid.width} grid"


def summary(inst: Instance) -> str:
    """One line of counts."""
    p = inst.parameters
    return (
        f"{safe(inst.name)}: {grid_size(inst)}, {count(len(inst.tasks), 'task')}, "
        f"{count(len(inst.agvs), 'AGV')}, {count(len(inst.workstations), 'workstation')}, "
        f"energy model {p.energy_model}, return_to_depot={str(p.return_to_depot).lower()}"
    )


def _mark(i: int, marks: str, more: str) -> str:
    return marks[i] if i < len(marks) else more


def ascii_picture(inst: Instance) -> str:
    """The grid with AGV depots as digits and task pods as letters, plus a key."""
    depots = [_mark(i, DEPOT_MARKS, MORE_DEPOTS) for i in range(len(inst.agvs))]
    tasks = [_mark(i, TASK_MARKS, MORE_TASKS) for i in range(len(inst.tasks))]
    marks = {a.start: m for a, m in zip(inst.agvs, depots, strict=True)}
    marks.update({k.pod: m for k, m in zip(inst.tasks, tasks, strict=True)})
    lines = [inst.grid.render(marks), LEGEND]
    lines += [f"  {m} = {a.id} at {list(a.start)}" for a, m in zip(inst.agvs, depots, strict=True)]
    lines += [
        f"  {m} = {k.id} at {list(k.pod)}, aisle {safe(inst.aisle_of(k.id))}"
        for k, m in zip(inst.tasks, tasks, strict=True)
    ]
    lines += [f"  W {w.id} at {list(w.cell)}" for w in inst.workstations]
    return "\n".join(lines)
