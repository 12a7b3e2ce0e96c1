"""Switching the room and reach checks off, for the agreement benchmark only (:mod:`rbt_cli.bench.agreement`):
it asks whether a task that validate refuses for room or reach also fails in the simulator, so it runs
that task with the check off. Not a user option: no command line, file or environment variable sets it.
The switch is the running context's (a ``ContextVar``), not the process's: :func:`off` sets it for
its block, in this thread only, and :func:`current` (or ``unchecked.CHECKS``) reads it.

With ``reach`` off the reach model (:func:`rbt_cli.tabletop.reach.reach_problem`) accepts every finite
point: validate, random layouts, free spots and the skills' gate all ask it, so the arm is sent there
and the simulator's own physics decides. With ``room`` off a free spot (:func:`rbt_cli.tabletop.places.spot`)
that finds none still gives the best it can without its room tests: of the spots of its grid whose
footprint is inside the place's edges, the one that keeps the most room from its nearest neighbour
(the least overlap where all overlap one; the hand's room aside); else the place's centre. The
object is set down there (against or on what stands there, at worst) and the physics decides.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from contextvars import ContextVar
from dataclasses import dataclass


@dataclass(frozen=True)
class Checks:
    """Which of the two checks are on (both, unless :func:`off` says otherwise)."""

    reach: bool = True
    room: bool = True


#: Both checks on: what every context starts with.
ON = Checks()
#: The checks of the running context: :data:`ON`, unless :func:`off` switched one off in this thread
#: (or task) and the block has not ended. No process-wide state: another thread keeps its own.
_CHECKS: ContextVar[Checks] = ContextVar("rbt_tabletop_checks", default=ON)


def current() -> Checks:
    """The checks as they are here and now."""
    return _CHECKS.get()


def __getattr__(name: str) -> Checks:
    """``unchecked.CHECKS``: :func:`current`, read anew each time (never import the name itself)."""
    if name == "CHECKS":
        return _CHECKS.get()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@contextlib.contextmanager
def off(*, reach: bool = False, room: bool = False) -> Iterator[None]:
    """Within the block, the reach check is off when ``reach``, the room check when ``room`` (in this
    context only); both as they were afterwards, however the block ends."""
    before = _CHECKS.get()
    token = _CHECKS.set(Checks(before.reach and not reach, before.room and not room))
    try:
        yield
    finally:
        _CHECKS.reset(token)
