"""Every bound of a tabletop object is written once, in the scenario schema: the schema `rbt schema
scenario` prints, the scene's checks and the simulator's own check of a configuration built in code
take the same numbers (the same objects) from it (``rbt_cli.tabletop.bounds``)."""

from __future__ import annotations

from typing import Any

from rbt_cli.builtin import builtin_registry
from rbt_cli.scenario.document import scenario_schema
from rbt_cli.tabletop import scene
from rbt_cli.tabletop.bounds import OBJECT


def _fields() -> dict[str, Any]:
    schema = scenario_schema(builtin_registry().worlds)
    fields: dict[str, Any] = schema["properties"]["world"]["properties"]["objects"]["items"]["properties"]
    return fields


def test_the_checks_numbers_are_the_schemas() -> None:
    from rbt_cli.sim import world as sim_world  # no pybullet until a world is built

    fields = _fields()
    size = fields["size"]
    side, _, height = size["oneOf"][1]["prefixItems"]
    assert OBJECT.min_side is side["minimum"] and OBJECT.max_side is side["maximum"]
    assert OBJECT.max_height is height["maximum"]
    assert OBJECT.max_narrow is size["x-narrowest-maximum"]
    assert OBJECT.min_mass is fields["mass"]["minimum"] and OBJECT.max_mass is fields["mass"]["maximum"]
    assert scene.MAX_WIDTH is OBJECT.max_narrow
    simulator = (sim_world.MIN_SIDE, sim_world.MAX_NARROW, sim_world.MAX_SIDE, sim_world.MAX_HEIGHT)
    schema = (side["minimum"], size["x-narrowest-maximum"], side["maximum"], height["maximum"])
    assert all(a is b for a, b in zip(simulator, schema, strict=True))
    assert sim_world.MIN_MASS is fields["mass"]["minimum"] and sim_world.MAX_MASS is fields["mass"]["maximum"]


def test_the_schemas_other_numbers_and_words_follow_from_the_bounds() -> None:
    """The schema's cube edge, cylinder radius and height, and what its texts say, are the bounds'."""
    b, fields = OBJECT, _fields()
    size = fields["size"]
    cube, box = size["oneOf"]
    assert (cube["minimum"], cube["maximum"]) == (b.min_side, min(b.max_narrow, b.max_height))
    assert [(s["minimum"], s["maximum"]) for s in box["prefixItems"]] == [
        (b.min_side, b.max_side), (b.min_side, b.max_side), (b.min_side, b.max_height)
    ]  # fmt: skip
    assert (fields["radius"]["minimum"], fields["radius"]["maximum"]) == (b.min_side / 2, b.max_narrow / 2)
    assert (fields["height"]["minimum"], fields["height"]["maximum"]) == (b.min_side, b.max_height)
    words = size["description"]
    assert (
        f"Sides from {b.min_side} m" in words
        and f"narrowest horizontal side at most {b.max_narrow} m" in words
    )
    assert f"the other up to {b.max_side} m; height at most {b.max_height} m" in words
    assert (
        fields["mass"]["description"].startswith(f"kg, from {b.min_mass} (")
        and f"to {b.max_mass} (" in (fields["mass"]["description"])
    )
