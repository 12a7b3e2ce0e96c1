"""``VideoWriter``: a short sim run filmed to GIF and MP4, read back; the instant world films nothing."""

from __future__ import annotations

import gc
import os
import warnings
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rbt_cli.builtin import builtin_registry
from rbt_cli.errors import RunError, UsageError
from rbt_cli.files import default_mode
from rbt_cli.runtime import RunOptions, RunResult, run_scenario
from rbt_cli.runtime.loop import open_world
from rbt_cli.runtime.observers import Observer
from rbt_cli.runtime.records import TickRecord
from rbt_cli.runtime.video import VideoWriter

PIL = pytest.importorskip("PIL.Image")
imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")

TICKS = 60  # at 30 Hz: ticks at t = 0 .. 59/30 s


def film(
    load_shipped: Any, path: Path, kind: str = "sim", also: Sequence[Observer] = (), **kw: Any
) -> tuple[VideoWriter, RunResult]:
    sc, index = load_shipped("case2", kind=kind)
    sc = replace(sc, kind=kind)
    registry = builtin_registry()
    world = open_world(sc, registry)
    video = VideoWriter(world, path, **kw)
    options = RunOptions(max_ticks=TICKS)
    result = run_scenario(sc, index, registry, options, world=world, observers=[video, *also])
    return video, result


class Listing(Observer):
    """What the video's folder holds at tick 30, mid-run."""

    def __init__(self, folder: Path) -> None:
        self.folder, self.seen = folder, [""]

    def ticked(self, record: TickRecord) -> None:
        if record.tick == 30:
            self.seen = sorted(os.listdir(self.folder))


def expected_frames(fps: float) -> int:
    """One at the start, one per 1/fps sim seconds passed by a tick, and the final state."""
    last = (TICKS - 1) / 30
    periodic = sum(1 for k in range(1, 1000) if k / fps <= last + 1e-9)
    final = 0 if abs(round(last * fps) - last * fps) < 1e-9 else 1
    return 1 + periodic + final


def caption_is_drawn(frame: Any, video: VideoWriter) -> None:
    bar = np.asarray(frame)[-video.caption_height :]
    assert bar.shape[0] >= 30 and (bar > 150).any(axis=2).sum() > 100, "the caption bar looks blank"


@pytest.mark.sim
def test_a_short_run_makes_a_gif_at_the_fps_rule(load_shipped, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from PIL import Image

    path = tmp_path / "run.gif"
    video, result = film(load_shipped, path, fps=10.0, width=240, height=180)
    assert result.ticks == TICKS and video.reason is None
    assert video.frames == expected_frames(10.0) == 21  # about 20: 2 s at 10 frames per sim second
    with Image.open(path) as im:
        assert im.n_frames == video.frames and im.size == (240, 180)
        assert im.info["duration"] == 100 and im.info["loop"] == 0
        for i in (0, im.n_frames - 1):
            im.seek(i)
            caption_is_drawn(im.convert("RGB"), video)
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
        im.seek(im.n_frames - 1)
        assert (np.asarray(im.convert("RGB")) != first).any(), "the arm moved: frames differ"
    # rendering (the world's render_s: only the video rendered) and encoding are counted, and left
    # out of the run's wall time, which still holds all its stepping (it came out negative)
    assert video.seconds >= result.world_stats["render_s"] > 0
    assert result.wall_time_s >= result.step_s > 0


@pytest.mark.sim
def test_a_short_run_makes_an_mp4(load_shipped, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "run.mp4"
    video, _ = film(load_shipped, path, fps=5.0, width=160, height=128)
    assert video.frames == expected_frames(5.0) == 11
    with warnings.catch_warnings():  # imageio-ffmpeg's reader leaves a pipe to the garbage collector
        warnings.simplefilter("ignore", ResourceWarning)
        reader = imageio_ffmpeg.read_frames(str(path))
        meta = next(reader)
        frames = [np.frombuffer(f, dtype=np.uint8).reshape(128, 160, 3) for f in reader]
        reader.close()
        del reader
        gc.collect()
    assert tuple(meta["size"]) == (160, 128) and meta["fps"] == 5
    assert len(frames) == video.frames
    caption_is_drawn(frames[-1], video)
    assert video.seconds > 0


@pytest.mark.sim
@pytest.mark.parametrize("name", ["run.gif", "run.mp4"])
def test_the_video_is_there_whole_or_not_at_all(load_shipped, tmp_path: Path, name: str) -> None:  # type: ignore[no-untyped-def]
    folder = tmp_path / "films"
    folder.mkdir()
    listing = Listing(folder)
    film(load_shipped, folder / name, also=[listing], fps=5.0, width=96, height=96)
    assert (
        len(listing.seen) == 1
        and listing.seen[0].startswith(f".{name}.")
        and listing.seen[0].endswith(".tmp")
    )
    assert sorted(os.listdir(folder)) == [name]  # renamed into place; no temporary file left
    assert (folder / name).stat().st_mode & 0o777 == default_mode()


@pytest.mark.sim
def test_a_failing_encoder_leaves_no_file(load_shipped, tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", lambda: "/bin/false")
    (tmp_path / "run.mp4").write_bytes(b"an older video")
    with pytest.raises(RunError, match="ffmpeg could not write the video"):
        film(load_shipped, tmp_path / "run.mp4", fps=5.0, width=96, height=96)
    assert sorted(os.listdir(tmp_path)) == ["run.mp4"]  # the older file is as it was, no temporary file
    assert (tmp_path / "run.mp4").read_bytes() == b"an older video"


def test_the_instant_world_films_nothing_and_says_why(load_shipped, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "run.gif"
    video, result = film(load_shipped, path, kind="instant")
    assert result.outcome == "goal"
    assert video.frames == 0 and not path.exists()
    assert video.reason is not None and "does not film" in video.reason


@pytest.mark.parametrize("name", ["run.avi", "run", "run.png"])
def test_a_bad_suffix_is_an_error_before_the_run(load_shipped, tmp_path: Path, name: str) -> None:  # type: ignore[no-untyped-def]
    sc, _ = load_shipped("case2", kind="instant")
    world = open_world(replace(sc, kind="instant"), builtin_registry())
    with pytest.raises(UsageError, match=r"video format .*FILE\.gif or FILE\.mp4"):
        VideoWriter(world, tmp_path / name)
    assert not (tmp_path / name).exists()


def test_a_missing_library_names_the_extra(load_shipped, tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import sys

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    sc, _ = load_shipped("case2", kind="instant")
    world = open_world(replace(sc, kind="instant"), builtin_registry())
    with pytest.raises(RunError) as e:
        VideoWriter(world, tmp_path / "run.mp4")
    assert e.value.hint == "pip install 'rbt-cli[video]'"


@pytest.mark.sim
def test_run_video_through_the_cli(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from rbt_cli.cli import app

    out = tmp_path / "films" / "run.gif"
    args = [
        "run",
        str(Path(__file__).resolve().parents[2] / "scenarios/case2.json"),
        "--max-ticks",
        "30",
        "--video",
        str(out),
    ]
    result = CliRunner().invoke(app, [*args, "--video-size", "128x96"])
    assert result.exit_code == 1, result.output  # the budget ends it: 1 s of sim time
    assert f"video in {out}" in result.stdout
    from PIL import Image

    with Image.open(out) as im:
        assert im.size == (128, 96) and im.n_frames >= 10
    bad = CliRunner().invoke(app, [*args[:-1], str(tmp_path / "run.avi")])
    assert bad.exit_code == 2 and "use FILE.gif or FILE.mp4" in bad.stderr
    small = CliRunner().invoke(app, [*args, "--video-size", "10x10"])
    assert small.exit_code == 2 and "--video-size takes WIDTHxHEIGHT" in small.stderr
