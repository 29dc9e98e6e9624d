"""The planner's schedules are those of the planner before its speed-ups.

``tests/data/planner_golden.json`` holds fingerprints (SHA-256 of routes, events, objectives,
waste, search statistics and message) of whole planning runs written by an older commit with
``scripts/planner_golden.py`` (the commit is in the file); this tree must reproduce every one.
"""

from __future__ import annotations

import importlib.util
import json
import sys

import pytest

from conftest import INSTANCES
from matec.instance import load_instance
from matec.validator import validate_schedule

ROOT = INSTANCES.parent


def _golden_module():
    spec = importlib.util.spec_from_file_location(
        "planner_golden", ROOT / "scripts" / "planner_golden.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["planner_golden"] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


GOLDEN = _golden_module()
STORED = json.loads((ROOT / "tests" / "data" / "planner_golden.json").read_text())


def _check(cases, stored: dict[str, list[str]]) -> int:
    """Plan every case's scenarios, compare fingerprints, validate; the number of schedules."""
    planned = 0
    for case in cases:
        instance = load_instance(INSTANCES / f"{case.instance}.json")
        expected = stored[case.name]
        scenarios = GOLDEN.scenarios_of(case, instance)
        assert len(scenarios) == len(expected), case.name
        for i, (scenario, want) in enumerate(zip(scenarios, expected, strict=True)):
            result = GOLDEN.plan_case(case, instance, scenario)
            assert GOLDEN.fingerprint(result) == want, f"{case.name} scenario {i}"
            if result.schedule is not None:
                assert validate_schedule(result.schedule, instance).ok, f"{case.name} {i}"
                planned += 1
    return planned


def test_quick_cases_plan_the_stored_schedules():
    """30 runs on 8 instance/rule/option cases (about 1-2 s)."""
    assert STORED["commit"] and STORED["seed"] == GOLDEN.SEED
    assert _check(GOLDEN.QUICK, STORED["quick"]) >= 28


@pytest.mark.slow
def test_full_cases_plan_the_stored_schedules():
    """258 runs: every 21x47 instance with two rules, and the other options (about 20 s)."""
    assert _check(GOLDEN.FULL, STORED["full"]) > 200
