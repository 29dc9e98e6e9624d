"""The instance format: every rejection with its message, round-trip, the JSON Schema."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest

from conftest import INSTANCES
from matec.errors import MatecInputError
from matec.instance import (
    FORMAT,
    Parameters,
    dumps_instance,
    instance_from_dict,
    instance_to_dict,
    load_instance,
    loads_instance,
    save_instance,
)

BAD = Path(__file__).parent / "data" / "instances"
SCHEMA = json.loads((INSTANCES / "schema" / "matec-instance-1.schema.json").read_text())
SHIPPED = sorted(INSTANCES.glob("*.json"))

# file in tests/data/instances -> (field named by the error, words of the reason)
REJECTIONS = {
    "unknown-top-key": ("colour", "unknown key"),
    "unknown-parameter": ("parameters.speed", "unknown key"),
    "unknown-task-key": ("tasks[0].weight", "unknown key"),
    "missing-tasks": ("tasks", "required key is missing"),
    "wrong-format": ("format", "must be 'matec-instance/1'"),
    "duplicate-agv-id": ("agvs[1].id", "duplicate id 'A1' (already used by agvs[0])"),
    "duplicate-id-across-kinds": ("tasks[0].id", "duplicate id 'W1'"),
    "bad-id-character": ("tasks[0].id", "not a valid id"),
    "agv-off-grid": ("agvs[0].start", "cell [6, 4] is off the 6x6 (rows x columns) grid"),
    "task-off-grid": ("tasks[1].pod", "cell [2, -1] is off the 6x6 (rows x columns) grid"),
    "workstation-off-grid": ("workstations[0].cell", "off the 6x6 (rows x columns) grid"),
    "agv-on-storage": ("agvs[0].start", "is a storage cell; AGVs start on free cells"),
    "agv-on-workstation": ("agvs[1].start", "is a workstation cell"),
    "two-agvs-one-start": ("agvs[1].start", "also the start of A1"),
    "task-pod-not-storage": ("tasks[2].pod", "is free, not a storage cell"),
    "two-tasks-one-pod": ("tasks[2].pod", "also the pod of task K1"),
    "workstation-not-w-cell": ("workstations[0].cell", "not a 'W' cell"),
    "unlisted-w-cell": ("grid", "'W' cell [0, 5] is not listed"),
    "unreachable-pod": ("tasks[1].pod", "unreachable from the free cells"),
    "unreachable-workstation": ("workstations[0].cell", "W1 is unreachable"),
    "zero-lift-time": ("parameters.lift_time", "positive whole number of seconds, got 0"),
    "negative-station-time": ("parameters.station_time", "positive whole number"),
    "fractional-release-time": ("parameters.release_time", "got 2.5"),
    "zero-energy-rate": ("parameters.energy_unloaded", "must be a positive number"),
    "unknown-energy-model": ("parameters.energy_model", "per_second"),
    "return-to-depot-not-bool": ("parameters.return_to_depot", "true or false"),
    "cell-wrong-type": ("tasks[0].pod", "cell [x, y] of two integers"),
    "cell-three-numbers": ("tasks[0].pod", "two integers, got [2, 1, 0]"),
    "cell-float": ("agvs[0].start", "two integers, got [0, 4.5]"),
    "name-not-string": ("name", "must be a string"),
    "grid-not-list": ("grid", "list of strings"),
    "grid-ragged": ("grid[3]", "has length 5, row 0 has 6"),
    "grid-bad-char": ("grid[3]", "unknown cell characters ['x']"),
    "tasks-not-list": ("tasks", "must be a list"),
    "task-id-not-string": ("tasks[0].id", "must be a string"),
    "aisle-label-on-free-cell": ("aisles", "not a storage cell"),
    "too-few-tasks-for-agvs": ("parameters.allow_idle_agvs", "every AGV needs a task"),
    "not-an-object": ("instance", "must be a JSON object"),
}
FILE_ERRORS = {
    "malformed-json": "malformed JSON at line 6",
    "huge-integer": "malformed JSON",
    "not-utf8": "not UTF-8",
}


def test_every_bad_file_has_an_expectation():
    """Each file in tests/data/instances is covered by exactly one table entry."""
    files = {p.stem for p in BAD.glob("*.json")}
    assert files == set(REJECTIONS) | set(FILE_ERRORS)


@pytest.mark.parametrize("name", sorted(REJECTIONS))
def test_rejection_names_field_and_reason(name):
    """A bad instance file raises one MatecInputError naming the field and saying why."""
    field, words = REJECTIONS[name]
    with pytest.raises(MatecInputError) as err:
        load_instance(BAD / f"{name}.json")
    assert err.value.field == field
    assert words in err.value.reason
    assert str(err.value) == f"{field}: {err.value.reason}"
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("name", sorted(FILE_ERRORS))
def test_unparsable_files_name_the_file(name):
    """Malformed JSON (or not text at all) is reported against the file path."""
    path = BAD / f"{name}.json"
    with pytest.raises(MatecInputError) as err:
        load_instance(path)
    assert err.value.field == str(path)
    assert FILE_ERRORS[name] in err.value.reason


def test_missing_file():
    """A file that does not exist is an input error, not an OSError."""
    with pytest.raises(MatecInputError, match="cannot read file"):
        load_instance(BAD / "no-such-file.json")


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_round_trip_is_identical_and_byte_stable(path, tmp_path):
    """load -> save -> load gives the same instance; saving reproduces the shipped bytes."""
    first = load_instance(path)
    out = tmp_path / path.name
    save_instance(first, out)
    second = load_instance(out)
    assert second == first
    assert instance_to_dict(second) == instance_to_dict(first)
    assert second.content_hash == first.content_hash
    assert out.read_bytes() == path.read_bytes()
    assert dumps_instance(second) == out.read_text()


def test_defaults_when_parameters_are_omitted(tiny):
    """Without 'parameters' (and 'description') the paper's defaults apply."""
    data = instance_to_dict(tiny)
    del data["parameters"], data["description"]
    inst = instance_from_dict(data)
    assert inst.parameters == Parameters(3, 8, 3, 500, 200, "per_second", True, False)
    assert inst.parameters.service_time == 14
    assert inst.description == ""


def test_explicit_aisles_round_trip(tiny):
    """Aisle labels given in the file override the computed ones and survive a save."""
    data = instance_to_dict(tiny)
    data["aisles"] = [{"id": "north", "pods": [[1, 1], [2, 1]]}, {"id": "east", "pods": [[4, 2]]}]
    inst = instance_from_dict(data)
    assert inst.pod_aisles == {(1, 1): "north", (2, 1): "north", (4, 2): "east"}
    assert inst.aisle_of("K2") == "east" and inst.aisle_of("K3") == "-"
    again = loads_instance(dumps_instance(inst))
    assert again.pod_aisles == inst.pod_aisles


def test_duplicate_aisle_pod_rejected(tiny):
    """A pod listed under two aisle labels is named by its second listing."""
    data = instance_to_dict(tiny)
    data["aisles"] = [{"id": "a", "pods": [[1, 1]]}, {"id": "b", "pods": [[1, 1]]}]
    with pytest.raises(MatecInputError) as err:
        instance_from_dict(data)
    assert err.value.field == "aisles[1].pods[0]" and "already has aisle a" in err.value.reason


def test_idle_agvs_allowed_when_switched_on(tiny):
    """With allow_idle_agvs the 'too few tasks' rule is lifted."""
    data = instance_to_dict(tiny)
    data["tasks"] = data["tasks"][:1]
    data["parameters"]["allow_idle_agvs"] = True
    assert len(instance_from_dict(data).tasks) == 1


def test_with_parameters_is_validated_again(tiny):
    """Changing a parameter re-runs validation."""
    assert tiny.with_parameters(energy_model="per_metre").parameters.energy_model == "per_metre"
    with pytest.raises(MatecInputError, match="lift_time"):
        tiny.with_parameters(lift_time=0)


def test_lone_surrogate_rejected(tiny):
    """Strings that are not valid Unicode text are rejected with their path."""
    data = instance_to_dict(tiny)
    data["description"] = "bad \ud800 text"
    with pytest.raises(MatecInputError) as err:
        instance_from_dict(data)
    assert err.value.field == "description"


# ----- the JSON Schema ------------------------------------------------------------------------
def _validator() -> jsonschema.Draft202012Validator:
    jsonschema.Draft202012Validator.check_schema(SCHEMA)
    return jsonschema.Draft202012Validator(SCHEMA)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_instances_validate_against_schema(path):
    """Every shipped instance is valid under the published schema."""
    errors = list(_validator().iter_errors(json.loads(path.read_text())))
    assert not errors, [e.message for e in errors]


def test_schema_format_constant_matches_loader():
    """The schema pins the same format version as the loader."""
    assert SCHEMA["properties"]["format"]["const"] == FORMAT


STRUCTURAL = [
    "unknown-top-key",
    "unknown-parameter",
    "unknown-task-key",
    "missing-tasks",
    "wrong-format",
    "bad-id-character",
    "zero-lift-time",
    "negative-station-time",
    "fractional-release-time",
    "zero-energy-rate",
    "unknown-energy-model",
    "return-to-depot-not-bool",
    "cell-wrong-type",
    "cell-three-numbers",
    "cell-float",
    "name-not-string",
    "grid-not-list",
    "grid-bad-char",
    "tasks-not-list",
    "task-id-not-string",
    "not-an-object",
]
SEMANTIC = [
    "duplicate-agv-id",
    "agv-off-grid",
    "agv-on-storage",
    "two-agvs-one-start",
    "task-pod-not-storage",
    "unreachable-pod",
    "grid-ragged",
]


@pytest.mark.parametrize("name", STRUCTURAL)
def test_schema_and_loader_agree_on_structural_errors(name):
    """Files with a structural fault are rejected by both the schema and the loader."""
    data = json.loads((BAD / f"{name}.json").read_text())
    assert not _validator().is_valid(data)
    with pytest.raises(MatecInputError):
        instance_from_dict(data)


@pytest.mark.parametrize("name", SEMANTIC)
def test_semantic_errors_need_the_loader(name):
    """Faults a schema cannot see (cells, uniqueness, reachability) pass it; the loader does not."""
    data = json.loads((BAD / f"{name}.json").read_text())
    assert _validator().is_valid(data)
    with pytest.raises(MatecInputError):
        instance_from_dict(data)


# ----- bounds on sizes and parameters ---------------------------------------------------------
@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [
        ("lift_time", 10**30, "at most 10000 s"),
        ("station_time", 10**18, "at most 10000 s"),
        ("release_time", 10**9, "at most 10000 s"),
        ("release_time", 10_001, "at most 10000 s"),
        ("energy_loaded", 1e308, "at most 1000000 J/s"),
        ("energy_unloaded", 10**400, "at most 1000000 J/s"),
        ("energy_unloaded", float("inf"), "at most 1000000 J/s"),
    ],
)
def test_extreme_parameters_are_refused_naming_the_field(tiny, name, value, reason):
    """Values that overflow or hang the solvers later are refused by the loader."""
    data = instance_to_dict(tiny)
    data["parameters"][name] = value
    with pytest.raises(MatecInputError, match=reason) as err:
        instance_from_dict(data)
    assert err.value.field == f"parameters.{name}"
    text = json.dumps(data)  # the same through the JSON text (10**400 parses as an int)
    with pytest.raises(MatecInputError, match=reason):
        loads_instance(text.replace("Infinity", "1e999"))


def test_largest_parameters_are_accepted(tiny):
    """The bounds themselves are allowed."""
    from matec.instance import MAX_ENERGY_RATE, MAX_SERVICE_SECONDS

    inst = tiny.with_parameters(release_time=MAX_SERVICE_SECONDS, energy_loaded=MAX_ENERGY_RATE)
    assert inst.parameters.release_time == 10_000


@pytest.mark.parametrize(("rows", "columns"), [(5000, 5000), (5001, 1), (501, 500)])
def test_oversized_grids_are_refused_before_any_work(tiny, rows, columns):
    """A 5000 x 5000 grid (25 M cells), a row count over 5000 or 250,500 cells: refused by size
    before the grid is built (the message gives rows x columns and the limits)."""
    data = instance_to_dict(tiny)
    data["grid"] = ["." * columns] * rows
    with pytest.raises(
        MatecInputError,
        match=rf"{rows}x{columns} \(rows x columns\) is too "
        "large: at most 5,000 rows and columns and 250,000 cells",
    ) as err:
        instance_from_dict(data)
    assert err.value.field == "grid"


def test_schema_states_the_loader_bounds():
    """The schema's maxima are the loader's constants."""
    from matec import instance as mod

    defs, props = SCHEMA["$defs"], SCHEMA["properties"]
    assert defs["seconds"]["maximum"] == mod.MAX_SERVICE_SECONDS
    assert defs["rate"]["maximum"] == mod.MAX_ENERGY_RATE
    assert props["tasks"]["maxItems"] == mod.MAX_TASKS
    assert props["agvs"]["maxItems"] == mod.MAX_AGVS
    assert props["workstations"]["maxItems"] == mod.MAX_WORKSTATIONS
    assert props["grid"]["maxItems"] == props["grid"]["items"]["maxLength"] == mod.MAX_GRID_SIDE
    assert f"{mod.MAX_GRID_CELLS:,} grid cells" in SCHEMA["description"]
    data = json.loads((INSTANCES / "tiny-6x6-3t-2a.json").read_text())
    data.setdefault("parameters", {})["lift_time"] = mod.MAX_SERVICE_SECONDS + 1
    assert not _validator().is_valid(data)
