"""Scenario enumeration (CP-SAT and direct), counts, the vectorised table and ``matec relax``."""

from __future__ import annotations

import itertools
import math
import re
import threading
from dataclasses import replace

import numpy as np
import pytest

from matec.cli import main
from matec.errors import MatecInputError
from matec.instance import Instance
from matec.relaxation.bounds import scenario_bound
from matec.relaxation.enumerate import (
    compositions,
    count_for,
    enumerate_scenarios,
    evaluate_scenarios,
    scenario_count,
    scenario_table,
)
from matec.scenario import Scenario
from matec.travel import TravelGraph


def _brute_force_count(n: int, m: int, idle: bool) -> int:
    """Count task->AGV maps times orders by brute force: every map, n_a! orders per AGV."""
    total = 0
    for owners in itertools.product(range(m), repeat=n):
        sizes = [owners.count(a) for a in range(m)]
        if idle or min(sizes) > 0:
            total += math.prod(math.factorial(s) for s in sizes)
    return total


@pytest.mark.parametrize(("n", "m"), [(5, 3), (4, 2), (3, 3), (2, 3), (4, 1), (6, 2)])
def test_counts_match_the_formula_and_brute_force(n, m):
    """n! C(n-1, m-1) without idle AGVs, n! C(n+m-1, m-1) with them; 720 for the paper."""
    assert scenario_count(n, m) == _brute_force_count(n, m, False)
    assert scenario_count(n, m, allow_idle=True) == _brute_force_count(n, m, True)
    assert scenario_count(5, 3) == 720
    assert scenario_count(8, 3) == 846_720


def test_compositions():
    """Ordered splits of 4 into 2 parts, with and without zeros."""
    assert list(compositions(4, 2)) == [(1, 3), (2, 2), (3, 1)]
    assert list(compositions(2, 2, allow_zero=True)) == [(0, 2), (1, 1), (2, 0)]


def _subset(instance: Instance, n: int, m: int, idle: bool) -> Instance:
    return replace(
        instance,
        tasks=instance.tasks[:n],
        agvs=instance.agvs[:m],
        parameters=replace(instance.parameters, allow_idle_agvs=idle),
    )


def _keys(
    instance: Instance, method: str, allow_idle: bool | None = None, model: str = "position"
) -> list[str]:
    return [
        s.key
        for s in enumerate_scenarios(
            instance, method=method, allow_idle=allow_idle, cpsat_model=model
        )
    ]


def test_cpsat_and_direct_agree_on_the_reference_case(reference):
    """720 scenarios from both enumerators, the same set, no duplicates, every one valid."""
    cpsat, direct = _keys(reference, "cpsat"), _keys(reference, "direct")
    assert len(cpsat) == len(set(cpsat)) == 720
    assert set(cpsat) == set(direct) and len(direct) == 720
    for key in cpsat[::37]:
        assert Scenario.from_key(reference, key).key == key  # stable, parseable keys
    assert all(":-" not in key for key in cpsat)


def test_circuit_model_agrees_on_the_reference_case(reference):
    """The MDTSP giant-tour CP-SAT model enumerates the same 720 scenarios, once each."""
    circuit = _keys(reference, "cpsat", model="circuit")
    assert len(circuit) == len(set(circuit)) == 720
    assert set(circuit) == set(_keys(reference, "direct"))
    with pytest.raises(MatecInputError):
        enumerate_scenarios(reference, cpsat_model="tour")


@pytest.mark.parametrize("model", ["position", "circuit"])
@pytest.mark.parametrize(("n", "m"), [(5, 3), (3, 3), (2, 3), (4, 2), (3, 1)])
def test_cpsat_and_direct_agree_with_idle_agvs(reference, n, m, model):
    """With idle AGVs allowed both enumerators give the n! C(n+m-1, m-1) same scenarios."""
    instance = _subset(reference, n, m, idle=True)
    cpsat, direct = _keys(instance, "cpsat", model=model), _keys(instance, "direct")
    expected = scenario_count(n, m, allow_idle=True)
    assert len(cpsat) == len(set(cpsat)) == expected == count_for(instance)
    assert set(cpsat) == set(direct) and len(direct) == expected
    if m > 1:
        assert any(":-" in key for key in cpsat)


def test_allow_idle_overrides_the_instance(reference):
    """allow_idle=True on an instance without idle AGVs enumerates the larger set."""
    assert len(_keys(reference, "cpsat", allow_idle=True)) == 2520
    with pytest.raises(MatecInputError):
        enumerate_scenarios(_subset(reference, 2, 3, idle=True), allow_idle=False)
    with pytest.raises(MatecInputError):
        enumerate_scenarios(reference, method="magic")


def test_cpsat_stream_stops_cleanly_when_abandoned(reference):
    """Taking a few scenarios and dropping the iterator stops the solver thread."""
    stream = enumerate_scenarios(reference, method="cpsat")
    first = list(itertools.islice(stream, 5))
    stream.close()
    assert len(first) == 5
    assert not any(t.name == "matec-cpsat-enumeration" for t in threading.enumerate())


def test_cpsat_stopping_early_by_itself_is_an_error_not_a_short_table(reference, monkeypatch):
    """CP-SAT ending its search before every solution (a status other than OPTIMAL while the
    consumer still reads) fails the stream: its status used to be ignored, so the scenarios
    found so far would have passed for all of them."""
    from matec.errors import MatecError
    from matec.relaxation import enumerate as module

    real = module.cpsat_solve_all

    def stops_after_ten(built, on_values):  # noqa: ANN001, ANN202
        seen = []
        return real(
            built, lambda values: seen.append(values) or len(seen) < 10 and on_values(values)
        )

    monkeypatch.setattr(module, "cpsat_solve_all", stops_after_ten)
    with pytest.raises(MatecError, match="ended the scenario enumeration early"):
        list(enumerate_scenarios(reference, method="cpsat"))


def _bounds_by_loop(instance: Instance, keys) -> np.ndarray:
    travel = TravelGraph(instance)
    return np.array(
        [
            scenario_bound(instance, Scenario.from_key(instance, k), travel).objectives.as_tuple()
            for k in keys
        ],
        dtype=float,
    )


def test_table_agrees_with_scenario_bound_on_all_720(reference):
    """Every row of the numpy table equals the pure-Python bound exactly."""
    table = scenario_table(reference)
    assert list(table.columns) == ["key", "G1", "G2", "G3", "G4"]
    assert len(table) == 720 and table.key.is_unique
    assert set(table.key) == set(_keys(reference, "direct"))
    expected = _bounds_by_loop(reference, table.key)
    assert np.array_equal(table[["G1", "G2", "G3", "G4"]].to_numpy(dtype=float), expected)


@pytest.mark.parametrize("model", ["per_second", "per_metre"])
@pytest.mark.parametrize("back", [True, False])
def test_table_agrees_under_every_variant_with_small_chunks(reference, model, back):
    """Both energy models, with/without return, idle AGVs, chunks of 7, per-AGV columns."""
    instance = _subset(reference, 4, 3, idle=True).with_parameters(
        energy_model=model, return_to_depot=back
    )
    table = scenario_table(instance, chunk=7, per_agv=True)
    assert len(table) == scenario_count(4, 3, True) and table.key.is_unique
    expected = _bounds_by_loop(instance, table.key)
    assert np.array_equal(table[["G1", "G2", "G3", "G4"]].to_numpy(dtype=float), expected)
    row = table.iloc[11]
    per_agv = scenario_bound(instance, Scenario.from_key(instance, row.key)).agvs
    assert [row[f"time_{a.agv}"] for a in per_agv] == [a.time for a in per_agv]
    assert [row[f"energy_{a.agv}"] for a in per_agv] == [a.energy for a in per_agv]


def test_cpsat_table_equals_direct_table(reference):
    """The CP-SAT-streamed, chunk-evaluated table has the same rows as the direct one."""
    direct = scenario_table(reference).sort_values("key").reset_index(drop=True)
    cpsat = scenario_table(reference, method="cpsat", chunk=100).sort_values("key")
    assert cpsat.reset_index(drop=True).equals(direct)


def test_evaluate_given_scenarios(tiny):
    """Vectorised evaluation of a hand-picked list (idle AGV included) equals the loop."""
    idle = tiny.with_parameters(allow_idle_agvs=True)
    keys = ["A1:K3|A2:K1,K2", "A1:-|A2:K2,K3,K1", "A1:K1,K2,K3|A2:-"]
    table = evaluate_scenarios(idle, [Scenario.from_key(idle, k) for k in keys])
    assert list(table.key) == keys
    expected = _bounds_by_loop(idle, keys)
    assert np.array_equal(table[["G1", "G2", "G3", "G4"]].to_numpy(float), expected)
    assert table.G1.iloc[0] == 88  # hand-checked in test_relaxation_bounds


def test_cli_relax_prints_counts_front_and_writes_csv(reference, tmp_path, capsys):
    """matec relax: 720 scenarios, the front and a CSV with all rows."""
    out = tmp_path / "all.csv"
    assert main(["relax", str(_path(reference)), "--csv", str(out), "--top", "3"]) == 0
    text = capsys.readouterr().out
    assert "720 scenarios" in text and "non-dominated relaxation points:" in text
    import pandas as pd

    written = pd.read_csv(out)
    assert len(written) == 720 and list(written.columns) == ["key", "G1", "G2", "G3", "G4"]
    front_size = int(re.search(r"relaxation points: \d+ \((\d+) scenarios\)", text).group(1))
    from matec.pareto import nondominated_mask

    assert front_size == int(nondominated_mask(written[["G1", "G2", "G3", "G4"]]).sum())


def test_cli_relax_refuses_too_large_and_missing_pyarrow(reference, capsys):
    """Too many scenarios -> a message naming --routing; Parquet without pyarrow -> clear error."""
    assert main(["relax", str(_path(reference)), "--limit", "100"]) == 1
    assert "--routing" in capsys.readouterr().err
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        assert main(["relax", str(_path(reference)), "--parquet", "x.parquet"]) == 1
        assert "pyarrow" in capsys.readouterr().err


def test_cli_relax_routing_mode(reference, capsys):
    """--routing prints a scenario and its relaxation, said to bound that scenario only (it
    printed "bound G1=2326" on the 36-task set, whose best validated G1 is about 2030: the
    scenario is a heuristic optimum, its value no lower bound on the instance)."""
    assert (
        main(
            [
                "relax",
                str(_path(reference)),
                "--routing",
                "--objective",
                "G2",
                "--time-limit",
                "0.5",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "scenario  A1:" in text and "its relaxation  G1=" in text and "G2=" in text
    assert "a lower bound for this scenario only" in text and "matec bound" in text
    assert not any(line.startswith("bound") for line in text.splitlines())


def _path(instance: Instance):
    from conftest import INSTANCES

    return INSTANCES / f"{instance.name}.json"


def test_keys_with_task_ids_of_different_lengths(reference):
    """Ids of unequal length take the general key builder; keys still parse and match the loop."""
    renamed = replace(
        reference, tasks=tuple(replace(k, id="T" * (i + 1)) for i, k in enumerate(reference.tasks))
    )
    table = scenario_table(renamed)
    assert set(table.key) == set(_keys(renamed, "direct")) and len(table) == 720
    assert "A1:T|A2:TT|A3:TTT,TTTT,TTTTT" in set(table.key)
    expected = _bounds_by_loop(renamed, table.key)
    assert np.array_equal(table[["G1", "G2", "G3", "G4"]].to_numpy(dtype=float), expected)


@pytest.mark.parametrize("seed", range(4))
def test_table_agrees_on_random_layouts_and_fractional_rates(seed):
    """Random pods on generated layouts, random dwells and non-integer energy rates: the numpy rows
    still equal scenario_bound exactly (same integer arithmetic, same float order)."""
    from matec.instance import Parameters
    from matec.layouts import layout_instance, paper_layout, small_layout

    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(2, 5)), int(rng.integers(1, 4))
    params = Parameters(
        lift_time=int(rng.integers(1, 5)),
        station_time=int(rng.integers(1, 10)),
        release_time=int(rng.integers(1, 5)),
        energy_loaded=float(rng.uniform(100, 900)),
        energy_unloaded=float(rng.uniform(10, 400)),
        energy_model=("per_second", "per_metre")[seed % 2],
        return_to_depot=bool(seed // 2),
        allow_idle_agvs=bool(rng.integers(2)),
    )
    layout = paper_layout() if seed == 3 else small_layout()
    instance = layout_instance(
        layout, name=f"random-{seed}", n_tasks=n, n_agvs=m, seed=seed, parameters=params
    )
    table = scenario_table(instance, chunk=5)
    assert len(table) == count_for(instance) and table.key.is_unique
    expected = _bounds_by_loop(instance, table.key)
    assert np.array_equal(table[["G1", "G2", "G3", "G4"]].to_numpy(dtype=float), expected)
