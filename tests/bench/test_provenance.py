"""Every bench file carries one header (``rbt_cli.provenance.header``): its format version, the date,
the commit of rbt it measured (and whether the checkout differed from it), and the machine."""

from __future__ import annotations

import re
import subprocess
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import pytest

from rbt_cli import provenance

ROOT = Path(__file__).resolve().parents[2]
HEADER = {"format_version", "date", "commit", "dirty", "machine", "load_average"}


def check_header(doc: dict[str, Any], version: int = 1) -> None:
    assert set(doc) >= HEADER
    assert doc["format_version"] == version
    when = datetime.strptime(doc["date"], "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=timezone.utc)
    assert abs((datetime.now(timezone.utc) - when).total_seconds()) < 3600
    if (ROOT / ".git").exists():
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True)
        assert doc["commit"] == head.stdout.strip() and re.fullmatch(r"[0-9a-f]{40}", doc["commit"])
        assert isinstance(doc["dirty"], bool)
    assert {"cpu", "cores", "python", "py_trees", "pybullet", "rbt"} <= set(doc["machine"])


def test_the_header_names_the_version_the_date_the_commit_and_the_machine() -> None:
    check_header(provenance.header(3), version=3)


def test_outside_a_git_checkout_the_commit_is_none(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setattr(provenance, "_SOURCE", tmp_path)  # an installed wheel: no .git beside it
    assert provenance.source_commit() == (None, None)
    assert provenance.header(1)["commit"] is None


def test_the_bench_report_carries_the_header() -> None:
    from rbt_cli.bench import BenchReport, machine_info

    doc = BenchReport(machine_info(), []).as_dict()
    check_header(doc)
    assert doc["machine"]["timer"].startswith("time.perf_counter_ns")


def test_the_overhead_benchmark_carries_the_header() -> None:
    from rbt_cli.bench.overhead import measure

    check_header(measure(20))


@pytest.mark.sim
@pytest.mark.slow
def test_the_throughput_benchmark_carries_the_header() -> None:
    from rbt_cli.sweep.throughput import measure

    doc = measure(seeds=2, scaling=2)
    check_header(doc)
    assert doc["runs"] == 2 and doc["scaling"]["seeds"] == 2
    cpu = doc["cpu"]  # where the time goes: every part measured, none negative
    assert cpu["alone_s_per_run"] > 0 and cpu["local"]["workers_s_per_run"] > 0
    assert cpu["dask"]["workers_s_per_run"] > 0 and cpu["dask"]["scheduler_nannies_and_client_s"] > 0


@pytest.mark.sim
def test_the_audits_carry_the_header() -> None:
    from rbt_cli.bench.audit import contact_survey

    check_header(contact_survey([], 0, progress=False))
