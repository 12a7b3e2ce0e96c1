"""What a tabletop object may be (metres, kilograms): the scenario schema's numbers
(``rbt_cli/schemas/scenario.schema.json``, its one table), read from it. The schema refuses a file
out of them; the checks that see what a schema cannot (the scene's narrowest side) and the simulator
building a configuration made in code take the same numbers from here, so they cannot disagree."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rbt_cli import schemas


@dataclass(frozen=True)
class ObjectBounds:
    """``min_side``: every side (a box's, a cylinder's diameter and height), so the fingers have
    something to close on; ``max_narrow``: the narrowest horizontal side (wider cannot be pushed
    stably); ``max_side``: the other horizontal side; ``max_height``; ``min_mass`` and ``max_mass``."""

    min_side: float
    max_narrow: float
    max_side: float
    max_height: float
    min_mass: float
    max_mass: float


def object_fields() -> dict[str, Any]:
    """The scenario schema's ``world.objects[]`` properties, where the bounds are written."""
    world = schemas.load("scenario.schema.json")["properties"]["world"]["properties"]
    fields: dict[str, Any] = world["objects"]["items"]["properties"]
    return fields


def _read() -> ObjectBounds:
    fields = object_fields()
    size = fields["size"]
    side, _, height = size["oneOf"][1]["prefixItems"]
    return ObjectBounds(
        min_side=side["minimum"],
        max_narrow=size["x-narrowest-maximum"],
        max_side=side["maximum"],
        max_height=height["maximum"],
        min_mass=fields["mass"]["minimum"],
        max_mass=fields["mass"]["maximum"],
    )


#: the bounds of every tabletop object
OBJECT = _read()
