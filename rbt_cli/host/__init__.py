"""The plugin host: everything rbt does about plugin code, in one package, around one explicit object.

A :class:`PluginHost` knows where each loaded plugin's code is (its file, or its package's folder), what
loading them had to say, and which stop signals came while a command ran. Its parts:

- ``loading``: finding and importing plugins, the API version, and the sandbox around their import and
  ``register()`` (the working folder and sys.stdout / sys.stderr restored);
- ``guard``: the wrappers around what a plugin hands to the registry, so that what it raises or returns
  is said as its fault;
- ``faults``: a fault during a run, traced to the plugin, hook, leaf and tick;
- ``attribution``: whose code a traceback is in, and what it raised, on one line;
- ``hooks``: Python's reports of an exception in a thread or a finaliser, as one line.

Each registry owns a host (``Registry.host``); the CLI makes one per command and gives it the signals
that come (``rbt_cli.commands._common``). Nothing here is process-wide.
"""

from __future__ import annotations

import signal

from rbt_cli.errors import Abort, plugin_failed
from rbt_cli.host.attribution import fault_text, plugin_frame

#: The plugin API this rbt provides. A plugin declaring a newer one is refused with a clear error.
API_VERSION = 1


class PluginHost:
    """The plugins of one command (or one library use of rbt): their files, their warnings, and the
    stop signals that came, which tell a user's Ctrl-C from a KeyboardInterrupt plugin code raised."""

    def __init__(self) -> None:
        #: where each plugin's code lives, by plugin name: a module's file, or a package's folder
        self.files: dict[str, str] = {}
        #: what loading the plugins has to say (a plugin that changed the working folder), for the CLI
        self.warnings: list[str] = []
        #: the stop signals that came (the CLI's and the run loop's handlers note them)
        self.signals: list[int] = []

    def note_file(self, plugin: str, where: str) -> None:
        self.files[plugin] = where

    # -- signals --------------------------------------------------------------------------------------
    def note_signal(self, signum: int) -> None:
        """A real signal arrived: a KeyboardInterrupt after it is the user's Ctrl-C, not plugin code's."""
        self.signals.append(signum)

    def last_signal(self) -> int | None:
        """The last stop signal that came (None: none)."""
        return self.signals[-1] if self.signals else None

    # -- faults ---------------------------------------------------------------------------------------
    def not_a_fault(self, e: BaseException) -> bool:
        """``e`` must go on up, whoever's code it passed through: an :class:`~rbt_cli.errors.Abort`, or a
        KeyboardInterrupt of a real Ctrl-C (a SIGINT arrived, or nothing records SIGINT, as in a
        library use of rbt). A KeyboardInterrupt that no signal explains was raised by plugin code."""
        if isinstance(e, Abort):
            return True
        if isinstance(e, KeyboardInterrupt):
            return bool(self.signals) or signal.getsignal(signal.SIGINT) is signal.default_int_handler
        return False

    def frame(self, e: BaseException) -> tuple[str, str]:
        """(plugin, hook) of the innermost frame of ``e``'s traceback in a plugin's code, or ('', '')."""
        return plugin_frame(e, self.files)

    def fault_line(self, e: BaseException) -> str | None:
        """``plugin 'X' failed in HOOK(): TEXT`` when plugin code raised ``e`` (none of rbt's own)."""
        if self.not_a_fault(e):
            return None
        plugin, hook = self.frame(e)
        if not plugin:
            return None
        return plugin_failed(plugin, hook, "", None, fault_text(e))


__all__ = ["API_VERSION", "PluginHost"]
