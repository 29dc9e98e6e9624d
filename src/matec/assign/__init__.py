"""Task assignment (the paper's Section 4.3-4.5): operators, evaluators, NSGA-II and ALNS."""

from matec.assign.alns import ALNS, ALNSSettings, run_alns
from matec.assign.evaluators import EVALUATORS, CachedEvaluator, Evaluation, make_evaluator
from matec.assign.front import Archive, Budget, HeuristicResult
from matec.assign.nsga2 import NSGA2, NSGA2Settings, run_nsga2

ALGORITHMS = ("nsga2", "alns")

__all__ = ["ALGORITHMS", "ALNS", "ALNSSettings", "Archive", "Budget", "CachedEvaluator",
           "EVALUATORS", "Evaluation", "HeuristicResult", "NSGA2", "NSGA2Settings",
           "make_evaluator", "run_alns", "run_nsga2"]
