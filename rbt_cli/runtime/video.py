"""``--video FILE.gif|.mp4``: the scene, filmed while the run goes, with a caption bar.

:class:`VideoWriter` is an :class:`~rbt_cli.runtime.observers.Observer`. It takes a frame at the start
and then whenever sim time passes the next frame time (``1/fps`` sim seconds apart, so the video plays
at sim speed), and one of the final state. Under each picture of the scene a caption bar says the tick,
the sim time, the loaded subtree, the top three priorities and the last event (kept on screen for
``event_hold`` sim seconds). Frames are streamed to the file: a GIF through Pillow (one palette from the
first frame; each later frame stores only the pixels that changed), an MP4 (H.264) through imageio-ffmpeg,
whose wheel bundles ffmpeg, into a hidden temporary file beside the target that is renamed into place
when the video is finished (also after Ctrl-C): the file is there whole or not at all. Nothing is
downloaded at run time. The libraries are the ``video`` extra: without them, constructing the
writer raises a :class:`~rbt_cli.errors.RunError` with the hint.

A world that does not :class:`~rbt_cli.worlds.base.Films` gets no file: ``frames`` stays 0 and
``reason`` says why. ``seconds``: wall time spent here (rendering and encoding), which the loop leaves out
of the run's wall time and real-time factor, as it does for snapshots.
"""

from __future__ import annotations

import contextlib
import os
import struct
import subprocess
import tempfile
import time
from pathlib import Path
from typing import IO, Any

import numpy as np

from rbt_cli.errors import Problem, RunError, UsageError
from rbt_cli.events import Outcome, describe
from rbt_cli.files import Staged, open_output
from rbt_cli.runtime.observers import Observer
from rbt_cli.runtime.records import TickRecord
from rbt_cli.scenario.model import Scenario
from rbt_cli.worlds.base import Films, World

#: File suffixes and the format each writes.
FORMATS = {".gif": "gif", ".mp4": "mp4"}
HINT = "pip install 'rbt-cli[video]'"
#: How long the GIF holds its final frame (ms) before it loops.
FINAL_HOLD_MS = 2000


def video_format(path: Path) -> str:
    """The format ``path``'s suffix names (``gif`` or ``mp4``); any other suffix is a usage error."""
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise UsageError(
            Problem(
                str(path),
                message=f"cannot tell the video format from {path.suffix or 'no suffix'!r}: "
                "use FILE.gif or FILE.mp4",
            )
        )
    return fmt


def check_video(path: Path) -> str:
    """What the CLI checks before a run: ``path``'s format (:func:`video_format`) and that its libraries
    are installed (else a :class:`~rbt_cli.errors.RunError` with the hint to install the extra)."""
    fmt = video_format(path)
    if Path(path).is_dir():  # found now, not when the finished video is renamed into place
        raise UsageError(f"--video: '{path}' is a folder, not a file")
    _require(fmt, path)
    return fmt


def _require(fmt: str, path: Path) -> None:
    """Import what ``fmt`` needs, or raise the extra's hint."""
    try:
        import PIL.ImageDraw  # noqa: F401

        if fmt == "mp4":
            import imageio_ffmpeg  # noqa: F401
    except ImportError as e:
        raise RunError(
            Problem(str(path), message=f"writing a video needs {e.name or 'a missing library'}"), hint=HINT
        ) from None


class VideoWriter(Observer):
    """Films the run into ``path`` (``.gif`` or ``.mp4``), ``width`` x ``height`` pixels per frame (the
    caption bar included), ``fps`` frames per sim second. ``frames``: frames written; ``reason``: why none
    were, when the world does not film. ``seconds``: wall time spent rendering and encoding."""

    def __init__(
        self,
        world: World,
        path: Path,
        fps: float = 10.0,
        width: int = 640,
        height: int = 480,
        event_hold: float = 1.0,
    ) -> None:
        self.path, self.fps, self.width, self.height, self.event_hold = (
            Path(path),
            fps,
            width,
            height,
            event_hold,
        )
        self.format = check_video(self.path)
        if not fps > 0:
            raise RunError(Problem(str(path), message=f"--fps must be positive, not {fps}"))
        if width < 64 or height < 64:
            raise RunError(Problem(str(path), message=f"a video frame of {width}x{height} is too small"))
        self.world = world
        self.frames = 0
        self.seconds = 0.0
        self.reason: str | None = None
        if not isinstance(world, Films):
            self.reason = f"the {type(world).__name__} does not film: no video written"
        self._next = 0.0
        self._last: TickRecord | None = None
        self._last_filmed = -1
        self._event = ""
        self._event_until = -1.0
        self._sink: _GifSink | _Mp4Sink | None = None
        self._bar_h, self._font, self._line_h = _caption_font(width, height)

    @property
    def caption_height(self) -> int:
        """The caption bar's height in pixels, at the bottom of every frame."""
        return self._bar_h

    # -- observer -------------------------------------------------------------------------------------
    def started(self, scenario: Scenario) -> None:
        self._shoot(None)

    def ticked(self, record: TickRecord) -> None:
        self._last = record
        if record.events:
            self._event = describe(record.events[-1])
            self._event_until = record.time + self.event_hold
        if record.time + 1e-9 >= self._next:
            self._shoot(record)

    def ending(self, outcome: Outcome) -> None:
        if outcome is Outcome.INTERRUPTED or self._last is None:
            return
        if self._last_filmed != self._last.tick:  # the end state, when the last tick was not filmed
            self._shoot(self._last, final=True)
        elif self._sink is not None:
            self._sink.hold_last()

    def close(self) -> None:
        if self._sink is not None:
            t = time.perf_counter()
            try:
                self._sink.close()
            finally:
                self._sink = None
                self.seconds += time.perf_counter() - t

    # -- frames ---------------------------------------------------------------------------------------
    def _shoot(self, record: TickRecord | None, final: bool = False) -> None:
        world = self.world
        if not isinstance(world, Films):
            return
        start = time.perf_counter()
        try:
            sim_t = record.time if record is not None else 0.0
            while self._next <= sim_t + 1e-9:
                self._next += 1.0 / self.fps
            scene = np.asarray(world.frame(self.width, self.height - self._bar_h), dtype=np.uint8)
            image = np.empty((self.height, self.width, 3), dtype=np.uint8)
            image[: scene.shape[0]] = scene[:, : self.width]
            image[scene.shape[0] :] = self._caption(record)
            if self._sink is None:
                self._sink = self._open()
            self._sink.write(image, final=final)
            self.frames += 1
            self._last_filmed = record.tick if record is not None else -1
        finally:
            self.seconds += time.perf_counter() - start

    def _open(self) -> _GifSink | _Mp4Sink:
        try:
            if self.format == "gif":
                return _GifSink(self.path, self.fps)
            return _Mp4Sink(self.path, self.fps, self.width, self.height)
        except OSError as e:
            raise RunError(Problem(str(self.path), message=f"cannot write the video: {e.strerror}")) from None

    def _caption(self, record: TickRecord | None) -> Any:
        from PIL import Image, ImageDraw

        bar = Image.new("RGB", (self.width, self._bar_h), (24, 26, 30))
        draw = ImageDraw.Draw(bar)
        if record is None:
            lines = ["tick 0  t=0.00 s  loaded: -", "", ""]
        else:
            top = sorted(
                ((n, p) for n, p in record.priorities.items() if p is not None), key=lambda np_: -np_[1]
            )[:3]
            lines = [
                f"tick {record.tick}  t={record.time:.2f} s  loaded: {record.loaded or '-'}",
                "priorities: " + ("  ".join(f"{n} {p:.2f}" for n, p in top) if top else "-"),
                self._event if record.time <= self._event_until else "",
            ]
        pad = max(2, self._line_h // 5)
        colours = [(235, 235, 235), (170, 200, 235), (250, 200, 110)]
        for i, (text, colour) in enumerate(zip(lines, colours, strict=True)):
            draw.text((pad * 2, pad + i * self._line_h), text, fill=colour, font=self._font)
        return np.asarray(bar, dtype=np.uint8)


def _caption_font(width: int, height: int) -> tuple[int, Any, int]:
    """The caption bar's height, Pillow's bundled default font sized for the frame, a line's height."""
    from PIL import ImageFont

    size = max(10, min(height // 24, width // 30))
    font: Any
    try:
        font = ImageFont.load_default(size=size)  # Pillow >= 10.1 with FreeType: a scalable bundled font
    except (TypeError, ImportError):  # pragma: no cover -- older Pillow / no FreeType: the bitmap font
        font = ImageFont.load_default()
        size = 11
    line_h = size + max(2, size // 4)
    bar_h = 3 * line_h + 2 * max(2, line_h // 5)
    return bar_h, font, line_h


class _GifSink:
    """A looping GIF written frame by frame (Pillow's GIF encoder, nothing kept but the last frame).

    The first frame's adaptive palette (255 colours, the 256th transparent) serves every frame; each
    later frame stores only the bounding box of the pixels that changed, the unchanged ones transparent."""

    TRANSPARENT = 255

    def __init__(self, path: Path, fps: float) -> None:
        self.path = path
        self.out = Staged(path)  # renamed into place whole by close(): never half a GIF
        try:
            self.file: IO[bytes] = self.out.open()
        except BaseException:
            self.out.abandon()
            raise
        self.delay_ms = max(
            20, round(1000.0 / fps / 10) * 10
        )  # GIF delays are centiseconds; < 20 ms plays slow
        self.palette: Any = None
        self.previous: Any = None
        self.pending: tuple[Any, tuple[int, int], bool] | None = None  # written when the next comes

    def write(self, rgb: Any, final: bool = False) -> None:
        from PIL import Image

        image = Image.fromarray(np.ascontiguousarray(rgb, dtype=np.uint8))
        if self.palette is None:
            self.palette = image.quantize(255, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
            colours = bytes(self.palette.getpalette()[: 3 * 255]).ljust(768, b"\0")
            w, h = image.size
            self.file.write(  # GIF89a, the logical screen with a 256-colour global table, loop forever
                b"GIF89a"
                + struct.pack("<HHBBB", w, h, 0xF7, 0, 0)
                + colours
                + b"!\xff\x0bNETSCAPE2.0\x03\x01\x00\x00\x00"
            )
        indexed = np.asarray(image.quantize(palette=self.palette, dither=Image.Dither.NONE), dtype=np.uint8)
        if self.previous is None:
            box, patch = (0, 0), indexed
        else:
            changed = indexed != self.previous
            if not changed.any():
                changed[0, 0] = True  # an empty frame still takes its time
            rows, cols = np.flatnonzero(changed.any(axis=1)), np.flatnonzero(changed.any(axis=0))
            y0, y1, x0, x1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
            patch = np.where(changed[y0:y1, x0:x1], indexed[y0:y1, x0:x1], self.TRANSPARENT).astype(np.uint8)
            box = (int(x0), int(y0))
        self.previous = indexed
        self._flush()
        self.pending = (patch, box, final)

    def hold_last(self) -> None:
        if self.pending is not None:
            self.pending = (self.pending[0], self.pending[1], True)

    def _flush(self) -> None:
        from PIL import GifImagePlugin, Image

        if self.pending is None:
            return
        patch, box, final = self.pending
        frame = Image.frombytes("P", (patch.shape[1], patch.shape[0]), patch.tobytes())
        duration = FINAL_HOLD_MS if final else self.delay_ms
        # disposal 1: leave the frame in place, the next one draws over it (its transparent pixels show it)
        params = {"duration": duration, "disposal": 1, "transparency": self.TRANSPARENT}
        for chunk in GifImagePlugin.getdata(frame, offset=box, **params):
            self.file.write(chunk)
        self.pending = None

    def close(self) -> None:
        try:
            with self.file:
                if self.palette is not None:
                    self._flush()
                    self.file.write(b";")
        except BaseException:
            self.out.abandon()
            raise
        self.out.commit()


class _Mp4Sink:
    """An H.264 MP4 (yuv420p, so players everywhere show it): raw RGB frames piped into the ffmpeg that
    the imageio-ffmpeg wheel bundles."""

    def __init__(self, path: Path, fps: float, width: int, height: int) -> None:
        import imageio_ffmpeg

        self.path = path
        self.out = Staged(path)  # ffmpeg writes here; close() renames it into place whole
        self.size = (width - width % 2, height - height % 2)  # yuv420p wants even sides
        w, h = self.size
        # a FIFO or a device is opened here, never waited on (a FIFO nobody reads is an error), and gets
        # a fragmented MP4, which needs no seeking back; a file gets the moov atom first (faststart)
        self.fd = open_output(self.out.path) if self.out.in_place else -1
        into, flags = (
            (f"pipe:{self.fd}", "frag_keyframe+empty_moov")
            if self.fd >= 0
            else (str(self.out.path), "+faststart")
        )
        command = [
            imageio_ffmpeg.get_ffmpeg_exe(),
            "-y", "-loglevel", "error", "-hide_banner",
            "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-",
            "-an", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "23", "-movflags", flags,
            "-f", "mp4", into,
        ]  # fmt: skip
        self.log = tempfile.TemporaryFile()  # noqa: SIM115 -- closed in close()
        try:
            self.process = subprocess.Popen(
                command,
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=self.log,
                start_new_session=True,  # Ctrl-C stops the run, not ffmpeg: the file is still finished
                pass_fds=(self.fd,) if self.fd >= 0 else (),
            )
        except BaseException:
            self._close_fd()
            self.out.abandon()
            raise
        self._close_fd()  # ffmpeg has its own copy
        if self.process.stdin is None:  # Popen(stdin=PIPE) always gives one; for the type checker
            raise RunError(Problem(str(path), message="cannot open a pipe to ffmpeg"))
        self.stdin: IO[bytes] = self.process.stdin

    def write(self, rgb: Any, final: bool = False) -> None:
        w, h = self.size
        try:
            self.stdin.write(np.ascontiguousarray(rgb[:h, :w], dtype=np.uint8).tobytes())
        except BrokenPipeError:
            self._fail()

    def hold_last(self) -> None:
        pass

    def _close_fd(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1

    def _fail(self) -> None:
        """Raise what ffmpeg said; the half-written file is removed. Once: close() after a failed
        write() has nothing left to do."""
        if self.log.closed:
            return
        with contextlib.suppress(BrokenPipeError):
            self.stdin.close()
        self.process.wait()
        self.out.abandon()
        self.log.seek(0)
        said = self.log.read().decode(errors="replace").strip().splitlines()
        self.log.close()
        raise RunError(
            Problem(str(self.path), message=f"ffmpeg could not write the video: {said[-1] if said else '?'}")
        )

    def close(self) -> None:
        if self.log.closed:  # a write() failed and said so
            return
        with contextlib.suppress(BrokenPipeError):
            self.stdin.close()
        if self.process.wait() != 0:
            self._fail()
        self.log.close()
        self.out.commit()
