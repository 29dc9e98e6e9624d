"""Property tests: random damage to a valid instance file never crashes the loader.

Whatever the mutation (a deleted key, a value of another type, random values, random text,
truncated JSON), :func:`loads_instance` either returns a valid instance or raises
:class:`MatecInputError` — never any other exception.
"""

from __future__ import annotations

import copy
import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import INSTANCES
from matec.errors import MatecInputError
from matec.instance import Instance, dumps_instance, loads_instance

TEXT = (INSTANCES / "tiny-6x6-3t-2a.json").read_text()
BASE = json.loads(TEXT)
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**6), 10**6)
    | st.floats(allow_nan=True)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=12,
)


def _paths(node, prefix=()):
    """Every path (tuple of keys/indices) to a value inside a JSON document."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*prefix, i))


PATHS = [p for p in _paths(BASE) if p]


def _parent(doc, path):
    for step in path[:-1]:
        doc = doc[step]
    return doc


def _must_not_crash(text: str) -> None:
    try:
        inst = loads_instance(text)
    except MatecInputError as exc:
        assert str(exc) and "\n" not in str(exc)
    else:
        assert isinstance(inst, Instance)
        assert loads_instance(dumps_instance(inst)) == inst


@FUZZ
@given(st.sampled_from(PATHS))
def test_deleting_any_key_or_item(path):
    """Removing one key or list item anywhere."""
    doc = copy.deepcopy(BASE)
    parent = _parent(doc, path)
    del parent[path[-1]]
    _must_not_crash(json.dumps(doc))


@FUZZ
@given(st.sampled_from(PATHS), json_values)
def test_replacing_any_value(path, value):
    """Replacing one value anywhere by a random JSON value (any type)."""
    doc = copy.deepcopy(BASE)
    _parent(doc, path)[path[-1]] = value
    _must_not_crash(json.dumps(doc))


@FUZZ
@given(st.sampled_from(PATHS), st.text(max_size=12))
def test_random_strings_anywhere(path, text):
    """Replacing one value by a random string (ids, grid rows, numbers, cells...)."""
    doc = copy.deepcopy(BASE)
    _parent(doc, path)[path[-1]] = text
    _must_not_crash(json.dumps(doc))


@FUZZ
@given(
    st.sampled_from([p for p in PATHS if isinstance(_parent(BASE, p), dict)]),
    st.text(max_size=8),
    json_values,
)
def test_adding_keys(path, key, value):
    """Adding a random key next to an existing one."""
    doc = copy.deepcopy(BASE)
    _parent(doc, path)[key] = value
    _must_not_crash(json.dumps(doc))


@FUZZ
@given(st.integers(0, len(TEXT)))
def test_truncated_json(cut):
    """Any prefix of the file."""
    _must_not_crash(TEXT[:cut])


@FUZZ
@given(st.integers(0, len(TEXT) - 1), st.characters())
def test_one_character_changed(where, char):
    """Any single character of the file replaced by any character."""
    _must_not_crash(TEXT[:where] + char + TEXT[where + 1 :])


@FUZZ
@given(st.text(max_size=40))
def test_random_text(text):
    """Arbitrary text is not an instance."""
    _must_not_crash(text)


def test_deep_nesting_is_an_input_error():
    """JSON nested deeper than the recursion limit is an input error, not a RecursionError."""
    _must_not_crash("[" * 100_000 + "]" * 100_000)
    deep = copy.deepcopy(BASE)
    deep["description"] = json.loads("[" * 500 + "]" * 500)
    _must_not_crash(json.dumps(deep))
