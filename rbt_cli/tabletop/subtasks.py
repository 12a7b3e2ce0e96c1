"""What the tabletop checks of a scenario's ``subtasks`` and ``disturbances`` beyond the generic reading
(:mod:`rbt_cli.scenario.subtasks`, which it passes these to): an object on itself, ``{a} placed`` of an
object without a target, a disturbance of an object while it is held; and the goals: contradictions,
``on`` cycles, preconditions nothing makes true, objects never present (:func:`goal_problems`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from collections.abc import Set as AbstractSet

from rbt_cli.errors import Problem
from rbt_cli.ltm.template import compile_pattern
from rbt_cli.tabletop import geometry
from rbt_cli.tabletop import vocabulary as tabletop
from rbt_cli.tabletop.config import TabletopConfig, tabletop_config
from rbt_cli.tabletop.geometry import fmt
from rbt_cli.tabletop.scene import floor_under, resting_problem, spawn_overlaps
from rbt_cli.tree.spec import SubtaskSpec
from rbt_cli.worlds.base import Disturbance, Region, WorldConfig


def condition_problem(label: str, world: WorldConfig) -> str | None:
    """What is wrong with condition ``label`` in ``world`` beyond not being sensed, if anything: an
    object on itself, ``{a} placed`` of an object without a target."""
    names = world.indices
    m = compile_pattern(tabletop.ON).match(label)
    if m is not None and m.group("a") == m.group("b") and m.group("a") in names:
        return f"'{label}': an object cannot be on itself"
    m = compile_pattern(tabletop.PLACED).match(label)
    if m is not None and m.group("a") in names:
        a = m.group("a")
        if world.object(a).target is None:
            return f"'{label}': '{a}' has no target (give world.objects[{names[a]}].target)"
    return None


def goal_hint(obj: str) -> str:
    """The postconditions a ``goal_distance`` stimulus of ``obj`` may follow (SPEC §5)."""
    return f"'{obj} placed', '{obj} on B' or '{obj} in C'"


def rest_z(world: WorldConfig, obj: str) -> float:
    """The height of ``obj``'s centre resting on the table (a random disturbance destination)."""
    scene = tabletop_config(world)
    height = next((o.height for o in scene.objects if o.name == obj), 0.05)
    return scene.table_height + height / 2


def disturbance_problem(kind: str, obj: str, when: str | None, delay: float | None) -> str | None:
    """A ``move`` or ``knock`` of an object while it is held (``when`` its ``picked``, no delay): a person
    cannot take it out of the hand, and the instant world never senses it picked."""
    if kind in ("move", "knock") and when == tabletop.picked(obj) and not (delay is not None and delay > 0):
        return (
            f"{kind}s '{obj}' while it is held ('{when}'): a person cannot take an object out of "
            f"the hand here, and the instant world never senses it picked; disturb it at rest instead "
            f"(e.g. 'when': '{obj} placed' or an object 'in' a place, 'at' a time, or a 'delay' after "
            f"the grasp)"
        )
    return None


def initially(world: TabletopConfig, labels: AbstractSet[str]) -> dict[str, bool]:
    """Which of ``labels`` hold in the initial scene: every object at rest where it starts, nothing held
    (sensed as the worlds sense them, :class:`rbt_cli.tabletop.vocabulary.Senses`)."""
    senses = tabletop.Senses(world)
    senses.focus(labels, frozenset())
    states = {o.name: tabletop.BodyState(o.position, present=o.present) for o in world.objects}
    cond, _ = senses.sense(states, world.gripper_start, None)
    return {lbl: cond.get(lbl, False) for lbl in labels}


def goal_problems(
    shown: str,
    subtasks: Sequence[SubtaskSpec],
    disturbances: Sequence[Disturbance],
    world: TabletopConfig,
    sim_time_s: float,
) -> tuple[list[Problem], list[Problem]]:
    """``(errors, warnings)`` of goals that can never all be reached: preconditions in a cycle (error);
    a precondition that no subtask's postcondition, no disturbance and no initial state makes true
    (warning); an object bound to two goals that cannot both hold (error); a subtask binding an object
    that is never present (error); a timed disturbance after the sim-time budget (warning). Also: two
    objects on one top, ``on`` goals in a cycle of any length, ``a placed`` on the table with ``a on b``
    (errors); a spawn onto another object's start (an error, a warning when a subtask moves that object
    away); a ``remove`` of what a remaining subtask's precondition needs (warning; a remove never counts
    as making a precondition true); a disturbance keyed on ``X picked`` (warning: instant mode never
    senses it)."""
    errors: list[Problem] = []
    warnings: list[Problem] = []
    names = set(world.names)
    spawned = {d.object for d in disturbances if d.kind == "spawn"}
    touched = {d.object for d in disturbances if d.kind != "remove"}  # a remove only takes away
    absent = {o.name for o in world.objects if not o.present}
    for i, st in enumerate(subtasks):
        for key, value in st.bindings:
            if value in absent and value not in spawned:
                message = (
                    f"'{value}' never appears: it is \"present\": false and no disturbance spawns it (add a "
                    f'spawn disturbance, or drop "present": false)'
                )
                errors.append(Problem(shown, st.name, f"subtasks[{i}].bind.{key}", message))
    moves = _movers(subtasks, world)
    problems, said = spawn_overlaps(shown, world, disturbances, moves)
    errors.extend(problems)
    warnings.extend(said)
    if any(not st.post for st in subtasks):  # a template not known (reported): what it makes true is not
        subtasks = ()  # known either, so no word on preconditions
    labels = {lbl for st in subtasks for lbl in (*st.pre, *st.post)}
    start = initially(world, frozenset(labels))
    providers: dict[str, list[int]] = {}
    for i, st in enumerate(subtasks):
        for lbl in st.post:
            providers.setdefault(lbl, []).append(i)
    # a label only one subtask makes true, and nothing else: that subtask must come first
    needs: dict[int, list[tuple[int, str]]] = {}
    for i, st in enumerate(subtasks):
        for j, lbl in enumerate(st.pre):
            words = set(lbl.split(" "))
            other = (
                start.get(lbl, False)
                or bool(words & touched)
                or (lbl.endswith(" present") and lbl.split(" ")[0] in spawned)
            )
            if lbl not in providers and not other:
                message = (
                    f"'{lbl}' may never hold: no subtask's post makes it true, no disturbance touches its "
                    "objects and it does not hold at the start (add a subtask whose post is it)"
                )
                warnings.append(
                    Problem(shown, st.name, f"subtasks[{i}].pre[{j}]", message, severity="warning")
                )
            elif not other and len(providers.get(lbl, ())) == 1:
                needs.setdefault(i, []).append((providers[lbl][0], lbl))
    for cycle in _cycles(needs):
        first = cycle[0]
        lbl = next(lbl for k, lbl in needs[first] if k == (cycle[1] if len(cycle) > 1 else first))
        j = subtasks[first].pre.index(lbl)
        if len(cycle) == 1:
            message = f"needs its own postcondition '{lbl}' to start: it can never start (drop it from pre)"
        else:
            steps = []
            for a, b in zip(cycle, [*cycle[1:], cycle[0]], strict=True):
                need = next(x for k, x in needs[a] if k == b)
                steps.append(f"'{subtasks[a].name}' needs '{need}' (only '{subtasks[b].name}' makes it true)")
            message = (
                "the preconditions form a cycle, so none of these can ever start: "
                + "; ".join(steps)
                + " (drop one of these preconditions)"
            )
        errors.append(Problem(shown, subtasks[first].name, f"subtasks[{first}].pre[{j}]", message))
    errors.extend(_contradictions(shown, subtasks, world, names))
    warnings.extend(_removed_needs(shown, subtasks, disturbances, providers))
    picked = compile_pattern(tabletop.PICKED)
    for i, d in enumerate(disturbances):
        m = picked.match(d.when or "")
        if m is not None and m.group("a") in names and (d.delay > 0 or d.kind in ("spawn", "remove")):
            after = (
                f"{d.delay:g} s after '{d.when}' first holds"
                if d.delay > 0
                else f"when '{d.when}' first holds"
            )
            message = (
                f"fires {after}: the simulator senses '{m.group('a')}' picked while the hand holds it, but "
                "the instant world's pick and place finish within one tick, so it never senses it picked "
                "and in --mode instant this never fires (key it on a condition at rest, e.g. "
                f"'{m.group('a')} placed', for both worlds to agree)"
            )
            warnings.append(Problem(shown, d.object, f"disturbances[{i}].when", message, severity="warning"))
        if d.at is not None and d.at > sim_time_s:
            message = (
                f"fires at {d.at:g} s of sim time, after the budget's {sim_time_s:g} s: it never happens "
                "(fire it earlier, or raise budget.sim_time_s)"
            )
            warnings.append(Problem(shown, d.object, f"disturbances[{i}].at", message, severity="warning"))
    return errors, warnings


def _movers(subtasks: Sequence[SubtaskSpec], world: TabletopConfig) -> dict[str, str]:
    """object -> the first subtask that binds it with a postcondition putting it somewhere (placed, in
    a place, on another object): that subtask moves it away from its start."""
    names = set(world.names)
    out: dict[str, str] = {}
    for st in subtasks:
        bound = {v for _, v in st.bindings}
        for lbl in st.post:
            a = _goal_object(lbl)
            if a is not None and a in names and a in bound:
                out.setdefault(a, st.name)
    return out


def _goal_object(label: str) -> str | None:
    """The object a goal label puts somewhere (``a placed``, ``a on b``, ``a in c``), if it is one."""
    for pattern in (tabletop.PLACED, tabletop.ON, tabletop.IN):
        m = compile_pattern(pattern).match(label)
        if m is not None:
            return m.group("a")
    return None


def _removed_needs(
    shown: str,
    subtasks: Sequence[SubtaskSpec],
    disturbances: Sequence[Disturbance],
    providers: Mapping[str, Sequence[int]],
) -> list[Problem]:
    """A ``remove`` of an object that a precondition of a subtask that stays (it does not bind the
    object) needs: the label names the object, or only subtasks binding it (dropped with it) make it
    true. A warning at the disturbance: unless that subtask is done by then, it can never start."""
    out: list[Problem] = []
    for k, d in enumerate(disturbances):
        if d.kind != "remove":
            continue
        x = d.object
        for i, st in enumerate(subtasks):
            if x in {v for _, v in st.bindings}:
                continue  # dropped with it
            for j, lbl in enumerate(st.pre):
                givers = providers.get(lbl, ())
                names_it = x in lbl.split(" ")
                if not names_it and not (
                    givers and all(x in {v for _, v in subtasks[g].bindings} for g in givers)
                ):
                    continue
                why = "" if names_it else f" (only subtasks binding '{x}', dropped with it, make it true)"
                message = (
                    f"removes '{x}': '{lbl}', which '{st.name}' needs (subtasks[{i}].pre[{j}]), can then "
                    f"never hold{why}; unless '{st.name}' is done by then, it never starts or its subtree "
                    f"fails (remove '{x}' later, or drop the precondition)"
                )
                out.append(Problem(shown, x, f"disturbances[{k}].remove", message, severity="warning"))
    return out


def _cycles(needs: Mapping[int, Sequence[tuple[int, str]]]) -> list[list[int]]:
    """The cycles of the graph ``needs`` (subtask -> the subtasks it must wait for), each once, found by
    a depth-first search (iterative), each starting at its lowest subtask."""
    found: dict[frozenset[int], list[int]] = {}
    done: set[int] = set()
    for root in sorted(needs):
        if root in done:
            continue
        path: list[int] = [root]
        on_path = {root: 0}
        todo = [iter([k for k, _ in needs.get(root, ())])]
        while todo:
            k = next(todo[-1], None)
            if k is None:
                todo.pop()
                done.add(path.pop())
                on_path = {n: i for i, n in enumerate(path)}
                continue
            if k in on_path:
                cycle = path[on_path[k] :]
                low = cycle.index(min(cycle))
                cycle = cycle[low:] + cycle[:low]
                found.setdefault(frozenset(cycle), cycle)
            elif k not in done:
                path.append(k)
                on_path[k] = len(path) - 1
                todo.append(iter([n for n, _ in needs.get(k, ())]))
    return sorted(found.values())


def _contradictions(
    shown: str, subtasks: Sequence[SubtaskSpec], world: TabletopConfig, names: AbstractSet[str]
) -> list[Problem]:
    """An object bound to two goals that cannot both hold: in two places apart, on ``b`` and ``b`` on
    it, placed on a target outside the place it is also to be in."""
    on_re, in_re, placed_re = (compile_pattern(p) for p in (tabletop.ON, tabletop.IN, tabletop.PLACED))
    goals: list[tuple[int, int, str, str, str]] = []  # (subtask, post index, object, relation, other)
    for i, st in enumerate(subtasks):
        for j, lbl in enumerate(st.post):
            for regex, rel in ((on_re, "on"), (in_re, "in"), (placed_re, "placed")):
                m = regex.match(lbl)
                if m is not None and m.group("a") in names:
                    other = m.groupdict().get("b") or m.groupdict().get("c") or ""
                    goals.append((i, j, m.group("a"), rel, other))
    inside = {(a, o): (i, j) for i, j, a, rel, o in goals if rel == "in"}
    place_of: dict[str, str] = {a: o for (a, o) in inside}

    def area(place: str) -> Region | None:
        c = world.container(place)
        if c is not None:
            return geometry.container_inner(c)
        return world.regions.get(place)

    def apart(p: str, q: str) -> bool:
        a, b = area(p), area(q)
        if a is None or b is None or p == q:
            return False
        return (
            a.high[0] <= b.low[0] or b.high[0] <= a.low[0] or a.high[1] <= b.low[1] or b.high[1] <= a.low[1]
        )

    out: list[Problem] = []
    on_goals: dict[tuple[str, str], tuple[int, int]] = {}
    for i, j, a, rel, o in goals:
        if rel == "on" and a != o and o in names:
            on_goals.setdefault((a, o), (i, j))
    in_cycle = _on_cycles(shown, subtasks, on_goals, out)
    tops: dict[str, tuple[str, int, int]] = {}  # top -> the first object bound on it, and where
    for (a, o), (i, j) in on_goals.items():
        if (a, o) in in_cycle:
            continue
        if o in tops and tops[o][0] != a:
            b, k, n = tops[o]
            message = (
                f"'{subtasks[i].post[j]}' cannot hold with '{subtasks[k].post[n]}' "
                f"(subtasks[{k}].post[{n}]): '{o}''s top holds one object ('place A on B' centres each on "
                f"it, so '{a}' and '{b}' would take the same spot)"
            )
            out.append(Problem(shown, subtasks[i].name, f"subtasks[{i}].post[{j}]", message))
        tops.setdefault(o, (a, i, j))
    out.extend(_taken_tops(shown, subtasks, world, {k: v for k, v in on_goals.items() if k not in in_cycle}))
    first: dict[str, tuple[int, int, str]] = {}  # object -> where its first place goal is, and the place
    for i, j, a, rel, o in goals:
        place = o if rel == "in" else (place_of.get(o, "") if rel == "on" else "")
        where = f"subtasks[{i}].post[{j}]"
        label = subtasks[i].post[j]
        if rel == "on" and (a, o) in in_cycle:
            continue
        if rel == "placed":
            oa = world.object(a)
            t = oa.target
            for (x, b), (k, n) in on_goals.items():
                if (
                    x != a
                    or t is None
                    or not all(math.isfinite(v) for v in t)
                    or resting_problem(world, oa, t, ()) is not None
                ):
                    continue  # (a target resting on objects, or a bad one: reported elsewhere)
                floor = floor_under(oa, t, oa.yaw, world.containers)
                on = "the table" if floor is None else f"the floor of '{floor.name}'"
                message = (
                    f"'{label}' cannot hold with '{subtasks[k].post[n]}' (subtasks[{k}].post[{n}]): '{a}''s "
                    f"target {fmt(t)} rests on {on}, not on '{b}''s top"
                )
                out.append(Problem(shown, subtasks[i].name, where, message))
            for (x, c), (k, n) in inside.items():
                ar = area(c)
                if x == a and t is not None and ar is not None and not geometry.inside(ar, t):
                    message = (
                        f"'{label}' cannot hold with '{subtasks[k].post[n]}' (subtasks[{k}].post[{n}]): "
                        f"'{a}''s target {fmt(t)} is not in '{c}'"
                    )
                    out.append(Problem(shown, subtasks[i].name, where, message))
            continue
        if not place:
            continue
        if a in first and apart(first[a][2], place):
            k, n, _ = first[a]
            message = (
                f"'{label}' cannot hold with '{subtasks[k].post[n]}' (subtasks[{k}].post[{n}]): "
                f"'{a}' can be in one place at a time"
            )
            out.append(Problem(shown, subtasks[i].name, where, message))
        first.setdefault(a, (i, j, place))
    return out


def _taken_tops(
    shown: str,
    subtasks: Sequence[SubtaskSpec],
    world: TabletopConfig,
    on_goals: Mapping[tuple[str, str], tuple[int, int]],
) -> list[Problem]:
    """``a on b`` goals whose top another object rests on from the start (sensed as the worlds sense
    it) that no subtask moves away: a top holds one object, so the goal can never hold."""
    moved = _movers(subtasks, world)
    present = [o.name for o in world.objects if o.present]
    tops = {b for _, b in on_goals}
    start = initially(world, frozenset(tabletop.on(c, b) for b in tops for c in present if c != b))
    out: list[Problem] = []
    for (a, b), (i, j) in on_goals.items():
        c = next((c for c in present if c not in (a, b) and start.get(tabletop.on(c, b))), None)
        if c is None or c in moved:
            continue
        message = (
            f"'{subtasks[i].post[j]}' cannot hold: '{c}' rests on '{b}''s top from the start and no subtask "
            f"moves it ('{b}''s top holds one object, so '{a}' and '{c}' would take the same spot)"
        )
        out.append(Problem(shown, subtasks[i].name, f"subtasks[{i}].post[{j}]", message))
    return out


def _on_cycles(
    shown: str,
    subtasks: Sequence[SubtaskSpec],
    on_goals: Mapping[tuple[str, str], tuple[int, int]],
    out: list[Problem],
) -> set[tuple[str, str]]:
    """The ``a on b`` goals that form a cycle of any length (``a on b``, ``b on c``, ``c on a``): one
    error per cycle, at its goal of the alphabetically first object, into ``out``; the goals in a cycle
    are returned (no further word on them)."""
    objects = sorted({x for pair in on_goals for x in pair})
    number = {n: k for k, n in enumerate(objects)}
    needs: dict[int, list[tuple[int, str]]] = {}
    for a, b in on_goals:
        needs.setdefault(number[a], []).append((number[b], f"{a} on {b}"))
    found: set[tuple[str, str]] = set()
    for cycle in _cycles(needs):
        names = [objects[k] for k in cycle]
        pairs = list(zip(names, [*names[1:], names[0]], strict=True))
        found.update(pairs)
        i, j = on_goals[pairs[0]]
        label = subtasks[i].post[j]
        if len(pairs) == 2:
            other = f"{pairs[1][0]} on {pairs[1][1]}"
            message = f"'{label}' cannot hold with '{other}': two objects cannot each be on the other"
        else:
            rest = [f"'{subtasks[k].post[n]}'" for k, n in (on_goals[p] for p in pairs[1:])]
            chain = " on ".join([*names, names[0]])
            message = (
                f"'{label}' cannot hold with {', '.join(rest[:-1])} and {rest[-1]}: the 'on' goals form a "
                f"cycle ({chain}), and no object can rest on one that rests on it"
            )
        out.append(Problem(shown, subtasks[i].name, f"subtasks[{i}].post[{j}]", message))
    return found
