"""The plugin host: one explicit object per registry (and per command), no process-wide plugin state."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import rbt_cli.errors
from rbt_cli import plugin
from rbt_cli.builtin import builtin_registry, make_registry
from rbt_cli.host import PluginHost
from rbt_cli.tree.registry import Registry

PACKAGE = Path(rbt_cli.errors.__file__).parent


def test_each_registry_knows_only_the_code_of_its_own_plugins(tmp_path: Path) -> None:
    path = tmp_path / "half.py"
    path.write_text("def register(r):\n    r.priority('half', lambda t, lo, hi: 0.5)\n")
    loaded = make_registry([str(path)], entry_points=False)
    assert loaded.host.files == {str(path): str(path.resolve())}
    assert builtin_registry().host.files == {}  # a registry made after it is not told of it
    assert Registry().host is not Registry().host


def test_a_registry_loads_its_plugins_into_the_host_it_is_given(tmp_path: Path) -> None:
    path = tmp_path / "half.py"
    path.write_text("def register(r):\n    r.priority('half', lambda t, lo, hi: 0.5)\n")
    host = PluginHost()
    reg = make_registry([str(path)], entry_points=False, host=host)
    assert reg.host is host and list(host.files) == [str(path)]


def test_the_error_module_holds_no_state() -> None:
    """errors.py is the error family: no list, dict or set at module level (plugin files and signals
    are the host's)."""
    state = [name for name, v in vars(rbt_cli.errors).items() if isinstance(v, (list, dict, set))]
    assert [n for n in state if not n.startswith("__")] == []


def test_there_is_one_registry_and_one_builtin_registry() -> None:
    assert plugin.Registry is Registry
    found = re.compile(r"^\s*(?:def|class) (builtin_registry|Registry)\b", re.MULTILINE)
    defined = [
        f"{path.relative_to(PACKAGE)}:{name}"
        for path in PACKAGE.rglob("*.py")
        for name in found.findall(path.read_text(encoding="utf-8"))
    ]
    assert sorted(defined) == ["builtin.py:builtin_registry", "tree/registry.py:Registry"]


def test_after_a_stop_the_process_pools_ignored_pipe_errors_are_not_said(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """A stop ending a parallel sweep can leave ProcessPoolExecutor's finaliser closing a pipe one of
    its threads closed (EBADF, which Python can only ignore): nothing for the user after a Ctrl-C. The
    same error without a stop, or from a plugin's finaliser after one, is said."""
    import errno
    from multiprocessing.connection import Connection
    from types import SimpleNamespace

    from rbt_cli.host import hooks

    def ignored(host: PluginHost, obj: object, e: BaseException) -> str:
        hooks._ignored(lambda: host, SimpleNamespace(exc_value=e, object=obj))
        return capsys.readouterr().err

    class PluginObject:
        def __del__(self) -> None: ...

    stopped, calm = PluginHost(), PluginHost()
    stopped.note_signal(2)
    ebadf = OSError(errno.EBADF, "Bad file descriptor")
    assert ignored(stopped, Connection.__del__, ebadf) == ""
    said = "warning: an exception was ignored (OSError: [Errno 9] Bad file descriptor)\n"
    assert ignored(calm, Connection.__del__, ebadf) == said
    assert ignored(stopped, PluginObject.__del__, ebadf) == said
    assert ignored(stopped, Connection.__del__, ValueError("x")) == (
        "warning: an exception was ignored (ValueError: x)\n"
    )
