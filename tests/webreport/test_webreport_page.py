"""``rbt report`` without a browser: the page is self-contained, the trees are laid out without
overlaps, an interrupted trace renders and says so, frames get their ticks, bad files are one exact line."""

from __future__ import annotations

import json
import random
import re
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app
from rbt_cli.webreport import read_trace
from rbt_cli.webreport.frames import frame_ticks, read_gif
from rbt_cli.webreport.layout import Node, lay_out, tree_of, variants
from rbt_cli.webreport.page import build

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()


def record(tmp: Path, name: str, *extra: str, scenario: str = "case1") -> Path:
    trace = tmp / f"{name}.jsonl"
    result = runner.invoke(
        app, ["run", str(ROOT / f"scenarios/{scenario}.json"), "-m", "instant", "--trace", str(trace), *extra]
    )
    assert result.exit_code == 0, result.output
    return trace


@pytest.fixture(scope="module")
def traces(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("traces")
    return {
        "statuses": record(tmp, "statuses", "--trace-statuses"),
        "plain": record(tmp, "plain", scenario="case2"),
    }


def page_data(text: str) -> dict[str, Any]:
    m = re.search(r'<script type="application/json" id="rbt-data">(.*?)</script>', text, re.S)
    assert m, "the page holds its data"
    data: dict[str, Any] = json.loads(m.group(1))
    return data


def report(trace: Path, out: Path, *extra: str) -> Any:
    return runner.invoke(app, ["report", str(trace), "-o", str(out), *extra])


# -- the page ------------------------------------------------------------------------------------------------


def test_the_page_is_self_contained(traces: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "run.html"
    result = report(traces["statuses"], out)
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith(f"wrote {out} (")
    assert "7 ticks, 7 events, node statuses" in result.stdout
    text = out.read_text(encoding="utf-8")
    assert "http://" not in text and "https://" not in text
    assert not re.search(r"<(link|iframe|object|embed)\b", text)
    assert not re.search(r"<script[^>]+src=", text) and not re.search(r"\bsrc=\"(?!data:)", text)
    assert "@import" not in text and "url(" not in text
    data = page_data(text)
    assert data["tick"] == list(range(1, 8))
    assert data["subtasks"] == ["sort b_box", "sort g_box", "sort r_box"]
    assert data["hasStatuses"] is True
    assert len(data["drawings"]) == 4  # the static tree and one per loaded subtask
    assert "Interrupted" not in text and 'id="no-statuses"' not in text
    assert [p.name for p in tmp_path.iterdir()] == ["run.html"]  # no temporary file left


def test_the_page_is_titled_by_the_scenarios_name_and_shows_each_objects_goal(tmp_path: Path) -> None:
    """A bin task's goal is '{a} in {bin}', not 'placed': the page shows what the CLI's Objects table
    shows (each object's goals at the end, as sensed); its title is the scenario's name, not its file's."""
    doc = json.loads((ROOT / "scenarios" / "bins.json").read_text(encoding="utf-8"))
    doc["name"], doc["ltm"] = "Sort by colour", "rbt:shipped"
    scenario = tmp_path / "scenario.json"
    scenario.write_text(json.dumps(doc), encoding="utf-8")
    trace = tmp_path / "t.jsonl"
    result = runner.invoke(app, ["run", str(scenario), "-m", "instant", "--trace", str(trace)])
    assert result.exit_code == 0, result.output
    assert report(trace, tmp_path / "t.html").exit_code == 0
    text = (tmp_path / "t.html").read_text(encoding="utf-8")
    assert "<title>Sort by colour · instant · seed 0 · rbt report</title>" in text
    table = text.split("<h3>Objects at the end</h3>")[1].split("</table>")[0]
    head, *rows = re.findall(r"<tr>(.*?)</tr>", table)
    assert re.findall(r"<th>(.*?)</th>", head) == ["object", "position (m)", "goal at the end"]
    goals = [re.findall(r"<td>(.*?)</td>", row)[2] for row in rows]
    assert len(goals) == len(doc["subtasks"]), goals
    assert all(g.startswith("✓ ") and " in " in g for g in goals), goals


def test_statuses_match_the_trace(traces: dict[str, Path]) -> None:
    trace = read_trace(traces["statuses"])
    data = page_data(build(trace).html)
    for i, r in enumerate(trace.ticks):
        drawing = data["drawings"][data["drawing"][i]]
        chars = data["statusTable"][data["statuses"][i]]
        shown = {n[7]: c for n, c in zip(drawing["nodes"], chars, strict=True) if c != "."}
        assert shown == {p: s[0] for p, s in r["statuses"].items()}, f"tick {r['tick']}"


def test_without_statuses_the_page_says_so(traces: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "plain.html"
    result = report(traces["plain"], out)
    assert result.exit_code == 0, result.output
    assert "no node statuses (record with --trace-statuses)" in result.stdout
    text = out.read_text(encoding="utf-8")
    assert 'id="no-statuses"' in text and "Node statuses were not recorded" in text
    data = page_data(text)
    assert data["hasStatuses"] is False and set(data["statuses"]) == {-1}
    assert data["loaded"][0] >= 0 and data["priorities"]  # the loaded subtask and priorities are there


def cut(trace: Path, out: Path, ticks: int, partial: bool) -> Path:
    lines = trace.read_bytes().splitlines(keepends=True)
    body = b"".join(lines[: 1 + ticks])
    if partial:
        body += lines[1 + ticks][: len(lines[1 + ticks]) // 2]
    out.write_bytes(body)
    return out


@pytest.mark.parametrize("partial", [False, True], ids=["at a line end", "mid-line"])
def test_an_interrupted_trace_renders_to_its_last_tick(
    traces: dict[str, Path], tmp_path: Path, partial: bool
) -> None:
    trace = cut(traces["statuses"], tmp_path / "cut.jsonl", 3, partial)
    out = tmp_path / "cut.html"
    result = report(trace, out)
    assert result.exit_code == 0, result.output
    assert "3 ticks" in result.stdout and "interrupted run" in result.stdout
    text = out.read_text(encoding="utf-8")
    assert "Interrupted run: the trace has no summary line; shown up to its last tick, 3" in text
    assert "interrupted (the trace stops: no summary line)" in text  # the summary table says it too
    assert page_data(text)["tick"] == [1, 2, 3]
    if partial:
        assert "line 5 is cut off (the run was killed while writing it): dropped" in result.stderr


# -- layout --------------------------------------------------------------------------------------------------


def overlaps(boxes: list[Any], gap: float = 1.0) -> list[tuple[str, str]]:
    out = []
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            if a.x < b.x + b.w + gap and b.x < a.x + a.w + gap and a.y < b.y + b.h and b.y < a.y + a.h:
                out.append((a.path, b.path))
    return out


def test_the_trees_of_a_trace_do_not_overlap(traces: dict[str, Path]) -> None:
    trace = read_trace(traces["statuses"])
    which, drawings, notes = variants(trace.header, [r["loaded"] for r in trace.ticks])
    assert notes == [] and set(which) == {None, "sort b_box", "sort g_box", "sort r_box"}
    for d in drawings:
        assert overlaps(d.boxes) == []
        for b in d.boxes:  # children below their parent, everything inside the drawing
            assert b.x >= 0 and b.x + b.w <= d.width and b.y >= 0 and b.y + b.h <= d.height
            if b.parent >= 0:
                assert d.boxes[b.parent].y + d.boxes[b.parent].h < b.y
        if d.dynamic is not None:  # the outline holds the loaded subtree and nothing else
            x, y, w, h = d.dynamic
            for b in d.boxes:
                inside = x <= b.x and b.x + b.w <= x + w and y <= b.y and b.y + b.h <= y + h
                touches = b.x < x + w and x < b.x + b.w and b.y < y + h and y < b.y + b.h
                assert inside if b.dynamic else not touches, b.path


def test_random_trees_do_not_overlap() -> None:
    rng = random.Random(7)
    kinds = ["sequence", "fallback", "parallel", "decorator"]
    for _ in range(40):
        root = Node("root", "fallback", True)
        frontier = [root]
        for k in range(rng.randint(1, 60)):
            parent = rng.choice(frontier)
            leaf = rng.random() < 0.5
            name = rng.choice(["a", "pick b_box", "a long condition label that wraps", f"n{k}", "x"])
            node = Node(name, rng.choice(["action", "condition"]) if leaf else rng.choice(kinds), not leaf)
            parent.children.append(node)
            if not leaf:
                frontier.append(node)
        dyn = rng.choice(frontier)
        d = lay_out(root, dyn if dyn is not root else None, "dynamically allocated: x")
        assert overlaps(d.boxes) == []


def test_a_header_tree_is_rebuilt_in_child_order() -> None:
    nodes = [
        {"path": "r", "name": "r", "kind": "sequence"},
        {"path": "r/a", "name": "a", "kind": "action"},
        {"path": "r/a#1", "name": "a", "kind": "action"},
        {"path": "r/x\\/y", "name": "x/y", "kind": "condition"},
    ]
    root = tree_of(nodes)
    assert [(c.name, c.kind) for c in root.children] == [
        ("a", "action"),
        ("a", "action"),
        ("x/y", "condition"),
    ]
    assert [b.path for b in lay_out(root).boxes] == ["r", "r/a", "r/a#1", "r/x\\/y"]


# -- frames --------------------------------------------------------------------------------------------------


class FakeFilm:
    """A world that films: each frame a different picture, and the tick it was taken at, noted."""

    def __init__(self) -> None:
        self.tick = 0
        self.shot: list[int] = []

    def frame(self, width: int = 640, height: int = 480) -> Any:
        import numpy as np

        k = len(self.shot)
        self.shot.append(self.tick)
        image = np.zeros((height, width, 3), dtype=np.uint8)
        image[:, :, 0] = np.arange(width, dtype=np.uint8)[None, :] * 3  # a palette-filling gradient
        for bit in range(8):  # the frame number in black and white blocks: every frame differs
            image[:8, bit * 8 : bit * 8 + 8] = 255 if (k >> bit) & 1 else 0
        return image


@pytest.mark.parametrize("fps", [10.0, 15.0, 7.0])
def test_gif_frames_get_the_ticks_they_were_filmed_at(tmp_path: Path, fps: float) -> None:
    pytest.importorskip("PIL.Image")
    from rbt_cli.events import Outcome
    from rbt_cli.runtime.records import TickRecord
    from rbt_cli.runtime.video import VideoWriter

    world = FakeFilm()
    path = tmp_path / "v.gif"
    video = VideoWriter(world, path, fps=fps, width=96, height=96)  # type: ignore[arg-type]
    video.started(None)  # type: ignore[arg-type]
    times = [(t, round((t - 1) / 30, 6)) for t in range(1, 80)]
    for t, time in times:
        world.tick = t
        video.ticked(TickRecord(t, time, "RUNNING", None, {}, [], 13, 1))
    video.ending(Outcome.GOAL)
    video.close()
    assert frame_ticks(times, fps) == world.shot
    frames, notes = read_gif(path, times)  # the fps is found from the GIF's delay and frame count
    assert notes == []
    assert frames.ticks == [float(t) for t in world.shot]
    assert len(frames.uris) == len(world.shot) and all(u.startswith("data:image/") for u in frames.uris)


def test_snapshots_are_placed_at_their_ticks(traces: dict[str, Path], tmp_path: Path) -> None:
    png = (ROOT / "docs" / "rbt-tick.png").read_bytes()
    snaps = tmp_path / "snaps"
    snaps.mkdir()
    for name in ("initial.png", "tick00003.png", "tick00001.png", "final.png", "tick00099.png", "notes.txt"):
        (snaps / name).write_bytes(png)
    out = tmp_path / "s.html"
    result = report(traces["statuses"], out, "--snapshots", str(snaps))
    assert result.exit_code == 0, result.output
    assert "tick00099.png is after the trace's last tick (7): left out" in result.stderr
    (frames,) = page_data(out.read_text(encoding="utf-8"))["frames"]
    assert frames["ticks"] == [0, 1, 3, 7]
    assert [label.split(":")[0] for label in frames["labels"]] == [
        "initial.png",
        "tick00001.png",
        "tick00003.png",
        "final.png",
    ]


# -- errors: one exact line, nothing written --------------------------------------------------------------


def fmt1(tmp: Path) -> Path:
    p = tmp / "old.jsonl"
    p.write_text('{"tick": 1, "time": 0.0, "status": "RUNNING"}\n')
    return p


def _after_header(tmp: Path, line: str) -> Path:
    """A good trace's header, then ``line``."""
    from typer.testing import CliRunner

    from rbt_cli.cli import app

    trace = tmp / "g.jsonl"
    CliRunner().invoke(
        app, ["run", str(ROOT / "scenarios/case1.json"), "-m", "instant", "--trace", str(trace)]
    )
    header = trace.read_text().splitlines()[0]
    bad = tmp / "bad.jsonl"
    bad.write_text(header + "\n" + line + "\n")
    return bad


CASES = {
    "missing": (lambda tmp: tmp / "nope.jsonl", "{p}: does not exist"),
    "folder": (lambda tmp: tmp, "{p}: is a folder, not a trace file (rbt run --trace FILE.jsonl writes one)"),
    "empty": (
        lambda tmp: (tmp / "e.jsonl", (tmp / "e.jsonl").write_text(""))[0],
        "{p}: is empty: not a trace",
    ),
    "not json": (
        lambda tmp: ROOT / "README.md",
        "{p}: line 1: is not a trace: its first line is not JSON (Expecting value at column 1)",
    ),
    "binary": (
        lambda tmp: ROOT / "docs" / "rbt-tick.png",
        "{p}: line 1: is not UTF-8 text: not a JSON Lines trace",
    ),
    "other json": (
        lambda tmp: (tmp / "o.json", (tmp / "o.json").write_text('{"format_version": 1}\n'))[0],
        '{p}: line 1: is not a trace: its first line is not a header ({{"record": "header", ...}})',
    ),
    "NaN": (
        lambda tmp: _after_header(tmp, '{"record": "tick", "tick": 1, "time": NaN}'),
        "{p}: line 2: NaN is not a number a trace holds (JSON has no NaN or Infinity)",
    ),
    "deep": (
        lambda tmp: _after_header(tmp, "[" * 100_000 + "]" * 100_000),
        "{p}: line 2: is nested more than 100 levels deep (arrays and objects in one another): not read",
    ),
    "tick -5": (
        lambda tmp: _after_header(
            tmp,
            '{"record": "tick", "tick": -5, "time": 0, "status": "RUNNING", "loaded": null, '
            '"priorities": {}, "events": [], "nodes": 1, "tick_ns": 5, "world": null, "skill_events": []}',
        ),
        "{p}: line 2: tick: -5 is below 1",
    ),
    "format 1": (
        fmt1,
        "{p}: line 1: is a format-1 trace (no header line): the report needs format 2; record it again "
        "with this rbt (rbt run --trace)",
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_trace_is_one_line_and_exit_1(tmp_path: Path, case: str) -> None:
    make, message = CASES[case]
    path = make(tmp_path)
    out = tmp_path / "out.html"
    result = report(path, out)
    assert result.exit_code == 1, result.output
    assert result.stderr == f"error: {message.format(p=path)}\n"
    assert not out.exists() and not list(tmp_path.glob(".out.html.*"))


def test_a_broken_line_is_named(traces: dict[str, Path], tmp_path: Path) -> None:
    lines = traces["statuses"].read_text(encoding="utf-8").splitlines(keepends=True)
    lines[2] = lines[2].replace('"status":"RUNNING"', '"status":"RUN"', 1)
    bad = tmp_path / "bad.jsonl"
    bad.write_text("".join(lines), encoding="utf-8")
    result = report(bad, tmp_path / "bad.html")
    assert result.exit_code == 1
    assert result.stderr == (
        f'error: {bad}: line 3: status: "RUN" is not one of SUCCESS, FAILURE, RUNNING, INVALID\n'
    )


def test_the_input_is_never_overwritten(traces: dict[str, Path], tmp_path: Path) -> None:
    trace = tmp_path / "t.jsonl"
    trace.write_bytes(traces["statuses"].read_bytes())
    before = trace.read_bytes()
    result = report(trace, trace)
    assert result.exit_code == 2
    assert (
        result.stderr == f"error: {trace}: would overwrite an input ({trace}): choose another -o FILE.html\n"
    )
    assert trace.read_bytes() == before


def test_the_output_is_whole_or_not_at_all(traces: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "missing" / "r.html"
    result = report(traces["statuses"], out)
    assert result.exit_code == 1
    assert result.stderr == (f"error: {out}: cannot be written: the folder {out.parent} does not exist\n")
    good = tmp_path / "r.html"
    good.write_text("an older report")
    bad = tmp_path / "bad.jsonl"
    bad.write_text("not a trace\n")
    assert report(bad, good).exit_code == 1
    assert good.read_text() == "an older report"  # a failed report leaves the old file as it was


def test_usage_errors_exit_2(traces: dict[str, Path], tmp_path: Path) -> None:
    result = runner.invoke(app, ["report"])
    assert result.exit_code == 2
    result = report(traces["statuses"], tmp_path / "x.html", "--video", str(tmp_path / "v.mp4"))
    assert result.exit_code == 2
    assert "--video takes the GIF of rbt run --video FILE.gif" in result.stderr


def test_default_output_is_beside_the_trace(traces: dict[str, Path], tmp_path: Path) -> None:
    trace = tmp_path / "run.jsonl"
    trace.write_bytes(traces["statuses"].read_bytes())
    result = runner.invoke(app, ["report", str(trace)])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "run.html").is_file()


def test_help_teaches() -> None:
    result = runner.invoke(app, ["report", "--help"])
    assert result.exit_code == 0
    for word in ("--snapshots", "--video", "--trace-statuses", "self-contained", "rbt report out/d.jsonl"):
        assert word in result.stdout
