"""LTM file text in the shipped files' layout."""

from __future__ import annotations

import json
from typing import Any


def format_ltm_file(nodes: list[dict[str, Any]]) -> str:
    """LTM file text for ``nodes``, formatted like the shipped files: an array of nodes, one field a
    line, lists on one line, non-ASCII characters written as they are, a final newline.

    Write it as UTF-8 (``.encode("utf-8")``); that is what the loader reads.
    """
    items = []
    for node in nodes:
        fields = ",\n".join(
            f"    {json.dumps(k)}: {json.dumps(v, ensure_ascii=False)}" for k, v in node.items()
        )
        items.append("  {\n" + fields + "\n  }")
    return "[\n" + ",\n".join(items) + "\n]\n"
