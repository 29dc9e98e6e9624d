"""Both MILP formulations against the joint-state search on generated small hard scenarios.

For every scenario: a MILP result proven ``optimal`` has the search's optimum in every level of
the lexicographic order (G1, G3, G2, G4); ``infeasible`` only where the search exhausted the joint
states; a schedule is always valid; a result stopped by the time limit is never better than the
optimum and never claims infeasibility. The default run checks the first
:data:`DEFAULT_CASES` seeds of the ``small`` profile with the staged formulation and the first
:data:`DEFAULT_PAPER_CASES` of them with the paper formulation too (about 75 s on the project's
machine; the paper model is the slower one); the slow run 2,000 seeds of the ``hard`` profile
with both.
"""

from __future__ import annotations

import pytest

from matec.milp.formulation import SolverSettings
from matec.milp.solve import solve_scenario
from matec.search.generate import Profile, generate_case
from matec.search.joint import SearchStatus, search_scenario
from matec.validator import validate_schedule

pytestmark = pytest.mark.solver

DEFAULT_CASES = 200
DEFAULT_PAPER_CASES = 60
SLOW_CASES = 2000
LEX = ("G1", "G3", "G2", "G4")


def check_against_search(
    seed: int,
    profile: Profile,
    time_limit: float,
    formulations: tuple[str, ...] = ("staged", "paper"),
) -> dict[str, str]:
    """Solve one generated scenario by the search and both formulations; assert agreement.

    Returns the MILP statuses (for the counts a caller may report)."""
    case = generate_case(seed, profile=profile)
    instance, scenario = case.instance, case.scenario
    exact = search_scenario(instance, scenario)
    assert exact.status in (SearchStatus.OPTIMAL, SearchStatus.INFEASIBLE)
    if exact.schedule is not None:
        assert validate_schedule(exact.schedule, instance).ok
    statuses = {}
    settings = SolverSettings(time_limit=time_limit)
    for formulation in formulations:
        result = solve_scenario(instance, scenario, formulation=formulation, settings=settings)
        statuses[formulation] = result.status
        where = f"seed {seed} ({case.family}) {formulation}: {result.certificate}"
        assert result.status in ("optimal", "infeasible", "time_limit"), where
        if result.status == "infeasible":
            assert exact.status == SearchStatus.INFEASIBLE, where
            continue
        if exact.status == SearchStatus.INFEASIBLE:
            assert result.schedule is None, where
            continue
        if result.schedule is None:
            continue
        report = validate_schedule(result.schedule, instance)
        assert report.ok, where + "\n" + report.summary()
        assert report.objectives == result.objectives, where
        got = tuple(getattr(result.objectives, n) for n in LEX)
        best = tuple(getattr(exact.objectives, n) for n in LEX)
        stalled = result.proof.get("milp_values")  # the MILP's own best when the search closed
        if stalled is not None:
            assert tuple(stalled[n] for n in LEX) >= best, where
        if result.status == "optimal":
            assert got == best, where
        else:
            assert got >= best, where  # lexicographically never better than the optimum
    return statuses


@pytest.mark.parametrize("seed", range(DEFAULT_CASES))
def test_milp_equals_search_small(seed):
    both = seed < DEFAULT_PAPER_CASES
    check_against_search(seed, Profile.SMALL, 2.0, ("staged", "paper") if both else ("staged",))


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(SLOW_CASES))
def test_milp_equals_search_hard(seed):
    check_against_search(seed, Profile.HARD, time_limit=10.0)
