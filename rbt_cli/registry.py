"""The registry of everything a run can be made of: leaves, priority functions, stimuli and kinds of
world. Filled by the built-ins, then by plugins: every ``rbt.plugins`` and ``rbt.worlds`` entry point,
then each ``--plugin`` module (a module name, importable from the current folder too, or a path to a
``.py`` file). Each entry remembers its provider.

A plugin is a module with ``def register(registry: Registry) -> None`` and, optionally,
``RBT_PLUGIN_API = N``: the plugin API version it was written for (see :data:`API_VERSION`).
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import importlib.util
import inspect
import os
import sys
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from types import ModuleType
from typing import Any

from rbt_cli.errors import PLUGIN_FILES, RbtError, RunError, UsageError, escape, fault_text, not_a_fault
from rbt_cli.ltm.syntax import did_you_mean
from rbt_cli.ltm.template import placeholders
from rbt_cli.tree import guard
from rbt_cli.tree.context import PriorityFunction
from rbt_cli.tree.registry import BUILTIN, Builder, Check, LeafRegistry, StimulusFactory
from rbt_cli.worlds.base import WorldKind

#: The plugin API this rbt provides. A plugin declaring a newer one is refused with a clear error.
API_VERSION = 1
#: Entry-point groups: ``rbt.plugins`` names a module (or a register function); ``rbt.worlds`` names a
#: WorldKind object (or a module or function that registers one).
ENTRY_POINT_GROUPS = ("rbt.plugins", "rbt.worlds")


class Registry:
    """Leaves (``leaves``) and world kinds (``worlds``) by name. What ``register(registry)`` receives."""

    def __init__(self) -> None:
        self.leaves = LeafRegistry()
        self.worlds: dict[str, WorldKind] = {}
        self.plugins: list[str] = []
        #: where each plugin's code lives (a module's file, or a package's folder): a fault during a
        #: run is traced back to the plugin whose code raised it (rbt_cli.runtime.faults). The one
        #: place that knows plugin files; rbt_cli.errors.PLUGIN_FILES holds those of every registry of
        #: this process, for the CLI's edge and the build-time guards.
        self.plugin_files: dict[str, str] = {}
        #: what loading the plugins has to say (a plugin that changed the working folder), for the CLI
        self.warnings: list[str] = []

    @property
    def provider(self) -> str:
        return self.leaves.provider

    @contextlib.contextmanager
    def providing(self, name: str) -> Iterator[None]:
        """Everything registered inside the block is credited to ``name``."""
        previous, self.leaves.provider = self.leaves.provider, name
        try:
            yield
        finally:
            self.leaves.provider = previous

    # -- what plugins call ------------------------------------------------------------------------------
    def action(self, pattern: str, builder: Builder, check: Check | None = None) -> None:
        """``builder(ctx, label, **params)`` builds the leaf for action labels matching ``pattern``."""
        self.leaves.action(pattern, builder, check)

    def condition(self, pattern: str, builder: Builder, check: Check | None = None) -> None:
        """``builder(ctx, label, **params)`` builds the leaf for condition labels matching ``pattern``."""
        self.leaves.condition(pattern, builder, check)

    def sensed_condition(
        self,
        pattern: str,
        function: Callable[..., bool],
        objects: tuple[str, ...] | None = None,
        description: str = "",
    ) -> None:
        """A condition sensed every tick, ``function(observation, **params) -> bool``, for labels matching
        ``pattern``: usable as a subtask's ``pre``/``post``, in LTM conditions and in ``when``."""
        self.leaves.sensed_condition(pattern, function, objects, description)

    def sensed_value(
        self,
        pattern: str,
        function: Callable[..., float],
        objects: tuple[str, ...] | None = None,
        description: str = "",
    ) -> None:
        """A number sensed every tick, ``function(observation, **params) -> float``, for names matching
        ``pattern``: what the ``value`` stimulus reads."""
        self.leaves.sensed_value(pattern, function, objects, description)

    def priority(self, name: str, function: PriorityFunction) -> None:
        """A priority function ``f(theta, theta_min, theta_max) -> [0, 1]`` (scenario ``priority``)."""
        self.leaves.priority(name, function)

    def stimulus(self, kind: str, factory: StimulusFactory) -> None:
        """A stimulus kind: ``factory(spec) -> (lambda blackboard: theta)`` (subtask ``stimulus.kind``)."""
        self.leaves.stimulus(kind, factory)

    def world(self, kind: WorldKind) -> None:
        """A kind of world, as ``--mode NAME`` names it (a later one replaces an earlier one)."""
        from dataclasses import replace

        if self.provider != BUILTIN:  # a plugin's: its code guarded, its results checked
            kind = guard.world_kind(kind, self.provider)
        self.worlds[kind.name] = replace(kind, provider=self.provider)

    # -- reading ----------------------------------------------------------------------------------------
    def world_kind(self, name: str) -> WorldKind:
        """The world kind ``name``, or a usage error listing the known ones."""
        kind = self.worlds.get(name)
        if kind is None:
            known = ", ".join(sorted(self.worlds))
            hint = did_you_mean(name, self.worlds)
            raise UsageError(f"--mode: unknown world '{name}'{hint} (known: {known})")
        return kind


@dataclass(frozen=True)
class Pattern:
    """One label pattern a run can resolve, for listing (``rbt plugins``) and export (BT.CPP node types).

    ``kind``: "action" or "condition" (a leaf), or "value" (a sensed number). ``origin``: "leaf" (a
    registered builder), "skill" (a world's skill), "sensed" (sensed by the world or a plugin sensor).
    ``world``: the world kind that serves it, for skills and world-sensed conditions.
    """

    kind: str
    pattern: str
    params: tuple[str, ...]
    provider: str
    origin: str
    world: str = ""
    description: str = ""


def patterns(registry: Registry, world: str | None = None) -> list[Pattern]:
    """Every pattern of ``registry`` (leaves, plugin sensors) and of its world kinds (``world``: one)."""
    leaves = registry.leaves
    out: list[Pattern] = []
    for kind in ("action", "condition"):
        for e in reversed(leaves.entries(kind)):  # registration order: built-ins first
            out.append(Pattern(kind, e.pattern, placeholders(e.pattern), e.provider, "leaf"))
    for sensed in ("condition", "value"):
        for sensor in reversed(leaves.sensors[sensed]):
            p = sensor.pattern
            out.append(Pattern(sensed, p, placeholders(p), sensor.provider, "sensed", "", sensor.description))
    for kind_ in registry.worlds.values():
        if world is not None and kind_.name != world:
            continue
        for skill in kind_.skills:
            p = skill.pattern
            out.append(
                Pattern("action", p, placeholders(p), kind_.provider, "skill", kind_.name, skill.description)
            )
        for p in kind_.conditions:
            out.append(Pattern("condition", p, placeholders(p), kind_.provider, "sensed", kind_.name))
        for p in kind_.values:
            out.append(Pattern("value", p, placeholders(p), kind_.provider, "sensed", kind_.name))
    return out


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


def _import(name: str, path: Path | None, registry: Registry) -> Any:
    """A module by name (importable from the current folder too), or a ``.py`` file by path. Its file
    is known before its code runs, so a fault at import is traced to it."""
    if path is not None:
        module_name = f"rbt_plugin_{path.stem}"
        spec = importlib.util.spec_from_file_location(module_name, path)
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot import '{name}'")
        _note(registry, name, str(path.resolve()))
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
        _note(registry, name, str(origin.parent if origin.name == "__init__.py" else origin))
    return importlib.import_module(name)


def _note(registry: Registry, name: str, where: str) -> None:
    registry.plugin_files[name] = where
    PLUGIN_FILES[name] = where


def _note_files(registry: Registry, name: str, obj: Any) -> None:
    """Remember where plugin ``name``'s code is: its module's file (a package: its folder)."""
    module = obj if isinstance(obj, ModuleType) else sys.modules.get(getattr(obj, "__module__", "") or "")
    file = getattr(module, "__file__", None) if module is not None else None
    if file:
        path = Path(file).resolve()
        _note(registry, name, str(path.parent if path.name == "__init__.py" else path))


class _Watch:
    """What a plugin's import and register() may not change for the rest of the run: the working folder
    (restored, with a warning: the scenario's paths are relative to it) and sys.stdout / sys.stderr
    (restored, with a warning; one the plugin closed is its fault: rbt could print nothing)."""

    def __init__(self, registry: Registry, name: str) -> None:
        self.registry, self.name = registry, name
        try:
            self.cwd: str | None = os.getcwd()
        except OSError:
            self.cwd = None
        self.streams = (sys.stdout, sys.stderr)

    def restore(self) -> None:
        name, warnings = escape(self.name), self.registry.warnings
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


def load_plugins(registry: Registry, modules: Iterable[str] = (), *, entry_points: bool = True) -> list[str]:
    """Let plugins add to ``registry``: every ``rbt.plugins`` entry point, then each ``modules`` name.
    Returns the names loaded. A plugin that fails to load or to register is a RunError naming it;
    whatever it raises (SystemExit, KeyboardInterrupt, any BaseException) is its fault, never an exit.
    A plugin named twice (the same file or module) is loaded once."""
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
        targets.append((name, functools.partial(_import, name, path, registry)))
    for name, load in targets:
        if name in registry.plugins:
            continue
        watch = _Watch(registry, name)
        try:
            obj = load()
        except RbtError:
            raise
        except BaseException as e:  # a third-party import can fail in any way; report it
            if not_a_fault(e):
                raise
            raise RunError(f"plugin '{name}' could not be loaded: {fault_text(e)}") from None
        finally:
            watch.restore()
        _note_files(registry, name, obj)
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
        watch = _Watch(registry, name)
        with registry.providing(name):
            try:
                result = register(registry)
            except BaseException as e:
                if not_a_fault(e):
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


__all__ = [
    "API_VERSION",
    "BUILTIN",
    "Pattern",
    "Registry",
    "load_plugins",
    "patterns",
]
