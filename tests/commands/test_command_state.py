"""What a command keeps while it runs (its plugin host, the stdout its JSON document goes to) is its
context's, not the process's: a command running at the same time in another thread has its own."""

from __future__ import annotations

import io
import sys
import threading
from typing import Any

from rbt_cli.commands import _common


def test_a_command_in_another_thread_has_its_own_host_and_stdout(monkeypatch: Any) -> None:
    seen: dict[str, Any] = {}
    inside, done = threading.Event(), threading.Event()

    @_common.guarded
    def other() -> None:
        seen["other"] = (_common.command_host(), _common.machine_stdout())
        inside.set()
        done.wait(10)

    @_common.guarded
    def command() -> None:
        seen["command"] = (_common.command_host(), _common.machine_stdout())
        monkeypatch.setattr(sys, "stdout", io.StringIO())  # the other command's stdout, when it starts
        worker = threading.Thread(target=other)
        worker.start()
        assert inside.wait(10)
        try:  # while the other command runs, this one's host and stdout are still its own
            assert (_common.command_host(), _common.machine_stdout()) == seen["command"]
        finally:
            done.set()
            worker.join()

    command()
    assert seen["other"][0] is not seen["command"][0] and seen["other"][1] is not seen["command"][1]
