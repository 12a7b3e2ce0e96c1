"""A spawn in the simulator onto a spot that another object holds at that moment fails the run, saying
so, instead of letting the physics throw both about (off the table, often)."""

from __future__ import annotations

from typing import Any

import pytest

from rbt_cli.errors import RunError
from rbt_cli.sim.kind import default_config
from rbt_cli.tabletop.config import TabletopObject
from rbt_cli.tabletop.layout import DEFAULT_OBJECTS
from rbt_cli.tabletop.vocabulary import COLORS
from rbt_cli.worlds.base import Disturbance

pytestmark = pytest.mark.sim
LATE = TabletopObject("late", (0.45, 0.3, 0.025), present=False, color=COLORS["red"])


def test_a_spawn_onto_an_occupied_spot_fails_naming_what_is_there(make_world: Any) -> None:
    world = make_world(default_config(objects=(*DEFAULT_OBJECTS, LATE)))
    world.sense()
    world.disturb(Disturbance("move", "r_box", (0.45, 0.31, 0.025), at=0.0))
    with pytest.raises(RunError) as e:
        world.disturb(Disturbance("spawn", "late", None, at=1.0))
    assert str(e.value.problems[0].message) == (
        "spawn late: cannot put late at [0.450, 0.300, 0.025]: 'r_box' is there (at [0.450, 0.310, 0.025]); "
        "a spawn needs a free spot at that moment"
    )
    assert not world.state("late").present  # nothing appeared


def test_a_spawn_onto_a_free_spot_appears(make_world: Any) -> None:
    world = make_world(default_config(objects=(*DEFAULT_OBJECTS, LATE)))
    world.sense()
    world.disturb(Disturbance("spawn", "late", None, at=1.0))
    assert world.state("late").present
