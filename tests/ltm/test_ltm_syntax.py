"""The small languages inside LTM strings, as a library: parse_child, roots, condition ids, placeholders."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rbt_cli.errors import LtmError
from rbt_cli.ltm.loader import parse_child
from rbt_cli.ltm.model import ActionRef, NodeRef
from rbt_cli.ltm.syntax import (
    ConditionId,
    brace_problems,
    format_child,
    is_root,
    read_child,
    read_condition_id,
)
from rbt_cli.ltm.template import PLACEHOLDER, substitute


@pytest.mark.parametrize(
    ("text", "ref"),
    [
        ("A(pick {box})", ActionRef("pick {box}")),
        ("sort_box_root", NodeRef("sort_box_root")),
        ("sort_box_root{box=b_box}", NodeRef("sort_box_root", (("box", "b_box"),))),
        ("sort_box_root{box={item}}", NodeRef("sort_box_root", (("box", "{item}"),))),
        ("s{a=1, b = two words}", NodeRef("s", (("a", "1"), ("b", "two words")))),
        ("A(pick box", NodeRef("A(pick box")),  # not of the form A(...): a node name (SPEC §1)
    ],
)
def test_parse_child(text: str, ref: object) -> None:
    assert parse_child(text) == ref


def test_parse_child_raises_ltm_error_with_every_problem() -> None:
    with pytest.raises(LtmError) as caught:
        parse_child("s{1=a, b=c=d}")
    assert [p.message for p in caught.value.problems] == [
        "binding key '1' is not a placeholder name (letters, digits and _, not starting with a digit)",
        "binding value 'c=d' must not contain '='",
    ]
    assert all(p.file == "" and p.path == "" for p in caught.value.problems)


idents = st.from_regex(r"[a-z_][a-z0-9_]{0,5}", fullmatch=True)
literals = st.from_regex(r"[a-z0-9_.][a-z0-9_. ]{0,6}[a-z0-9_.]", fullmatch=True)
names = st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True).filter(lambda s: s not in ("a",))
node_refs = st.builds(
    NodeRef,
    names,
    st.dictionaries(idents, st.one_of(literals, idents.map(lambda p: "{" + p + "}")), max_size=3).map(
        lambda d: tuple(d.items())
    ),
)
actions = st.builds(ActionRef, st.text(min_size=1, max_size=12).filter(lambda s: s.strip() != ""))


@pytest.mark.slow
@settings(max_examples=400, deadline=None)
@given(st.one_of(node_refs, actions))
def test_format_child_round_trips(ref: NodeRef | ActionRef) -> None:
    text = format_child(ref)
    parsed = read_child(text)
    if isinstance(ref, ActionRef) and parsed.errors:
        return  # a random label may hold malformed braces; that is reported, not mis-read
    assert parsed.ref == ref


@pytest.mark.parametrize(
    ("name", "root"),
    [
        ("rbt_root", True),
        ("sort_box_root", True),
        ("root", True),
        ("Root", True),
        ("my-ROOT", True),
        ("a root", True),
        ("root_of_all", True),
        ("uproot_weeds", False),
        ("rooted", False),
        ("roots", False),
        ("ro_ot", False),
        ("root.x", False),  # "." does not split
        ("", False),
    ],
)
def test_is_root(name: str, root: bool) -> None:
    assert is_root(name) is root


@pytest.mark.parametrize(
    ("text", "cid"),
    [
        ("C_11", ConditionId("C", 1, 1)),
        ("G_99", ConditionId("G", 9, 9)),
        ("C_1_1", ConditionId("C", 1, 1)),
        ("G_10_1", ConditionId("G", 10, 1)),
        ("C_2_12", ConditionId("C", 2, 12)),
    ],
)
def test_condition_ids(text: str, cid: ConditionId) -> None:
    assert read_condition_id(text) == cid


def test_condition_id_prints_in_its_canonical_form() -> None:
    assert [str(ConditionId("C", 1, 1)), str(ConditionId("G", 10, 2))] == ["C_11", "G_10_2"]


@settings(max_examples=500, deadline=None)
@given(st.text(alphabet=st.sampled_from(["{", "}", "a", "1", "_", " "]), max_size=10))
def test_brace_check_agrees_with_the_instantiator(text: str) -> None:
    """A label passes exactly when each of its braces is part of {name}, {{ or }} for the Instantiator."""
    stray = "{" in PLACEHOLDER.sub("", text) or "}" in PLACEHOLDER.sub("", text)
    assert bool(brace_problems(text)) == stray
    if not stray:
        names = {m.group(1) for m in PLACEHOLDER.finditer(text) if m.group(1)}
        substitute(text, dict.fromkeys(names, "X"))  # binds without a KeyError
