"""`rbt validate PATH [--format text|json]`: check an LTM (or a scenario file) and report every problem."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any, Protocol

import typer

from rbt_cli.commands._common import (
    PluginOption,
    TextFormat,
    echo_json,
    guarded,
    json_stdout,
    registry_with,
    say,
)
from rbt_cli.data import scenario_path
from rbt_cli.errors import LtmError, Problem, UsageError
from rbt_cli.ltm.jsontext import parse_document
from rbt_cli.ltm.loader import check_ltms
from rbt_cli.ltm.source import display_folder, read_regular_file
from rbt_cli.text import escape


class Report(Protocol):
    """What validate renders: an LTM report, or a scenario report of the same shape."""

    @property
    def errors(self) -> list[Problem]: ...

    @property
    def warnings(self) -> list[Problem]: ...

    @property
    def files(self) -> int | None: ...

    @property
    def nodes(self) -> int | None: ...

    @property
    def tasks(self) -> list[str]: ...


#: The one-line summary names at most this many tasks (--format json lists them all).
MAX_TASKS_SHOWN = 8


def _looks_like_ltm_file(path: Path) -> bool:
    """A node object, or an array of them: someone passed one LTM file instead of its folder."""
    doc = read_regular_file(path, str(path))
    if doc.data is None:
        return False
    parsed = parse_document(doc.name, doc.data)
    value: Any = parsed.value
    items = value if isinstance(value, list) else [value]
    return bool(items) and all(isinstance(v, dict) and "children" in v and "type" in v for v in items)


def _scenario_folder(paths: list[Path]) -> list[Path]:
    """The scenario files of a single folder argument that holds scenarios and no LTM file; else []."""
    if len(paths) != 1 or not paths[0].is_dir():
        return []
    files = sorted(f for f in paths[0].glob("*.json") if f.is_file() and not f.is_symlink())
    if not files or any(_looks_like_ltm_file(f) for f in files):
        return []
    scenarios = [f for f in files if _looks_like_scenario_file(f)]
    return scenarios if len(scenarios) == len(files) else []


def _looks_like_scenario_file(path: Path) -> bool:
    doc = read_regular_file(path, str(path))
    if doc.data is None:
        return False
    value: Any = parse_document(doc.name, doc.data).value
    return isinstance(value, dict) and "subtasks" in value and "world" in value


def _check(paths: list[Path], plugins: tuple[str, ...] = (), mode: str | None = None) -> tuple[Report, str]:
    """Check ``paths`` and say how to show them: a scenario for one ``.json`` file, else LTMs composed."""
    scenarios = [p for p in paths if p.suffix == ".json" and p.is_file() and not _looks_like_ltm_file(p)]
    if scenarios and len(paths) > 1:
        raise UsageError("give one scenario file, or one or more LTMs (composed in order), not both")
    path = paths[0]
    if len(paths) == 1 and path.suffix == ".json" and path.is_file():
        if _looks_like_ltm_file(path):
            folder = display_folder(path.parent)
            raise LtmError(
                Problem(str(path), message="is an LTM file; an LTM is a whole folder of them"),
                hint=f"validate the folder: rbt validate {folder}",
            )
        from rbt_cli.scenario import check_scenario

        registry = registry_with(plugins)
        report: Report = check_scenario(path, registry, kind=registry.world_kind(mode or "sim").name)
        return report, str(path)
    ltm = check_ltms(paths)
    return ltm, ltm.source or " + ".join(str(p) for p in paths)


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def _summary(report: Report, shown: str) -> str:
    files, nodes, tasks = report.files, report.nodes, list(report.tasks)
    head = escape(shown)
    if report.errors:
        counts = _plural(len(report.errors), "error")
        if report.warnings:
            counts += ", " + _plural(len(report.warnings), "warning")
        where = f" in {_plural(files, 'file')}" if files else ""
        return f"{head}: {counts}{where}"
    parts = []
    if files is not None:
        parts.append(_plural(files, "file"))
    if nodes is not None:
        parts.append(_plural(nodes, "node"))
    if tasks or files is not None:
        shown = ", ".join(escape(t) for t in tasks[:MAX_TASKS_SHOWN])
        more = f", and {len(tasks) - MAX_TASKS_SHOWN} more" if len(tasks) > MAX_TASKS_SHOWN else ""
        names = f" ({shown}{more})" if tasks else ""
        parts.append(_plural(len(tasks), "task") + names)
    state = "valid" if not report.warnings else f"valid, {_plural(len(report.warnings), 'warning')}"
    return f"{head}: {state}" + (" — " + ", ".join(parts) if parts else "")


def _printable(text: str) -> str:
    """Keep output writable on any terminal encoding (names may hold any character)."""
    encoding = getattr(sys.stdout, "encoding", None) or "utf-8"
    return text.encode(encoding, "backslashreplace").decode(encoding)


def _document(report: Report) -> dict[str, Any]:
    """The ``--format json`` document of one report."""
    return {
        "format_version": 1,
        "valid": not report.errors,
        "files": report.files or 0,
        "nodes": report.nodes or 0,
        "tasks": list(report.tasks),
        "errors": [p.as_dict() for p in report.errors],
        "warnings": [p.as_dict() for p in report.warnings],
    }


def _print_text(report: Report, shown: str) -> None:
    """One line per error and warning, then the summary line."""
    for problem in report.errors:
        say(_printable(problem.render()))
    for problem in report.warnings:
        say(_printable(f"warning: {problem.render()}"))
    say(_printable(_summary(report, shown)))
    hint = getattr(report, "hint", None) if report.errors else None  # a scenario's: a plugin may be missing
    if hint:
        say(_printable(f"hint: {hint}"))


def register(app: typer.Typer) -> None:
    @app.command("validate")
    @guarded
    @json_stdout
    def validate(
        paths: Annotated[
            list[Path],
            typer.Argument(
                help="An LTM (a folder of *.json files, a .sqlite file, or rbt:shipped), several LTMs "
                "composed in order, one scenario .json file (or a shipped one's name), or a folder of "
                "scenario files.",
                metavar="PATH...",
                show_default=False,
            ),
        ],
        output: Annotated[
            TextFormat,
            typer.Option("--format", "-f", help="text: one line per problem; json: one document."),
        ] = TextFormat.text,
        plugin: PluginOption = [],  # noqa: B006 -- typer reads the default; it is never mutated
        mode: Annotated[
            str,
            typer.Option(
                "--mode",
                "-m",
                metavar="WORLD",
                help="For a scenario: the world to check it for (sim, instant, or a plugin's).",
            ),
        ] = "sim",
    ) -> None:
        """Check LTMs (or a scenario file) and report every problem, one line each.

        An LTM is a folder of JSON files, each holding one node object or an array of them:

            [{"name": "sort_box_root", "type": "fallback",
              "children": ["sort_box_sequence"], "params": ["G_11", "{box} placed"]}]

        Each line names the file, the node and the JSON path, e.g.

            ltm/tree.json: node 'fallback_1': children[1]: 'ghost' is not defined

        Examples:

            rbt validate ltm/

            rbt validate ltm/ --format json

            rbt validate scenarios/case1.json

            rbt validate scenarios/          # every scenario file of a folder

            rbt validate bins                # a shipped scenario by name (rbt scenarios)

            rbt validate rbt:shipped my_task/ltm    # an LTM that builds on rbt's own

        Exit status: 0 valid (warnings allowed), 1 invalid, 2 bad usage.
        """
        paths = [scenario_path(p) for p in paths]  # a shipped scenario by name: rbt validate case2
        folder = _scenario_folder(paths)
        if folder:  # rbt validate scenarios/: each scenario file, not the files as LTM nodes
            reports = [(_check([f], tuple(plugin), mode), f) for f in folder]
            if output is TextFormat.json:
                docs = [{"path": str(f), **_document(r)} for (r, _), f in reports]
                echo_json(json.dumps({"format_version": 1, "scenarios": docs}, indent=2))
            else:
                for (report, shown), _ in reports:
                    _print_text(report, shown)
            if any(r.errors for (r, _), _ in reports):
                raise typer.Exit(1)
            return
        report, shown = _check(paths, tuple(plugin), mode)
        if output is TextFormat.json:
            # ensure_ascii: a name may hold a lone surrogate, which no encoding can write raw
            echo_json(json.dumps(_document(report), indent=2))
        else:
            _print_text(report, shown)
        if report.errors:
            raise typer.Exit(1)
