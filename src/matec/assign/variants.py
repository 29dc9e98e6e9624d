"""The variants of the task-assignment algorithms (one vocabulary for the library and the CLI).

``improved`` and ``benchmark`` are the paper's (Section 4.3-4.5: guided or random aisle operators
from random start solutions); ``hybrid`` is this toolkit's: start solutions from the relaxation
under several weightings of G1..G4 (:mod:`matec.assign.seeding`), the paper's guided operators plus
relaxation-guided repairs (:mod:`matec.assign.repair`).
"""

from __future__ import annotations

from enum import StrEnum
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matec.assign.operators import Operator
    from matec.relaxation.vectorised import RelaxationCosts


class Variant(StrEnum):
    """How an algorithm starts and which neighbourhood operators it uses."""

    IMPROVED = "improved"  # the paper's: guided aisle operators, random starts
    BENCHMARK = "benchmark"  # the paper's: random operators, random starts
    HYBRID = "hybrid"  # ours: relaxation seeds, guided operators and relaxation repairs


class CountCrossover(StrEnum):
    """How NSGA-II's crossover sets the children's tasks per AGV (the chromosome's second part)."""

    ARC = "arc"  # the paper's arithmetic crossover of both parents' counts, repaired
    INHERIT = "inherit"  # ablation: a child keeps the counts of the parent its PMX segment is from


PAPER_VARIANTS = (Variant.IMPROVED, Variant.BENCHMARK)
DEFAULT_VARIANT = Variant.HYBRID
#: what ``matec validate`` measures by default: the default variant beside the paper's
VALIDATED_VARIANTS = (DEFAULT_VARIANT, *PAPER_VARIANTS)


def parse_variant(value: str) -> Variant:
    """The variant named ``value``; a ValueError naming the choices otherwise."""
    try:
        return Variant(value)
    except ValueError:
        raise ValueError(
            f"variant must be one of {[v.value for v in Variant]}, got {value!r}"
        ) from None


def mutation_operators(
    variant: Variant, costs: RelaxationCosts | None, allow_idle: bool, *, with_random: bool
) -> dict[str, Operator]:
    """The neighbourhood operators of a variant by name.

    ``with_random``: the paper's ALNS uses the random operators beside the guided ones (improved)
    or alone (benchmark); NSGA-II uses one family. ``hybrid`` is ``improved`` plus the relaxation
    repairs.
    """
    from matec.assign.operators import GUIDED, RANDOM
    from matec.assign.repair import relaxation_repairs

    if variant is Variant.BENCHMARK:
        return dict(RANDOM)
    table = {**(RANDOM if with_random else {}), **GUIDED}
    if variant is Variant.HYBRID:
        if costs is None:
            raise ValueError("the hybrid variant needs the relaxation costs")
        table.update(relaxation_repairs(costs, allow_idle))
    return table
