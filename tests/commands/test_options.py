"""The command line's shared option definitions: one ``--plugin``, one text/json ``--format``."""

from __future__ import annotations

from typing import Any

from rbt_cli.cli import command
from rbt_cli.commands._common import TextFormat


def _commands(group: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, sub in getattr(group, "commands", {}).items():
        out.update(_commands(sub, f"{prefix}{name} ") if hasattr(sub, "commands") else {prefix + name: sub})
    return out


def test_every_plugin_option_is_the_one_definition() -> None:
    options = {
        name: p
        for name, cmd in _commands(command()).items()
        for p in cmd.params
        if "--plugin" in getattr(p, "opts", ())
    }
    assert sorted(options) == ["plugins", "run", "schema", "show", "sweep", "validate"]
    said = {(tuple(p.opts), p.metavar, p.help, p.multiple) for p in options.values()}
    assert len(said) == 1, said


def test_text_or_json_is_one_choice() -> None:
    formats = {
        name: tuple(getattr(c, "value", c) for c in p.type_descriptor.choices)
        for name, cmd in _commands(command()).items()
        for p in cmd.params
        if "--format" in getattr(p, "opts", ()) and p.type_descriptor.is_choice
    }
    assert {n for n, c in formats.items() if c == ("text", "json")} == {"plugins", "run", "sweep", "validate"}
    enums = {
        p.type_descriptor.annotation
        for name, cmd in _commands(command()).items()
        for p in cmd.params
        if "--format" in getattr(p, "opts", ()) and formats.get(name) == ("text", "json")
    }
    assert enums == {TextFormat}
