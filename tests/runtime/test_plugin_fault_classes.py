"""Every call into plugin code is guarded, whatever it raises or returns: one test per hook and kind of
fault, through the CLI (in-process). The standard: a plugin fault is said as the plugin's (which
plugin, which hook, which leaf or what it was doing, which tick), the run stops cleanly (summary, exit
1), never a traceback, never "internal error ... a bug in rbt", never exit 0, never rich markup read
from the plugin's text. Build-time faults are located problems (``rbt validate`` too)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
RAIL = ROOT / "tests" / "plugins" / "rail_world.py"
runner = CliRunner()

HEADER = """\
from rbt_cli.plugin import LeanBehaviour, Registry, Status


class Boom(BaseException):
    pass


"""

#: kind of fault -> (the statement, what the fault line says)
RAISES = {
    "exception": ("raise RuntimeError('boom [n, 3] [red] [/]')", "RuntimeError: boom [n, 3] [red] [/]"),
    "sysexit0": ("raise SystemExit(0)", "SystemExit(0): plugin code must not end the process"),
    "kbint": ("raise KeyboardInterrupt", "KeyboardInterrupt raised by plugin code"),
    "genexit": ("raise GeneratorExit", "GeneratorExit"),
    "custom": ("raise Boom('custom')", "Boom: custom"),
}
KINDS = list(RAISES)

#: hook -> (plugin body with {r} for the statement, scenario changes, how the fault is said)
LEAF_HOOKS: dict[str, tuple[str, dict[str, Any], str]] = {
    "update": (
        "class Bad(LeanBehaviour):\n    def update(self):\n        {r}\n\n\n"
        "def register(registry):\n    registry.action('pick {{obj}}', lambda ctx, label, obj: Bad(label))\n",
        {},
        "failed: plugin '{p}' failed in update() of leaf 'pick b_box' at tick 2: {t}",
    ),
    "initialise": (
        "class Bad(LeanBehaviour):\n    def initialise(self):\n        {r}\n\n"
        "    def update(self):\n        return Status.RUNNING\n\n\n"
        "def register(registry):\n    registry.action('pick {{obj}}', lambda ctx, label, obj: Bad(label))\n",
        {},
        "failed: plugin '{p}' failed in initialise() of leaf 'pick b_box' at tick 2: {t}",
    ),
    "builder": (
        "def build(ctx, label, obj):\n    {r}\n\n\n"
        "def register(registry):\n    registry.action('pick {{obj}}', build)\n",
        {},
        "failed: plugin '{p}' failed in build() building action 'pick b_box' at tick 1: {t}",
    ),
    "priority": (
        "def f(theta, lo, hi):\n    {r}\n\n\ndef register(registry):\n    registry.priority('bad', f)\n",
        {"priority": {"function": "bad"}},
        "failed: plugin '{p}' failed in f() called by leaf 'handle priority' at tick 1: {t}",
    ),
    "theta": (
        "def theta(bb):\n    {r}\n\n\n"
        "def register(registry):\n    registry.stimulus('bad', lambda spec: theta)\n",
        {"stimulus": {"kind": "bad"}},
        "failed: plugin '{p}' failed in theta() called by leaf 'handle priority' at tick 1: {t}",
    ),
    "sensed condition": (
        "def f(obs, a):\n    {r}\n\n\n"
        "def register(registry):\n    registry.sensed_condition('ok {{a}}', f)\n",
        {"pre": ["ok {box}"]},
        "failed: plugin '{p}' failed in f() sensing 'ok b_box' at tick 1: {t}",
    ),
    "sensed value": (
        "def f(obs, a):\n    {r}\n\n\ndef register(registry):\n    registry.sensed_value('weird {{a}}', f)\n",
        {"stimulus": {"kind": "value", "key": "weird {box}"}},
        "failed: plugin '{p}' failed in f() sensing 'weird b_box' at tick 1: {t}",
    ),
}

#: hooks whose fault is found before the run: each subtask's located problem (stderr of run, stdout
#: of validate)
BUILD_HOOKS: dict[str, tuple[str, dict[str, Any], str]] = {
    "check": (
        "class Ok(LeanBehaviour):\n    def update(self):\n        return Status.SUCCESS\n\n\n"
        "def chk(ctx, obj):\n    {r}\n\n\n"
        "def register(registry):\n"
        "    registry.action('pick {{obj}}', lambda ctx, label, obj: Ok(label), chk)\n",
        {},
        "{s}: node 'sort b_box': subtasks[0]: plugin '{p}' failed in chk() checking action 'pick b_box': {t}",
    ),
    "stimulus factory": (
        "def factory(spec):\n    {r}\n\n\ndef register(registry):\n    registry.stimulus('bad', factory)\n",
        {"stimulus": {"kind": "bad"}},
        "{s}: node 'sort b_box': subtasks[0]: plugin '{p}' failed in factory() making the 'bad' stimulus of "
        "subtask 'sort b_box': {t}",
    ),
}


def _case1(tmp_path: Path, changes: dict[str, Any]) -> Path:
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    for st in doc["subtasks"]:
        box = st["bind"]["box"]
        for key, value in changes.items():
            if key == "priority":
                continue
            st[key] = json.loads(json.dumps(value).replace("{box}", box))
    if "priority" in changes:
        doc["priority"] = changes["priority"]
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    return path


def _plugin(tmp_path: Path, name: str, body: str) -> Path:
    path = tmp_path / f"{name}.py"
    path.write_text(HEADER + body)
    return path


def _invoke(*args: str) -> Any:
    result = runner.invoke(app, [str(a) for a in args])
    assert "Traceback" not in result.output and "internal error" not in result.output, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return result


def _kinds(hook: str) -> list[str]:
    """Every kind for the leaf's update (the common case), two for the other hooks (the guards are
    one code path per hook; the kinds, one classification)."""
    return KINDS if hook in ("update", "check") else ["sysexit0", "custom"]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("hook", "kind"), [(h, k) for h in LEAF_HOOKS for k in _kinds(h)], ids=lambda v: str(v)
)
def test_a_tick_time_fault_fails_the_run_as_the_plugins(tmp_path: Path, hook: str, kind: str) -> None:
    body, changes, said = LEAF_HOOKS[hook]
    statement, text = RAISES[kind]
    plugin = _plugin(tmp_path, "faulty", body.format(r=statement))
    scenario = _case1(tmp_path, changes)
    trace = tmp_path / "t.jsonl"
    result = _invoke("run", scenario, "-m", "instant", "--plugin", plugin, "--trace", trace)
    assert result.exit_code == 1, result.output
    assert result.stdout.strip().splitlines()[-1] == said.format(p=plugin, t=text)
    assert "Subtasks" in result.stdout and "Timing" in result.stdout  # the summary is printed
    last = json.loads(trace.read_text().splitlines()[-1])
    assert (last["record"], last["outcome"], last["reason"]) == ("summary", "failed", "plugin")


@pytest.mark.parametrize(
    ("hook", "kind"), [(h, k) for h in BUILD_HOOKS for k in _kinds(h)], ids=lambda v: str(v)
)
def test_a_build_time_fault_is_a_located_problem(tmp_path: Path, hook: str, kind: str) -> None:
    body, changes, said = BUILD_HOOKS[hook]
    statement, text = RAISES[kind]
    plugin = _plugin(tmp_path, "faulty", body.format(r=statement))
    scenario = _case1(tmp_path, changes)
    line = said.format(s=scenario, p=plugin, t=text)
    result = _invoke("run", scenario, "-m", "instant", "--plugin", plugin)
    assert result.exit_code == 1 and result.stdout == ""
    assert result.stderr.splitlines()[0] == f"error: {line}"
    assert len(result.stderr.splitlines()) == 3  # one per subtask
    result = _invoke("validate", scenario, "-m", "instant", "--plugin", plugin)
    assert result.exit_code == 1
    assert result.stdout.splitlines()[0] == line
    assert result.stdout.splitlines()[-1] == f"{scenario}: 3 errors"


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("where", ["import", "register"])
def test_a_load_time_fault_names_the_plugin_in_every_command(tmp_path: Path, where: str, kind: str) -> None:
    statement, text = RAISES[kind]
    body = (
        f"{statement}\n\n\ndef register(registry):\n    pass\n"
        if where == "import"
        else (f"def register(registry):\n    {statement}\n")
    )
    plugin = _plugin(tmp_path, "faulty", body)
    said = "could not be loaded" if where == "import" else "failed in register()"
    scenario = _case1(tmp_path, {})
    for command in (["run", scenario, "-m", "instant"], ["validate", scenario], ["plugins"]):
        result = _invoke(*command, "--plugin", plugin)
        assert result.exit_code == 1, (command, result.output)
        assert result.stderr == f"error: plugin '{plugin}' {said}: {text}\n"


# -- bad return values ---------------------------------------------------------------------------------

RETURNS = {
    "None": "None",
    "text": "'0.5'",
    "list": "[0.5]",
    "nan": "float('nan')",
    "huge": "10**400",
    "complex": "0.5 + 1j",
    "status": "Status.SUCCESS",
}


@pytest.mark.parametrize("value", ["None", "text", "nan", "huge", "status"])
def test_a_priority_that_is_no_number_in_range_is_the_plugins_fault(tmp_path: Path, value: str) -> None:
    body = f"def register(registry):\n    registry.priority('bad', lambda theta, lo, hi: {RETURNS[value]})\n"
    plugin = _plugin(tmp_path, "faulty", body)
    scenario = _case1(tmp_path, {"priority": {"function": "bad"}})
    result = _invoke("run", scenario, "-m", "instant", "--plugin", plugin, "-f", "json")
    assert result.exit_code == 1
    doc = json.loads(result.stdout)
    assert (doc["outcome"], doc["reason"]) == ("failed", "plugin")
    shown = {"None": "None", "text": "'0.5'", "nan": "nan", "status": "<Status.SUCCESS: 'SUCCESS'>"}
    given = shown.get(value, "")
    assert doc["message"].startswith(
        f"plugin '{plugin}' failed at tick 1: the priority function gave {given}"
    )
    # a huge value is shortened in the middle: the explanation after it survives
    assert doc["message"].endswith(
        "for subtask 'sort b_box' (theta 0.06971; a priority is a number in [0, 1]"
    ) or (doc["message"].endswith("a priority is a number in [0, 1]"))
    assert len(doc["message"]) < 300


@pytest.mark.parametrize(
    ("value", "shown"),
    [("None", "None"), ("text", "'0.5'"), ("nan", "nan"), ("huge", "1000000000"), ("complex", "(0.5+1j)"),
     ("True", "True")],
)  # fmt: skip
def test_a_sensed_value_or_theta_that_is_no_finite_number_is_named(
    tmp_path: Path, value: str, shown: str
) -> None:
    v = RETURNS.get(value, value)
    body = f"def register(registry):\n    registry.sensed_value('weird {{a}}', lambda obs, a: {v})\n"
    plugin = _plugin(tmp_path, "faulty", body)
    scenario = _case1(tmp_path, {"stimulus": {"kind": "value", "key": "weird {box}"}})
    result = _invoke("run", scenario, "-m", "instant", "--plugin", plugin, "-f", "json")
    assert result.exit_code == 1
    message = json.loads(result.stdout)["message"]
    assert message.startswith(
        f"plugin '{plugin}' failed in a lambda (line 9) sensing 'weird b_box' at tick 1: "
    )
    assert f"returned {shown}" in message and message.endswith("; a sensed value is a finite number")
    body = f"def register(registry):\n    registry.stimulus('bad', lambda spec: (lambda bb: {v}))\n"
    plugin = _plugin(tmp_path, "faulty2", body)
    scenario = _case1(tmp_path, {"stimulus": {"kind": "bad"}})
    result = _invoke("run", scenario, "-m", "instant", "--plugin", plugin, "-f", "json")
    message = json.loads(result.stdout)["message"]
    assert result.exit_code == 1 and message.startswith(
        f"plugin '{plugin}' failed in a lambda (line 9) computing the 'bad' stimulus of subtask 'sort b_box' "
        "at tick 1: "
        f"gave theta {shown}"
    )


@pytest.mark.parametrize(
    ("value", "shown"), [("'false'", "'false'"), ("float('nan')", "nan"), ("1.0", "1.0"), ("None", "None")]
)
def test_a_sensed_condition_that_is_no_bool_is_the_plugins_fault_not_a_goal(
    tmp_path: Path, value: str, shown: str
) -> None:
    """A truthy "false" once made a run "reach its goal" in 1 tick with the boxes untouched."""
    body = f"def register(registry):\n    registry.sensed_condition('ok {{a}}', lambda obs, a: {value})\n"
    plugin = _plugin(tmp_path, "faulty", body)
    scenario = _case1(tmp_path, {"post": ["ok {box}"]})
    result = _invoke("run", scenario, "-m", "instant", "--plugin", plugin, "-f", "json")
    assert result.exit_code == 1
    doc = json.loads(result.stdout)
    assert (doc["outcome"], doc["reason"], doc["ticks"]) == ("failed", "plugin", 0)
    assert doc["message"] == (
        f"plugin '{plugin}' failed in a lambda (line 9) sensing 'ok b_box' at tick 1: returned {shown}; "
        "a sensed condition is true or false"
    )


@pytest.mark.parametrize(
    ("value", "shown"),
    [("None", "None"), ("'SUCCESS'", "'SUCCESS'"), ("1", "1"),
     ("Status.INVALID", "<Status.INVALID: 'INVALID'>"),
     ("True", "True")],
)  # fmt: skip
def test_a_leaf_update_that_is_no_status_is_the_plugins_fault(tmp_path: Path, value: str, shown: str) -> None:
    body = (
        f"class Bad(LeanBehaviour):\n    def update(self):\n        return {value}\n\n\n"
        "def register(registry):\n    registry.action('pick {obj}', lambda ctx, label, obj: Bad(label))\n"
    )
    plugin = _plugin(tmp_path, "faulty", body)
    result = _invoke("run", _case1(tmp_path, {}), "-m", "instant", "--plugin", plugin, "-f", "json")
    assert result.exit_code == 1
    assert json.loads(result.stdout)["message"] == (
        f"plugin '{plugin}' failed in update() of leaf 'pick b_box' at tick 2: returned {shown}, "
        "not a Status "
        "(SUCCESS, FAILURE or RUNNING)"
    )


@pytest.mark.parametrize(
    ("value", "shown"), [("None", "None"), ("'leaf'", "'leaf'"), ("LeanBehaviour", "<class")]
)
def test_a_builder_that_returns_no_behaviour_is_the_plugins_fault(
    tmp_path: Path, value: str, shown: str
) -> None:
    body = f"def register(registry):\n    registry.action('pick {{obj}}', lambda ctx, label, obj: {value})\n"
    plugin = _plugin(tmp_path, "faulty", body)
    result = _invoke("run", _case1(tmp_path, {}), "-m", "instant", "--plugin", plugin, "-f", "json")
    assert result.exit_code == 1
    message = json.loads(result.stdout)["message"]
    assert message.startswith(
        f"plugin '{plugin}' failed in a lambda (line 9) building action 'pick b_box' at tick 1: "
        f"returned {shown}"
    )
    assert message.endswith(", not a behaviour")


# -- a plugin world --------------------------------------------------------------------------------------

RAIL_PLUGIN = """\
import dataclasses
import importlib.util

_spec = importlib.util.spec_from_file_location("rail_base_for_faults", {rail!r})
base = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(base)


class Boom(BaseException):
    pass


class World(base.RailWorld):
{methods}

KIND = dataclasses.replace(base.KIND, open=World{kind})


def register(registry):
    registry.world(KIND)
"""

#: hook -> (World methods, WorldKind changes, the outcome line, exit code) with {r} the statement
WORLD_HOOKS: dict[str, tuple[str, str, str]] = {
    "step": (
        "    def step(self):\n        if self.ticks >= 2:\n            {r}\n        super().step()\n",
        "",
        "failed: plugin '{p}' failed in step() at tick 3: {t}",
    ),
    "sense": (
        "    def sense(self):\n        if self.ticks >= 2:\n            {r}\n"
        "        return super().sense()\n",
        "",
        "failed: plugin '{p}' failed in sense() at tick 3: {t}",
    ),
    "skill": (
        "    def skill(self, verb, params):\n        {r}\n",
        "",
        "failed: plugin '{p}' failed in skill() called by leaf 'slide near' at tick 2: {t}",
    ),
    "close": (
        "    def close(self):\n        {r}\n",
        "",
        "failed: plugin '{p}' failed in close(): {t} (after the run: goal reached after 8 ticks)",
    ),
    "step then halt": (
        "    def step(self):\n        if self.ticks >= 2:\n            raise RuntimeError('step boom')\n"
        "        super().step()\n\n    def halt(self):\n        {r}\n",
        "",
        "failed: plugin '{p}' failed in step() at tick 3: RuntimeError: step boom; then plugin '{p}' failed "
        "in halt(): {t}",
    ),
}


@pytest.fixture
def rail(rail_scenario: Path) -> Path:
    return rail_scenario


def _rail_plugin(tmp_path: Path, methods: str, kind: str = "") -> Path:
    path = tmp_path / "faultyworld.py"
    path.write_text(RAIL_PLUGIN.format(rail=str(RAIL), methods=methods or "    pass\n", kind=kind))
    return path


@pytest.mark.parametrize(("hook", "kind"), [(h, k) for h in WORLD_HOOKS for k in ("sysexit0", "custom")])
def test_a_plugin_worlds_fault_fails_the_run_with_its_summary(
    rail: Path, tmp_path: Path, hook: str, kind: str
) -> None:
    methods, changes, said = WORLD_HOOKS[hook]
    statement, text = RAISES[kind]
    plugin = _rail_plugin(tmp_path, methods.format(r=statement), changes)
    trace = tmp_path / "t.jsonl"
    result = _invoke("run", rail, "-m", "rail", "--plugin", plugin, "--trace", trace)
    assert result.exit_code == 1, result.output
    assert result.stdout.strip().splitlines()[-1] == said.format(p=plugin, t=text)
    last = json.loads(trace.read_text().splitlines()[-1])
    assert (last["record"], last["outcome"], last["reason"]) == ("summary", "failed", "plugin")


WORLD_BUILD = {
    "check": ("check=lambda config: {v}", "a lambda (line 17) checking the world 'rail'"),
    "vocabulary": ("vocabulary=lambda config: {v}", "a lambda (line 17) the vocabulary of the world 'rail'"),
}


@pytest.mark.parametrize(
    ("hook", "value", "said"),
    [
        ("check", "None", "returned None, not a list of Problem"),
        ("check", "'bad'", "returned 'bad', not a list of Problem"),
        ("check", "[1]", "returned [1], not a list of Problem"),
        ("vocabulary", "None", "returned None, not a Vocabulary"),
        (
            "check",
            "(_ for _ in ()).throw(SystemExit(0))",
            "SystemExit(0): plugin code must not end the process",
        ),
    ],
)
def test_a_plugin_worlds_build_time_fault_is_a_located_problem(
    rail: Path, tmp_path: Path, hook: str, value: str, said: str
) -> None:
    change = WORLD_BUILD[hook][0]
    plugin = _rail_plugin(tmp_path, "", ", " + change.format(v=value))
    result = _invoke("validate", rail, "-m", "rail", "--plugin", plugin)
    assert result.exit_code == 1
    first = result.stdout.splitlines()[0]
    assert first.startswith(f"{rail}: world: plugin '{plugin}' failed in ")
    assert first.endswith(f": {said}")
    result = _invoke("run", rail, "-m", "rail", "--plugin", plugin)
    assert result.exit_code == 1 and result.stderr.startswith(
        f"error: {rail}: world: plugin '{plugin}' failed in "
    )


@pytest.mark.parametrize(
    ("methods", "said"),
    [
        (
            "    def sense(self):\n        return None\n",
            "failed in sense() at tick 1: returned None, not an Observation",
        ),
        (
            "    def sense(self):\n        o = super().sense()\n"
            "        return dataclasses.replace(o, conditions="
            "{k: 'no' for k in o.conditions})\n",
            "failed in sense() at tick 1: condition 'near home' is 'no', not true or false",
        ),
        (
            "    def sense(self):\n        o = super().sense()\n        return dataclasses.replace(o, values="
            "{k: float('nan') for k in o.values})\n",
            "failed in sense() at tick 1: value 'distance near' is nan, not a finite number",
        ),
        (
            "    def skill(self, verb, params):\n        return None\n",
            "failed in skill() called by leaf 'slide near' at tick 2",
        ),
    ],
)
def test_a_plugin_worlds_bad_values_are_its_fault(
    rail: Path, tmp_path: Path, methods: str, said: str
) -> None:
    plugin = _rail_plugin(tmp_path, methods)
    result = _invoke("run", rail, "-m", "rail", "--plugin", plugin, "-f", "json")
    assert result.exit_code == 1
    doc = json.loads(result.stdout)
    assert (doc["outcome"], doc["reason"]) == ("failed", "plugin")
    assert doc["message"].startswith(f"plugin '{plugin}' {said}")


def test_open_returning_no_world_is_the_plugins_fault(rail: Path, tmp_path: Path) -> None:
    plugin = _rail_plugin(tmp_path, "", "")
    source = plugin.read_text().replace("open=World", "open=lambda config: None")
    plugin.write_text(source)
    result = _invoke("run", rail, "-m", "rail", "--plugin", plugin)
    assert result.exit_code == 1
    assert result.stderr.startswith(
        f"error: plugin '{plugin}' failed in a lambda (line 17) opening the world 'rail': "
    )
    assert "returned None, not a World" in result.stderr
