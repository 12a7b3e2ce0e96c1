"""One edge: the stop signals have one handler (``rbt_cli.edge.on_stop``) from the console script's
first instant to its last, inside a command as outside one; and one function turns an exception into
the exit code and the words, whether it comes inside a command or while the CLI starts."""

from __future__ import annotations

import contextlib
import errno
import signal
import sys
import types
from collections.abc import Iterator
from typing import Any

import pytest
import typer

from rbt_cli import edge, entry
from rbt_cli.commands._common import guarded
from rbt_cli.errors import ScenarioError


@contextlib.contextmanager
def _signals_kept() -> Iterator[None]:
    kept = {sig: signal.getsignal(sig) for sig in edge.STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in kept.items():
            signal.signal(sig, handler)


def _in_command(error: BaseException) -> int:
    @guarded
    def command() -> None:
        raise error

    with pytest.raises(typer.Exit) as e:
        command()
    return e.value.exit_code


def _at_start(monkeypatch: pytest.MonkeyPatch, error: BaseException) -> int:
    cli = types.ModuleType("rbt_cli.cli")

    def main() -> None:
        raise error

    cli.main = main  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "rbt_cli.cli", cli)
    with _signals_kept(), pytest.raises(SystemExit) as e:
        entry.main()
    assert isinstance(e.value.code, int)
    return e.value.code


@pytest.mark.parametrize(
    ("error", "code", "said"),
    [
        (ScenarioError("s.json: bad", hint="fix it"), 1, "error: s.json: bad\nhint: fix it\n"),
        (OSError(errno.ENOSPC, "No space left on device"), 1,
         "error: cannot write the output: No space left on device\n"),
        (OSError(errno.ENAMETOOLONG, "File name too long", "x" * 10), 1,
         f"error: {'x' * 10}: File name too long\n"),
        (KeyboardInterrupt(), 130, "interrupted\n"),
        (ValueError("oops"), 1,
         "internal error: ValueError: oops\n"
         "This is a bug in rbt. Re-run with RBT_DEBUG=1 for the traceback.\n"),
    ],
)  # fmt: skip
def test_inside_a_command_and_while_starting_an_error_ends_the_same(
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    error: BaseException,
    code: int,
    said: str,
) -> None:
    monkeypatch.delenv("RBT_DEBUG", raising=False)
    monkeypatch.setattr(edge, "quiet_stdout", lambda: None)  # the test's own stdout stays
    monkeypatch.setattr(edge, "signalled", [])
    assert _in_command(error) == code
    inside = capsys.readouterr().err
    assert _at_start(monkeypatch, error) == code
    assert capsys.readouterr().err == inside == said


def test_one_handler_takes_the_stop_signals_inside_and_outside_a_command() -> None:
    seen: list[Any] = []

    @guarded
    def command() -> None:
        seen.append([signal.getsignal(sig) for sig in edge.STOP_SIGNALS])

    with _signals_kept():
        for sig in edge.STOP_SIGNALS:  # as a terminal leaves them (nohup or `&` would ignore some)
            signal.signal(sig, signal.SIG_DFL)
        before = [signal.getsignal(sig) for sig in edge.STOP_SIGNALS]
        command()  # called in-process (as tests do): the handler for the command's time only
        assert seen == [[edge.on_stop] * 3]
        assert [signal.getsignal(sig) for sig in edge.STOP_SIGNALS] == before
        edge.install()  # as the console script does first
        command()
        assert seen[-1] == [edge.on_stop] * 3
        assert [signal.getsignal(sig) for sig in edge.STOP_SIGNALS] == [edge.on_stop] * 3


def test_an_inherited_ignore_stays_ignored_inside_and_outside_a_command() -> None:
    """Started under ``nohup`` (SIGHUP ignored) or as a background job of a script (SIGINT ignored),
    rbt keeps those ignored, in a command and from the console script's start: as a sweep's workers
    do."""
    seen: list[Any] = []

    @guarded
    def command() -> None:
        seen.append([signal.getsignal(sig) for sig in edge.STOP_SIGNALS])

    with _signals_kept():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGHUP, signal.SIG_IGN)
        command()
        edge.install()
        command()
        assert seen == [[signal.SIG_IGN, edge.on_stop, signal.SIG_IGN]] * 2


def test_a_stop_signal_in_a_command_is_noted_in_its_host_and_ends_it_as_ctrl_c(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from rbt_cli.commands._common import command_host

    hosts: list[Any] = []
    monkeypatch.setattr(edge, "signalled", [])

    @guarded
    def command() -> None:
        hosts.append(command_host())
        signal.raise_signal(signal.SIGTERM)

    with _signals_kept(), pytest.raises(typer.Exit) as e:
        command()
    assert e.value.exit_code == 128 + signal.SIGTERM
    assert hosts[0].signals == [signal.SIGTERM] and edge.signalled
    assert capsys.readouterr().err == "interrupted by SIGTERM\n"
