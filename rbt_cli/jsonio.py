"""Strict JSON reading (RFC 8259): UTF-8 only (a BOM is ignored), no NaN/Infinity, no duplicate keys.

Returns problems instead of raising, so callers can report every file's problems at once.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

from rbt_cli.errors import Problem


class _Strict(ValueError):
    pass


def _no_constants(name: str) -> Any:
    raise _Strict(f"{name} is not valid JSON (RFC 8259 has no NaN or Infinity)")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise _Strict(f"duplicate key '{k}'")
        out[k] = v
    return out


def parse_json(shown: str, raw: bytes) -> tuple[Any, list[Problem]]:
    """Parse bytes strictly. ``shown`` is the file name used in problems."""
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff") or (len(raw) >= 2 and (raw[0] == 0 or raw[1] == 0)):
        return None, [Problem(shown, message="is not UTF-8 (UTF-16 or UTF-32 is not allowed; save it as UTF-8)")]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        return None, [Problem(shown, message=f"invalid UTF-8 byte 0x{raw[e.start]:02x} at offset {e.start}")]
    try:
        data = json.loads(text, parse_constant=_no_constants, object_pairs_hook=_no_duplicates)
    except _Strict as e:
        return None, [Problem(shown, message=str(e))]
    except json.JSONDecodeError as e:
        return None, [Problem(shown, message=f"invalid JSON at line {e.lineno} column {e.colno}: {e.msg}")]
    except RecursionError:
        return None, [Problem(shown, message="JSON is nested too deeply to read")]
    except ValueError as e:
        return None, [Problem(shown, message=f"invalid JSON: {e}")]
    return data, []


def read_json(path: Path, *, max_bytes: int) -> tuple[Any, list[Problem]]:
    """Read a regular file (never a FIFO or device; not over ``max_bytes``, checked before reading)."""
    shown = str(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None, [Problem(shown, message="does not exist")]
    except OSError as e:
        return None, [Problem(shown, message=f"cannot be read: {e.strerror}")]
    if stat.S_ISLNK(st.st_mode):
        return None, [Problem(shown, message="is a symbolic link; refusing to follow it")]
    if not stat.S_ISREG(st.st_mode):
        return None, [Problem(shown, message="is not a regular file")]
    if st.st_size > max_bytes:
        return None, [Problem(shown, message=f"is {st.st_size:,} bytes, over the limit of {max_bytes:,}; not read")]
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOFOLLOW", 0))
        with os.fdopen(fd, "rb") as f:
            raw = f.read(max_bytes + 1)
    except OSError as e:
        return None, [Problem(shown, message=f"cannot be read: {e.strerror}")]
    return parse_json(shown, raw)
