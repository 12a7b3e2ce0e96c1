"""One pipeline: an ``rbt run`` reads, checks and compiles its scenario once (every subtask's plan and
the task compiled once, each plan's leaves resolved once, the world's configuration checked once),
and the run, the live view and the trace take that one compiled scenario."""

from __future__ import annotations

import dataclasses
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.scenario import document
from rbt_cli.tabletop.checks import TabletopChecks
from rbt_cli.tree.instantiate import Instantiator
from rbt_cli.tree.registry import Registry

ROOT = Path(__file__).resolve().parents[2]


@dataclasses.dataclass
class Spy:
    compiled: Counter[tuple[str, tuple[tuple[str, str], ...]]] = dataclasses.field(default_factory=Counter)
    resolved: Counter[str] = dataclasses.field(default_factory=Counter)
    checks: Counter[str] = dataclasses.field(default_factory=Counter)


@pytest.fixture
def spy(monkeypatch: pytest.MonkeyPatch) -> Iterator[Spy]:
    """Counts the compiles (the task with its bindings), the leaf resolutions of a plan, and each check
    of the world's configuration: the schema, the tabletop's reading of the world, the kind's check."""
    seen = Spy()
    compile_, resolve, world_kind = Instantiator.compile, Instantiator.resolve, Registry.world_kind
    schema, parse_world = document.schema_problems, TabletopChecks.parse_world

    def compile_spy(self: Instantiator, task: str, bindings: Any = None) -> Any:
        seen.compiled[task, tuple(sorted((bindings or {}).items()))] += 1
        return compile_(self, task, bindings)

    def resolve_spy(self: Instantiator, plan: Any) -> Any:
        seen.resolved[f"{plan.task} {plan.bindings}"] += 1
        return resolve(self, plan)

    def counted(name: str, function: Any) -> Any:
        def call(*args: Any, **kwargs: Any) -> Any:
            seen.checks[name] += 1
            return function(*args, **kwargs)

        return call

    def world_kind_spy(self: Registry, name: str) -> Any:
        kind = world_kind(self, name)
        return dataclasses.replace(kind, check=counted("kind.check", kind.check))

    monkeypatch.setattr(Instantiator, "compile", compile_spy)
    monkeypatch.setattr(Instantiator, "resolve", resolve_spy)
    monkeypatch.setattr(Registry, "world_kind", world_kind_spy)
    monkeypatch.setattr(document, "schema_problems", counted("schema", schema))
    monkeypatch.setattr(TabletopChecks, "parse_world", staticmethod(counted("parse_world", parse_world)))
    yield seen


@pytest.mark.parametrize("live", [False, True], ids=["run", "live"])
def test_a_run_compiles_its_scenario_once(spy: Spy, live: bool, tmp_path: Path) -> None:
    trace = tmp_path / "run.jsonl"
    args = ["run", str(ROOT / "scenarios/case2.json"), "--mode", "instant", "--trace", str(trace)]
    result = CliRunner().invoke(app, [*args, "--live", "--speed", "0"] if live else args)
    assert result.exit_code == 0, result.output
    sorts = [("sort_box_root", (("box", b),)) for b in ("b_box", "g_box", "r_box")]
    assert spy.compiled == Counter({("rbt_root", ()): 1, **dict.fromkeys(sorts, 1)})
    assert sorted(spy.resolved.values()) == [1, 1, 1]  # each subtask's plan, resolved once
    assert spy.checks == Counter({"schema": 1, "parse_world": 1, "kind.check": 1})


def test_validate_and_show_compile_once(spy: Spy, tmp_path: Path) -> None:
    scenario, trace = str(ROOT / "scenarios/case2.json"), tmp_path / "run.jsonl"
    result = CliRunner().invoke(app, ["validate", scenario, "--mode", "instant"])
    assert result.exit_code == 0, result.output
    assert set(spy.compiled.values()) == {1} and len(spy.compiled) == 4
    assert spy.checks == Counter({"schema": 1, "parse_world": 1, "kind.check": 1})
    result = CliRunner().invoke(app, ["run", scenario, "--mode", "instant", "--trace", str(trace)])
    assert result.exit_code == 0, result.output
    spy.compiled.clear()
    args = ["show", "rbt_root", "--trace", str(trace), "--tick", "3", "--scenario", scenario, "-f", "dot"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    subtasks = {k: n for k, n in spy.compiled.items() if k[0] == "sort_box_root"}
    assert len(subtasks) == 3 and set(subtasks.values()) == {1}  # (the task: drawn, and the scenario's)


def test_a_compiled_tree_runs_once(load_shipped: Any) -> None:
    from rbt_cli.builtin import builtin_registry
    from rbt_cli.runtime import RunOptions, run_compiled
    from rbt_cli.scenario import compile_scenario

    registry = builtin_registry()
    sc, index = load_shipped("case1", kind="instant")
    compiled = compile_scenario(sc, index, registry)
    assert run_compiled(compiled, RunOptions()).goal_reached
    with pytest.raises(RuntimeError, match="ran already"):
        run_compiled(compiled, RunOptions())


@pytest.mark.sim
def test_the_simulator_trusts_what_the_checks_passed(
    monkeypatch: pytest.MonkeyPatch, load_shipped: Any
) -> None:
    """The ``sim`` kind opens a configuration the scenario checks passed without checking it again;
    a PandaWorld built directly (a test's, a tool's) checks its own."""
    from rbt_cli.builtin import builtin_registry
    from rbt_cli.sim import world as sim_world

    calls: list[object] = []
    real = sim_world._check_config

    def check_spy(*args: Any) -> Any:
        calls.append(args)
        return real(*args)

    monkeypatch.setattr(sim_world, "_check_config", check_spy)
    sc, _ = load_shipped("case1", kind="sim")
    builtin_registry().world_kind("sim").open(sc.world).close()
    assert calls == []
    sim_world.PandaWorld(sc.world).close()
    assert len(calls) == 1
