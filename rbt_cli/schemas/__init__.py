"""The shipped JSON Schemas (``*.schema.json`` beside this file), each parsed once per process: every
reader (the scenario layer, the tabletop's bounds, ``rbt schema``) shares the one parse, so the numbers
they take from a schema are the same objects. Callers copy before they change a schema."""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any


@cache
def load(name: str) -> dict[str, Any]:
    """The schema ``name`` (``"scenario.schema.json"``), parsed."""
    data: dict[str, Any] = json.loads(resources.files(__name__).joinpath(name).read_text(encoding="utf-8"))
    return data
