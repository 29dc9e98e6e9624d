"""The refinement's vocabulary of methods (light: the CLI reads it to build its choices)."""

from __future__ import annotations

from enum import StrEnum


class Method(StrEnum):
    """How ``matec solve`` finds the front; ``auto`` is resolved per instance.

    ``algorithm1`` and ``prune`` work on the table of all scenarios
    (:mod:`matec.refine.algorithm`); ``bnb`` searches partial assignments instead
    (:mod:`matec.refine.branch`). All three give the same front.
    """

    AUTO = "auto"
    ALGORITHM1 = "algorithm1"
    PRUNE = "prune"
    BNB = "bnb"


#: ``auto`` enumerates (Algorithm 1) up to this many scenarios and searches (bnb) beyond.
AUTO_ENUMERATION_LIMIT = 100_000
