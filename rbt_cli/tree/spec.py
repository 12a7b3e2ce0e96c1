"""What the tree is told about a task: the subtasks the Emphasizer arbitrates, their stimuli, and the
preemption policy. Plain frozen data, read by the tree; scenarios produce it (``rbt_cli.scenario``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

PreemptionPolicyName = Literal["hysteresis", "always", "never"]

#: The leaf that is the Instantiator's slot in the generic RBT (``A(execute subtree)``, SPEC §3).
SLOT_LABEL = "execute subtree"


@dataclass(frozen=True)
class Stimulus:
    """What theta is for a subtask. ``gripper_distance``: distance from the gripper to ``object`` (m);
    ``value``: the sensed value named ``key``; ``none``: the same for every subtask."""

    kind: str = "gripper_distance"
    object: str = ""
    theta_min: float = 0.05
    theta_max: float = 1.0
    key: str = ""


@dataclass(frozen=True)
class SubtaskSpec:
    """One subtask the Emphasizer arbitrates: a bound template with its subtree-level conditions.

    ``pre``: labels that must all hold for it to be active (case study 1's dashed sequence).
    ``post``: labels that, once all hold, make it done; by default the template root's goals, bound.
    """

    name: str
    template: str
    bindings: tuple[tuple[str, str], ...]
    pre: tuple[str, ...]
    post: tuple[str, ...]
    stimulus: Stimulus
    retries: int = 0

    @property
    def bound_object(self) -> str:
        """The object this subtask is about (for traces): the stimulus object, else the first binding."""
        if self.stimulus.object:
            return self.stimulus.object
        return self.bindings[0][1] if self.bindings else self.name


@dataclass(frozen=True)
class Preemption:
    """``hysteresis`` (default): switch from an unfinished subtree only when the winner's priority exceeds
    the loaded one's by more than ``margin``, and never while an object is held (unless
    ``while_holding``). ``always``: switch whenever the top subtree changes. ``never``: only switch
    once the loaded subtree is done or no longer active."""

    policy: PreemptionPolicyName = "hysteresis"
    margin: float = 0.1
    while_holding: bool = False
