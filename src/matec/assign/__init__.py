"""Task assignment (the paper's Section 4.3-4.5): operators, evaluators, NSGA-II and ALNS.

Names are loaded on first use, so that the command line can read the vocabularies
(:mod:`matec.assign.variants`) without importing the algorithms.
"""

from __future__ import annotations

import importlib
from typing import Any

ALGORITHMS = ("nsga2", "alns")

_WHERE = {
    "ALNS": "alns",
    "ALNSSettings": "alns",
    "run_alns": "alns",
    "EVALUATORS": "evaluators",
    "CachedEvaluator": "evaluators",
    "Evaluation": "evaluators",
    "make_evaluator": "evaluators",
    "Archive": "front",
    "Budget": "front",
    "HeuristicResult": "front",
    "NSGA2": "nsga2",
    "NSGA2Settings": "nsga2",
    "run_nsga2": "nsga2",
    "SeedSettings": "seeding",
    "Variant": "variants",
    "DEFAULT_VARIANT": "variants",
}

__all__ = ["ALGORITHMS", *_WHERE]


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'matec.assign' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"matec.assign.{_WHERE[name]}"), name)
    globals()[name] = value
    return value
