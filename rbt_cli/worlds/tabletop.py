"""The vocabulary of tabletop pick-and-place worlds (the instant world and the simulator share it).

One home for the decided names of SPEC §5 that the tree, the scenarios and the worlds all spell: the
condition patterns ``{obj} picked`` / ``{obj} placed``, the sensed value ``distance {obj}`` (gripper to
object, metres: the Emphasizer's theta), the skills ``pick {obj}`` / ``place {obj}``, and the colours a
scenario may name. A world kind lists them (``WorldKind.conditions`` etc.); its vocabulary for a scene
is these patterns expanded over the scene's objects.
"""

from __future__ import annotations

from rbt_cli.worlds.base import SkillPattern

PICKED = "{obj} picked"  # held between the fingers, off its support
PLACED = "{obj} placed"  # at rest on its target, released
DISTANCE = "distance {obj}"  # the gripper's distance to the object in metres (0 while held)
CONDITIONS = (PICKED, PLACED)
VALUES = (DISTANCE,)


def picked(obj: str) -> str:
    return PICKED.format(obj=obj)


def placed(obj: str) -> str:
    return PLACED.format(obj=obj)


def distance(obj: str) -> str:
    return DISTANCE.format(obj=obj)


SKILLS: tuple[SkillPattern, ...] = (
    SkillPattern("pick {obj}", "pick", ("obj",), "grasp the object and lift it off its support"),
    SkillPattern("place {obj}", "place", ("obj",), "put the held object down on its target"),
)

COLORS: dict[str, tuple[float, float, float, float]] = {
    "red": (0.85, 0.1, 0.1, 1.0),
    "green": (0.1, 0.7, 0.15, 1.0),
    "blue": (0.1, 0.25, 0.9, 1.0),
    "yellow": (0.95, 0.85, 0.1, 1.0),
    "orange": (1.0, 0.5, 0.0, 1.0),
    "purple": (0.55, 0.2, 0.75, 1.0),
    "cyan": (0.0, 0.75, 0.8, 1.0),
    "magenta": (0.9, 0.1, 0.7, 1.0),
    "white": (0.95, 0.95, 0.95, 1.0),
    "black": (0.1, 0.1, 0.1, 1.0),
}
