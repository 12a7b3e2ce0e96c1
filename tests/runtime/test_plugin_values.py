"""What plugins hand back is kept as plain Python values (round 2 of the adversarial run of issue 14):
a numpy-based world or priority function runs, traces and summarises like any other; an exception whose
own ``str()`` raises is still a plugin fault; a huge failure reason is shortened; a thread a plugin
leaves running does not keep rbt alive."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # each starts rbt in another process: seconds (make test-fast leaves them out)

ROOT = Path(__file__).resolve().parents[2]
RAIL = ROOT / "tests" / "plugins" / "rail_world.py"
CASE1 = ROOT / "scenarios" / "case1.json"

NUMPY_WORLD = f"""
import importlib.util, numpy as np
from rbt_cli.plugin import ObjectState, Observation, WorldKind
spec = importlib.util.spec_from_file_location("rail_world_base", {str(RAIL)!r})
rail = importlib.util.module_from_spec(spec); spec.loader.exec_module(rail)

class NumpyRail(rail.RailWorld):
    def sense(self):
        o = super().sense()
        return Observation(
            np.float32(o.time), {{k: np.bool_(v) for k, v in o.conditions.items()}},
            {{k: np.float32(v) for k, v in o.values.items()}}, None,
            {{n: ObjectState(np.array(s.position, dtype=np.float32)) for n, s in o.objects.items()}}, o.skill)

def register(registry):
    from dataclasses import replace
    registry.world(replace(rail.KIND, open=NumpyRail))
"""


def _rbt(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rbt_cli", *args], capture_output=True, text=True, cwd=cwd, timeout=120
    )


def test_a_numpy_world_traces_and_summarises_like_any_other(rail_scenario: Path, tmp_path: Path) -> None:
    (tmp_path / "np_rail.py").write_text(NUMPY_WORLD)
    r = _rbt("run", "rail.json", "-m", "rail", "--plugin", "np_rail.py", "--trace", "t.jsonl", "-f", "json",
             cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["outcome"] == "goal" and type(doc["objects"]["near"]["position"][0]) is float
    assert (
        _rbt("report", "t.jsonl", "-o", "t.html", cwd=tmp_path).returncode == 0
    )  # the trace is one rbt reads


@pytest.mark.parametrize("value", ["np.float32(0.5)", "Fraction(1, 2)", "True"])
def test_a_priority_that_is_a_number_of_another_type_is_taken_as_a_plain_float(
    tmp_path: Path, value: str
) -> None:
    (tmp_path / "prio.py").write_text(
        "import numpy as np\nfrom fractions import Fraction\n\n"
        f"def register(registry):\n    registry.priority('odd', lambda theta, lo, hi: {value})\n"
    )
    doc = json.loads(CASE1.read_text())
    doc["ltm"] = str(ROOT / "ltm")
    doc["priority"] = {"function": "odd"}
    (tmp_path / "s.json").write_text(json.dumps(doc))
    r = _rbt("run", "s.json", "-m", "instant", "--plugin", "prio.py", "--trace", "t.jsonl", "-f", "json",
             cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["outcome"] == "goal"


def _leaf_plugin(tmp_path: Path, body: str) -> Path:
    (tmp_path / "leaf.py").write_text(
        "import threading, time\nfrom rbt_cli.plugin import LeanBehaviour, Status\n\n"
        f"{body}\n\n"
        "def register(registry):\n"
        "    registry.action('pick {obj}', lambda ctx, label, obj: Bad(label, ctx))\n"
    )
    doc = json.loads(CASE1.read_text())
    doc["ltm"] = str(ROOT / "ltm")
    (tmp_path / "s.json").write_text(json.dumps(doc))
    return tmp_path / "s.json"


def test_an_exception_whose_str_raises_is_still_the_plugins_fault(tmp_path: Path) -> None:
    _leaf_plugin(tmp_path, (
        "class E(Exception):\n    def __str__(self):\n        raise SystemExit(0)\n\n"
        "class Bad(LeanBehaviour):\n    def __init__(self, name, ctx):\n        super().__init__(name)\n"
        "    def update(self):\n        raise E()"))  # fmt: skip
    r = _rbt("run", "s.json", "-m", "instant", "--plugin", "leaf.py", "-f", "json", cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    assert json.loads(r.stdout)["message"] == (
        "plugin 'leaf.py' failed in update() of leaf 'pick b_box' at tick 2: E: (its message cannot be shown)"
    )


def test_a_huge_failure_reason_is_shortened(tmp_path: Path) -> None:
    _leaf_plugin(tmp_path, (
        "class Bad(LeanBehaviour):\n    def __init__(self, name, ctx):\n        super().__init__(name)\n"
        "        self.ctx = ctx\n"
        "    def update(self):\n        self.ctx.note_failure('jam ' * 2_000_000)\n"
        "        return Status.FAILURE"))  # fmt: skip
    r = _rbt("run", "s.json", "-m", "instant", "--plugin", "leaf.py", "-f", "json", cwd=tmp_path)
    assert r.returncode == 1 and len(r.stdout) < 100_000
    message = json.loads(r.stdout)["message"]
    assert message.startswith("subtask 'sort b_box' failed: jam jam") and len(message) < 400


def test_a_thread_a_plugin_leaves_running_does_not_keep_rbt_alive(tmp_path: Path) -> None:
    _leaf_plugin(tmp_path, (
        "class Bad(LeanBehaviour):\n    def __init__(self, name, ctx):\n        super().__init__(name)\n"
        "    def update(self):\n"
        "        threading.Thread(target=lambda: time.sleep(600), name='stray').start()\n"
        "        return Status.SUCCESS"))  # fmt: skip
    r = _rbt("run", "s.json", "-m", "instant", "--plugin", "leaf.py", "-f", "json", cwd=tmp_path)  # no 600 s
    assert r.returncode == 1  # its pick succeeds without picking: the place that follows fails
    json.loads(r.stdout)
    assert r.stderr.strip().splitlines()[-1] == (
        "warning: a thread still runs ('stray'), started by plugin code: rbt exits without waiting for it"
    )


FAILING_RAIL = f"""
import importlib.util
from rbt_cli.plugin import SkillState, SkillStatus
spec = importlib.util.spec_from_file_location("rail_world_base", {str(RAIL)!r})
rail = importlib.util.module_from_spec(spec); spec.loader.exec_module(rail)

class Jammed(rail.Slide):
    def poll(self):
        return SkillStatus(SkillState.FAILED, "jam " * 2_000_000, CODE)

class JammedRail(rail.RailWorld):
    def skill(self, verb, params):
        return Jammed(self, params["tok"])

def register(registry):
    from dataclasses import replace
    registry.world(replace(rail.KIND, open=JammedRail))
"""


@pytest.mark.parametrize("code", ["None", "999"])
def test_a_plugin_skill_s_failure_is_checked_and_its_reason_shortened(
    rail_scenario: Path, tmp_path: Path, code: str
) -> None:
    (tmp_path / "jam.py").write_text(FAILING_RAIL.replace("CODE", code))
    r = _rbt("run", "rail.json", "-m", "rail", "--plugin", "jam.py", "-f", "json", cwd=tmp_path)
    assert r.returncode == 1 and len(r.stdout) < 100_000, r.stderr
    message = json.loads(r.stdout)["message"]
    assert len(message) < 400
    if code == "999":
        assert message.endswith("the 'slide' skill's code is 999, not a FailureReason")
    else:
        assert "jam jam" in message


def test_a_plugin_s_del_or_thread_that_raises_is_one_warning_line_not_a_traceback(tmp_path: Path) -> None:
    _leaf_plugin(tmp_path, (
        "class Doomed:\n    def __del__(self):\n        raise RuntimeError('del boom')\n\n"
        "def boom():\n    raise ValueError('thread boom')\n\n"
        "class Bad(LeanBehaviour):\n    def __init__(self, name, ctx):\n        super().__init__(name)\n"
        "    def update(self):\n        Doomed()\n"
        "        t = threading.Thread(target=boom, name='worker')\n        t.start()\n        t.join()\n"
        "        return Status.FAILURE"))  # fmt: skip
    r = _rbt("run", "s.json", "-m", "instant", "--plugin", "leaf.py", "-f", "json", cwd=tmp_path)
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert "warning: an exception was ignored (RuntimeError: del boom)" in lines
    assert "warning: thread 'worker' ended with ValueError: thread boom" in lines


ODD_RAIL = f"""
import importlib.util
from dataclasses import replace as copy
from rbt_cli.plugin import Observation

spec = importlib.util.spec_from_file_location("rail_world_base", {str(RAIL)!r})
rail = importlib.util.module_from_spec(spec); spec.loader.exec_module(rail)

class OddRail(rail.RailWorld):
    def sense(self):
        o = super().sense()
        return ODD

def register(registry):
    registry.world(copy(rail.KIND, open=OddRail))
"""


@pytest.mark.parametrize(
    ("odd", "said"),
    [
        ("copy(o, values={})", "gave no value 'distance far', which the tree reads (a stimulus needs it)"),
        ("copy(o, skill='slide')", "skill is 'slide', not a SkillInfo or None"),
    ],
)
def test_an_observation_missing_what_the_tree_reads_is_the_world_s_fault(
    rail_scenario: Path, tmp_path: Path, odd: str, said: str
) -> None:
    (tmp_path / "odd.py").write_text(ODD_RAIL.replace("ODD", odd))
    r = _rbt("run", "rail.json", "-m", "rail", "--plugin", "odd.py", "-f", "json", cwd=tmp_path)
    assert r.returncode == 1 and "internal error" not in r.stderr, r.stderr
    assert json.loads(r.stdout)["message"] == f"plugin 'odd.py' failed in sense() at tick 1: {said}"
