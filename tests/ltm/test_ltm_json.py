"""Strict JSON (RFC 8259) for LTM files, and the paper's Listing 1 as printed and corrected."""

from __future__ import annotations

import codecs
import json
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from rbt_cli.ltm.jsontext import LISTING_HINT, parse_document
from rbt_cli.ltm.loader import check_ltm
from rbt_cli.ltm.model import ActionRef, NodeRef

if TYPE_CHECKING:
    from conftest import Ltm

LISTING = Path(__file__).with_name("listing1_as_printed.txt")
GOOD = b'[{"name": "t_root", "type": "sequence", "children": ["A(x)"]}]'


def one_error(ltm: Ltm, data: bytes) -> tuple[str, str, str, str]:
    rows = ltm.errors({"t.json": data})
    assert len(rows) == 1, rows
    return rows[0]


# -- encodings -------------------------------------------------------------------------------------


def test_utf8_bom_is_ignored(ltm: Ltm) -> None:
    assert ltm.errors({"t.json": codecs.BOM_UTF8 + GOOD}) == []


@pytest.mark.parametrize("codec", ["utf-16", "utf-16-le", "utf-16-be", "utf-32"])
def test_utf16_and_utf32_are_refused(ltm: Ltm, codec: str) -> None:
    data = GOOD.decode().encode(codec)
    assert one_error(ltm, data) == (
        "ltm/t.json",
        "",
        "",
        "is UTF-16 or UTF-32 encoded; LTM files must be UTF-8 (save the file as UTF-8)",
    )


def test_bad_bytes_are_reported_with_their_byte_offset(ltm: Ltm) -> None:
    data = b'[{"name": "t_r\xffoot"}]'
    assert one_error(ltm, data) == (
        "ltm/t.json",
        "",
        "",
        "invalid UTF-8 at byte offset 14 (byte 0xff, invalid start byte)",
    )


def test_byte_offset_counts_the_bom(ltm: Ltm) -> None:
    data = codecs.BOM_UTF8 + b'["\xc3"]'
    assert one_error(ltm, data)[3] == "invalid UTF-8 at byte offset 5 (byte 0xc3, invalid continuation byte)"


def test_utf8_encoded_surrogates_are_bad_bytes(ltm: Ltm) -> None:
    assert one_error(ltm, b'["\xed\xa0\x80"]')[3].startswith("invalid UTF-8 at byte offset 2 (byte 0xed")


# -- what RFC 8259 refuses and Python's json accepts -----------------------------------------------


@pytest.mark.parametrize(
    ("token", "column"),
    [("NaN", 13), ("Infinity", 13), ("-Infinity", 13)],
)
def test_nan_and_infinity_are_refused_at_their_position(ltm: Ltm, token: str, column: int) -> None:
    data = f'[\n  {{"x": "NaN", "a": {token}}}]'.encode()
    assert one_error(ltm, data) == (
        "ltm/t.json",
        "",
        f"line 2, column {column + 8}",
        f"{token} is not allowed (JSON has no NaN or Infinity)",
    )


def test_numbers_beyond_float_range_are_refused(ltm: Ltm) -> None:
    assert one_error(ltm, b'[{"a": 1e999}]') == (
        "ltm/t.json",
        "",
        "line 1, column 8",
        "the number 1e999 is too large",
    )


def test_integers_beyond_pythons_digit_limit(ltm: Ltm) -> None:
    data = b'[{"a": ' + b"9" * 5000 + b"}]"
    assert one_error(ltm, data) == ("ltm/t.json", "", "", "invalid JSON: a number has too many digits")


def test_duplicate_keys_name_the_key_node_and_path(ltm: Ltm) -> None:
    data = b'[{"name": "t_root", "type": "sequence", "children": ["A(x)"], "type": "fallback"}]'
    assert one_error(ltm, data) == ("ltm/t.json", "t_root", "", "duplicate key 'type'")


def test_nested_duplicate_keys(ltm: Ltm) -> None:
    data = (
        b'[{"name": "t_root", "type": "sequence", "children": ["A(x)"]},'
        b' {"name": "d", "type": "decorator", "children": ["A(x)"],'
        b' "decorator": {"kind": "retry", "kind": "x"}}]'
    )
    assert one_error(ltm, data) == ("ltm/t.json", "d", "decorator", "duplicate key 'kind'")


def test_duplicate_keys_in_a_nameless_single_object(ltm: Ltm) -> None:
    assert one_error(ltm, b'{"a": 1, "a": 2}') == ("ltm/t.json", "#0", "", "duplicate key 'a'")


@pytest.mark.parametrize(
    ("data", "path", "message"),
    [
        (
            b'[{"a": 1,}]',
            "line 1, column 10",
            "invalid JSON: Expecting property name enclosed in double quotes "
            "(JSON allows no comma before a closing bracket)",
        ),
        (
            b"[1, 2,]",
            "line 1, column 7",
            "invalid JSON: Expecting value (JSON allows no comma before a closing bracket)",
        ),
        (b"[\n  // note\n  {}]", "line 2, column 3", "invalid JSON: Expecting value (JSON has no comments)"),
        (
            b"[{'a': 1}]",
            "line 1, column 3",
            "invalid JSON: Expecting property name enclosed in double quotes "
            "(JSON strings use double quotes)",
        ),
        (
            b'[{"a": "tab\there"}]',
            "line 1, column 12",
            "invalid JSON: Invalid control character in a string (write it escaped, e.g. \\n or \\u0000)",
        ),
        (b'[{"a" 1}]', "line 1, column 7", "invalid JSON: Expecting ':' delimiter"),
    ],
)
def test_syntax_errors_have_line_and_column(ltm: Ltm, data: bytes, path: str, message: str) -> None:
    assert one_error(ltm, data) == ("ltm/t.json", "", path, message)


@pytest.mark.parametrize("data", [b"", b"  \n\t"])
def test_empty_file(ltm: Ltm, data: bytes) -> None:
    assert one_error(ltm, data) == (
        "ltm/t.json",
        "",
        "",
        "is empty: an LTM file holds one node object or an array of node objects",
    )


@pytest.mark.parametrize("depth", [5_000, 200_000])
def test_deep_nesting_is_an_ltm_problem_not_a_crash(ltm: Ltm, depth: int) -> None:
    row = one_error(ltm, b"[" * depth + b"]" * depth)
    assert (
        row[3]
        == "invalid JSON: nested more than 100 levels deep (arrays and objects in one another): not read"
    )


def test_deep_but_parseable_nesting_inside_a_node(ltm: Ltm) -> None:
    deep = "[" * 500 + "]" * 500  # Python reads it; the checks that walk it would exhaust its recursion
    data = f'[{{"name": "t_root", "type": "sequence", "children": ["A(x)"], "description": {deep}}}]'
    said = "nested more than 100 levels deep (arrays and objects in one another): not read"
    assert ltm.errors({"t.json": data.encode()}) == [("ltm/t.json", "", "[0]", said)]
    shallow = "[" * 90 + "]" * 90
    data = f'[{{"name": "t_root", "type": "sequence", "children": ["A(x)"], "description": {shallow}}}]'
    assert ltm.errors({"t.json": data.encode()}) == [
        ("ltm/t.json", "t_root", "description", "description must be a string, not a list")
    ]


def test_parse_document_never_raises_on_odd_bytes() -> None:
    for data in (b"\x00", b"\xff\xfe", b"\xfe\xff\x00[", b"[\x00]", b'"\\ud800"', b"\xef\xbb\xbf"):
        parsed = parse_document("x.json", data)
        assert parsed.ok == (data == b'"\\ud800"')


# -- the paper's Listing 1 -------------------------------------------------------------------------


def test_listing_fixture_is_the_papers_listing(ltm: Ltm) -> None:
    if not ltm.paper.is_file():
        pytest.skip("the paper's source is not beside this checkout")
    tex = ltm.paper.read_text(encoding="utf-8")
    start = tex.index("label=lst:jsonschema")
    body = tex[tex.index("\n", start) + 1 : tex.index("\\end{lstlisting}", start)]
    assert LISTING.read_text(encoding="utf-8") == body


def test_listing_1_as_printed_is_rejected_with_the_wrap_hint(ltm: Ltm) -> None:
    row = one_error(ltm, LISTING.read_bytes())
    assert row[:3] == ("ltm/t.json", "", "line 6, column 2")
    assert row[3] == LISTING_HINT + "; once wrapped, line 22, column 1 still fails: Expecting ',' delimiter"
    assert "wrap the node objects in [ ]" in row[3]


def test_listing_1_as_printed_in_a_folder(ltm: Ltm, tmp_path: Path) -> None:
    folder = ltm.write(tmp_path / "ltm", {"rbt.json": LISTING.read_bytes()})
    report = check_ltm(folder)
    assert [p.path for p in report.errors] == ["line 6, column 2"]
    assert report.errors[0].file == str(folder) + "/rbt.json"
    assert report.warnings == []  # no follow-on problems (e.g. "no root")


def corrected_listing() -> str:
    text = LISTING.read_text(encoding="utf-8")
    # The two corrections: wrap the objects in [ ], and add the comma missing after parallel_1.
    text = text.replace('  "params": [""]\n}\n{', '  "params": [""]\n},\n{')
    return "[\n" + text + "]\n"


def test_listing_1_corrected_is_accepted_and_is_the_shipped_rbt(ltm: Ltm) -> None:
    fixed = corrected_listing()
    report = ltm.report({"rbt.json": fixed.encode()})
    assert report.errors == [] and report.warnings == []
    assert report.tasks == ["rbt_root"] and report.nodes == 4

    shipped = json.loads((ltm.shipped / "rbt.json").read_text(encoding="utf-8"))
    for node in shipped:
        node.pop("description", None)  # the shipped copy only adds descriptions
    assert json.loads(fixed) == shipped


def test_listing_1_corrected_reads_as_the_generic_rbt_figure(ltm: Ltm) -> None:
    report = ltm.report({"rbt.json": corrected_listing().encode()})
    assert report.index is not None
    n = report.index.nodes
    # rbt_root = Fallback(goal reached, sequence_1)
    assert (n["rbt_root"].type, n["rbt_root"].children) == ("fallback", (NodeRef("sequence_1"),))
    assert n["rbt_root"].post == (("goal reached",),) and n["rbt_root"].pre == ((),)
    # sequence_1 = Sequence(Fallback(blackboard initialized, initialize blackboard), parallel_1)
    assert n["sequence_1"].type == "sequence"
    assert n["sequence_1"].children == (ActionRef("initialize blackboard"), NodeRef("parallel_1"))
    assert n["sequence_1"].post == (("blackboard initialized",), ())
    # parallel_1 = Parallel(handle priority, fallback_1), no params
    assert n["parallel_1"].type == "parallel"
    assert n["parallel_1"].children == (ActionRef("handle priority"), NodeRef("fallback_1"))
    assert n["parallel_1"].pre == ((), ()) and n["parallel_1"].post == ((), ())
    # fallback_1 = Fallback(Sequence(priority changed, load subtree), execute subtree)
    assert n["fallback_1"].type == "fallback"
    assert n["fallback_1"].children == (ActionRef("load subtree"), ActionRef("execute subtree"))
    assert n["fallback_1"].pre == (("priority changed",), ())


def test_run_of_objects_without_commas_also_gets_the_hint(ltm: Ltm) -> None:
    row = one_error(ltm, b'{"a": 1}\n{"b": 2}')
    assert row[2] == "line 2, column 1"
    assert row[3] == LISTING_HINT + "; once wrapped, line 2, column 1 still fails: Expecting ',' delimiter"


def test_an_array_followed_by_more_is_plain_extra_data(ltm: Ltm) -> None:
    assert one_error(ltm, b"[] []") == ("ltm/t.json", "", "line 1, column 4", "invalid JSON: Extra data")
