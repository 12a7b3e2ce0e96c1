"""``rbt show TASK``: print the tree an LTM task instantiates (Algorithm 1) and its node count, or export it
as BehaviorTree.CPP v4 XML, or draw it (DOT, SVG, PNG), optionally coloured by one tick of a trace."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from rbt_cli.commands._common import (
    PluginOption,
    echo_json,
    err_console,
    guarded,
    refuse_overwrite,
    registry_with,
    stdout_is_tty,
)
from rbt_cli.data import default_ltm
from rbt_cli.errors import Problem, RbtError, UsageError
from rbt_cli.files import write_atomic
from rbt_cli.markup import plain

if TYPE_CHECKING:
    from rbt_cli.ltm.model import LtmIndex
    from rbt_cli.tree.instantiate import Instantiator, Plan
    from rbt_cli.tree.registry import Registry


class ShowFormat(str, Enum):
    unicode = "unicode"
    json = "json"
    btcpp = "btcpp"
    dot = "dot"
    svg = "svg"
    png = "png"


def register(app: typer.Typer) -> None:
    app.command("show")(show)


def parse_bindings(pairs: list[str]) -> dict[str, str]:
    """``["box=b_box", "x=1"]`` -> ``{"box": "b_box", "x": "1"}``; a malformed pair is a usage error."""
    out: dict[str, str] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip() or not value:
            raise UsageError(f"--bind expects key=value, got '{pair}'")
        out[key.strip()] = value
    return out


def plan_json(node: Any) -> dict[str, Any]:
    out: dict[str, Any] = {"name": node.name, "type": node.kind}
    if node.children:
        out["children"] = [plan_json(c) for c in node.children]
    return out


@guarded
def show(
    task: str | None = typer.Argument(
        None,
        help="Task to instantiate: a root of the LTM, e.g. rbt_root. With --trace FILE --tick N and no "
        "TASK, the tree is drawn from the trace alone (its header holds the trees).",
        show_default=False,
    ),
    ltm: list[Path] = typer.Option(
        [],
        "--ltm",
        metavar="LTM",
        help="LTM folder or .sqlite file, or rbt:shipped (default: ./ltm, else the packaged one). "
        "Repeatable: each adds its nodes to those before it.",
    ),
    bind: list[str] = typer.Option(
        [], "--bind", "-b", help="Bind a template placeholder: key=value. Repeatable."
    ),
    fmt: ShowFormat = typer.Option(
        ShowFormat.unicode,
        "--format",
        "-f",
        help="unicode tree, json, btcpp (BehaviorTree.CPP v4 XML), dot (graphviz text), svg or png "
        "(svg/png need graphviz's dot program).",
    ),
    output: Path | None = typer.Option(None, "--output", "-o", help="Write to FILE instead of stdout."),
    trace: Path | None = typer.Option(
        None,
        "--trace",
        help="dot/svg/png: colour the tree by a tick of this JSON Lines trace (rbt run --trace).",
    ),
    tick: int | None = typer.Option(None, "--tick", min=1, help="The tick of --trace to draw."),
    scenario: Path | None = typer.Option(
        None,
        "--scenario",
        help="With --trace: the scenario the trace ran, to draw the loaded subtask's tree.",
    ),
    plugin: PluginOption = [],  # noqa: B006 -- typer reads the default; it is never mutated
    mode: str | None = typer.Option(
        None,
        "--mode",
        "-m",
        metavar="WORLD",
        help="With -f btcpp: the world whose skills and sensed conditions become node types "
        "(sim, instant, or a plugin's; default sim).",
    ),
) -> None:
    """Print the instantiated tree of TASK and its node count, export it, or draw it.

    Placeholders you do not bind are printed as they are ({box}).

    With -f btcpp, each leaf whose label fits a pattern of the built-ins, the world (--mode) or a
    plugin is a node of the pattern's type, its placeholders as ports: <Pick obj="b_box"/>.

    Examples:

      rbt show rbt_root                           # the generic RBT: 13 nodes

      rbt show sort_box_root --bind box=b_box     # the sort-box subtree: 7 nodes

      rbt show sort_box_root -b box=b_box -f btcpp -o sort_b_box.xml   # for BehaviorTree.CPP / Groot2

      rbt show rbt_root -f png -o rbt.png         # a picture (needs graphviz: apt-get install graphviz)

      rbt run scenarios/case1.json -m instant --trace out/case1.jsonl --trace-statuses

      rbt show rbt_root -f png --trace out/case1.jsonl --tick 4 --scenario scenarios/case1.json -o tick4.png

      rbt show --trace out/case1.jsonl --tick 4 -f dot    # from the trace alone: its header holds the trees
    """
    from rbt_cli.ltm.loader import load_ltms
    from rbt_cli.tree.instantiate import Instantiator

    bindings = parse_bindings(bind)
    # loaded before any output (a plugin's code is an input too), and only when needed: show stays fast
    registry = registry_with(plugin) if (plugin and output) or fmt is ShowFormat.btcpp else None
    refuse_overwrite(
        "--output", output, [*ltm, default_ltm() if not ltm else None, trace, scenario], registry
    )
    if (trace is None) != (tick is None):
        raise UsageError("--trace and --tick go together: give both, e.g. --trace out/run.jsonl --tick 4")
    if trace is not None and fmt not in (ShowFormat.dot, ShowFormat.svg, ShowFormat.png):
        raise UsageError(f"--trace colours a picture: use it with --format dot, svg or png, not {fmt.value}")
    if scenario is not None and trace is None:
        raise UsageError("--scenario is for drawing a trace: give --trace FILE --tick N too")
    if task is None:
        if trace is None or tick is None:
            raise UsageError("give TASK (e.g. rbt_root), or --trace FILE --tick N to draw a trace alone")
        _trace_alone(trace, tick, fmt, output)
        return
    if mode is not None and fmt is not ShowFormat.btcpp:
        raise UsageError(
            "--mode picks the world of the BehaviorTree.CPP node types: use it with --format btcpp, "
            f"not {fmt.value}"
        )
    ltms = tuple(ltm) or (default_ltm(),)
    index = load_ltms(ltms)
    inst = Instantiator(index, partial=True)
    plan = inst.compile(task, bindings)
    shown = _Shown(
        task, index, inst, plan, bindings, fmt, trace, tick, scenario, ltms, plugin, mode, registry
    )
    data = EXPORTERS[fmt](shown)
    if fmt is ShowFormat.json and output is None:  # a document: to the command's real stdout
        echo_json(str(data).rstrip("\n"))
    else:
        _emit(data, output)


@dataclass(frozen=True)
class _Shown:
    """What ``rbt show TASK`` exports: the compiled plan and what the command line said of it."""

    task: str
    index: LtmIndex
    inst: Instantiator
    plan: Plan
    bindings: dict[str, str]
    fmt: ShowFormat
    trace: Path | None
    tick: int | None
    scenario: Path | None
    ltms: tuple[Path, ...]
    plugins: list[str]
    mode: str | None
    registry: Registry | None


def _as_unicode(s: _Shown) -> str:
    import py_trees

    text = py_trees.display.unicode_tree(s.plan.build()).rstrip()
    unbound = [p for p in s.inst.parameters(s.task) if p not in s.bindings]
    note = f" (unbound: {', '.join('{' + p + '}' for p in unbound)})" if unbound else ""
    return f"{text}\n{s.plan.nodes} nodes{note}\n"


def _as_json(s: _Shown) -> str:
    doc = {"format_version": 1, "task": s.task, "bindings": s.bindings, "nodes": s.plan.nodes,
           "tree": plan_json(s.plan.root)}  # fmt: skip
    return json.dumps(doc, indent=2, ensure_ascii=False) + "\n"


def _as_btcpp(s: _Shown) -> str:
    from rbt_cli.interop.btcpp import export_btcpp

    command = " ".join(
        [
            "rbt show",
            s.task,
            *(f"-b {k}={v}" for k, v in s.bindings.items()),
            *(f"--plugin {m}" for m in s.plugins),
            *([f"-m {s.mode}"] if s.mode else []),
        ]
    )
    leaves = _leaf_patterns(s.registry or registry_with(s.plugins), s.mode)
    return export_btcpp(s.plan, command=command, patterns=leaves).text


def _as_picture(s: _Shown) -> str | bytes:
    """dot text, or an svg or png drawn from it (graphviz), coloured by a tick of ``--trace``."""
    from rbt_cli.interop.dot import Colouring, render, to_dot

    root, colouring, title = s.plan.root, Colouring(), f"{s.task}: {s.plan.nodes} nodes"
    if s.trace is not None and s.tick is not None:
        from rbt_cli.interop.statuses import tick_view
        from rbt_cli.runtime.trace import read_tick

        record = read_tick(s.trace, s.tick)
        plans = _subtask_plans(s.scenario, s.ltms, s.plugins) if s.scenario is not None else None
        view = tick_view(s.index, s.task, record, bindings=s.bindings, subtask_plans=plans)
        for w in view.warnings:
            err_console.print(f"[yellow]warning:[/] {plain(w)}", markup=True, highlight=False)
        root, colouring, title = view.root, view.colouring, view.title
    text = to_dot(root, colouring, title=title)
    if s.fmt is ShowFormat.dot:
        return text
    return render(text, "svg" if s.fmt is ShowFormat.svg else "png", source=s.task)


#: the one table of ``rbt show``'s output formats: each exporter gives the data, :func:`_emit` writes it
EXPORTERS: dict[ShowFormat, Callable[[_Shown], str | bytes]] = {
    ShowFormat.unicode: _as_unicode,
    ShowFormat.json: _as_json,
    ShowFormat.btcpp: _as_btcpp,
    ShowFormat.dot: _as_picture,
    ShowFormat.svg: _as_picture,
    ShowFormat.png: _as_picture,
}


def _leaf_patterns(registry: Registry, mode: str | None) -> list[tuple[str, str]]:
    """The ``(kind, pattern)`` of every action and condition the registry and the world ``mode`` serve."""
    from rbt_cli.tree.registry import patterns

    world = registry.world_kind(mode or "sim").name
    return [(p.kind, p.pattern) for p in patterns(registry, world) if p.kind in ("action", "condition")]


def _trace_alone(trace: Path, tick: int, fmt: ShowFormat, output: Path | None) -> None:
    """Draw tick ``tick`` of a format-2 trace from the trees its header holds (no LTM, no scenario)."""
    from rbt_cli.interop.dot import render, to_dot
    from rbt_cli.interop.statuses import plans_from_header, tick_view
    from rbt_cli.runtime.trace import read_header, read_tick

    record = read_tick(trace, tick)  # every line up to the tick checked: a bad trace is exit 1, not usage
    header = read_header(trace)
    if header is None:
        raise UsageError(f"{trace} has no header with its tree (a format-1 trace): give TASK and its --ltm")
    static, plans = plans_from_header(header)
    view = tick_view(None, str(header["task"]), record, subtask_plans=plans, static_root=static)
    for w in view.warnings:
        err_console.print(f"[yellow]warning:[/] {plain(w)}", markup=True, highlight=False)
    text = to_dot(view.root, view.colouring, title=view.title)
    if fmt is ShowFormat.dot:
        _emit(text, output)
        return
    _emit(render(text, "svg" if fmt is ShowFormat.svg else "png", source=str(trace)), output)


def _emit(data: str | bytes, output: Path | None) -> None:
    """Write ``data`` to ``output``, or to stdout (binary data only when stdout is not a terminal)."""
    if output is not None:
        try:
            write_atomic(output, data if isinstance(data, bytes) else data.encode("utf-8"))
        except OSError as e:
            raise RbtError(Problem(str(output), message=f"cannot be written: {e.strerror}")) from None
        return
    if isinstance(data, str):
        typer.echo(data, nl=False)
        return
    if stdout_is_tty():
        raise UsageError("a PNG is binary: write it to a file with --output FILE (or redirect stdout)")
    sys.stdout.buffer.write(data)
    sys.stdout.buffer.flush()


def _subtask_plans(scenario: Path, ltms: tuple[Path, ...], plugins: list[str]) -> dict[str, Any]:
    """The plan of every subtask of ``scenario``, built the way ``rbt run`` builds them."""
    from rbt_cli.scenario import check_scenario

    compiled = check_scenario(scenario, registry_with(plugins), ltm_override=ltms).require()
    return {st.name: st.plan for st in compiled.rbt.subtasks}
