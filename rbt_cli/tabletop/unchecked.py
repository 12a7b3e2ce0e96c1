"""Switching the room and reach checks off, for the agreement benchmark only (:mod:`rbt_cli.bench.agreement`):
it asks whether a task that validate refuses for room or reach also fails in the simulator, so it runs
that task with the check off. Not a user option: no command line, file or environment variable sets it.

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
from dataclasses import dataclass


@dataclass
class Checks:
    """Which of the two checks are on (both, unless :func:`off` says otherwise)."""

    reach: bool = True
    room: bool = True


#: The checks' state for this process (the benchmark runs one task at a time in each process).
CHECKS = Checks()


@contextlib.contextmanager
def off(*, reach: bool = False, room: bool = False) -> Iterator[None]:
    """Within the block, the reach check is off when ``reach``, the room check when ``room``; both as
    they were afterwards, however the block ends."""
    before = (CHECKS.reach, CHECKS.room)
    CHECKS.reach = CHECKS.reach and not reach
    CHECKS.room = CHECKS.room and not room
    try:
        yield
    finally:
        CHECKS.reach, CHECKS.room = before
