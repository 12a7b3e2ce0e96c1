"""Plugins add actions; Ctrl-C halts the tree, flushes the trace, prints the summary and exits 130."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
PLUGINS = ROOT / "tests" / "plugins"


def env() -> dict[str, str]:
    e = dict(os.environ)
    e["PYTHONPATH"] = os.pathsep.join([str(PLUGINS), e.get("PYTHONPATH", "")])
    return e


def test_a_plugin_replaces_an_action(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.syspath_prepend(str(PLUGINS))
    result = CliRunner().invoke(
        app,
        [
            "run",
            str(ROOT / "scenarios/case1.json"),
            "-m",
            "instant",
            "--plugin",
            "forever_plugin",
            "--max-ticks",
            "50",
            "-f",
            "json",
        ],
    )
    assert result.exit_code == 1, result.output
    doc = json.loads(result.stdout)
    assert doc["outcome"] == "budget" and doc["ticks"] == 50
    assert doc["order"] == ["b_box"]  # pick b_box never finishes


def test_a_missing_plugin_is_a_clear_error() -> None:
    result = CliRunner().invoke(
        app, ["run", str(ROOT / "scenarios/case1.json"), "-m", "instant", "--plugin", "no_such_plugin_xyz"]
    )
    assert result.exit_code == 1
    assert result.stderr.strip() == (
        "error: plugin 'no_such_plugin_xyz' could not be loaded: "
        "ModuleNotFoundError: No module named 'no_such_plugin_xyz'"
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    ("sig", "code", "said"),
    [(signal.SIGINT, 130, "interrupted after tick "),
     (signal.SIGTERM, 143, "interrupted by SIGTERM after tick "),
     (signal.SIGHUP, 129, "interrupted by SIGHUP after tick ")],
)  # fmt: skip
def test_a_signal_halts_flushes_and_exits_128_plus_its_number(
    tmp_path: Path, sig: signal.Signals, code: int, said: str, default_signals: Any
) -> None:
    """Ctrl-C, SIGTERM and SIGHUP all end a run at a tick boundary: summary printed, trace whole."""
    trace = tmp_path / "t.jsonl"
    cmd = [
        sys.executable,
        "-m",
        "rbt_cli",
        "run",
        str(ROOT / "scenarios/case1.json"),
        "-m",
        "instant",
        "--plugin",
        "forever_plugin",
        "--max-ticks",
        "100000000",
        "--trace",
        str(trace),
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env(), cwd=ROOT,
        preexec_fn=default_signals,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while (not trace.exists() or trace.stat().st_size < 10_000) and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, (out, err)
    assert "Traceback" not in out + err
    lines = trace.read_text().splitlines()
    # every record written whole; trace format 2: a header, the ticks, the summary
    assert lines and json.loads(lines[-1])["record"] == "summary"
    assert json.loads(lines[-2])["tick"] == json.loads(lines[-1])["ticks"] == len(lines) - 2
    assert "Subtasks" in out and "Timing" in out
    assert out.strip().splitlines()[-1].startswith(f"interrupted: {said}")


@pytest.mark.slow
def test_a_reader_that_leaves_is_not_a_failed_task() -> None:
    """`rbt run ... | head -1`: 141 (128 + SIGPIPE), quietly; rich's own answer would be exit 1."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "rbt_cli", "run", str(ROOT / "scenarios/case2.json"), "-m", "instant"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env(), cwd=ROOT,
    )  # fmt: skip
    assert proc.stdout is not None and proc.stderr is not None
    first = proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read()
    proc.stderr.close()
    assert proc.wait(timeout=60) == 141
    assert first.startswith(b"tick     1") and err == b""


def test_a_plugin_adds_a_priority_function_for_validate_and_run(monkeypatch, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.syspath_prepend(str(PLUGINS))
    doc = json.loads((ROOT / "scenarios/case2.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    doc["priority"] = {"function": "step"}
    path = tmp_path / "step.json"
    path.write_text(json.dumps(doc))
    runner = CliRunner()
    result = runner.invoke(app, ["validate", str(path)])
    assert result.exit_code == 1
    assert "priority.function: unknown priority function 'step' (known: eps" in result.stdout
    result = runner.invoke(app, ["validate", str(path), "--plugin", "step_plugin"])
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["run", str(path), "-m", "instant", "--plugin", "step_plugin", "-f", "json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["goal_reached"] is True


# -- a plugin's code on the stop path, and one that does not return -------------------------------------

BLOCKING = """
import time
from pathlib import Path
from rbt_cli.plugin import LeanBehaviour, Status

MARK = Path({mark!r})


class Sleepy(LeanBehaviour):
    def update(self):
        MARK.write_text("blocking")
        time.sleep(600)
        return Status.RUNNING


def register(registry):
    registry.action("pick {{obj}}", lambda ctx, label, obj: Sleepy(label))
"""

TERMINATE = """
from pathlib import Path
from rbt_cli.plugin import LeanBehaviour, Status

MARK = Path({mark!r})


class Stubborn(LeanBehaviour):
    def update(self):
        MARK.write_text("running")
        return Status.RUNNING

    def terminate(self, new_status):
        if new_status == Status.INVALID:
            raise SystemExit(0)


def register(registry):
    registry.action("pick {{obj}}", lambda ctx, label, obj: Stubborn(label))
"""


def _start(tmp_path: Path, source: str, default_signals: Any) -> tuple[subprocess.Popen[str], Path, Path]:
    mark, plugin, trace = tmp_path / "mark", tmp_path / "plug.py", tmp_path / "t.jsonl"
    plugin.write_text(source.format(mark=str(mark)))
    cmd = [sys.executable, "-m", "rbt_cli", "run", str(ROOT / "scenarios/case1.json"), "-m", "instant",
           "--plugin", str(plugin), "--trace", str(trace)]  # fmt: skip
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env(), cwd=ROOT,
        preexec_fn=default_signals,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while not mark.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    return proc, plugin, trace


@pytest.mark.slow
def test_a_second_ctrl_c_stops_a_plugin_leaf_that_does_not_return(
    tmp_path: Path, default_signals: Any
) -> None:
    """The first Ctrl-C asks for the end of the tick; the leaf blocks, so rbt says it waits; the second
    stops now: interrupted, the summary printed, the trace closed with its summary record."""
    proc, _, trace = _start(tmp_path, BLOCKING, default_signals)
    assert proc.stderr is not None
    proc.send_signal(signal.SIGINT)
    said = proc.stderr.readline()  # said once the tick has not ended after a while
    assert said == "stopping at the end of this tick (again to stop now)\n"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, (out, err)
    assert err == "stopping now: plugin leaf 'pick b_box' did not return\n"
    assert out.strip().splitlines()[-1] == (
        "interrupted: interrupted after tick 1; then stopping now: plugin leaf 'pick b_box' did not return"
    )
    assert "Subtasks" in out and "Traceback" not in out
    last = json.loads(trace.read_text().splitlines()[-1])
    assert (last["record"], last["outcome"]) == ("summary", "interrupted")


@pytest.mark.slow
def test_a_plugin_fault_while_stopping_is_noted_and_the_signal_still_decides(
    tmp_path: Path, default_signals: Any
) -> None:
    """terminate() raising SystemExit(0) when SIGTERM halts the tree once made rbt exit 0, silently."""
    proc, plugin, trace = _start(tmp_path, TERMINATE, default_signals)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, (out, err)
    last_line = out.strip().splitlines()[-1]
    assert last_line.startswith("interrupted: interrupted by SIGTERM after tick ")
    assert last_line.endswith(
        f"; then plugin '{plugin}' failed in terminate() of leaf 'pick b_box': SystemExit(0): plugin code "
        "must not end the process"
    )
    last = json.loads(trace.read_text().splitlines()[-1])
    assert (last["record"], last["outcome"]) == ("summary", "interrupted")


# -- loading: what plugins do to the process, and what --plugin names ------------------------------------


def _case1(tmp_path: Path) -> Path:
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    doc["ltm"] = str(ROOT / "ltm")
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    return path


PRINTING = """
import sys
print("hello from import")


def register(registry):
    print("hello from register")

    def f(theta, lo, hi):
        print("prio")
        sys.stdout.write("more\\n")
        return 0.5

    registry.priority("loud", f)
"""


@pytest.mark.parametrize("command", ["run", "validate", "plugins", "sweep"])
def test_plugin_output_never_corrupts_a_json_document(tmp_path: Path, command: str) -> None:
    plugin = tmp_path / "loud.py"
    plugin.write_text(PRINTING)
    scenario = _case1(tmp_path)
    doc = json.loads(scenario.read_text())
    doc["priority"] = {"function": "loud"}
    scenario.write_text(json.dumps(doc))
    args = {
        "run": ["run", str(scenario), "-m", "instant"],
        "validate": ["validate", str(scenario)],
        "plugins": ["plugins"],
        "sweep": [
            "sweep",
            str(scenario),
            "-m",
            "instant",
            "--seeds",
            "1",
            "--out",
            str(tmp_path / "r.sqlite"),
        ],
    }[command]
    result = CliRunner().invoke(app, [*args, "--plugin", str(plugin), "-f", "json"])
    assert result.exit_code == 0, result.output
    json.loads(result.stdout)  # the whole of stdout is the document
    assert "hello from import\nhello from register\n" in result.stderr


@pytest.mark.slow
def test_a_plugin_that_replaces_or_closes_stdout_does_not_silence_rbt(tmp_path: Path) -> None:
    swap = tmp_path / "swap.py"
    swap.write_text("import io, sys\nsys.stdout = io.StringIO()\n\ndef register(registry):\n    pass\n")
    close = tmp_path / "close.py"
    close.write_text("import sys\nsys.stdout.close()\n\ndef register(registry):\n    pass\n")
    scenario = _case1(tmp_path)
    for plugin, code in ((swap, 0), (close, 0)):
        proc = subprocess.run(
            [sys.executable, "-m", "rbt_cli", "run", str(scenario), "-m", "instant", "--plugin", str(plugin),
             "-f", "json"],
            capture_output=True, text=True, env=env(), cwd=tmp_path, timeout=120,
        )  # fmt: skip
        assert proc.returncode == code, proc.stderr
        assert json.loads(proc.stdout)["goal_reached"] is True
        # while a plugin loads, its sys.stdout writes to stderr and closing it closes nothing
        said = f"warning: plugin '{plugin}' replaced sys.stdout; restored\n" if plugin == swap else ""
        assert proc.stderr == said


def test_a_plugin_that_changes_the_working_folder_is_undone_and_named(
    tmp_path: Path, monkeypatch: Any
) -> None:
    plugin = tmp_path / "chdir.py"
    plugin.write_text("import os\n\ndef register(registry):\n    os.chdir('/')\n")
    _case1(tmp_path)
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["run", "s.json", "-m", "instant", "--plugin", "chdir.py", "-f", "json"])
    assert result.exit_code == 0, result.output
    assert result.stderr == "warning: plugin 'chdir.py' changed the working folder to '/'; restored\n"


@pytest.mark.parametrize(
    ("name", "source", "said"),
    [
        ("folder", None, "plugin '{p}' is a folder: name a .py file, or the module (a package by its name)"),
        ("notpy.txt", "x = 1\n",
         "plugin '{p}' is not a .py file: name a Python file, or a module by its name"),
        ("asyncreg.py", "async def register(registry):\n"
         "    pass\n",
         "plugin '{p}': register must be a plain function, not async"),
        ("twice.py", "def register(registry):\n    registry.action('{a} {a}', lambda ctx, label, a: None)\n",
         "plugin '{p}' failed in register(): ValueError: placeholder {{a}} appears twice in pattern "
         "'{{a}} {{a}}'"),
        ("apibool.py", "RBT_PLUGIN_API = True\n\n"
         "def register(registry):\n    pass\n",
         "plugin '{p}' needs plugin API True; this rbt provides API 1 (upgrade rbt, or use a release of the "
         "plugin made for API 1)"),
    ],
)  # fmt: skip
def test_what_cannot_be_a_plugin_is_said_plainly(
    tmp_path: Path, name: str, source: str | None, said: str
) -> None:
    path = tmp_path / name
    if source is None:
        path.mkdir()
    else:
        path.write_text(source)
    result = CliRunner().invoke(app, ["plugins", "--plugin", str(path)])
    assert result.exit_code == 1
    assert result.stderr == f"error: {said.format(p=path)}\n"
    assert "RuntimeWarning" not in result.output


def test_a_plugin_named_twice_is_loaded_and_listed_once(tmp_path: Path, monkeypatch: Any) -> None:
    counter = tmp_path / "count"
    plugin = tmp_path / "once.py"
    plugin.write_text(
        f"from pathlib import Path\np = Path({str(counter)!r})\n"
        "p.write_text(p.read_text() + 'x' if p.exists() else 'x')\n\ndef register(registry):\n    pass\n"
    )
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(
        app, ["plugins", "--plugin", str(plugin), "--plugin", "./once.py", "-f", "json"]
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["plugins"] == [str(plugin)]
    assert counter.read_text() == "x"


def test_systemexit_from_a_plugin_in_a_sweep_is_its_fault_not_exit_0(tmp_path: Path) -> None:
    plugin = tmp_path / "bye.py"
    plugin.write_text(
        "def register(registry):\n"
        "    registry.stimulus('bye', lambda spec: (_ for _ in ()).throw(SystemExit(0)))\n"
    )
    doc = json.loads(_case1(tmp_path).read_text())
    for st in doc["subtasks"]:
        st["stimulus"] = {"kind": "bye"}
    scenario = tmp_path / "s.json"
    scenario.write_text(json.dumps(doc))
    out = tmp_path / "r.sqlite"
    result = CliRunner().invoke(
        app,
        ["sweep", str(scenario), "-m", "instant", "--seeds", "2", "--plugin", str(plugin), "--out", str(out)],
    )
    assert result.exit_code == 1
    assert result.stderr.splitlines()[0] == (
        f"error: {scenario}: node 'sort b_box': subtasks[0]: plugin '{plugin}' failed in a lambda (line 2) "
        "making the 'bye' stimulus of subtask 'sort b_box': SystemExit(0): plugin code must not end the "
        "process"
    )
    assert not out.exists()


def test_a_plugin_fault_reaching_the_cli_edge_is_said_as_the_plugins(tmp_path: Path) -> None:
    """The last line of defence: whatever plugin code raises past every guard (here, a leaf of the
    static tree built for ``rbt show``... or anything) is the plugin's, exit 1, markup kept as text."""
    from rbt_cli.commands._common import guarded
    from rbt_cli.errors import PLUGIN_FILES

    plugin = tmp_path / "edge.py"
    plugin.write_text("def boom():\n    raise GeneratorExit('[bold]x[/] [/]')\n")
    import importlib.util

    spec = importlib.util.spec_from_file_location("edge_for_test", plugin)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    PLUGIN_FILES["edge"] = str(plugin.resolve())
    try:
        import typer

        command = typer.Typer()
        command.command()(guarded(lambda: module.boom()))
        result = CliRunner().invoke(command, [])
    finally:
        del PLUGIN_FILES["edge"]
    assert result.exit_code == 1
    assert result.stderr == "error: plugin 'edge' failed in boom(): GeneratorExit: [bold]x[/] [/]\n"
