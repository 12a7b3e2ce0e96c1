"""rbt's own registry: the generic leaves (``rbt_cli.tree.builtins``), the tabletop's stimulus and leaves
(``rbt_cli.tabletop.leaves``) and its world kinds, ``sim``, ``instant`` and ``mujoco``; then, for a run, every
plugin (``rbt_cli.host.loading.load_plugins``). The one module that knows which domain rbt ships: the tree,
the runtime, the registry and the generic scenario layer know none."""

from __future__ import annotations

from collections.abc import Iterable

from rbt_cli.host import PluginHost
from rbt_cli.host.loading import load_plugins
from rbt_cli.mujoco.kind import KIND as MUJOCO
from rbt_cli.sim.kind import KIND as SIM
from rbt_cli.tabletop import leaves
from rbt_cli.tabletop.kind import INSTANT
from rbt_cli.tree import builtins
from rbt_cli.tree.registry import Registry


def builtin_registry(host: PluginHost | None = None) -> Registry:
    """The built-in leaves and the built-in worlds, ``sim``, ``instant`` and ``mujoco`` (``host``: the plugin
    host the registry's plugins are to be loaded in)."""
    reg = Registry(host)
    builtins.register(reg)
    leaves.register(reg)
    reg.world(SIM)
    reg.world(INSTANT)
    reg.world(MUJOCO)
    return reg


def make_registry(
    plugins: Iterable[str] = (), *, entry_points: bool = True, host: PluginHost | None = None
) -> Registry:
    """The built-ins, then every plugin (entry points, then ``plugins`` modules), in ``host``."""
    reg = builtin_registry(host)
    load_plugins(reg, plugins, entry_points=entry_points)
    return reg
