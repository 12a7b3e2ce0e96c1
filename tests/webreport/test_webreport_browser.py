"""``rbt report``'s page in a real browser (Chromium through Playwright): it loads with no console
errors and no network, the slider and the keys recolour the tree as the trace says, the event timeline
jumps, play moves on, the scene follows the tick, and a screenshot shows the tree.

Skipped when Playwright or Debian's Chromium (``/usr/bin/chromium``; ``apt-get install chromium``) is
missing. Set ``RBT_REPORT_SHOTS=DIR`` to keep the screenshots.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from rbt_cli.cli import app

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = os.environ.get("RBT_CHROMIUM", "/usr/bin/chromium")
runner = CliRunner()
pytestmark = pytest.mark.browser  # `make test-fast` leaves these out


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (dev extra)")
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (Debian: apt-get install chromium)")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        try:
            yield b
        finally:
            b.close()


class Page:
    """A report opened in a fresh page, with its console errors, page errors and requests noted."""

    def __init__(self, browser: Any, html: Path, width: int = 1400) -> None:
        self.page = browser.new_page(viewport={"width": width, "height": 1000})
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.goto(html.as_uri())
        self.page.wait_for_selector("body[data-ready='1']")

    def tick(self) -> int:
        return int(self.page.get_attribute("body", "data-tick"))

    def status(self, path: str) -> str | None:
        node = self.page.locator(f'#tree-svg g.node[data-path="{css(path)}"]')
        if node.count() == 0:
            return None
        value: str | None = node.get_attribute("data-status")
        return value

    def close(self) -> None:
        self.page.close()


def css(text: str) -> str:
    return text.replace("\\", "\\\\").replace('"', '\\"')


def run_and_report(
    tmp: Path, name: str, run_args: list[str], report_args: tuple[str, ...] = ()
) -> tuple[Path, Path]:
    trace = tmp / f"{name}.jsonl"
    result = runner.invoke(app, ["run", *run_args, "--trace", str(trace), "--trace-statuses"])
    assert result.exit_code in (0, 1), result.output  # a failed run still has a trace to show
    html = tmp / f"{name}.html"
    result = runner.invoke(app, ["report", str(trace), "-o", str(html), *report_args])
    assert result.exit_code == 0, result.output
    return trace, html


def ticks_of(trace: Path) -> list[dict[str, Any]]:
    lines = [json.loads(x) for x in trace.read_text(encoding="utf-8").splitlines()]
    return [r for r in lines if r.get("record") == "tick"]


def keep(shot: Path) -> None:
    folder = os.environ.get("RBT_REPORT_SHOTS")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, Path(folder) / shot.name)


@pytest.fixture(scope="module")
def instant(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    tmp = tmp_path_factory.mktemp("instant")
    return run_and_report(tmp, "case1", [str(ROOT / "scenarios/case1.json"), "-m", "instant"])


def test_the_page_loads_and_the_slider_recolours_the_tree(
    browser: Any, instant: tuple[Path, Path], tmp_path: Path
) -> None:
    trace, html = instant
    ticks = ticks_of(trace)
    page = Page(browser, html)
    try:
        assert page.errors == []
        assert all(u.startswith(("file:", "data:")) for u in page.requests), page.requests
        assert page.tick() == 1
        first, last = ticks[0], ticks[-1]
        for path, status in first["statuses"].items():
            assert page.status(path) == status, path
        # drag the slider to the last tick: the node colours become the last tick's
        page.page.locator("#tick").fill(str(len(ticks) - 1))
        assert page.tick() == last["tick"]
        for path, status in last["statuses"].items():
            assert page.status(path) == status, path
        changed = [p for p, s in first["statuses"].items() if last["statuses"].get(p, s) != s]
        assert changed, "the trace's first and last ticks differ somewhere"
        goal = "rbt_root/goal reached"
        assert (first["statuses"][goal], last["statuses"][goal]) == ("FAILURE", "SUCCESS")
        fill = page.page.locator(f'#tree-svg g.node[data-path="{goal}"] .shape')
        assert fill.evaluate("e => getComputedStyle(e).fill") == "rgb(168, 220, 140)"  # SUCCESS green
        # the nodes the last tick did not visit are greyed
        drawn = page.page.eval_on_selector_all("#tree-svg g.node", "gs => gs.map(g => g.dataset.path)")
        unvisited = [p for p in drawn if p not in last["statuses"]]
        assert unvisited and all(page.status(p) == "not ticked" for p in unvisited)
        # the keys step; the loaded subtree is outlined with its name
        page.page.keyboard.press("Home")
        assert page.tick() == 1
        page.page.keyboard.press("ArrowRight")
        assert page.tick() == 2
        page.page.keyboard.press("Shift+ArrowRight")
        assert page.tick() == last["tick"]  # ten more, clamped at the last
        page.page.keyboard.press("ArrowLeft")
        assert page.tick() == last["tick"] - 1
        label = page.page.locator("#tree-svg .dyn-label").text_content()
        assert label == f"dynamically allocated: {ticks[-2]['loaded']}"
        assert page.page.locator("#tick-label").text_content().startswith(f"tick {last['tick'] - 1} / ")
        assert page.errors == []
    finally:
        page.close()


def test_the_event_timeline_jumps(browser: Any, instant: tuple[Path, Path]) -> None:
    trace, html = instant
    ticks = ticks_of(trace)
    evented = [r["tick"] for r in ticks if r["events"]]
    page = Page(browser, html)
    try:
        items = page.page.locator("#event-list .event")
        assert items.count() == sum(len(r["events"]) for r in ticks)
        items.nth(items.count() - 1).click()
        assert page.tick() == evented[-1]
        assert "now" in (items.nth(items.count() - 1).get_attribute("class") or "")
        marks = page.page.locator("#timeline .mark")
        marks.nth(1).click(force=True)
        assert page.tick() == ticks[int(marks.nth(1).get_attribute("data-index"))]["tick"]
        # the chart cursor follows the tick
        x = float(page.page.locator("#chart-cursor").get_attribute("x1"))
        assert x == pytest.approx(float(page.page.locator("#timeline-cursor").get_attribute("x1")))
        # play moves on by itself and stops at the last tick; the button toggles it
        page.page.keyboard.press("Home")
        page.page.locator("#play").click()
        page.page.wait_for_function(
            f"document.body.dataset.tick === '{ticks[-1]['tick']}' && "
            "document.getElementById('play').getAttribute('aria-pressed') === 'false'"
        )
        pressed = page.page.evaluate(
            """() => { const b = document.getElementById('play'); b.click(); const on = b.getAttribute(
                 'aria-pressed'); b.click(); return [on, b.getAttribute('aria-pressed')]; }"""
        )
        assert pressed == ["true", "false"]
        assert page.errors == []
    finally:
        page.close()


def test_a_screenshot_shows_the_tree(browser: Any, instant: tuple[Path, Path], tmp_path: Path) -> None:
    _, html = instant
    page = Page(browser, html)
    try:
        page.page.keyboard.press("End")
        shot = tmp_path / "report-case1.png"
        page.page.screenshot(path=str(shot), full_page=True)
        keep(shot)
        assert shot.stat().st_size > 20_000
        # what the browser drew: every node inside the tree panel, no two node shapes overlapping
        boxes = page.page.evaluate(
            """() => Array.from(document.querySelectorAll('#tree-svg g.node .shape')).map(e => {
                 const r = e.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; })"""
        )
        panel = page.page.locator("#tree").bounding_box()
        assert len(boxes) == 22
        for i, a in enumerate(boxes):
            assert panel["x"] <= a[0] and a[2] <= panel["x"] + panel["width"] + 1
            for b in boxes[i + 1 :]:
                assert not (a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]), (a, b)
        # the labels are readable: at least 9 px high on the screen
        size = page.page.evaluate(
            """() => { const t = document.querySelector('#tree-svg g.node.k-5 text');
                       return t.getBoundingClientRect().height; }"""
        )
        assert size >= 9
    finally:
        page.close()


@pytest.mark.sim
def test_a_sim_run_with_snapshots(browser: Any, tmp_path: Path) -> None:
    pytest.importorskip("pybullet")
    snaps = tmp_path / "snaps"
    trace, html = run_and_report(
        tmp_path,
        "case1-sim",
        [str(ROOT / "scenarios/case1.json"), "--snapshots", str(snaps)],
        ("--snapshots", str(snaps)),
    )
    ticks = ticks_of(trace)
    page = Page(browser, html)
    try:
        assert page.errors == []
        img = page.page.locator("#scene img")
        assert img.count() == 1
        assert (
            page.page.locator("#scene figcaption").text_content().startswith(("initial.png", "tick00001.png"))
        )
        first_src = img.get_attribute("src")
        assert first_src.startswith("data:image/png;base64,")
        page.page.keyboard.press("End")
        assert page.tick() == ticks[-1]["tick"]
        assert page.page.locator("#scene figcaption").text_content().startswith("final.png")
        assert img.get_attribute("src") != first_src or len(list(snaps.glob("*.png"))) == 1
        assert img.evaluate("e => e.complete && e.naturalWidth > 0")
        for path, status in ticks[-1]["statuses"].items():
            assert page.status(path) == status, path
        shot = tmp_path / "report-case1-sim.png"
        page.page.screenshot(path=str(shot), full_page=True)
        keep(shot)
    finally:
        page.close()
