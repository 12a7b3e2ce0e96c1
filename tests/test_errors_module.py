"""``rbt_cli.errors`` holds the error family and nothing else: the text helpers problems render with
are ``rbt_cli.text``'s (one home each), and the family's wording of a fault and its ``collect``."""

from __future__ import annotations

import inspect

from rbt_cli import errors, text


def test_errors_defines_only_the_error_family() -> None:
    own = {n: v for n, v in vars(errors).items() if getattr(v, "__module__", None) == errors.__name__}
    functions = sorted(n for n, v in own.items() if inspect.isfunction(v))
    assert functions == ["_natural", "collect", "plugin_failed"]
    classes = [v for v in own.values() if inspect.isclass(v)]
    assert all(c is errors.Problem or issubclass(c, BaseException) for c in classes)
    assert {"escape", "shorten", "short_value", "escape_quoted"} <= set(vars(text))
