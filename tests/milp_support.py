"""Small instances shared by the MILP test modules."""

from __future__ import annotations

from matec.grid import Grid
from matec.instance import AGV, Instance, Parameters, Task, Workstation


def square() -> Instance:
    """3x4 floor, two corner pods, one workstation: the AGVs queue for the station, and who
    goes first trades total time against the larger energy (a front of several points)."""
    return Instance(
        "square",
        Grid.from_rows(["P..P", "....", ".W.."]),
        (Workstation("W1", (1, 2)),),
        (AGV("A1", (0, 1)), AGV("A2", (3, 1))),
        (Task("K1", (0, 0)), Task("K2", (3, 0))),
        Parameters(lift_time=1, station_time=2, release_time=1),
    )
