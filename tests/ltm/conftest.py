"""Helpers for the LTM tests: build an LTM from Python values in memory or on disk, read its problems."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from rbt_cli.errors import Problem
from rbt_cli.ltm.loader import LtmReport, build_index

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "ltm"
PAPER = REPO.parent / "shared" / "paper" / "reconfigurable-behavior-trees.tex"

Row = tuple[str, str, str, str]


def _bytes(content: Any) -> bytes:
    return content if isinstance(content, bytes) else json.dumps(content, indent=1).encode("utf-8")


class Ltm:
    """An LTM given as {file name: content}; content is bytes, or a value dumped as JSON."""

    source = "ltm/"

    def report(self, files: dict[str, Any] | list[Any]) -> LtmReport:
        if isinstance(files, list):
            files = {"t.json": files}
        return build_index(self.source, [(self.source + name, _bytes(c)) for name, c in files.items()])

    @staticmethod
    def rows(problems: list[Problem]) -> list[Row]:
        return [(p.file, p.node, p.path, p.message) for p in problems]

    def errors(self, files: dict[str, Any] | list[Any]) -> list[Row]:
        return self.rows(self.report(files).errors)

    def warnings(self, files: dict[str, Any] | list[Any]) -> list[Row]:
        return self.rows(self.report(files).warnings)

    def write(self, folder: Path, files: dict[str, Any]) -> Path:
        folder.mkdir(parents=True, exist_ok=True)
        for name, content in files.items():
            (folder / name).write_bytes(_bytes(content))
        return folder

    @staticmethod
    def node(name: str, children: list[str], type: str = "sequence", **extra: Any) -> dict[str, Any]:
        return {"name": name, "type": type, "children": children, **extra}

    shipped = SHIPPED
    paper = PAPER


@pytest.fixture
def ltm() -> Ltm:
    return Ltm()
