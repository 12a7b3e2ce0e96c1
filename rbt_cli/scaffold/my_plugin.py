"""My rbt plugin: one sensed condition and one action. Load it with ``--plugin my_plugin.py``.

- ``{box} in storage`` (a condition, sensed every tick from the world's poses): the box rests on the
  storage side of the table (y below ``STORAGE_Y``), low, and out of the gripper. scenario.json uses
  it as each subtask's goal (the root of my template has it as ``G_11``).
- ``announce {box}`` (an action): says which box is next, then succeeds at once.

Edit either, or add more: ``registry.action``, ``registry.condition``, ``registry.sensed_condition``,
``registry.sensed_value``, ``registry.stimulus``, ``registry.priority``, ``registry.world`` (see
``rbt plugins`` for what exists, and the README's "Plugins").
"""

from __future__ import annotations

from rbt_cli.plugin import LeanBehaviour, Observation, Registry, Status

RBT_PLUGIN_API = 1

STORAGE_Y = -0.25  # metres: the storage plate lies beyond this, to the robot's right
RESTING_Z = 0.06  # metres: a box whose centre is higher than this is not resting on the table


def in_storage(obs: Observation, box: str) -> bool:
    """``{box} in storage``: on the storage side of the table, resting, released."""
    _, y, z = obs.objects[box].position
    return obs.holding != box and y < STORAGE_Y and z < RESTING_Z


class Announce(LeanBehaviour):
    """``announce {box}``: SUCCESS at once; its feedback message names the box."""

    def __init__(self, label: str, box: str) -> None:
        super().__init__(label)
        self.box = box

    def update(self) -> Status:
        self.feedback_message = f"next: {self.box}"
        return Status.SUCCESS


def register(registry: Registry) -> None:
    registry.sensed_condition("{box} in storage", in_storage, description="on the storage side, released")
    registry.action("announce {box}", lambda ctx, label, box: Announce(label, box))
