"""The instant world: the paper's timing protocol. Every action succeeds at once, and no physics runs.

It is still a world, not a script: it keeps object poses and the gripper's position, and conditions are
sensed from them through the same :class:`~rbt_cli.tabletop.vocabulary.Senses` as in the simulator (without
contacts: geometry alone says what rests on what). A pick holds the object (the gripper goes to it); a
place puts it down where the skill says (its target, on top of another object, on a free spot of a
container or region, chosen as the simulator chooses it); a drop puts it on a free spot of a container's
floor, as a place in it does; a push slides it to a free spot of a region.
So case study 2's closest-first order means the same here as in the simulator.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from collections.abc import Set as AbstractSet

from rbt_cli.events import FailureReason
from rbt_cli.tabletop import geometry, places, vocabulary
from rbt_cli.tabletop.config import TabletopConfig, TabletopObject, tabletop_config
from rbt_cli.tabletop.vocabulary import BodyState
from rbt_cli.worlds.base import (
    SUCCEEDED,
    Disturbance,
    Observation,
    Poses,
    Quat,
    SkillStatus,
    Vec3,
    WorldConfig,
    failed,
)


def _quat(yaw: float) -> Quat:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


class _InstantSkill:
    """Acts at ``start`` and reports at the first ``poll``: SUCCEEDED, or FAILED with a reason (as the
    simulator would: a place of an object that is not held, no free spot, an object not in the scene)."""

    def __init__(self, world: InstantWorld, verb: str, params: Mapping[str, str]) -> None:
        self.world, self.verb, self.params = world, verb, dict(params)
        self.status = SUCCEEDED

    def start(self) -> None:
        self.status = self.world.act(self.verb, self.params)

    def poll(self) -> SkillStatus:
        return self.status

    def cancel(self) -> None:
        pass


class InstantWorld:
    """A kinematic world: actions complete in zero time; ``step`` only advances the nominal clock."""

    def __init__(self, scene: WorldConfig) -> None:
        self.config: TabletopConfig = tabletop_config(scene)
        config = self.config
        self.objects: dict[str, TabletopObject] = {o.name: o for o in config.objects}
        self.states: dict[str, BodyState] = {
            o.name: BodyState(o.position, _quat(o.yaw), present=o.present) for o in config.objects
        }
        self.gripper: Vec3 = config.gripper_start
        self.holding: str | None = None
        self._ticks = 0
        self._period = 1.0 / config.tick_hz
        self._senses = vocabulary.Senses(config)

    @property
    def boxes(self) -> dict[str, Vec3]:
        """Every object's centre (the paper's name for them)."""
        return {n: s.position for n, s in self.states.items()}

    @property
    def time(self) -> float:
        return self._ticks * self._period

    @property
    def tick_period(self) -> float:
        return self._period

    def sense(self) -> Observation:
        states, held = self.states, self.holding
        conditions, values = self._senses.sense(states, self.gripper, held)
        poses = Poses(
            {n: s.position for n, s in states.items()},
            {n: s.orientation for n, s in states.items()},
            frozenset(n for n, s in states.items() if not s.present),
        )
        return Observation(self.time, conditions, values, held, poses, None, self.gripper)

    def step(self) -> None:
        self._ticks += 1

    def focus(self, conditions: AbstractSet[str], values: AbstractSet[str]) -> None:
        """Sense only the pair labels the run reads (the :class:`~rbt_cli.worlds.base.Focuses` ability)."""
        self._senses.focus(conditions, values)

    def skill(self, verb: str, params: Mapping[str, str]) -> _InstantSkill:
        return _InstantSkill(self, verb, params)

    # -- the skills, kinematically -------------------------------------------------------------------
    def act(self, verb: str, params: Mapping[str, str]) -> SkillStatus:
        if verb == "retreat":
            self.gripper = self.config.gripper_start
            return SUCCEEDED
        name = params.get("a", "")
        s = self.states.get(name)
        if s is None or not s.present:
            return failed(f"{name} is not in the scene", FailureReason.ABSENT)
        if verb == "pick":
            if self.holding is not None and self.holding != name:
                self._release()
            self.holding = name
            s.held = s.lifted = True
            self.gripper = s.position
            return SUCCEEDED
        if verb == "push":
            if self.holding is not None:
                return failed(f"cannot push {name} while holding {self.holding}", FailureReason.OTHER)
            bodies = [
                (self.objects[n], t.position, t.orientation)
                for n, t in self.states.items()
                if n != name and t.present and not t.held
            ]
            args = (self.config, self.objects[name], params["r"], self._occupants(name, params["r"]))
            at, yaw = s.position, geometry.yaw_of(s.orientation)
            around = places.standing(self.config, bodies)
            # as the push skill chooses: a spot whose straight push meets nothing, else the nearest
            found = places.push_spot(*args, at, yaw, reach=False, around=around) or places.push_spot(
                *args, at, yaw, reach=False
            )
            if found is None:
                return failed(f"no free spot for {name} in {params['r']}", FailureReason.FULL)
            s.position = self.gripper = found.centre
            return SUCCEEDED
        if self.holding != name:
            return failed(f"not holding {name}", FailureReason.NOT_HOLDING)
        o = self.objects[name]
        hand: Vec3 | None = None  # where the hand ends, if not where the object does
        if verb == "place":
            if o.target is None:
                return failed(f"{name} has no target", FailureReason.OTHER)
            goal = o.target
        elif verb == "place_on":
            below = self.states.get(params["b"])
            if below is None or not below.present or below.held:
                return failed(f"{params['b']} is not on the table to place {name} on", FailureReason.ABSENT)
            taken = self._resting_on(params["b"], name)
            if taken is not None:  # the simulator would set it down on that object, not on b
                return failed(f"{params['b']}'s top is taken by {taken}", FailureReason.FULL)
            top = below.position[2] + geometry.vertical_half(self.objects[params["b"]], below.orientation)
            goal = (below.position[0], below.position[1], top + o.height / 2)
        else:  # place_in, drop: a free spot of the floor (a drop falls onto it)
            container = self.config.container(params["c"])
            if verb == "drop" and container is None:
                return failed(f"{params['c']} is not a container", FailureReason.OTHER)
            found = self.spot(name, params["c"], hand=verb != "drop")  # a drop lets go above the rim
            if found is None:
                return failed(f"no free spot for {name} in {params['c']}", FailureReason.FULL)
            goal = found.centre
            s.orientation = _quat(found.object_yaw)  # the hand turned it to its spot's yaw
            if verb == "drop" and container is not None:  # the hand stays where it let go, over the rim
                hand = places.drop_point(self.config, o, container, goal)
        s.position = goal
        self.gripper = goal if hand is None else hand
        self._release()
        return SUCCEEDED

    def _resting_on(self, b: str, moving: str) -> str | None:
        """Another object than ``moving`` on ``b``'s top, sensed as every world senses ``X on b``."""
        others = [n for n, s in self.states.items() if n not in (b, moving) and s.present and not s.held]
        senses = vocabulary.Senses(self.config)
        senses.focus({vocabulary.on(n, b) for n in others}, set())
        conditions, _ = senses.sense(self.states, self.gripper, self.holding)
        return next((n for n in others if conditions.get(vocabulary.on(n, b))), None)

    def spot(self, name: str, place: str, *, hand: bool = True) -> places.Placement | None:
        """Where ``name`` goes in container or region ``place``, and the hand's yaw there
        (:func:`places.spot`, as the simulator chooses it; ``hand``: room for the open fingers), or None."""
        o = self.objects[name]
        occupied = self._occupants(name, place)
        # kinematic: no reach (the instant kind's checks have none either)
        return places.spot(self.config, o, place, occupied, hand=hand, reach=False)

    def _occupants(self, name: str, place: str) -> list[places.Obstacle]:
        """Every object on the table but ``name`` that reaches into container or region ``place``."""
        bodies = [
            (self.objects[n], s.position, s.orientation)
            for n, s in self.states.items()
            if n != name and s.present and not s.held
        ]
        return places.occupants(self.config, place, bodies)

    def _release(self) -> None:
        if self.holding is not None:
            s = self.states[self.holding]
            s.held = s.lifted = False
            self.holding = None

    # -- a person's actions ----------------------------------------------------------------------------
    def disturb(self, disturbance: Disturbance) -> None:
        name = disturbance.object
        s = self.states[name]
        if self.holding == name:
            self._release()
        if disturbance.kind == "remove":
            s.present = False
            return
        o = self.objects[name]
        if disturbance.kind == "spawn":
            s.present = True
            s.orientation = _quat(o.yaw)
        s.position = disturbance.to or o.position

    def halt(self) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> InstantWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
