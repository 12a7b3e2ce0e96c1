"""The shipped JSON Schema: valid draft 2020-12, accepts the shipped LTM, agrees with the Python checks."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from jsonschema import Draft202012Validator

from rbt_cli.ltm.schema import _node_validator, file_schema, schema_text, surely_valid
from rbt_cli.ltm.syntax import name_problems

if TYPE_CHECKING:
    from conftest import Ltm


def test_schema_is_valid_draft_2020_12() -> None:
    schema = file_schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    Draft202012Validator.check_schema(schema)
    assert json.loads(schema_text()) == schema


def test_schema_accepts_every_shipped_file(ltm: Ltm) -> None:
    validator = Draft202012Validator(file_schema())
    for path in sorted(ltm.shipped.glob("*.json")):
        errors = [e.message for e in validator.iter_errors(json.loads(path.read_text(encoding="utf-8")))]
        assert errors == [], path


def test_schema_takes_one_node_or_an_array_of_nodes() -> None:
    validator = Draft202012Validator(file_schema())
    node = {"name": "a_root", "type": "sequence", "children": ["A(x)"]}
    assert validator.is_valid(node) and validator.is_valid([node, node]) and validator.is_valid([])
    assert not validator.is_valid("a_root") and not validator.is_valid([1])


def test_the_node_validator_is_compiled_once() -> None:
    assert _node_validator() is _node_validator()


@pytest.mark.parametrize(
    "node",
    [
        {"name": "d", "type": "decorator", "children": ["A(x)"]},  # decorator field missing
        {"name": "d", "type": "decorator", "children": ["A(x)", "A(y)"], "decorator": "inverter"},
        {"name": "s", "type": "sequence", "children": ["A(x)"], "policy": "all"},
        {"name": "s", "type": "sequence", "children": ["A(x)"], "decorator": "inverter"},
        {"name": "d", "type": "decorator", "children": ["A(x)"], "decorator": {"kind": "retry"}},
        {
            "name": "d",
            "type": "decorator",
            "children": ["A(x)"],
            "decorator": {"kind": "timeout", "seconds": 0},
        },
        {"name": "a/b", "type": "sequence", "children": ["A(x)"]},
        {"name": "A(x)", "type": "sequence", "children": ["A(x)"]},
        {"name": "p", "type": "parallel", "children": ["A(x)"], "policy": 0},
    ],
)
def test_schema_and_validator_both_reject(ltm: Ltm, node: dict[str, Any]) -> None:
    """What the editor flags, rbt validate flags too (with its own, more precise message)."""
    assert not Draft202012Validator(file_schema()).is_valid(node)
    assert ltm.errors([{"name": "t_root", "type": "sequence", "children": ["A(x)"]}, node]) != []


NAMES = st.text(
    alphabet=st.sampled_from(
        ["a", "Z", "_", "-", " ", "\t", ".", "/", "\\", "{", "}", "(", ")", "A", "é", "\x07", "\x9f"]
    ),
    max_size=8,
)


@pytest.mark.slow
@settings(max_examples=600, deadline=None)
@given(NAMES)
def test_schema_name_pattern_agrees_with_the_name_rules(name: str) -> None:
    node = {"name": name, "type": "sequence", "children": ["A(x)"]}
    assert _node_validator().is_valid(node) == (name_problems(name) == [])


json_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-3, 3), st.floats(-2, 2, allow_nan=False), st.text(max_size=4)
)
field_values = st.one_of(
    json_scalars,
    st.sampled_from(
        ["sequence", "fallback", "selector", "parallel", "decorator", "all", "one", "inverter", "retry"]
    ),
    st.lists(st.sampled_from(["A(x)", "", "b", "C_11", "goal"]), max_size=3),
    st.dictionaries(
        st.sampled_from(["kind", "attempts", "seconds", "x"]),
        st.one_of(st.sampled_from(["retry", "timeout", "inverter"]), st.integers(-1, 3), st.floats(-1, 2)),
        max_size=3,
    ),
)
nodes = st.dictionaries(
    st.sampled_from(["name", "type", "children", "params", "description", "policy", "decorator", "chidren"]),
    field_values,
    max_size=7,
)


@pytest.mark.slow
@settings(max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(nodes)
def test_fast_path_never_accepts_what_the_schema_rejects(node: dict[str, Any]) -> None:
    if surely_valid(node):
        assert _node_validator().is_valid(node), node
