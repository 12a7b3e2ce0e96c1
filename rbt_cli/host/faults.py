"""Faults during a run, traced to whose code raised them: a plugin's leaf, stimulus, priority function,
sensor or world is reported as that plugin's fault (which plugin, which hook, which leaf, which tick),
and the run ends cleanly as failed (reason ``plugin``), never as an internal error of rbt and never as
a success.

Which plugin and which hook: the innermost frame of the traceback whose file is one of the plugin's
(``PluginHost.files``), and that frame's function (``update()``, ``sense()``). Which leaf: the
innermost behaviour (py_trees ``Behaviour``) on the stack. A bad value a plugin returned is found at
the boundary (``rbt_cli.host.guard``), which raises :class:`~rbt_cli.errors.PluginFault` naming all of
it. What plugin code may raise is anything: every ``BaseException`` (SystemExit, KeyboardInterrupt,
GeneratorExit, its own subclasses), but an :class:`~rbt_cli.errors.Abort` and a real Ctrl-C
(:meth:`~rbt_cli.host.PluginHost.not_a_fault`). An exception that is not a plugin's (a bug in rbt) is not a
fault: it goes on up.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from py_trees.behaviour import Behaviour

from rbt_cli.errors import PluginFault, PriorityFault, plugin_failed
from rbt_cli.host.attribution import fault_text, frames, owner

if TYPE_CHECKING:
    from rbt_cli.host import PluginHost

#: What plugin code may raise into rbt: anything. Guards catch it, then :func:`classify` decides (an
#: Abort, a real Ctrl-C and rbt's own exceptions go on up).
FAULTS = (BaseException,)


@dataclass(frozen=True)
class Fault:
    plugin: str  # '' when the fault is not in a plugin's code (a NaN priority of the built-in eps)
    leaf: str
    tick: int
    text: str
    hook: str = ""
    what: str = ""

    @property
    def untimed(self) -> str:
        """The message without its tick (a fault while halting or closing, after the ticks)."""
        if not self.plugin:
            return self.text
        what = self.what or (f"of leaf '{self.leaf}'" if self.leaf else "")
        return plugin_failed(self.plugin, self.hook, what, None, self.text)

    @property
    def message(self) -> str:
        if not self.plugin:  # nobody's code to name: the text says what went wrong
            where = f" in leaf '{self.leaf}'" if self.leaf else ""
            return f"{self.text} (tick {self.tick}{where})"
        what = self.what or (f"of leaf '{self.leaf}'" if self.leaf else "")
        return plugin_failed(self.plugin, self.hook, what, self.tick, self.text)


def leaf_of(e: BaseException) -> str:
    """The name of the innermost behaviour on ``e``'s stack, or ''."""
    return _leaf(e, {})[0]


def _leaf(e: BaseException, files: Mapping[str, str]) -> tuple[str, str]:
    """The innermost behaviour on ``e``'s stack and how a fault names it: ``of leaf 'X'`` for a leaf of
    a plugin's, ``called by leaf 'X'`` for one of rbt's (the Emphasizer calling a priority function)."""
    for tb in reversed(frames(e.__traceback__)):
        me = tb.tb_frame.f_locals.get("self")
        if isinstance(me, Behaviour):
            module = sys.modules.get(type(me).__module__)
            ours = owner(getattr(module, "__file__", "") or "", files) == "" if files else False
            return me.name, f"called by leaf '{me.name}'" if ours else f"of leaf '{me.name}'"
    return "", ""


def classify(e: BaseException, host: PluginHost, tick: int, priority_provider: str = "") -> Fault | None:
    """The fault ``e`` is, raised while running tick ``tick``; None when it is nobody's but rbt's (or
    an Abort, or a real Ctrl-C: they go on up)."""
    if host.not_a_fault(e):
        return None
    files = host.files
    leaf, said = _leaf(e, files)
    if isinstance(e, PriorityFault):
        return Fault(priority_provider, "", tick, fault_text(e))
    if isinstance(e, PluginFault):  # found at the boundary: it names the plugin and the hook itself
        return Fault(e.plugin, leaf, tick, e.text, e.hook, e.what or said)
    plugin, hook = host.frame(e)
    if plugin:
        return Fault(plugin, leaf, tick, fault_text(e), hook, said)
    if isinstance(e, (SystemExit, KeyboardInterrupt)) and files:
        return Fault("", leaf, tick, fault_text(e))  # no frame of ours raises these in the loop
    return None
