"""Faults during a run, traced to whose code raised them: a plugin's leaf, stimulus, priority function,
sensor or world is reported as that plugin's fault (which plugin, which leaf, which tick), and the run
ends cleanly as failed (reason ``plugin``), never as an internal error of rbt and never as a success.

Which plugin: the innermost frame of the traceback whose file is one of the plugin's
(``Registry.plugin_files``). Which leaf: the innermost behaviour (py_trees ``Behaviour``) on the stack.
An exception that is not a plugin's (a bug in rbt) is not a fault: it goes on up.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from types import TracebackType

from py_trees.behaviour import Behaviour

from rbt_cli.errors import PluginFault, PriorityFault, RunError

#: What plugin code may raise into the tick loop: any exception, and the two that would end the process
#: (a plugin calling sys.exit(0), or raising KeyboardInterrupt itself: a real Ctrl-C never raises in the
#: loop, it sets a flag).
FAULTS = (Exception, SystemExit, KeyboardInterrupt)

#: the longest exception text a fault line quotes
MAX_TEXT = 200


@dataclass(frozen=True)
class Fault:
    plugin: str  # '' when the fault is not in a plugin's code but names one (a RunError from a sensor)
    leaf: str
    tick: int
    text: str

    @property
    def message(self) -> str:
        where = f" in leaf '{self.leaf}'" if self.leaf else ""
        if not self.plugin:  # the text names the plugin already (a sensor's wrapper), or nobody can
            return f"{self.text} (tick {self.tick}{where})"
        return f"plugin '{self.plugin}' failed{where} at tick {self.tick}: {self.text}"


def _frames(tb: TracebackType | None) -> list[TracebackType]:
    out = []
    while tb is not None:
        out.append(tb)
        tb = tb.tb_next
    return out


def _owner(filename: str, files: Mapping[str, str]) -> str:
    try:
        path = os.path.realpath(filename)
    except (OSError, ValueError):
        return ""
    for name, where in files.items():
        if path == where or path.startswith(where.rstrip(os.sep) + os.sep):
            return name
    return ""


def _text(e: BaseException) -> str:
    if isinstance(e, SystemExit):
        text = f"SystemExit({e.code!r}): plugin code must not end the process"
    elif isinstance(e, KeyboardInterrupt):
        text = "KeyboardInterrupt raised by plugin code"
    elif isinstance(e, RunError):
        text = str(e)
    else:
        text = f"{type(e).__name__}: {e}"
    text = text.replace("\n", " ")
    return text if len(text) <= MAX_TEXT else text[: MAX_TEXT - 1] + "…"


def classify(
    e: BaseException, files: Mapping[str, str], tick: int, priority_provider: str = ""
) -> Fault | None:
    """The fault ``e`` is, raised while running tick ``tick``; None when it is nobody's but rbt's."""
    frames = _frames(e.__traceback__)
    plugin = ""
    for tb in reversed(frames):
        plugin = _owner(tb.tb_frame.f_code.co_filename, files)
        if plugin:
            break
    leaf = ""
    for tb in reversed(frames):
        me = tb.tb_frame.f_locals.get("self")
        if isinstance(me, Behaviour):
            leaf = me.name
            break
    if isinstance(e, PriorityFault):
        return Fault(priority_provider, "", tick, _text(e))
    if plugin:
        return Fault(plugin, leaf, tick, _text(e))
    if isinstance(e, PluginFault):  # a plugin sensor's, already named by its wrapper
        return Fault("", leaf, tick, _text(e))
    if isinstance(e, (SystemExit, KeyboardInterrupt)) and files:
        return Fault("", leaf, tick, _text(e))  # no frame of ours raises these in the loop
    return None
