"""The store of best-known schedules: nothing stored is trusted (validated, objectives
recomputed), bad files are one clear error, and only strictly better schedules are written."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import INSTANCES, ROOT
from matec.best_known import load_best, load_one, offer_best, store_file
from matec.errors import MatecInputError
from matec.heuristics.planner import plan
from matec.instance import Instance, load_instance
from matec.scenario import Scenario
from matec.schedule import Schedule
from matec.validator import validate_schedule
from script_support import load_script

KEY = "tiny"
GOOD, WORSE = "A1:K3|A2:K1,K2", "A1:K2|A2:K3,K1"  # planned G1 94 / G2 64 and 108 / 74


def planned(instance: Instance, key: str) -> Schedule:
    """The planner's schedule of scenario ``key`` (no objectives carried)."""
    schedule = plan(instance, Scenario.from_key(instance, key)).schedule
    assert schedule is not None
    return schedule


def stored(tmp_path: Path, tiny: Instance, key: str = GOOD) -> Path:
    """A store holding the plan of ``key`` as the best G1; the file's path."""
    assert offer_best(tmp_path, KEY, "G1", tiny, planned(tiny, key), "planner, by hand")
    return store_file(tmp_path, KEY, "G1")


def edit(path: Path, change) -> None:
    """Rewrite a store file's JSON through ``change``."""
    data = json.loads(path.read_text(encoding="utf-8"))
    change(data)
    path.write_text(json.dumps(data), encoding="utf-8")


def test_a_stored_schedule_comes_back_validated_with_recomputed_objectives(tiny, tmp_path):
    path = stored(tmp_path, tiny)
    best = load_best(tmp_path, KEY, tiny)
    assert list(best) == ["G1"] and best["G1"].path == path
    assert best["G1"].objectives == validate_schedule(planned(tiny, GOOD), tiny).objectives
    assert best["G1"].objectives.G1 == 94
    assert best["G1"].label == "store tiny-G1.json (planner, by hand)"


def test_only_a_strictly_better_schedule_replaces_the_stored_one(tiny, tmp_path):
    path = stored(tmp_path, tiny, WORSE)
    assert load_one(tmp_path, KEY, "G1", tiny).objectives.G1 == 108
    assert not offer_best(tmp_path, KEY, "G1", tiny, planned(tiny, WORSE), "again")
    assert offer_best(tmp_path, KEY, "G1", tiny, planned(tiny, GOOD), "better")
    assert load_one(tmp_path, KEY, "G1", tiny).objectives.G1 == 94
    assert not offer_best(tmp_path, KEY, "G1", tiny, planned(tiny, WORSE), "worse")
    assert json.loads(path.read_text())["meta"]["found_by"] == "better"


def test_a_stored_objective_that_disagrees_with_the_routes_is_refused(tiny, tmp_path):
    """The file claims G1 80 for routes that take 94 s: refused, the number never used."""
    path = stored(tmp_path, tiny)
    edit(path, lambda d: d["objectives"].update(G1=80))
    with pytest.raises(MatecInputError, match=r"tiny-G1.json.*states G1 = 80 .* give 94"):
        load_best(tmp_path, KEY, tiny)


def test_an_invalid_stored_schedule_is_refused(tiny, tmp_path):
    """A1 jumps two cells in one second: the validator's violation, not the stored G1."""
    path = stored(tmp_path, tiny)

    def teleport(data):
        cells = data["agvs"][0]["positions"]
        cells[1] = [cells[0][0] + 2, cells[0][1]]

    edit(path, teleport)
    with pytest.raises(MatecInputError, match="tiny-G1.json: fails validation"):
        load_best(tmp_path, KEY, tiny)


def test_a_schedule_of_another_instance_and_bad_files_are_refused(tiny, tmp_path):
    path = stored(tmp_path, tiny)
    edit(path, lambda d: d.update(instance="paper-10x10-5t-3a"))
    with pytest.raises(MatecInputError, match="instance 'paper-10x10-5t-3a', not"):
        load_best(tmp_path, KEY, tiny)
    path.write_text("{not json", encoding="utf-8")
    with pytest.raises(MatecInputError, match="tiny-G1.json.*malformed JSON"):
        load_best(tmp_path, KEY, tiny)
    path.unlink()
    path = stored(tmp_path, tiny)
    edit(path, lambda d: d["meta"].update(found_by="a | b"))
    with pytest.raises(MatecInputError, match="found_by"):
        load_best(tmp_path, KEY, tiny)


def test_store_keys_never_become_other_paths(tmp_path):
    with pytest.raises(ValueError, match="store key"):
        store_file(tmp_path, "../escape", "G1")
    with pytest.raises(ValueError, match="objective"):
        store_file(tmp_path, KEY, "G9")


def test_bench_bounds_takes_stored_schedules_as_candidates(tiny, tmp_path):
    stored(tmp_path, tiny)
    bench = load_script("bench_bounds")
    ((label, values, scenario, _),) = bench.stored_points(tiny, KEY, tmp_path)
    assert label.startswith("store tiny-G1.json") and values[0] == 94
    assert scenario.key == GOOD


def test_a_bad_store_file_is_one_line_without_traceback(tmp_path):
    """search_best.py reads the store first: a malformed file is exit 1, one line naming it."""
    (tmp_path / "36t-10a-G1.json").write_text("[1, 2", encoding="utf-8")
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "search_best.py"),
            "--targets",
            "36t-10a:G1",
            "--restarts",
            "1",
            "--store",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr and "36t-10a-G1.json" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["36t-10a-G1.json"]


def test_the_repository_store_is_valid():
    """Every file of docs/data/best/ belongs to a 21x47 set and passes the checks above."""
    store = ROOT / "docs" / "data" / "best"
    for path in sorted(store.glob("*.json")):
        name, objective = path.stem.rsplit("-", 1)
        instance = load_instance(INSTANCES / f"paper-21x47-{name}.json")
        assert load_one(store, name, objective, instance) is not None
