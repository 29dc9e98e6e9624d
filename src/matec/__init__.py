"""matec: exact and heuristic multi-AGV routing for robotic mobile fulfillment systems.

Data flows one way: instance -> scenario -> schedule -> objectives. The public API re-exports the
vocabulary every module shares.
"""

from matec.errors import MatecError, MatecInputError
from matec.grid import Cell, CellKind, Grid
from matec.instance import (
    AGV,
    Instance,
    Parameters,
    Task,
    Workstation,
    load_instance,
    save_instance,
)
from matec.objectives import Objectives
from matec.scenario import Scenario
from matec.schedule import Schedule, load_schedule, save_schedule
from matec.validator import ValidationReport, validate_schedule

__all__ = [
    "AGV",
    "Cell",
    "CellKind",
    "Grid",
    "Instance",
    "MatecError",
    "MatecInputError",
    "Objectives",
    "Parameters",
    "Scenario",
    "Schedule",
    "Task",
    "ValidationReport",
    "Workstation",
    "load_instance",
    "load_schedule",
    "save_instance",
    "save_schedule",
    "validate_schedule",
]

__version__ = "0.1.0"
