"""The wheel carries the shipped LTM and scenarios, and an installed rbt finds them anywhere."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_carries_ltm_and_scenarios_and_finds_them(tmp_path: Path) -> None:
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(ROOT),
         "-w", str(tmp_path / "whl")],
        check=True, capture_output=True,
    )  # fmt: skip
    (wheel,) = (tmp_path / "whl").glob("*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for f in (*ROOT.glob("ltm/*.json"), *ROOT.glob("scenarios/*.json")):
        assert f"rbt_cli/data/{f.parent.name}/{f.name}" in names
    assert "rbt_cli/schemas/node.schema.json" in names and "rbt_cli/schemas/scenario.schema.json" in names
    assert "rbt_cli/tabletop/reachmap.npz" in names  # the reach model's map
    from rbt_cli.commands.init import FILES

    assert {f"rbt_cli/scaffold/{packaged}" for packaged in FILES.values()} <= names  # rbt init's, all
    target = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(target)
    # run from an empty folder (no ./ltm): the packaged copy is used
    out = subprocess.run(
        [sys.executable, "-c", "from rbt_cli.data import default_ltm; print(default_ltm(None))"],
        check=True, capture_output=True, text=True, cwd=tmp_path, env={"PYTHONPATH": str(target)},
    )  # fmt: skip
    assert Path(out.stdout.strip()) == target / "rbt_cli" / "data" / "ltm"
