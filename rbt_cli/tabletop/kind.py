"""The tabletop world kinds: what ``instant`` and ``sim`` share (the SPEC §5 vocabulary, and the run
summary's ``boxes``), made into a :class:`~rbt_cli.worlds.base.WorldKind` by :func:`tabletop_kind`,
and the ``instant`` kind itself (the simulator's is :mod:`rbt_cli.sim.kind`)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from rbt_cli.errors import Problem
from rbt_cli.tabletop import vocabulary
from rbt_cli.tabletop.checks import TABLETOP
from rbt_cli.tabletop.instant import InstantWorld
from rbt_cli.worlds.base import Observation, Vec3, World, WorldConfig, WorldKind


def boxes(obs: Observation) -> dict[str, Any]:
    """The summary's ``boxes`` (the paper's scenarios), derived from the observation's ``objects``:
    each object's last position (also while absent) and whether it is ``placed``."""
    return {
        "boxes": {
            n: {
                "position": [round(v, 4) for v in s.position],
                "placed": bool(obs.conditions.get(vocabulary.placed(n))),
            }
            for n, s in obs.objects.items()
        }
    }


def _none(config: WorldConfig) -> list[Problem]:
    return []


def tabletop_kind(
    name: str,
    description: str,
    open: Callable[[WorldConfig], World],
    *,
    check: Callable[[WorldConfig], list[Problem]] = _none,
    settings: Mapping[str, Any] | None = None,
    accept: Callable[[WorldConfig, Vec3], bool] | None = None,
    open_window: Callable[[WorldConfig], World] | None = None,
    summary: Callable[[Observation], Mapping[str, Any]] | None = None,
    requires: Callable[[], None] | None = None,
) -> WorldKind:
    """A tabletop world kind: SPEC §5's conditions, values and skills (:mod:`rbt_cli.tabletop.vocabulary`)
    with the kind's own ``check`` of a configuration (e.g. the Panda's reach)."""
    return WorldKind(
        name=name,
        description=description,
        open=open,
        conditions=vocabulary.CONDITIONS,
        values=vocabulary.VALUES,
        skills=vocabulary.SKILLS,
        vocabulary=vocabulary.vocabulary,
        check=check,
        settings=settings or {},
        accept=accept,
        open_window=open_window,
        summary=summary,
        requires=requires,
        scenario=TABLETOP,
    )


INSTANT = tabletop_kind(
    "instant", "every action succeeds at once, no physics (the paper's timing protocol)", InstantWorld
)
