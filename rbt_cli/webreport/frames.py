"""Scene frames for a report: ``--snapshots DIR`` PNGs and ``--video FILE.gif`` frames, each given the
tick it shows, as data URIs.

Snapshots are named by their tick (``initial.png`` before tick 1, ``tickNNNNN.png`` after tick N,
``final.png`` after the last); they are embedded as they are. A GIF of ``rbt run --video`` holds no
tick numbers (they are in its caption bar, as pixels), so its frames are given ticks the way the
video writer took them: one at the start, then one on the first tick whose sim time reaches the next
frame time (``1/fps`` sim seconds apart), and the end state. The fps is the GIF's frame delay
(a centisecond rounding of ``1000/fps`` ms), refined so the frame count matches, or ``--fps``.
Frames are scaled to ``width`` pixels and stored as WebP (JPEG when Pillow has no WebP); identical
consecutive frames are stored once.
"""

from __future__ import annotations

import base64
import hashlib
import io
import math
import os
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rbt_cli.errors import Problem
from rbt_cli.files import MAX_INPUT, refusal
from rbt_cli.webreport.inputs import ReportError, refused

_SNAPSHOT = re.compile(r"^tick(\d+)\.png$")
_PNG = b"\x89PNG\r\n\x1a\n"


@dataclass
class Frames:
    """Frames in tick order: ``ticks[i]`` is the tick after which ``images[i]`` (an index into
    ``uris``) shows the scene (0: before the first tick); ``labels[i]`` says what it is."""

    source: str
    ticks: list[float]
    images: list[int]
    labels: list[str]
    uris: list[str]

    def as_json(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "ticks": self.ticks,
            "images": self.images,
            "labels": self.labels,
            "uris": self.uris,
        }


def _uri(mime: str, data: bytes) -> str:
    return f"data:{mime};base64," + base64.b64encode(data).decode("ascii")


def _unfit(path: Path, home: Path, confined: bool) -> str:
    """Why the snapshot ``path`` is left out, or "": not a regular file or too big (:func:`refusal`);
    ``confined`` (a folder the trace named): also a file elsewhere, through a symbolic link, or with
    other hard links (it may be a file from anywhere)."""
    why = refusal(path, "a PNG")
    if why or not confined:
        return why
    if not Path(os.path.realpath(path)).is_relative_to(home):
        return "is outside the snapshots' folder (through a symbolic link)"
    if os.stat(path).st_nlink > 1:
        return "has other hard links (it may be a file from elsewhere)"
    return ""


def read_snapshots(folder: Path, last_tick: int, *, confined: bool = False) -> tuple[Frames, list[str]]:
    """The snapshots in ``folder`` (``rbt run --snapshots``) and notes on what was left out. Each is a
    regular file of at most :data:`MAX_INPUT` bytes, and so are they all together; ``confined`` (a
    folder a trace named, not the command line): each also inside ``folder`` (see :func:`_unfit`)."""
    shown = os.fspath(folder)
    if not folder.exists():
        raise ReportError(
            Problem(shown, message="does not exist (give the folder rbt run --snapshots wrote)")
        )
    if not folder.is_dir():
        raise ReportError(Problem(shown, message="is not a folder (rbt run --snapshots DIR writes a folder)"))
    found: list[tuple[float, int, str, Path]] = []  # (tick, rank at that tick, label, file)
    try:
        names = sorted(os.listdir(folder))
    except OSError as e:
        raise ReportError(Problem(shown, message=f"cannot be read: {e.strerror}")) from None
    notes: list[str] = []
    for name in names:
        m = _SNAPSHOT.match(name)
        if name == "initial.png":
            found.append((0.0, 0, "initial scene", folder / name))
        elif name == "final.png":  # at the last tick, after that tick's own snapshot
            found.append((float(last_tick), 2, "final scene", folder / name))
        elif m:
            tick = int(m.group(1))
            if tick > last_tick:
                notes.append(f"{name} is after the trace's last tick ({last_tick}): left out")
                continue
            found.append((float(tick), 1, f"after tick {tick}", folder / name))
    if not found:
        raise ReportError(
            Problem(shown, message="holds no snapshots (initial.png, tickNNNNN.png, final.png)")
        )
    found.sort(key=lambda f: (f[0], f[1]))
    home = Path(os.path.realpath(folder))
    kept: list[tuple[float, int, str, Path]] = []
    total = 0
    for entry in found:
        path = entry[3]
        why = _unfit(path, home, confined)
        if not why and total + path.stat().st_size > MAX_INPUT:
            why = f"would take the snapshots over {MAX_INPUT // 2**20} MiB together"
        if why:
            notes.append(f"{path.name} {why}: left out")
            continue
        total += path.stat().st_size
        kept.append(entry)
    if not kept:
        raise ReportError(Problem(shown, message="holds no snapshot that can be read: " + "; ".join(notes)))
    found = kept
    uris: list[str] = []
    for _, _, _, path in found:
        try:
            data = path.read_bytes()
        except OSError as e:
            raise ReportError(Problem(os.fspath(path), message=f"cannot be read: {e.strerror}")) from None
        if not data.startswith(_PNG):
            raise ReportError(Problem(os.fspath(path), message="is not a PNG"))
        uris.append(_uri("image/png", data))
    return (
        Frames(
            "snapshots",
            [t for t, _, _, _ in found],
            list(range(len(found))),
            [f"{p.name}: {label}" for _, _, label, p in found],
            uris,
        ),
        notes,
    )


def frame_ticks(times: Sequence[tuple[int, float]], fps: float) -> list[int]:
    """The tick each frame of ``rbt run --video`` shows, replaying its writer over ``(tick, sim time)``:
    0 for the first (before tick 1), then the first tick reaching each frame time, then the end."""
    out = [0]
    step = 1.0 / fps
    due = step
    filmed = 0
    for tick, t in times:
        if t + 1e-9 >= due:
            while due <= t + 1e-9:
                due += step
            out.append(tick)
            filmed = tick
    if times and filmed != times[-1][0]:
        out.append(times[-1][0])
    return out


def _fps_for(count: int, delay_ms: int, times: Sequence[tuple[int, float]]) -> float | None:
    """The fps whose replay gives ``count`` frames, among those the GIF's (centisecond-rounded) delay
    allows: round values first (people film at 10 or 15 fps, not 14.3), each tier nearest to
    ``1000 / delay_ms``; None when none does."""
    nominal = 1000.0 / delay_ms
    lo, hi = 1000.0 / (delay_ms + 5), 1000.0 / max(1.0, delay_ms - 5)
    for step in (1.0, 0.5, 0.1, 0.01):
        grid = [
            k * step for k in range(math.ceil(lo / step), math.floor(hi / step) + 1) if lo < k * step <= hi
        ]
        if step == 0.01:
            grid.append(nominal)
        matching = [f for f in grid if f > 0 and len(frame_ticks(times, f)) == count]
        if matching:
            return min(matching, key=lambda f: abs(f - nominal))
    return None


def _encoder() -> tuple[str, str]:
    from PIL import features

    return ("WEBP", "image/webp") if features.check("webp") else ("JPEG", "image/jpeg")


def read_gif(
    path: Path, times: Sequence[tuple[int, float]], *, fps: float | None = None, width: int = 480
) -> tuple[Frames, list[str]]:
    """The frames of the GIF at ``path`` (``rbt run --video FILE.gif``) with their ticks, and notes."""
    shown = os.fspath(path)
    if not path.exists():
        raise ReportError(Problem(shown, message="does not exist (give the GIF rbt run --video wrote)"))
    error = refused(path, "a GIF")
    if error:
        raise error
    try:
        from PIL import Image, UnidentifiedImageError
    except ImportError:
        raise ReportError(
            Problem(shown, message="reading a video needs Pillow"), hint="pip install 'rbt-cli[video]'"
        ) from None
    try:
        with warnings.catch_warnings():  # a frame of a billion pixels is not rbt's: refused, not decoded
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            image = Image.open(path)
    except (
        UnidentifiedImageError,
        OSError,
        Image.DecompressionBombWarning,
        Image.DecompressionBombError,
    ) as e:
        message = "is not an image" if isinstance(e, UnidentifiedImageError) else f"cannot be read: {e}"
        raise ReportError(Problem(shown, message=message)) from None
    notes: list[str] = []
    with image:
        if image.format != "GIF":
            raise ReportError(Problem(shown, message=f"is a {image.format} image, not a GIF"))
        count = int(getattr(image, "n_frames", 1))
        delay = int(image.info.get("duration") or 100)
        if fps is None:
            fps = _fps_for(count, delay, times)
            if fps is None:
                fps = 1000.0 / delay
                notes.append(
                    f"{path.name}: {count} frames do not match the trace at {fps:g} fps (from another "
                    "run, or cut?): frames are shown in order, from the start; pass --fps"
                )
        ticks = frame_ticks(times, fps)
        fmt, mime = _encoder()
        uris: list[str] = []
        seen: dict[bytes, int] = {}
        images: list[int] = []
        frame_tick: list[float] = []
        labels: list[str] = []
        last_image = -1
        for i in range(count):
            try:
                image.seek(i)
                rgb = image.convert("RGB")
            except (OSError, EOFError, ValueError) as e:
                notes.append(f"{path.name}: frame {i + 1} cannot be read ({e}): the frames after it left out")
                break
            tick = ticks[i] if i < len(ticks) else ticks[-1]
            key = hashlib.blake2b(rgb.tobytes(), digest_size=16).digest()
            k = seen.get(key)
            if k is None:
                if width and rgb.width > width:
                    rgb = rgb.resize(
                        (width, round(rgb.height * width / rgb.width)), Image.Resampling.BILINEAR
                    )
                buf = io.BytesIO()
                rgb.save(
                    buf, fmt, quality=78, **({"method": 2} if fmt == "WEBP" else {})
                )  # 2: twice as fast as 4
                k = seen[key] = len(uris)
                uris.append(_uri(mime, buf.getvalue()))
            if k == last_image and frame_tick:  # the scene did not change: no new frame
                continue
            last_image = k
            images.append(k)
            frame_tick.append(float(tick))
            labels.append(f"{path.name}: frame {i + 1} of {count}")
    if len(ticks) < count:
        notes.append(f"{path.name}: {count - len(ticks)} frames after the trace's last tick share its tick")
    return Frames("video", frame_tick, images, labels, uris), notes
