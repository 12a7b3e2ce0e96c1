"""SPEC §1 rule by rule: each test asserts the exact message and where it points (file, node, path)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pytest

from rbt_cli.ltm.model import ActionRef, DecoratorSpec, NodeRef

if TYPE_CHECKING:
    from conftest import Ltm

F = "ltm/t.json"
ID_HELP = "(C_ij is precondition j of child i, G_ij postcondition j of child i)"
VALUE_RULE = "must be a literal without braces, or exactly {param} to pass the parent's binding through"


def root(*children: str, **extra: Any) -> dict[str, Any]:
    return {"name": "t_root", "type": "sequence", "children": list(children), **extra}


def leaf(name: str, **extra: Any) -> dict[str, Any]:
    return {"name": name, "type": "sequence", "children": ["A(x)"], **extra}


# -- a valid LTM, and what the index holds --------------------------------------------------------


def test_valid_ltm_gives_index(ltm: Ltm) -> None:
    report = ltm.report(
        [
            root("A(start)", "sub", params=["C_11", "ready", "G_21", "done", "G_2_2", "tidy"]),
            {"name": "sub", "type": "selector", "children": ["A(a (b) c)"], "description": "d"},
        ]
    )
    assert report.errors == [] and report.warnings == []
    assert (report.files, report.nodes, report.tasks) == (1, 2, ["t_root"])
    index = report.index
    assert index is not None
    assert index.roots == ("t_root",) and index.files == (F,) and index.source == "ltm/"
    top = index.nodes["t_root"]
    assert top.children == (ActionRef("start"), NodeRef("sub"))
    assert top.pre == (("ready",), ())
    assert top.post == ((), ("done", "tidy"))
    assert top.location.file == F and top.location.index == 0
    sub = index.nodes["sub"]
    assert sub.type == "fallback"  # selector is an alias
    assert sub.children == (ActionRef("a (b) c"),)
    assert sub.description == "d"


def test_single_object_file_has_no_element_index(ltm: Ltm) -> None:
    report = ltm.report({"t.json": root("A(x)")})
    assert report.index is not None
    assert report.index.nodes["t_root"].location.index is None


def test_index_is_read_only(ltm: Ltm) -> None:
    report = ltm.report([root("A(x)")])
    assert report.index is not None
    with pytest.raises(TypeError):
        report.index.nodes["x"] = report.index.nodes["t_root"]  # type: ignore[index]


# -- name ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("", "name must not be empty"),
        (" a", "name has leading or trailing white space"),
        ("a\u2003", "name has leading or trailing white space"),
        ("a\x07b", "name contains a control character (\\x07)"),
        ("a\ud800b", "name contains a lone surrogate (\\ud800)"),
        ("a/b", "name must not contain '/'"),
        ("a\\b", "name must not contain '\\'"),
        ("a..b", "name must not contain '..'"),
        ("A(pick)", "name must not have the form A(...), which writes an action"),
        ("a{b}", "name must not contain '{' or '}' (braces hold the bindings of a child reference)"),
    ],
)
def test_name_rules(ltm: Ltm, name: str, message: str) -> None:
    shown = name if name else "#1"
    assert ltm.errors([root("A(x)"), leaf(name)]) == [(F, shown, "name", message)]


def test_name_breaking_several_rules_gets_one_message_each(ltm: Ltm) -> None:
    rows = ltm.errors([root("A(x)"), leaf(" a/b")])
    assert [r[3] for r in rows] == ["name has leading or trailing white space", "name must not contain '/'"]


@pytest.mark.parametrize("name", ["a b", "A(", "Ab(c)", "a.b", "pick-up", "ünïcödé", "x)"])
def test_names_that_are_allowed(ltm: Ltm, name: str) -> None:
    assert ltm.errors([root(name), leaf(name)]) == []


def test_name_must_be_a_string_and_node_shows_element_index(ltm: Ltm) -> None:
    assert ltm.errors([root("A(x)"), {"name": 7, "type": "sequence", "children": ["A(x)"]}]) == [
        (F, "#1", "name", "name must be a string, not the number 7")
    ]


def test_names_are_unique_across_files_and_both_places_are_named(ltm: Ltm) -> None:
    files = {"a.json": [root("dup"), leaf("dup")], "b.json": [leaf("x"), leaf("dup")], "c.json": leaf("dup")}
    assert ltm.errors(files) == [
        (
            "ltm/a.json",
            "dup",
            "name",
            "name 'dup' is also defined in ltm/b.json (element 1), ltm/c.json; "
            "names are unique across the LTM",
        ),
        ("ltm/b.json", "dup", "name", "name 'dup' is already defined in ltm/a.json (element 1)"),
        ("ltm/c.json", "dup", "name", "name 'dup' is already defined in ltm/a.json (element 1)"),
    ]


def test_duplicate_names_within_one_file(ltm: Ltm) -> None:
    assert ltm.errors([root("a"), leaf("a"), leaf("a")]) == [
        (F, "a", "name", "name 'a' is already defined in ltm/t.json (element 1)"),
        (
            F,
            "a",
            "name",
            "name 'a' is also defined in ltm/t.json (element 2); names are unique across the LTM",
        ),
    ]


def test_names_compare_exactly_case_and_unicode_form(ltm: Ltm) -> None:
    composed, decomposed = "caf\u00e9", "cafe\u0301"
    report = ltm.report(
        [root("Sub", "sub", composed, decomposed), leaf("Sub"), leaf("sub"), leaf(composed), leaf(decomposed)]
    )
    assert report.errors == []
    assert report.index is not None and len(report.index.nodes) == 5


# -- type ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("given", "expected"),
    [("sequence", "sequence"), ("fallback", "fallback"), ("selector", "fallback"), ("parallel", "parallel")],
)
def test_types(ltm: Ltm, given: str, expected: str) -> None:
    report = ltm.report([root("A(x)", type=given)])
    assert report.index is not None and report.index.nodes["t_root"].type == expected


@pytest.mark.parametrize(
    ("given", "hint"),
    [("sequnce", " (did you mean 'sequence'?)"), ("Sequence", " (did you mean 'sequence'?)"), ("loop", "")],
)
def test_unknown_type_with_did_you_mean(ltm: Ltm, given: str, hint: str) -> None:
    message = f"unknown type '{given}'{hint}; a type is sequence, fallback, selector, parallel or decorator"
    assert ltm.errors([root("A(x)", type=given)]) == [(F, "t_root", "type", message)]


def test_type_must_be_a_string(ltm: Ltm) -> None:
    assert ltm.errors([root("A(x)", type=3)]) == [
        (
            F,
            "t_root",
            "type",
            "type must be one of sequence, fallback, selector, parallel or decorator, not the number 3",
        )
    ]


# -- fields ----------------------------------------------------------------------------------------


def test_required_fields(ltm: Ltm) -> None:
    assert ltm.errors([{"name": "t_root"}]) == [
        (F, "t_root", "", "missing required field 'children'"),
        (F, "t_root", "", "missing required field 'type'"),
    ]


def test_unknown_field_with_did_you_mean(ltm: Ltm) -> None:
    assert ltm.errors([{"name": "t_root", "type": "sequence", "chidren": ["A(x)"]}]) == [
        (F, "t_root", "", "missing required field 'children' ('chidren' looks like a typo for it)"),
        (F, "t_root", "chidren", "unknown field 'chidren' (did you mean 'children'?)"),
    ]


def test_unknown_field_without_a_near_miss(ltm: Ltm) -> None:
    assert ltm.errors([root("A(x)", colour="red")]) == [(F, "t_root", "colour", "unknown field 'colour'")]


def test_in_file_schema_key_is_an_unknown_field(ltm: Ltm) -> None:
    assert ltm.errors([root("A(x)", **{"$schema": "x"})]) == [
        (F, "t_root", "$schema", "unknown field '$schema'")
    ]


def test_description_must_be_a_string(ltm: Ltm) -> None:
    assert ltm.errors([root("A(x)", description=["a"])]) == [
        (F, "t_root", "description", "description must be a string, not a list")
    ]


# -- children --------------------------------------------------------------------------------------


def test_children_must_be_a_non_empty_list_of_strings(ltm: Ltm) -> None:
    assert ltm.errors([root()]) == [
        (F, "t_root", "children", "children must not be empty: a node needs at least one child")
    ]
    assert ltm.errors([{"name": "t_root", "type": "sequence", "children": "A(x)"}]) == [
        (F, "t_root", "children", "children must be a non-empty list of strings, not the string 'A(x)'")
    ]
    assert ltm.errors([root("A(x)", "")]) == [
        (F, "t_root", "children[1]", "child reference must not be empty")
    ]
    assert ltm.errors([{"name": "t_root", "type": "sequence", "children": ["A(x)", None]}]) == [
        (F, "t_root", "children[1]", "must be a string, not null")
    ]


@pytest.mark.parametrize(
    ("text", "label"),
    [
        ("A(pick box)", "pick box"),
        ("A(pick (the red) box)", "pick (the red) box"),
        ("A(a) and A(b)", "a) and A(b"),  # outermost rule: up to the final ')'
        ("A(place, then wave!)", "place, then wave!"),
        ("A(())", "()"),
    ],
)
def test_action_label_is_between_A_paren_and_the_final_paren(ltm: Ltm, text: str, label: str) -> None:
    report = ltm.report([root(text)])
    assert report.errors == []
    assert report.index is not None and report.index.nodes["t_root"].children == (ActionRef(label),)


@pytest.mark.parametrize("text", ["A()", "A( )", "A(\t)"])
def test_action_label_must_not_be_blank(ltm: Ltm, text: str) -> None:
    assert ltm.errors([root(text)]) == [
        (F, "t_root", "children[0]", "action label must not be blank: write A(label), e.g. A(pick box)")
    ]


def test_action_without_final_paren_is_a_node_reference(ltm: Ltm) -> None:
    assert ltm.errors([root("A(pick box")]) == [
        (
            F,
            "t_root",
            "children[0]",
            "'A(pick box' is not defined (an action is written A(label), ending with ')')",
        )
    ]


def test_child_reference_with_white_space_around(ltm: Ltm) -> None:
    assert ltm.errors([root(" sub"), leaf("sub")]) == [
        (F, "t_root", "children[0]", "child reference ' sub' has leading or trailing white space")
    ]


def test_action_label_warnings(ltm: Ltm) -> None:
    assert ltm.warnings([root("A( pick )", "A(a) and A(b)")]) == [
        (F, "t_root", "children[0]", "action label has leading or trailing white space"),
        (
            F,
            "t_root",
            "children[1]",
            "action label has unbalanced parentheses (the label runs from 'A(' to the final ')'; "
            "is this two actions in one string?)",
        ),
    ]


def test_undefined_reference_with_did_you_mean(ltm: Ltm) -> None:
    assert ltm.errors(
        [
            root("A(x)", "fallback_1"),
            {"name": "fallback_1", "type": "fallback", "children": ["A(a)", "ghost"]},
            leaf("ghost_1"),
        ]
    ) == [(F, "fallback_1", "children[1]", "'ghost' is not defined (did you mean 'ghost_1'?)")]


def test_undefined_reference_without_a_near_miss(ltm: Ltm) -> None:
    assert ltm.errors([root("zzz")]) == [(F, "t_root", "children[0]", "'zzz' is not defined")]


def test_references_resolve_across_files(ltm: Ltm) -> None:
    assert ltm.errors({"a.json": [root("sub")], "b.json": leaf("sub")}) == []


def test_shared_children_and_root_reuse_are_allowed(ltm: Ltm) -> None:
    report = ltm.report(
        [
            root("shared", "shared", "other_root"),
            leaf("shared"),
            {"name": "other_root", "type": "fallback", "children": ["shared"]},
        ]
    )
    assert report.errors == [] and report.tasks == ["other_root", "t_root"]


# -- decorator -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("decorator", "spec"),
    [
        ("inverter", DecoratorSpec("inverter")),
        ({"kind": "failure_is_success"}, DecoratorSpec("failure_is_success")),
        ({"kind": "retry", "attempts": 3}, DecoratorSpec("retry", {"attempts": 3})),
        ({"kind": "timeout", "seconds": 2.5}, DecoratorSpec("timeout", {"seconds": 2.5})),
    ],
)
def test_decorators(ltm: Ltm, decorator: object, spec: DecoratorSpec) -> None:
    report = ltm.report([root("d"), leaf("d", type="decorator", decorator=decorator)])
    assert report.errors == []
    assert report.index is not None
    got = report.index.nodes["d"].decorator
    assert got is not None and got.kind == spec.kind and dict(got.args) == dict(spec.args)


def test_decorator_has_exactly_one_child(ltm: Ltm) -> None:
    assert ltm.errors(
        [root("d"), {"name": "d", "type": "decorator", "children": ["A(a)", "A(b)"], "decorator": "inverter"}]
    ) == [(F, "d", "children", "a decorator node has exactly one child, not 2")]


@pytest.mark.parametrize(
    ("decorator", "path", "message"),
    [
        (
            None,
            "",
            "a decorator node needs a 'decorator' field saying which one "
            "(inverter, retry, timeout, success_is_failure, failure_is_success)",
        ),
        (
            "invertor",
            "decorator",
            "unknown decorator 'invertor' (did you mean 'inverter'?); "
            "one of inverter, retry, timeout, success_is_failure, failure_is_success",
        ),
        ("retry", "decorator", 'retry takes arguments: write {"kind": "retry", "attempts": ...}'),
        (
            3,
            "decorator",
            'decorator must be "inverter" or {"kind": "retry", "attempts": 3} or '
            '{"kind": "timeout", "seconds": 5}, not the number 3',
        ),
        (
            {"attempts": 2},
            "decorator",
            'a decorator object needs "kind", e.g. "inverter" or '
            '{"kind": "retry", "attempts": 3} or {"kind": "timeout", "seconds": 5}',
        ),
        ({"kind": "retry"}, "decorator", "retry needs 'attempts'"),
        (
            {"kind": "retry", "attempts": 0},
            "decorator.attempts",
            "attempts must be an integer >= 1, not the number 0",
        ),
        (
            {"kind": "retry", "attempts": 1.5},
            "decorator.attempts",
            "attempts must be an integer >= 1, not the number 1.5",
        ),
        (
            {"kind": "timeout", "seconds": -1},
            "decorator.seconds",
            "seconds must be a number > 0 (simulated time), not the number -1",
        ),
        (
            {"kind": "timeout", "seconds": True},
            "decorator.seconds",
            "seconds must be a number > 0 (simulated time), not true",
        ),
        (
            {"kind": "retry", "atempts": 2, "attempts": 2},
            "decorator.atempts",
            "unknown argument 'atempts' (did you mean 'attempts'?): retry takes attempts",
        ),
        (
            {"kind": "inverter", "attempts": 2},
            "decorator.attempts",
            "unknown argument 'attempts': inverter takes no arguments",
        ),
        ({"kind": 1}, "decorator.kind", "the decorator kind must be a string, not the number 1"),
    ],
)
def test_decorator_field_problems(ltm: Ltm, decorator: object, path: str, message: str) -> None:
    d = leaf("d", type="decorator")
    if decorator is not None:
        d["decorator"] = decorator
    assert ltm.errors([root("d"), d]) == [(F, "d", path, message)]


def test_decorator_field_on_another_type(ltm: Ltm) -> None:
    assert ltm.errors([root("A(x)", decorator="inverter")]) == [
        (F, "t_root", "decorator", "decorator applies only to decorator nodes, and this one is a sequence")
    ]


# -- policy ----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("policy", "expected"), [("all", "all"), ("one", "one"), (2, 2), (2.0, 2), (None, None)]
)
def test_parallel_policy(ltm: Ltm, policy: object, expected: object) -> None:
    extra = {} if policy is None else {"policy": policy}
    report = ltm.report([root("A(a)", "A(b)", type="parallel", **extra)])
    assert report.errors == []
    assert report.index is not None and report.index.nodes["t_root"].policy == expected


@pytest.mark.parametrize(
    ("policy", "message"),
    [
        (0, 'policy must be "all", "one" or an integer M >= 1, not the number 0'),
        (True, 'policy must be "all", "one" or an integer M >= 1, not true'),
        ("most", 'policy must be "all", "one" or an integer M >= 1, not the string \'most\''),
        (3, "policy 3 needs 3 children to succeed, but the node has 2"),
    ],
)
def test_parallel_policy_problems(ltm: Ltm, policy: object, message: str) -> None:
    assert ltm.errors([root("A(a)", "A(b)", type="parallel", policy=policy)]) == [
        (F, "t_root", "policy", message)
    ]


def test_policy_on_another_type(ltm: Ltm) -> None:
    assert ltm.errors([root("A(x)", policy="all")]) == [
        (F, "t_root", "policy", "policy applies only to parallel nodes, and this one is a sequence")
    ]


# -- params ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("params", [[], [""], None])
def test_params_may_be_missing_or_empty(ltm: Ltm, params: list[str] | None) -> None:
    extra = {} if params is None else {"params": params}
    report = ltm.report([root("A(a)", "A(b)", **extra)])
    assert report.errors == []
    assert report.index is not None
    assert report.index.nodes["t_root"].pre == ((), ()) and report.index.nodes["t_root"].post == ((), ())


def test_conditions_are_split_per_child_in_order_of_j(ltm: Ltm) -> None:
    params = ["G_12", "second", "C_21", "pre", "G_11", "first", "C_1_10", "tenth", "G_2_1", "post"]
    report = ltm.report([root("A(a)", "A(b)", params=params)])
    assert report.errors == []
    assert report.index is not None
    n = report.index.nodes["t_root"]
    assert n.pre == (("tenth",), ("pre",))
    assert n.post == (("first", "second"), ("post",))


def test_underscore_form_for_indices_of_ten_or_more(ltm: Ltm) -> None:
    children = [f"A(a{i})" for i in range(12)]
    report = ltm.report([root(*children, params=["C_12_1", "x", "G_10_2", "y", "G_10_1", "z"])])
    assert report.errors == []
    assert report.index is not None
    n = report.index.nodes["t_root"]
    assert n.pre[11] == ("x",) and n.post[9] == ("z", "y")


@pytest.mark.parametrize(
    ("ident", "message"),
    [
        ("C_111", "'C_111' is ambiguous: write C_1_11 or C_11_1"),
        ("G_1234", "'G_1234' is ambiguous: write G_1_234, G_12_34 or G_123_4"),
        ("C_100", "'C_100' is ambiguous: separate the two indices with an underscore, C_i_j"),
        (
            "C_10",
            "'C_10': indices count from 1 (the compact form C_ij takes digits 1 to 9; "
            "write C_i_j for an index of 10 or more)",
        ),
        ("C_0_1", "'C_0_1': indices count from 1"),
        ("C_01_1", "'C_01_1': indices must not have leading zeros"),
        (
            "C_1",
            "'C_1' needs two indices, child and condition: e.g. C_11 " + ID_HELP,
        ),
        ("c_11", "'c_11' is not a condition id (did you mean 'C_11'?)"),
        (
            "P_11",
            "'P_11' is not a condition id " + ID_HELP,
        ),
        (
            "C11",
            "'C11' is not a condition id " + ID_HELP,
        ),
        (
            "C_\u0661\u0661",
            "'C_\u0661\u0661' is not a condition id " + ID_HELP,
        ),
        ("", "'' is not a condition id " + ID_HELP),
    ],
)
def test_condition_id_problems(ltm: Ltm, ident: str, message: str) -> None:
    assert ltm.errors([root("A(a)", params=[ident, "label"])]) == [(F, "t_root", "params[0]", message)]


def test_C_1_1_is_the_same_id_as_C_11(ltm: Ltm) -> None:
    assert ltm.errors([root("A(a)", params=["C_11", "x", "C_1_1", "y", "C_11", "z"])]) == [
        (F, "t_root", "params[2]", "'C_1_1' is the same id as 'C_11' (params[0]); ids are unique"),
        (F, "t_root", "params[4]", "'C_11' is the same id (params[0]); ids are unique"),
    ]


def test_child_index_must_not_exceed_the_number_of_children(ltm: Ltm) -> None:
    assert ltm.errors([root("A(a)", params=["G_21", "x"])]) == [
        (F, "t_root", "params[0]", "'G_21' refers to child 2, but the node has 1 child")
    ]
    assert ltm.errors([root("A(a)", "A(b)", params=["C_3_1", "x"])]) == [
        (F, "t_root", "params[0]", "'C_3_1' refers to child 3, but the node has 2 children")
    ]


def test_params_of_odd_length(ltm: Ltm) -> None:
    assert ltm.errors([root("A(a)", params=["G_11", "x", "G_12"])]) == [
        (
            F,
            "t_root",
            "params",
            "params must pair each id with a label, but it holds 3 items: 'G_12' (params[2]) has no partner",
        )
    ]


def test_swapped_id_and_label(ltm: Ltm) -> None:
    assert ltm.errors([root("A(a)", params=["goal reached", "G_11"])]) == [
        (
            F,
            "t_root",
            "params[0]",
            "'goal reached' is not a condition id; the id and its label look swapped "
            "(write 'G_11' first, then the label)",
        )
    ]


@pytest.mark.parametrize("label", ["", "  "])
def test_labels_must_not_be_blank(ltm: Ltm, label: str) -> None:
    assert ltm.errors([root("A(a)", params=["G_11", label])]) == [
        (F, "t_root", "params[1]", "the label of 'G_11' must not be blank")
    ]


def test_params_items_must_be_strings(ltm: Ltm) -> None:
    assert ltm.errors([root("A(a)", params=["G_11", 5])]) == [
        (F, "t_root", "params[1]", "must be a string, not the number 5")
    ]
    assert ltm.errors([root("A(a)", params="G_11")]) == [
        (F, "t_root", "params", "params must be a list of strings, not the string 'G_11'")
    ]


def test_condition_warnings(ltm: Ltm) -> None:
    assert ltm.warnings([root("A(a)", params=["G_11", "x", "G_13", "y", "C_11", " z", "C_12", "a\x01"])]) == [
        (
            F,
            "t_root",
            "params",
            "postconditions of child 1 are numbered 1, 3: "
            "they are taken in order of j, so the gap only hides a missing condition",
        ),
        (F, "t_root", "params[5]", "label has leading or trailing white space (labels are compared exactly)"),
        (F, "t_root", "params[7]", "label contains a control character (\\x01)"),
    ]


# -- placeholders and bindings ---------------------------------------------------------------------


def test_placeholders_in_labels_and_bindings(ltm: Ltm) -> None:
    report = ltm.report(
        [
            root("sort_root{box=b_box}", "sort_root{box={item}}", "A(report {item})"),
            {
                "name": "sort_root",
                "type": "fallback",
                "children": ["seq"],
                "params": ["G_11", "{box} placed"],
            },
            {"name": "seq", "type": "sequence", "children": ["A(pick {box})", "A(place {box})"]},
        ]
    )
    assert report.errors == []
    assert report.index is not None
    assert report.index.nodes["t_root"].children[:2] == (
        NodeRef("sort_root", (("box", "b_box"),)),
        NodeRef("sort_root", (("box", "{item}"),)),
    )


@pytest.mark.parametrize(
    ("text", "path_index", "message"),
    [
        (
            "A(pick { box})",
            0,
            "malformed placeholder '{ box}' at character 6: write {name} with a name of letters, "
            "digits and _ not starting with a digit (write '{{' and '}}' for literal braces)",
        ),
        ("A(pick {box)", 0, "unmatched '{' at character 6 (write '{{' for a literal brace)"),
        ("A(pick box})", 0, "unmatched '}' at character 9 (write '}}' for a literal brace)"),
        (
            "A(pick {1box})",
            0,
            "malformed placeholder '{1box}' at character 6: write {name} with a name of letters, "
            "digits and _ not starting with a digit (write '{{' and '}}' for literal braces)",
        ),
    ],
)
def test_malformed_placeholders_in_actions(ltm: Ltm, text: str, path_index: int, message: str) -> None:
    assert ltm.errors([root(text)]) == [(F, "t_root", f"children[{path_index}]", message)]


def test_literal_braces_are_fine(ltm: Ltm) -> None:
    assert ltm.errors([root("A(say {{hi}})", params=["G_11", "{{x}} done"])]) == []


def test_malformed_placeholder_in_a_condition_label(ltm: Ltm) -> None:
    assert ltm.errors([root("A(a)", params=["G_11", "{box placed"])]) == [
        (F, "t_root", "params[1]", "unmatched '{' at character 1 (write '{{' for a literal brace)")
    ]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("sub{}", "empty bindings '{}': write name{key=value} or just the name"),
        ("sub{box}", "binding 'box' needs the form key=value"),
        ("sub{box=}", "binding 'box' has no value"),
        (
            "sub{1x=a}",
            "binding key '1x' is not a placeholder name (letters, digits and _, not starting with a digit)",
        ),
        ("sub{box=a, box=b}", "binding 'box' is given twice"),
        ("sub{box=a,}", "empty binding between commas"),
        ("sub{box=a", "bindings in 'sub{box=a' must end with '}'"),
        ("sub {box=a}", "no white space allowed between the node name and '{' in 'sub {box=a}'"),
        ("{box=a}", "child reference '{box=a}' has bindings but no node name"),
        (
            "sub{box={ x}}",
            "binding value '{ x}' " + VALUE_RULE,
        ),
        (
            "sub{box=a}}",
            "binding value 'a}' " + VALUE_RULE,
        ),
        ("sub{box=a=b}", "binding value 'a=b' must not contain '='"),
        ("sub}", "unmatched '}' in child reference 'sub}'"),
    ],
)
def test_binding_syntax(ltm: Ltm, text: str, message: str) -> None:
    assert ltm.errors([root(text), leaf("sub", children=["A({box})"])]) == [
        (F, "t_root", "children[0]", message)
    ]


def test_binding_values_may_hold_spaces(ltm: Ltm) -> None:
    report = ltm.report(
        [root("sub{ box = red box , to=bin }"), leaf("sub", children=["A(move {box} to {to})"])]
    )
    assert report.errors == []
    assert report.index is not None
    assert report.index.nodes["t_root"].children == (NodeRef("sub", (("box", "red box"), ("to", "bin"))),)


def test_bindings_must_target_placeholders_the_subtree_uses(ltm: Ltm) -> None:
    nodes = [
        root("sort_root{bx=b_box}", "plain{box=b}"),
        {"name": "sort_root", "type": "fallback", "children": ["seq"], "params": ["G_11", "{box} placed"]},
        {"name": "seq", "type": "sequence", "children": ["A(pick {box} with {tool})"]},
        leaf("plain"),
    ]
    assert ltm.errors(nodes) == [
        (
            F,
            "t_root",
            "children[0]",
            "'sort_root' has no placeholder {bx} (did you mean {box}?); it has {box}, {tool}",
        ),
        (F, "t_root", "children[1]", "cannot bind {box}: 'plain' has no placeholders"),
    ]


def test_a_binding_closes_a_placeholder_for_the_parents(ltm: Ltm) -> None:
    # mid binds {box}; so t_root cannot bind {box} through mid any more.
    nodes = [root("mid{box=b}"), leaf("mid", children=["sub{box=c}"]), leaf("sub", children=["A({box})"])]
    assert ltm.errors(nodes) == [(F, "t_root", "children[0]", "cannot bind {box}: 'mid' has no placeholders")]


def test_pass_through_binding_opens_the_parents_placeholder(ltm: Ltm) -> None:
    nodes = [
        root("mid{item=b}"),
        leaf("mid", children=["sub{box={item}}"]),
        leaf("sub", children=["A({box})"]),
    ]
    assert ltm.errors(nodes) == []


# -- roots -----------------------------------------------------------------------------------------


def test_an_ltm_needs_a_root(ltm: Ltm) -> None:
    assert ltm.errors([leaf("uproot_weeds")]) == [
        (
            "ltm/",
            "",
            "",
            "the LTM has no task: no node name holds the word 'root' (split on _, - and space), "
            "e.g. 'sort_box_root'",
        )
    ]


def test_many_tasks_one_root_each(ltm: Ltm) -> None:
    report = ltm.report([leaf("b-Root"), leaf("a root"), leaf("ROOT"), leaf("rooted")])
    assert report.tasks == ["ROOT", "a root", "b-Root"]
    assert report.index is not None and report.index.roots == ("ROOT", "a root", "b-Root")
    assert ltm.rows(report.warnings) == [
        (F, "rooted", "", "'rooted' is not reachable from any task (no root uses it)")
    ]


# -- file shape ------------------------------------------------------------------------------------


def test_file_holding_neither_object_nor_array(ltm: Ltm) -> None:
    assert ltm.errors({"t.json": "hello", "u.json": [root("A(x)")]}) == [
        (F, "", "", "holds the string 'hello': a file holds one node object or an array of node objects")
    ]


def test_element_that_is_not_an_object(ltm: Ltm) -> None:
    assert ltm.errors([root("A(x)"), [1]]) == [(F, "#1", "", "element 1 is a list, not a node object")]


def test_empty_array_is_a_warning(ltm: Ltm) -> None:
    report = ltm.report({"t.json": [], "u.json": [root("A(x)")]})
    assert report.errors == []
    assert ltm.rows(report.warnings) == [(F, "", "", "holds an empty array: no nodes")]


# -- follow-on problems ----------------------------------------------------------------------------


def test_no_follow_on_errors_after_a_file_fails_to_parse(ltm: Ltm) -> None:
    report = ltm.report({"a.json": [root("in_b", "elsewhere")], "b.json": b'[{"name": "in_b",'})
    assert ltm.rows(report.errors) == [
        (
            "ltm/b.json",
            "",
            "line 1, column 18",
            "invalid JSON: Expecting property name enclosed in double quotes",
        )
    ]
    assert ltm.rows(report.warnings) == [
        (
            "ltm/",
            "",
            "",
            "2 reference(s) to nodes not defined ('elsewhere', 'in_b') were not checked, "
            "because 1 file(s) could not be read; fix that first",
        )
    ]


def test_no_root_error_when_the_root_may_be_in_a_broken_file(ltm: Ltm) -> None:
    rows = ltm.errors({"a.json": [leaf("sub")], "b.json": b"{"})
    assert [r[0] for r in rows] == ["ltm/b.json"]


def test_a_nameless_node_also_suppresses_undefined_references(ltm: Ltm) -> None:
    report = ltm.report([root("who"), {"type": "sequence", "children": ["A(x)"]}])
    assert ltm.rows(report.errors) == [(F, "#1", "", "missing required field 'name'")]
    assert len(report.warnings) == 1 and "'who'" in report.warnings[0].message


def test_bindings_not_checked_against_a_broken_subtree(ltm: Ltm) -> None:
    nodes = [root("sub{box=b}"), leaf("sub", children=["A(pick {box)"])]
    assert [r[2:] for r in ltm.errors(nodes)] == [
        ("children[0]", "unmatched '{' at character 6 (write '{{' for a literal brace)")
    ]


# -- determinism -----------------------------------------------------------------------------------


def test_problems_come_out_in_the_same_order_whatever_the_input_order(ltm: Ltm) -> None:
    files = {
        "b.json": [root("ghost"), leaf(" x")],
        "a.json": [leaf("y", type="nope"), leaf("y")],
        "c.json": b"[NaN]",
    }
    forward = ltm.report(files)
    backward = ltm.report(dict(reversed(files.items())))
    assert forward.errors == backward.errors and forward.warnings == backward.warnings
    assert forward.errors == sorted(forward.errors)
