"""Loading plugins: every ``rbt.plugins`` and ``rbt.worlds`` entry point, then each ``--plugin`` module
(a module name, importable from the current folder too, or a path to a ``.py`` file), each into a
registry, credited to it; the sandbox around its import and its ``register()``.

A plugin is a module with ``def register(registry: Registry) -> None`` and, optionally,
``RBT_PLUGIN_API = N``: the plugin API version it was written for (``rbt_cli.host.API_VERSION``).
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import importlib.util
import inspect
import os
import sys
from collections.abc import Callable, Iterable
from importlib import metadata
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Protocol

from rbt_cli.errors import RbtError, RunError
from rbt_cli.host import API_VERSION
from rbt_cli.host.attribution import fault_text
from rbt_cli.text import escape
from rbt_cli.worlds.base import WorldKind

if TYPE_CHECKING:
    from rbt_cli.host import PluginHost

#: Entry-point groups: ``rbt.plugins`` names a module (or a register function); ``rbt.worlds`` names a
#: WorldKind object (or a module or function that registers one).
ENTRY_POINT_GROUPS = ("rbt.plugins", "rbt.worlds")


class Registrar(Protocol):
    """What loading needs of a registry (``rbt_cli.tree.registry.Registry``)."""

    host: PluginHost
    plugins: list[str]

    def providing(self, name: str) -> contextlib.AbstractContextManager[None]: ...

    def world(self, kind: WorldKind) -> None: ...


@functools.cache
def _entry_points() -> tuple[metadata.EntryPoint, ...]:
    """The installed plugin entry points (scanning them costs milliseconds: once per process)."""
    return tuple(ep for group in ENTRY_POINT_GROUPS for ep in metadata.entry_points(group=group))


def _file_of(name: str) -> Path | None:
    """The ``.py`` file ``--plugin name`` names, or None when it names a module; a folder, or a file
    that is not Python, is refused in words."""
    if not (name.endswith(".py") or "/" in name or "\\" in name or Path(name).is_dir()):
        return None
    path = Path(name)
    if path.is_dir():
        raise RunError(f"plugin '{name}' is a folder: name a .py file, or the module (a package by its name)")
    if not path.is_file():
        raise RunError(f"plugin '{name}' could not be loaded: FileNotFoundError: no plugin file '{name}'")
    if path.suffix != ".py":
        raise RunError(f"plugin '{name}' is not a .py file: name a Python file, or a module by its name")
    return path


def _import(name: str, path: Path | None, host: PluginHost) -> Any:
    """A module by name (importable from the current folder too), or a ``.py`` file by path. Its file
    is known before its code runs, so a fault at import is traced to it."""
    if path is not None:
        module_name = f"rbt_plugin_{path.stem}"
        spec = importlib.util.spec_from_file_location(module_name, path)
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot import '{name}'")
        host.note_file(name, str(path.resolve()))
        module = importlib.util.module_from_spec(spec)
        sys.modules[module_name] = module
        spec.loader.exec_module(module)
        return module
    if "" not in sys.path and str(Path.cwd()) not in sys.path:
        sys.path.append(str(Path.cwd()))  # `--plugin my_plugin` finds ./my_plugin.py
    try:
        found = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        found = None
    if found is not None and found.origin and found.origin not in ("built-in", "frozen"):
        origin = Path(found.origin).resolve()
        host.note_file(name, str(origin.parent if origin.name == "__init__.py" else origin))
    return importlib.import_module(name)


def _note_files(host: PluginHost, name: str, obj: Any) -> None:
    """Remember where plugin ``name``'s code is: its module's file (a package: its folder)."""
    module = obj if isinstance(obj, ModuleType) else sys.modules.get(getattr(obj, "__module__", "") or "")
    file = getattr(module, "__file__", None) if module is not None else None
    if file:
        path = Path(file).resolve()
        host.note_file(name, str(path.parent if path.name == "__init__.py" else path))


class _Watch:
    """What a plugin's import and register() may not change for the rest of the run: the working folder
    (restored, with a warning: the scenario's paths are relative to it) and sys.stdout / sys.stderr
    (restored, with a warning; one the plugin closed is its fault: rbt could print nothing)."""

    def __init__(self, host: PluginHost, name: str) -> None:
        self.host, self.name = host, name
        try:
            self.cwd: str | None = os.getcwd()
        except OSError:
            self.cwd = None
        self.streams = (sys.stdout, sys.stderr)

    def restore(self) -> None:
        name, warnings = escape(self.name), self.host.warnings
        try:
            now: str | None = os.getcwd()
        except OSError:
            now = None
        if self.cwd is not None and now != self.cwd:
            os.chdir(self.cwd)
            warnings.append(f"plugin '{name}' changed the working folder to '{escape(str(now))}'; restored")
        for attr, before in zip(("stdout", "stderr"), self.streams, strict=True):
            if getattr(sys, attr) is not before:
                setattr(sys, attr, before)
                warnings.append(f"plugin '{name}' replaced sys.{attr}; restored")
            if getattr(before, "closed", False):
                raise RunError(f"plugin '{name}' closed sys.{attr}: rbt cannot write its output")


def load_plugins(registry: Registrar, modules: Iterable[str] = (), *, entry_points: bool = True) -> list[str]:
    """Let plugins add to ``registry``: every ``rbt.plugins`` entry point, then each ``modules`` name.
    Returns the names loaded. A plugin that fails to load or to register is a RunError naming it;
    whatever it raises (SystemExit, KeyboardInterrupt, any BaseException) is its fault, never an exit.
    A plugin named twice (the same file or module) is loaded once."""
    host = registry.host
    targets: list[tuple[str, Callable[[], Any]]] = []
    if entry_points:
        targets.extend((ep.name, ep.load) for ep in _entry_points())
    seen: set[str] = set(registry.plugins)
    for name in modules:
        path = _file_of(name)
        key = f"file:{path.resolve()}" if path is not None else f"module:{name}"
        if key in seen:
            continue
        seen.add(key)
        targets.append((name, functools.partial(_import, name, path, host)))
    for name, load in targets:
        if name in registry.plugins:
            continue
        watch = _Watch(host, name)
        try:
            obj = load()
        except RbtError:
            raise
        except BaseException as e:  # a third-party import can fail in any way; report it
            if host.not_a_fault(e):
                raise
            raise RunError(f"plugin '{name}' could not be loaded: {fault_text(e)}") from None
        finally:
            watch.restore()
        _note_files(host, name, obj)
        wanted = getattr(obj, "RBT_PLUGIN_API", API_VERSION) if isinstance(obj, ModuleType) else API_VERSION
        if not isinstance(wanted, int) or isinstance(wanted, bool) or wanted > API_VERSION:
            raise RunError(
                f"plugin '{name}' needs plugin API {wanted!r}; this rbt provides API {API_VERSION} "
                f"(upgrade rbt, or use a release of the plugin made for API {API_VERSION})"
            )
        if isinstance(obj, WorldKind):  # an rbt.worlds entry point naming the kind itself
            with registry.providing(name):
                registry.world(obj)
            registry.plugins.append(name)
            continue
        register = getattr(obj, "register", obj)
        if not callable(register):
            raise RunError(f"plugin '{name}' has no register(registry) function")
        if inspect.iscoroutinefunction(register) or inspect.isasyncgenfunction(register):
            raise RunError(f"plugin '{name}': register must be a plain function, not async")
        watch = _Watch(host, name)
        with registry.providing(name):
            try:
                result = register(registry)
            except BaseException as e:
                if host.not_a_fault(e):
                    raise
                raise RunError(f"plugin '{name}' failed in register(): {fault_text(e)}") from None
            finally:
                watch.restore()
        if inspect.isawaitable(result) or inspect.isgenerator(result):
            if hasattr(result, "close"):
                result.close()
            raise RunError(
                f"plugin '{name}': register must be a plain function (it returned {type(result).__name__})"
            )
        registry.plugins.append(name)
    return registry.plugins


__all__ = ["ENTRY_POINT_GROUPS", "Registrar", "load_plugins"]
