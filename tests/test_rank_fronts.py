"""scripts/rank_fronts.py: the predictor of a front's cost and its check against a sweep."""

from __future__ import annotations

from types import ModuleType

import pandas as pd
import pytest

from matec.scenario import Scenario
from script_support import load_script


def _rank() -> ModuleType:
    return load_script("rank_fronts")


@pytest.mark.solver
@pytest.mark.slow
def test_the_predictor_is_zero_exactly_when_the_start_attains_the_bound(reference):
    """`A1:K5|A2:K3|A3:K1,K2,K4`: the start is the ideal point (predictor 0, a one-point front);
    the hardest lexicographic scenario's start is above the bound in every objective but G2."""
    rank = _rank()
    easy = rank.scenario_row(reference, Scenario.from_key(reference, "A1:K5|A2:K3|A3:K1,K2,K4"))
    assert easy["predictor"] == 0.0
    assert all(easy[f"start_{n}"] == easy[f"bound_{n}"] for n in ("G1", "G2", "G3", "G4"))
    hard = rank.scenario_row(reference, Scenario.from_key(reference, "A1:K2,K3|A2:K1|A3:K5,K4"))
    gaps = {n: hard[f"start_{n}"] - hard[f"bound_{n}"] for n in ("G1", "G2", "G3", "G4")}
    assert all(g >= 0 for g in gaps.values()) and hard["predictor"] > 0.1
    assert hard["predictor"] == pytest.approx(sum(g / hard[f"bound_{n}"] for n, g in gaps.items()))


def test_the_check_counts_measured_fronts_per_predictor_class():
    """Two fronts at predictor 0 (fast), one at 0.1 over the target, one unproven at 0.03; the
    frontbefore rows are ignored."""
    rank = pd.DataFrame(
        {"scenario": ["a", "b", "c", "d", "e"], "predictor": [0.0, 0.0, 0.1, 0.03, 0.2]}
    )
    sweep = pd.DataFrame(
        {
            "scenario": ["a", "b", "c", "d", "a"],
            "variant": ["base", "base", "base", "base", "frontbefore"],
            "wall": [1.0, 2.0, 50.0, 10.0, 99.0],
            "status": ["optimal", "optimal", "optimal", "time_limit", "optimal"],
        }
    )
    text = _rank().check_ranking(rank, sweep)
    assert text.startswith("4 measured fronts")
    assert "| 0 | 2 | 2 | 0 | 2.0 |" in text
    assert "| (0.02, 0.05] | 1 | 1 | 1 | 10.0 |" in text
    assert "| (0.05, inf] | 2 | 1 | 1 | 50.0 |" in text
