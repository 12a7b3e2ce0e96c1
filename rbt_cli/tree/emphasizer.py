"""The Emphasizer (``A(handle priority)``, SPEC §3): subtask activity, priorities, and when to switch.

The priority function is pluggable (scenario ``priority.function``); :func:`eps` is the paper's eq. (1).
"""

from __future__ import annotations

from py_trees.common import Status

from rbt_cli.errors import PriorityFault
from rbt_cli.events import Event, EventKind
from rbt_cli.host.guard import is_real
from rbt_cli.text import short_value
from rbt_cli.tree.context import PriorityFunction, RunContext, SubtaskState
from rbt_cli.tree.leaves import LeanBehaviour
from rbt_cli.tree.spec import Preemption


def eps(theta: float, theta_min: float, theta_max: float) -> float:
    """The paper's eq. (1): 1 at or below theta_min, 0 at or above theta_max, linear between."""
    if theta <= theta_min:
        return 1.0
    if theta >= theta_max:
        return 0.0
    return (theta - theta_max) / (theta_min - theta_max)


class Emphasizer(LeanBehaviour):
    """``handle priority``: always RUNNING. Each tick: a subtask is active when the objects it binds are
    in the scene, all its preconditions hold, not all its postconditions do, and it was not dropped (an
    object it binds was removed); an active subtask's priority is f(theta); the winner is the
    highest priority, ties broken by raw theta (closest first), then by declaration order. Sets
    ``bb.priority_changed`` when the winner should replace the loaded subtree under the preemption
    policy. Writes ``bb.priorities`` (None = inactive) and ``ctx.winner``; emits ``deadlock``."""

    def __init__(self, name: str, ctx: RunContext, policy: Preemption, priority: PriorityFunction) -> None:
        super().__init__(name)
        self.ctx = ctx
        self.policy = policy
        self.priority = priority
        self.deadlocked = False

    def update(self) -> Status:
        ctx, bb = self.ctx, self.ctx.bb
        cond, prios, f = bb.conditions, bb.priorities, self.priority
        best: SubtaskState | None = None
        best_p, best_theta = -1.0, 0.0
        loaded = ctx.loaded
        loaded_active = False
        # Plain loops and scalar comparisons: this runs for every subtask on every tick (measured at
        # 1,000 subtasks: half the cost of generator expressions and tuple keys).
        dropped = ctx.dropped
        for st in ctx.subtasks:
            active = True
            for k in st.gate:  # its objects are in the scene, and its preconditions hold
                if not cond.get(k, False):
                    active = False
                    break
            if active and dropped and st.name in dropped:
                active = False
            if active:
                done = True
                for k in st.post:
                    if not cond.get(k, False):
                        done = False
                        break
                active = not done
            if not active:
                prios[st.name] = None
                continue
            theta = st.theta(bb)
            p = f(theta, st.theta_min, st.theta_max)
            if type(p) is not float:  # a plugin's (numpy, Fraction, a float subclass): kept as a plain
                plain = _plain(p)  # float, judged by what float() gives (the trace takes only those)
                if plain is None:
                    raise PriorityFault(self._bad(st, theta, p))
                p = plain
            try:  # every priority, the built-in's too: a NaN value of a world would otherwise deadlock
                ok = 0.0 <= p <= 1.0  # False for NaN
            except (TypeError, ValueError):  # None, a text, an array: not a number at all
                ok = False
            if not ok:
                raise PriorityFault(self._bad(st, theta, p))
            prios[st.name] = p
            # highest priority; ties by raw theta (closest first), then declaration order (first wins)
            if p > best_p or (p == best_p and theta < best_theta):
                best, best_p, best_theta = st, p, theta
            if st is loaded:
                loaded_active = True
        ctx.winner = best
        if best is None:
            bb.priority_changed = False
            # waiting: a spawn is still to come, so the run idles (SPEC §5), it is not stuck
            if not self.deadlocked and not ctx.waiting and not ctx.goal_holds():
                self.deadlocked = True
                unmet = {
                    st.name: [k for k in st.gate if not cond.get(k, False)]
                    for st in ctx.subtasks
                    if not st.done(cond) and st.name not in dropped
                }
                ctx.events.append(Event(EventKind.DEADLOCK, detail={"unmet": unmet}))
            return Status.RUNNING
        self.deadlocked = False
        bb.priority_changed = self._should_switch(best, loaded, loaded_active)
        return Status.RUNNING

    def _bad(self, st: SubtaskState, theta: float, p: object) -> str:
        key = st.spec.stimulus.key
        source = f", from the sensed value '{key}'" if key else ""
        return (
            f"the priority function gave {short_value(p)} for subtask '{st.name}' "
            f"(theta {short_value(theta)}{source}); a priority is a number in [0, 1]"
        )

    def _should_switch(self, best: SubtaskState, loaded: SubtaskState | None, loaded_active: bool) -> bool:
        if self.ctx.reload_requested:
            return True
        if loaded is None or not loaded_active:
            return best is not loaded
        if best is loaded:
            return False
        policy = self.policy
        if policy.policy == "never":
            return False
        if policy.policy == "always":
            return True
        if self.ctx.bb.holding is not None and not policy.while_holding:
            return False
        prios = self.ctx.bb.priorities
        return (prios[best.name] or 0.0) - (prios[loaded.name] or 0.0) > policy.margin


def _plain(p: object) -> float | None:
    """A plugin priority as a plain float when it is a finite real number (a bool counts: 0 or 1)."""
    if isinstance(p, bool) or is_real(p):
        return float(p)  # type: ignore[arg-type]
    return None
