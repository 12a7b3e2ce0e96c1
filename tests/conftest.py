"""Shared fixtures: the shipped LTM and scenarios, and scripted worlds for physics-free runtime tests."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LTM = ROOT / "ltm"
SCENARIOS = ROOT / "scenarios"


@pytest.fixture(scope="session")
def shipped_index():  # type: ignore[no-untyped-def]
    from rbt_cli.ltm.loader import load_ltm

    return load_ltm(LTM)


@pytest.fixture
def load_shipped():  # type: ignore[no-untyped-def]
    """load_shipped("case1") -> (Scenario, LtmIndex) from scenarios/."""
    from rbt_cli.scenario import load_scenario

    def load(name: str, **kw):  # type: ignore[no-untyped-def]
        return load_scenario(SCENARIOS / f"{name}.json", **kw)

    return load
