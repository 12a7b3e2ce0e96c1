"""The boundary between rbt and plugin code: what a plugin hands to the registry (a leaf builder, a
check, a sensor, a stimulus, a world kind) is wrapped here, once, so that what it raises or returns is
said as the plugin's fault (:class:`~rbt_cli.errors.PluginFault`: plugin, hook, what it was doing).

Only plugin-provided callables are wrapped: the built-ins are called as they are, at no cost. The
checks are the documented types, at the cost of a call and a type test: a sensed condition is a bool
(numpy's too; ``"false"``, NaN or 1.0 is not), a sensed value or a stimulus is a finite real number
(not a bool), a leaf's ``update()`` returns SUCCESS, FAILURE or RUNNING, a builder returns a behaviour,
a check returns None or a message; a world kind's ``open()`` returns a world whose ``sense()`` gives an
:class:`~rbt_cli.worlds.base.Observation` of bools and finite numbers and whose skills' ``poll()`` gives
a :class:`~rbt_cli.worlds.base.SkillStatus`; its ``check()`` returns Problems, its ``vocabulary()`` a
:class:`~rbt_cli.worlds.base.Vocabulary`; each ``sense()`` reports every condition of that vocabulary
the tree reads (one set comparison a tick: else the tree would wait on it, a "no progress" blamed on a
subtask).

An exception raised inside a wrapped call at build time (a check, a factory, ``open()``) becomes a
PluginFault here; at tick time it goes on up with the plugin's frame in its traceback, and the run's
fault handling (``rbt_cli.host.faults``) names plugin, hook, leaf and tick. Each wrapper is made for
one :class:`~rbt_cli.host.PluginHost`: it knows the plugins' files and the signals that came.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Mapping
from collections.abc import Set as AbstractSet
from functools import cache
from typing import TYPE_CHECKING, Any, NoReturn

from py_trees.behaviour import Behaviour
from py_trees.common import Status

from rbt_cli.errors import PluginFault, Problem, RbtError
from rbt_cli.events import FailureReason
from rbt_cli.host.attribution import MAX_TEXT, fault_text, function_hook
from rbt_cli.text import escape, short_value, shorten
from rbt_cli.worlds.base import (
    Focuses,
    ObjectState,
    Observation,
    SkillInfo,
    SkillState,
    SkillStatus,
    Vocabulary,
    WorldConfig,
    WorldKind,
)

if TYPE_CHECKING:
    from rbt_cli.host import PluginHost

#: what a leaf's update() may return
RESULTS = (Status.SUCCESS, Status.FAILURE, Status.RUNNING)


def call(
    host: PluginHost, plugin: str, function: Callable[..., Any], what: str, *args: Any, **kwargs: Any
) -> Any:
    """``function(*args, **kwargs)``, plugin code called at build time: what it raises is the plugin's
    fault, named (an RbtError it raises on purpose goes on as it is; an Abort or a real Ctrl-C too)."""
    try:
        return function(*args, **kwargs)
    except RbtError:
        raise
    except BaseException as e:
        if host.not_a_fault(e):
            raise
        raise PluginFault(plugin, _hook(host, e, function), fault_text(e), what=what) from e


def _hook(host: PluginHost, e: BaseException, function: Callable[..., Any]) -> str:
    """The plugin function ``e`` came from: its innermost plugin frame's, else ``function``'s name."""
    _, hook = host.frame(e)
    return hook or function_hook(function)


# -- leaves ----------------------------------------------------------------------------------------------


def builder(
    host: PluginHost, plugin: str, kind: str, label: str, build: Callable[[], Any], hook: str
) -> Callable[[], Behaviour]:
    """A factory of the plugin's leaf for ``label``: a behaviour, whose ``update()`` is checked."""

    def make() -> Behaviour:
        node = call(host, plugin, build, f"building {kind} '{label}'")
        if not isinstance(node, Behaviour):
            raise PluginFault(
                plugin,
                hook,
                f"returned {short_value(node)}, not a behaviour",
                what=f"building {kind} '{label}'",
            )
        update = node.update

        def checked_update() -> Status:
            status = update()
            if status not in RESULTS or type(status) is not Status:
                raise PluginFault(
                    plugin,
                    function_hook(update),
                    f"returned {short_value(status)}, not a Status (SUCCESS, FAILURE or RUNNING)",
                )
            return status

        node.update = checked_update  # type: ignore[method-assign]
        return node

    return make


def check_result(plugin: str, hook: str, what: str, result: Any) -> str | None:
    """A leaf check's result: None (or '') when fine, else the problem's text."""
    if result is None or isinstance(result, str):
        return result
    raise PluginFault(plugin, hook, f"returned {short_value(result)}, not None or a message", what=what)


def _sensed(
    host: PluginHost,
    plugin: str,
    hook: str,
    what: str,
    function: Callable[..., Any],
    obs: Observation,
    bound: Mapping[str, str],
) -> Any:
    """A plugin sensor's raw result; what it raises is its fault, named (an RbtError, an Abort or a
    real Ctrl-C goes on as it is)."""
    try:
        return function(obs, **bound)
    except RbtError:
        raise
    except BaseException as e:
        if host.not_a_fault(e):
            raise
        raise PluginFault(plugin, hook, fault_text(e), what=what) from e


def condition_sensor(
    host: PluginHost, plugin: str, label: str, function: Callable[..., Any], bound: Mapping[str, str]
) -> Callable[[Observation], bool]:
    hook, what = function_hook(function), f"sensing '{label}'"

    def sense(obs: Observation) -> bool:
        v = _sensed(host, plugin, hook, what, function, obs, bound)
        if v is True or v is False or is_bool(v):
            return bool(v)
        raise PluginFault(
            plugin, hook, f"returned {short_value(v)}; a sensed condition is true or false", what=what
        )

    return sense


def value_sensor(
    host: PluginHost, plugin: str, label: str, function: Callable[..., Any], bound: Mapping[str, str]
) -> Callable[[Observation], float]:
    hook, what = function_hook(function), f"sensing '{label}'"

    def sense(obs: Observation) -> float:
        v = _sensed(host, plugin, hook, what, function, obs, bound)
        if is_real(v):
            return float(v)
        raise PluginFault(
            plugin, hook, f"returned {short_value(v)}; a sensed value is a finite number", what=what
        )

    return sense


def stimulus(plugin: str, kind: str, subtask: str, theta: Any) -> Callable[[Any], float]:
    """The theta of a plugin stimulus, checked: a finite real number."""
    what = f"computing the '{kind}' stimulus of subtask '{subtask}'"
    if not callable(theta):
        raise PluginFault(
            plugin,
            "its factory",
            f"returned {short_value(theta)}, not a function of the blackboard",
            what=f"making the '{kind}' stimulus of subtask '{subtask}'",
        )
    hook = function_hook(theta)

    def checked(bb: Any) -> float:
        v = theta(bb)
        if type(v) is float and v == v and v not in (float("inf"), float("-inf")):
            return v
        if is_real(v):
            return float(v)
        raise PluginFault(
            plugin, hook, f"gave theta {short_value(v)}; a stimulus is a finite number", what=what
        )

    return checked


# -- worlds ----------------------------------------------------------------------------------------------


def _plain_pose(state: Any) -> ObjectState | None:
    """``state`` as an ObjectState of plain floats, or None when it is not a pose of finite numbers."""
    try:
        position, orientation = tuple(state.position), tuple(state.orientation)
        numbers = (*position, *orientation)
        if len(position) != 3 or len(orientation) != 4 or not all(is_real(v) for v in numbers):
            return None
        x, y, z = (float(v) for v in position)
        qx, qy, qz, qw = (float(v) for v in orientation)
        return ObjectState((x, y, z), (qx, qy, qz, qw), bool(state.present))
    except (AttributeError, TypeError, ValueError):
        return None


_OPTIONAL = ("focus", "render", "frame", "retreat", "time_breakdown")


def world_kind(host: PluginHost, kind: WorldKind, plugin: str) -> WorldKind:
    """``kind`` with every callable of the plugin's guarded (checked here: ``settings`` is a mapping of
    JSON Schema fragments, so a bad one is the plugin's fault when it registers, not a crash later)."""
    if not isinstance(kind, WorldKind):
        raise TypeError(f"registry.world() takes a WorldKind, got {short_value(kind)}")
    name = kind.name
    if not isinstance(name, str) or not name or not name.isprintable():
        raise ValueError(f"a world kind's name is a printable, non-empty text, got {short_value(name)}")
    settings = kind.settings
    if not isinstance(settings, Mapping) or not all(
        isinstance(k, str) and isinstance(v, Mapping) for k, v in settings.items()
    ):
        raise TypeError(f"the world '{name}': settings is {{name: JSON Schema}}, got {short_value(settings)}")
    if settings:
        from jsonschema import Draft202012Validator, SchemaError

        for key, fragment in settings.items():
            try:
                Draft202012Validator.check_schema(dict(fragment))
            except SchemaError as e:
                raise ValueError(
                    f"the world '{name}': setting '{key}' is no JSON Schema: {e.message}"
                ) from None
    changes: dict[str, Any] = {"open": _opener(host, kind.open, plugin, name)}
    if kind.open_window is not None:
        changes["open_window"] = _opener(host, kind.open_window, plugin, name)
    check = kind.check

    def checked(config: WorldConfig) -> list[Problem]:
        what = f"checking the world '{name}'"
        found = call(host, plugin, check, what, config)
        try:
            problems = list(found) if not isinstance(found, (str, bytes)) else None
        except TypeError:
            problems = None
        if problems is None or not all(isinstance(p, Problem) for p in problems):
            raise PluginFault(
                plugin,
                function_hook(check),
                f"returned {short_value(found)}, not a list of Problem",
                what=what,
            )
        return problems

    changes["check"] = checked
    if kind.vocabulary is not None:
        vocabulary = kind.vocabulary

        def vocab(config: WorldConfig) -> Vocabulary:
            what = f"giving the vocabulary of the world '{name}'"
            v = call(host, plugin, vocabulary, what, config)
            if not isinstance(v, Vocabulary):
                raise PluginFault(
                    plugin,
                    function_hook(vocabulary),
                    f"returned {short_value(v)}, not a Vocabulary",
                    what=what,
                )
            meanings: dict[str, Any] = {  # what the labels mean: the plugin's too, guarded and checked
                f: _meaning(host, plugin, name, f, getattr(v, f), optional)
                for f, optional in (("presence", False), ("goal_value", True), ("skill_problem", False))
                if getattr(v, f) is not None
            }
            return dataclasses.replace(v, **meanings) if meanings else v

        changes["vocabulary"] = vocab
    if kind.summary is not None:
        summary = kind.summary

        def summarized(obs: Observation) -> dict[str, Any]:
            what = f"summarizing a run of the world '{name}'"
            found = call(host, plugin, summary, what, obs)
            try:  # kept as plain JSON values
                ok = isinstance(found, Mapping) and all(isinstance(k, str) for k in found)
                out = json.loads(json.dumps(dict(found), allow_nan=False)) if ok else None
            except (TypeError, ValueError):
                out = None
            if not isinstance(out, dict):
                message = f"returned {short_value(found)}, not a JSON object of fields"
                raise PluginFault(plugin, function_hook(summary), message, what=what)
            return out

        changes["summary"] = summarized
    if kind.scenario is not None:
        changes["scenario"] = _GuardedChecks(host, plugin, name, kind.scenario)
    if kind.accept is not None:
        accept = kind.accept
        changes["accept"] = lambda config, point: bool(
            call(host, plugin, accept, f"placing objects in the world '{name}'", config, point)
        )
    return dataclasses.replace(kind, **changes)


def _meaning(
    host: PluginHost, plugin: str, name: str, field: str, f: Callable[..., Any], optional: bool
) -> Callable[..., Any]:
    """A plugin vocabulary's ``presence``, ``goal_value`` or ``skill_problem``, guarded: a text (or None
    where ``optional``) or it is the plugin's fault."""

    def guarded(*args: Any) -> Any:
        what = f"naming the {field.replace('_', ' ')} of the world '{name}'"
        found = call(host, plugin, f, what, *args)
        if not (isinstance(found, str) or (optional and found is None)):
            wanted = "a text or None" if optional else "a text"
            raise PluginFault(
                plugin, function_hook(f), f"returned {short_value(found)}, not {wanted}", what=what
            )
        return found

    return guarded


class _GuardedChecks:
    """A plugin kind's own scenario checks (``WorldKind.scenario``): every function of them guarded."""

    def __init__(self, host: PluginHost, plugin: str, name: str, checks: Any) -> None:
        self._host, self._plugin, self._name, self._checks = host, plugin, name, checks

    def __getattr__(self, attr: str) -> Any:
        what = f"reading the scenario checks of the world '{self._name}'"
        found = call(self._host, self._plugin, getattr, what, self._checks, attr)
        if not callable(found):
            return found
        what = f"checking a scenario for the world '{self._name}' ({attr})"
        return lambda *args, **kwargs: call(self._host, self._plugin, found, what, *args, **kwargs)


def _opener(
    host: PluginHost, open_: Callable[[WorldConfig], Any], plugin: str, name: str
) -> Callable[[WorldConfig], Any]:
    def opened(config: WorldConfig) -> Any:
        what = f"opening the world '{name}'"
        world = call(host, plugin, open_, what, config)
        missing = [
            m
            for m in ("sense", "step", "skill", "disturb", "halt", "close")
            if not callable(getattr(world, m, None))
        ]
        if missing:
            raise PluginFault(
                plugin,
                function_hook(open_),
                f"returned {short_value(world)}, not a World (no {', '.join(missing)})",
                what=what,
            )
        return guarded_world(world, plugin)

    return opened


class GuardedWorld:
    """A plugin's world, its results checked (see the module docstring). Attributes pass through."""

    def __init__(self, world: Any, plugin: str) -> None:
        self._world, self._plugin = world, plugin
        self.config = getattr(world, "config", None)
        #: the conditions of its vocabulary the tree reads (told by focus()): each sense() reports them
        self._reads: frozenset[str] = frozenset()

    @property
    def plugin(self) -> str:
        """The plugin whose world this is (a fault found outside it names it)."""
        return self._plugin

    def __getattr__(self, name: str) -> Any:
        return getattr(self._world, name)

    @property
    def time(self) -> float:
        return self._world.time  # type: ignore[no-any-return]

    @property
    def tick_period(self) -> float:
        return self._world.tick_period  # type: ignore[no-any-return]

    def sense(self) -> Observation:
        """The plugin world's observation, checked and rebuilt of plain Python values (a numpy float
        or bool, a dict subclass, an Observation subclass goes no further than here: the trace and the
        JSON summary take only plain ones)."""
        obs: Observation = self._world.sense()
        if not isinstance(obs, Observation):
            self._bad("sense()", f"returned {short_value(obs)}, not an Observation")
        conditions, values = obs.conditions, obs.values
        if not isinstance(conditions, Mapping) or not isinstance(values, Mapping):
            self._bad("sense()", "conditions and values must be mappings {label: bool} and {name: number}")
        plain_conditions: dict[str, bool] = {}
        for label, v in conditions.items():
            if not is_bool(v):
                self._bad("sense()", f"condition '{label}' is {short_value(v)}, not true or false")
            plain_conditions[str(label)] = bool(v)
        plain_values: dict[str, float] = {}
        for label, x in values.items():
            if not is_real(x):
                self._bad("sense()", f"value '{label}' is {short_value(x)}, not a finite number")
            plain_values[str(label)] = float(x)
        if not is_real(obs.time) or float(obs.time) < 0:
            self._bad("sense()", f"time is {short_value(obs.time)}, not a finite number of seconds from 0")
        objects: dict[str, ObjectState] = {}
        for name, state in obs.objects.items():
            pose = _plain_pose(state)
            if pose is None:
                self._bad("sense()", f"the pose of '{name}' is not finite numbers ({short_value(state)})")
            else:
                objects[str(name)] = pose
        gripper = obs.gripper
        if gripper is not None:
            if len(gripper) != 3 or not all(is_real(v) for v in gripper):
                self._bad("sense()", f"the gripper is at {short_value(gripper)}, not [x, y, z]")
            gx, gy, gz = (float(v) for v in gripper)
            gripper = (gx, gy, gz)
        if not self._reads <= plain_conditions.keys():
            label = min(self._reads - plain_conditions.keys())
            self._bad("sense()", f"its vocabulary promises '{label}', but sense() did not report it")
        if obs.skill is not None and not isinstance(obs.skill, SkillInfo):
            self._bad("sense()", f"skill is {short_value(obs.skill)}, not a SkillInfo or None")
        holding = obs.holding if obs.holding is None or isinstance(obs.holding, str) else str(obs.holding)
        return Observation(
            float(obs.time), plain_conditions, plain_values, holding, objects, obs.skill, gripper
        )

    def focus(self, conditions: AbstractSet[str], values: AbstractSet[str]) -> None:
        """Which labels the tree reads (``Rbt.attach``): passed on to a world that
        :class:`~rbt_cli.worlds.base.Focuses`; the conditions are checked in every :meth:`sense`."""
        self._reads = frozenset(conditions)
        if isinstance(self._world, Focuses):
            self._world.focus(conditions, values)

    def step(self) -> None:
        self._world.step()

    def skill(self, verb: str, params: Mapping[str, str]) -> Any:
        s = self._world.skill(verb, params)
        if not all(callable(getattr(s, m, None)) for m in ("start", "poll", "cancel")):
            self._bad("skill()", f"returned {short_value(s)} for '{verb}', not a Skill (start, poll, cancel)")
        return GuardedSkill(s, self._plugin, verb)

    def disturb(self, disturbance: Any) -> None:
        self._world.disturb(disturbance)

    def halt(self) -> None:
        self._world.halt()

    def close(self) -> None:
        self._world.close()

    def _bad(self, hook: str, text: str) -> NoReturn:
        raise PluginFault(self._plugin, hook, text)


class GuardedSkill:
    """A plugin world's skill, ``poll()`` checked: a SkillStatus."""

    def __init__(self, skill: Any, plugin: str, verb: str) -> None:
        self._skill, self._plugin, self._verb = skill, plugin, verb

    def start(self) -> None:
        self._skill.start()

    def poll(self) -> SkillStatus:
        s = self._skill.poll()
        if not isinstance(s, SkillStatus) or not isinstance(s.state, SkillState):
            raise PluginFault(
                self._plugin,
                "poll()",
                f"the '{self._verb}' skill returned {short_value(s)}, not a SkillStatus",
            )
        if s.code is not None and not isinstance(s.code, FailureReason):
            raise PluginFault(
                self._plugin,
                "poll()",
                f"the '{self._verb}' skill's code is {short_value(s.code)}, not a FailureReason",
            )
        if s.state is SkillState.FAILED:  # its reason goes into every line that reports it: text, short
            reason = s.reason if isinstance(s.reason, str) else short_value(s.reason)
            s = SkillStatus(s.state, shorten(escape(reason), MAX_TEXT), s.code)
        return s

    def cancel(self) -> None:
        self._skill.cancel()


@cache
def _proxy(optional: frozenset[str]) -> type[GuardedWorld]:
    """A GuardedWorld class with the optional protocol methods (Focuses, Renders, ...) its world has:
    ``isinstance(world, Renders)`` says the same of the proxy as of the world."""
    body = {m: _passing(m) for m in optional}
    return type("GuardedWorld", (GuardedWorld,), body)


def _passing(name: str) -> Callable[..., Any]:
    def method(self: GuardedWorld, *args: Any, **kwargs: Any) -> Any:
        return getattr(self._world, name)(*args, **kwargs)

    method.__name__ = name
    return method


def guarded_world(world: Any, plugin: str) -> GuardedWorld:
    if isinstance(world, GuardedWorld):
        return world
    optional = frozenset(m for m in _OPTIONAL if callable(getattr(world, m, None)))
    return _proxy(optional)(world, plugin)


# -- the documented types of what plugin code gives ------------------------------------------------------


def is_real(value: object) -> bool:
    """A finite real number, not a bool (a condition where a number belongs): int, float, numpy's.
    Judged by what ``float(value)`` gives (a float subclass may convert to NaN); callers keep that
    plain float, never the object itself (numpy scalars do not go into JSON)."""
    if type(value) is float:
        return math.isfinite(value)
    if isinstance(value, bool) or _is_numpy_bool(value):
        return False
    import numbers

    if not isinstance(value, numbers.Real):
        return False
    try:
        return math.isfinite(float(value))
    except BaseException:  # a plugin's __float__ may raise anything
        return False


def is_bool(value: object) -> bool:
    """A bool, or numpy's: what a sensed condition must be (``"false"``, NaN or 1.0 is not; nor a class
    that merely calls itself ``bool_``)."""
    return value is True or value is False or _is_numpy_bool(value)


def _is_numpy_bool(value: object) -> bool:
    kind = type(value)
    return kind.__module__ == "numpy" and kind.__name__ in ("bool", "bool_")
