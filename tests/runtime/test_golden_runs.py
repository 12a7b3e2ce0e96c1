"""Behaviour is pinned: the shipped scenarios give the same traces and summaries, timing fields aside.

The golden files in ``tests/golden/`` were recorded with ``rbt run SCENARIO --mode M --trace FILE
--format json`` (through the CLI, so they do not depend on library internals). A deliberate change of
behaviour re-records them::

    RBT_UPDATE_GOLDEN=1 .venv/bin/python -m pytest tests/runtime/test_golden_runs.py

and the diff of ``tests/golden/`` then shows what changed, tick by tick. The traces are format 2
(``rbt_cli.runtime.trace``): the header is pinned whole, the tick records (``tick_ns`` aside) by their
hash, and the summary line must equal the ``--format json`` summary.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "golden"
#: Summary fields that are wall-clock measurements: everything else must match exactly.
TIMING = {"tick_time_ms", "tick_ms", "instantiation_ms", "wall_time_s", "physics_time_s", "step_time_s",
          "realtime_factor", "world_time_s"}  # fmt: skip
RUNS = [
    pytest.param(s, m, marks=[pytest.mark.sim] if m == "sim" else [])
    for s in ("case1", "case2", "disturbance", "knocked-off")
    for m in ("instant", "sim")
]


def _record(name: str, mode: str, tmp: Path, statuses: bool) -> dict[str, Any]:
    trace = tmp / f"{name}-{mode}.jsonl"
    args = ["run", f"scenarios/{name}.json", "--mode", mode, "--trace", str(trace), "--format", "json"]
    result = CliRunner().invoke(app, args + (["--trace-statuses"] if statuses else []))
    assert result.exit_code == 0, result.output
    summary = {k: v for k, v in json.loads(result.stdout).items() if k not in TIMING}
    lines = [json.loads(line) for line in trace.read_text(encoding="utf-8").splitlines()]
    header, footer = lines[0], lines[-1]
    assert header["record"] == "header" and footer["record"] == "summary"
    assert {k: v for k, v in footer.items() if k not in TIMING | {"record"}} == summary
    records = lines[1:-1]
    for r in records:
        assert r.pop("record") == "tick"
        del r["tick_ns"]
    body = json.dumps(records, sort_keys=True, separators=(",", ":"))
    return {
        "header": header,
        "summary": summary,
        "ticks_with_events": [
            {k: r[k] for k in ("tick", "time", "status", "loaded", "events", "nodes")}
            for r in records
            if r["events"]
        ],
        "first_ticks": records[:3],
        "trace_sha256": hashlib.sha256(body.encode()).hexdigest(),
    }


@pytest.mark.parametrize(("name", "mode"), RUNS, ids=[f"{p.values[0]}-{p.values[1]}" for p in RUNS])
def test_shipped_scenario_runs_as_recorded(
    name: str, mode: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(ROOT)  # the summary names the scenario as given on the command line
    if mode == "sim":
        pytest.importorskip("pybullet")
    statuses = mode == "instant"  # the node-status snapshots are pinned too (cheap in instant mode)
    got = _record(name, mode, tmp_path, statuses)
    path = GOLDEN / f"{name}-{mode}.json"
    if os.environ.get("RBT_UPDATE_GOLDEN"):
        path.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    want = json.loads(path.read_text(encoding="utf-8"))
    assert got["header"] == want["header"]
    assert got["summary"] == want["summary"]
    assert got["ticks_with_events"] == want["ticks_with_events"]
    assert got["first_ticks"] == want["first_ticks"]
    assert got["trace_sha256"] == want["trace_sha256"], "same events, but a tick's priorities or state differ"
