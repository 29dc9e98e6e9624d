"""The words shared across the toolkit, each defined once.

Every one is a :class:`~enum.StrEnum`: its members compare equal to (and serialise as) their
strings, so files and stores written before keep their meaning, and the CLI uses them as
``choices``. :func:`parse` turns a user's string into a member or a
:class:`~matec.errors.MatecInputError` naming the field.
"""

from __future__ import annotations

from enum import StrEnum
from typing import TypeVar

from matec.errors import MatecInputError


class Status(StrEnum):
    """What an exact evaluation proved about a scenario (or a front)."""

    OPTIMAL = "optimal"  # proven optimal, horizon-independent
    TIME_LIMIT = "time_limit"  # a solver or horizon limit stopped the proof (never "infeasible")
    INFEASIBLE = "infeasible"  # proven: no valid schedule at any horizon
    ERROR = "error"  # a solve failed or its schedule was rejected by the validator


#: statuses that are final: nothing is gained by solving again
PROVEN_STATUSES = frozenset({Status.OPTIMAL, Status.INFEASIBLE})


class SolverStatus(StrEnum):
    """What one solver call ended with."""

    OPTIMAL = "optimal"
    FEASIBLE = "feasible"  # a limit was hit with a solution
    INFEASIBLE = "infeasible"
    LIMIT = "limit"  # a limit was hit without a solution
    ERROR = "error"


class Relaxation(StrEnum):
    """Which lower bound feeds the refinement and the MILP's horizon argument."""

    AUTO = "auto"  # capacity where affordable, else MDTSP
    CAPACITY = "capacity"  # MDTSP plus one AGV at a time per workstation
    MDTSP = "mdtsp"  # the paper's collision-free multi-depot TSP


E = TypeVar("E", bound=StrEnum)


def parse(kind: type[E], value: str, field: str) -> E:
    """``value`` as a member of ``kind``, or a one-line input error naming ``field``."""
    try:
        return kind(value)
    except ValueError:
        allowed = ", ".join(m.value for m in kind)
        raise MatecInputError(field, f"must be one of {allowed}, got {value!r}") from None


class ScenarioObjective(StrEnum):
    """What ``matec solve`` / ``matec validate`` ask of each scenario's exact solve."""

    FRONT = "front"  # the scenario's own non-dominated set: the front of the whole problem
    LEX = "lex"  # the scenario's lexicographic optimum (G1, G3, G2, G4): one point each


class Method(StrEnum):
    """How ``matec solve`` finds the front; all give the same front (docs/refinement.md)."""

    AUTO = "auto"  # Algorithm 1 up to AUTO_ENUMERATION_LIMIT scenarios, branch-and-bound beyond
    ALGORITHM1 = "algorithm1"  # the paper's two stages on the table of all scenarios
    PRUNE = "prune"  # bound order on that table, pruning by every true point found
    BNB = "bnb"  # branch-and-bound over partial assignments: no table of all scenarios


#: ``Method.AUTO`` enumerates up to this many scenarios and searches beyond.
AUTO_ENUMERATION_LIMIT = 100_000


class Reference(StrEnum):
    """What ``matec validate`` compares the heuristic fronts with."""

    AUTO = "auto"  # the exact front where affordable, else the bound set
    EXACT = "exact"
    BOUNDS = "bounds"


#: largest scenario count for which ``matec validate`` computes the exact front (8 tasks / 3 AGVs
#: on 21x47, 846,720 scenarios, takes about 80 s; beyond that the bound set is used)
EXACT_SCENARIO_LIMIT = 1_000_000


#: how the heuristic planner picks each task's workstation (``matec plan --workstation``)
WORKSTATION_CHOICES = ("nearest", "earliest")
