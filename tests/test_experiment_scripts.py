"""Smoke runs of the older paper-table scripts (matec.experiments supersedes them): tiny budget,
one 21x47 set, one seed.

Each script runs end to end through its ``main``; the test then checks the table's shape and
recomputes its numbers from the run's own output files (so no number can be made up).
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from matec.instance import load_instance
from matec.metrics import coverage, hypervolumes
from matec.objectives import OBJECTIVE_NAMES
from matec.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
SET = "paper-21x47-36t-5a"
G = list(OBJECTIVE_NAMES)


@pytest.fixture(scope="module")
def scripts():
    """The two experiment modules, imported from scripts/."""
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        yield (
            importlib.import_module("experiments_priority_rules"),
            importlib.import_module("experiments_task_assignment"),
        )
    finally:
        sys.path.remove(str(ROOT / "scripts"))


def test_random_scenarios_give_every_agv_a_task(scripts) -> None:
    """The priority-rule draws are valid scenarios with no idle AGV, reproducible from the seed."""
    priority, _ = scripts
    instance = load_instance(ROOT / "instances" / f"{SET}.json")
    draws = [priority.random_scenario(instance, np.random.default_rng(7)) for _ in range(2)]
    assert draws[0] == draws[1]
    for scenario in draws:
        assert all(len(tasks) >= 1 for tasks in scenario.sequences)
        served = sorted(t for s in scenario.sequences for t in s)
        assert served == sorted(k.id for k in instance.tasks)
        assert Scenario.from_key(instance, scenario.key) == scenario


def test_markdown_table_has_one_row_per_frame_row(scripts) -> None:
    """Header, rule and one line per row; NaN shown as '-'."""
    priority, _ = scripts
    text = priority.markdown_table(pd.DataFrame({"a": [1.23456, np.nan], "b": ["x", "y"]}))
    lines = text.strip().splitlines()
    assert lines == ["| a | b |", "|---|---|", "| 1.235 | x |", "| - | y |"]


def test_priority_rules_smoke(scripts, tmp_path: Path) -> None:
    """Both rules on two drawn scenarios; the HVs are recomputed from runs.csv."""
    priority, _ = scripts
    assert (
        priority.main(
            ["--instances", SET, "--scenarios", "2", "--seed", "3", "--out", str(tmp_path)]
        )
        == 0
    )
    runs = pd.read_csv(tmp_path / "runs.csv")
    table = pd.read_csv(tmp_path / "table.csv")
    assert len(runs) == 4 and set(runs["rule"]) == {"benchmark", "proposed"}
    assert len(table) == 1 and table.loc[0, "instance"] == SET
    assert (table.loc[0, "T"], table.loc[0, "V"]) == (36, 5)
    paired = runs[runs.groupby("scenario")["ok"].transform("all")]
    assert table.loc[0, "planned_by_both"] == paired["scenario"].nunique()
    assert table.loc[0, "planned_by_both"] >= 1, runs["message"].tolist()
    hv = hypervolumes(
        {r: paired[paired["rule"] == r][G].to_numpy(float) for r in ("benchmark", "proposed")}
    )
    for rule in ("benchmark", "proposed"):
        assert table.loc[0, f"HV_{rule}"] == pytest.approx(hv[rule])
        mean_g1 = paired[paired["rule"] == rule]["G1"].mean()
        assert table.loc[0, f"G1_{rule}"] == pytest.approx(mean_g1)
    assert not table.filter(like="HV_").isna().any().any()
    assert (table.loc[0, "paper_HV_benchmark"], table.loc[0, "paper_HV_proposed"]) == (3.55, 3.556)
    assert "| T | V |" in (tmp_path / "table.md").read_text()


def test_task_assignment_smoke(scripts, tmp_path: Path) -> None:
    """Four algorithms, tiny budget; HV and CSS tables recomputed from the front files."""
    _, assignment = scripts
    assert (
        assignment.main(
            ["--instances", SET, "--budget", "4evals", "--seeds", "1", "--out", str(tmp_path)]
        )
        == 0
    )
    runs = pd.read_csv(tmp_path / "runs.csv")
    hv_table = pd.read_csv(tmp_path / "hv_table.csv")
    css_table = pd.read_csv(tmp_path / "css_table.csv")
    labels = assignment.LABELS
    assert list(runs["algorithm"]) == labels and (runs["evaluations"] == 4).all()
    assert len(hv_table) == 1 and list(hv_table.columns[3:7]) == labels
    assert len(css_table) == 4 and list(css_table["Algorithm"]) == labels
    fronts = {
        label: pd.read_csv(tmp_path / f)[G].to_numpy(float)
        for label, f in zip(runs["algorithm"], runs["front_file"], strict=True)
    }
    assert all(len(f) == n for f, n in zip(fronts.values(), runs["points"], strict=True))
    hv = hypervolumes({k: v for k, v in fronts.items() if len(v)})
    for label in labels:
        assert hv_table.loc[0, label] == pytest.approx(hv.get(label, 0.0))
    assert not hv_table[labels].isna().any().any()
    assert all(len(f) for f in fronts.values()), "every algorithm found at least one point"
    for i, row in enumerate(labels):
        for col in labels:
            expected = np.nan if row == col else coverage(fronts[row], fronts[col])
            got = css_table.loc[i, col]
            assert (np.isnan(got) and np.isnan(expected)) or got == pytest.approx(expected)
    assert hv_table.loc[0, "paper_NSGA-II_improved"] == 0.117
    assert css_table.loc[1, "paper_ALNS_benchmark"] == 0.92  # C(ALNS_imp, ALNS_bench), paper
    assert np.isnan(css_table.loc[1, "paper_ALNS_improved"])
