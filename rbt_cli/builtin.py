"""rbt's own registry: the generic leaves (``rbt_cli.tree.builtins``), the tabletop's stimulus and leaves
(``rbt_cli.tabletop.leaves``) and its two world kinds, ``sim`` and ``instant``; then, for a run, every
plugin (``rbt_cli.registry.load_plugins``). The one module that knows which domain rbt ships: the tree,
the runtime, the registry and the generic scenario layer know none."""

from __future__ import annotations

from collections.abc import Iterable

from rbt_cli.registry import Registry, load_plugins
from rbt_cli.sim.kind import KIND as SIM
from rbt_cli.tabletop import leaves
from rbt_cli.tabletop.kind import INSTANT
from rbt_cli.tree import builtins


def builtin_registry() -> Registry:
    """The built-in leaves and the two built-in worlds, ``sim`` and ``instant``."""
    reg = Registry()
    builtins.register(reg.leaves)
    leaves.register(reg.leaves)
    reg.world(SIM)
    reg.world(INSTANT)
    return reg


def make_registry(plugins: Iterable[str] = (), *, entry_points: bool = True) -> Registry:
    """The built-ins, then every plugin (entry points, then ``plugins`` modules)."""
    reg = builtin_registry()
    load_plugins(reg, plugins, entry_points=entry_points)
    return reg
