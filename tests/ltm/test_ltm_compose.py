"""LTMs that build on each other: several LTMs as one index, rbt's own by name, duplicates named."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.ltm.loader import SHIPPED, check_ltms, load_ltms

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()
MINE = [{"name": "wave_root", "type": "sequence", "children": ["sort_box_root{box=b_box}"]}]


def ltm(tmp_path: Path, nodes: list[dict[str, object]], name: str = "mine") -> Path:
    folder = tmp_path / name
    folder.mkdir()
    (folder / "mine.json").write_text(json.dumps(nodes))
    return folder


def test_a_later_ltm_adds_nodes_that_use_the_shipped_ones(tmp_path: Path) -> None:
    index = load_ltms([SHIPPED, ltm(tmp_path, MINE)])
    assert {"rbt_root", "sort_box_root", "wave_root"} <= set(index.nodes)
    assert index.source == f"{SHIPPED} + {tmp_path / 'mine'}/"


def test_a_name_defined_in_two_ltms_names_both_files(tmp_path: Path) -> None:
    twice = [{"name": "sort_box_root", "type": "sequence", "children": ["A(wave)"]}]
    report = check_ltms([SHIPPED, ltm(tmp_path, twice)])
    mine, shipped = f"{tmp_path / 'mine'}/mine.json", str(ROOT / "ltm" / "sort_box.json")
    # the earlier LTM's definition is the first one, whatever the paths
    also = f"name 'sort_box_root' is also defined in {mine} (element 0); names are unique across the LTM"
    already = f"name 'sort_box_root' is already defined in {shipped} (element 0)"
    assert sorted((p.file, p.node, p.path, p.message) for p in report.errors) == sorted(
        [(shipped, "sort_box_root", "name", also), (mine, "sort_box_root", "name", already)]
    )


def test_validate_composes_ltms_given_in_order(tmp_path: Path) -> None:
    folder = ltm(tmp_path, MINE)
    alone = runner.invoke(app, ["validate", str(folder)])
    assert alone.exit_code == 1 and "'sort_box_root' is not defined" in alone.stdout
    both = runner.invoke(app, ["validate", SHIPPED, str(folder)])
    assert both.exit_code == 0, both.output
    assert both.stdout.startswith(f"{SHIPPED} + {folder}/: valid")


def test_a_scenario_names_several_ltms_and_a_copied_scenario_says_what_to_change(tmp_path: Path) -> None:
    doc = json.loads((ROOT / "scenarios/case1.json").read_text())
    copied = tmp_path / "case1.json"
    copied.write_text(json.dumps(doc))  # "ltm": "../ltm" no longer points anywhere
    result = runner.invoke(app, ["validate", str(copied)])
    assert result.exit_code == 1
    assert result.stdout.splitlines()[0] == (
        f"{copied}: ltm: the LTM '{tmp_path.parent / 'ltm'}' does not exist "
        f'(for the LTM shipped with rbt, write "ltm": "{SHIPPED}")'
    )
    doc["ltm"] = [SHIPPED, "mine"]
    ltm(tmp_path, MINE)
    copied.write_text(json.dumps(doc))
    result = runner.invoke(app, ["run", str(copied), "-m", "instant", "-f", "json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["order"] == ["b_box", "g_box", "r_box"]
