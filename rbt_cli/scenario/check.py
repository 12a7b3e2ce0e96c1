"""Checking a scenario before any physics starts, and the one way to build its RBT.

:func:`check_scenario` reads the file, checks it against the schema, builds the world configuration
for the chosen world kind (checked there once: the world opened from it trusts it), checks subtasks
and disturbances against the LTM and the world's vocabulary, compiles each subtask's plan once,
checks what those plans ask of the world's objects (the kind's own ``scenario`` checks: the
tabletop's are ``rbt_cli.tabletop.checks``; a kind without them is read by
``rbt_cli.scenario.world.GENERIC``), and builds the whole RBT from them against the registry (so an
unknown action, condition, stimulus or priority function is found now). What it gives when the
scenario is valid, a :class:`CompiledScenario`, is what run, validate, show, bench and sweep take;
:func:`compile_scenario` makes one of a scenario built in code.
"""

from __future__ import annotations

import itertools
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from rbt_cli.data import default_ltm
from rbt_cli.errors import InstantiationError, PluginFault, Problem, RbtError, ScenarioError
from rbt_cli.files import unnameable
from rbt_cli.ltm.loader import SHIPPED, check_ltms
from rbt_cli.ltm.model import LtmIndex
from rbt_cli.scenario import document
from rbt_cli.scenario.model import Budget, Scenario, ScenarioChecks
from rbt_cli.scenario.subtasks import task_problem
from rbt_cli.scenario.world import GENERIC
from rbt_cli.text import shorten
from rbt_cli.tree.instantiate import Plan
from rbt_cli.tree.rbt import Rbt, compile_subtasks
from rbt_cli.tree.registry import Registry, SensedKind
from rbt_cli.tree.spec import Preemption, PreemptionPolicyName, SubtaskSpec
from rbt_cli.worlds.base import Disturbance, WorldConfig

#: The world kind a scenario is checked for when none is named (what ``rbt run`` uses by default).
DEFAULT_KIND = "sim"


@dataclass(frozen=True)
class CompiledScenario:
    """A scenario read, checked and compiled once: what ``rbt run``, ``validate``, ``show``, ``bench``
    and ``sweep`` take. ``rbt``: its tree, compiled and never ticked; one run takes it (an RBT runs
    once: another run compiles the scenario again, :func:`compile_scenario`). ``scenario.world`` passed
    the world kind's checks: the world opened from it trusts it."""

    scenario: Scenario
    index: LtmIndex
    registry: Registry
    rbt: Rbt


@dataclass
class ScenarioReport:
    """The result of checking a scenario (never raises for a bad scenario); ``compiled`` when valid."""

    path: str
    scenario: Scenario | None
    index: LtmIndex | None
    errors: list[Problem] = field(default_factory=list)
    warnings: list[Problem] = field(default_factory=list)
    # the shape of an LTM report, for `rbt validate`: a scenario is one file of no nodes or tasks
    files: int | None = None
    nodes: int | None = None
    tasks: list[str] = field(default_factory=list)

    @property
    def valid(self) -> bool:
        return not self.errors

    #: what may fix the errors when it is not in the file (a plugin that was not loaded), or None
    hint: str | None = None
    compiled: CompiledScenario | None = None

    def require(self) -> CompiledScenario:
        """The compiled scenario; ScenarioError with every problem if it is not valid."""
        if self.errors or self.compiled is None:
            problems = self.errors or [Problem(self.path, message="invalid scenario")]
            raise ScenarioError(problems, hint=self.hint)
        return self.compiled

    def loaded(self) -> tuple[Scenario, LtmIndex]:
        """The checked scenario and its LTMs; ScenarioError with every problem if it is not valid."""
        compiled = self.require()
        return compiled.scenario, compiled.index


#: the openings of the problems that name what no loaded code provides (a condition, an action, a
#: value, a priority function, a stimulus): what a missing ``--plugin`` gives
def _shipped_hint(path: Path) -> str | None:
    """For a bare name that is no file (``rbt run case9``): the shipped scenarios' names."""
    if path.exists() or path.suffix or len(path.parts) != 1:
        return None
    from rbt_cli.data import shipped_scenarios
    from rbt_cli.ltm.syntax import did_you_mean

    names = [p.stem for p in shipped_scenarios()]
    near = did_you_mean(path.name, names)
    return f"nor is it the name of a shipped scenario{near}: rbt scenarios lists them"


#: how many entries of the scenario's folder :func:`plugin_hint` looks at, at most
MAX_LISTED = 10_000
_UNKNOWN_NAME = re.compile(r"'[^']*' is not a sensed condition|^unknown |^no sensed value |: unknown ")


def plugin_hint(path: Path, problems: Sequence[Problem], loaded: Iterable[str]) -> str | None:
    """When a problem names what no loaded code provides: a plugin may be missing, and which Python
    files sit beside the scenario that no ``--plugin`` loaded (they are only listed, never opened)."""
    if not any(_UNKNOWN_NAME.search(p.message) for p in problems):
        return None
    known = {os.path.realpath(f) for f in loaded}
    try:  # the first entries of a folder of any size
        entries = list(itertools.islice(path.parent.iterdir(), MAX_LISTED))
    except OSError:
        entries = []
    beside = sorted(f.name for f in entries if f.suffix == ".py" and os.path.realpath(f) not in known)
    if not beside:
        return "a plugin may be missing: load it with --plugin FILE.py"
    files = ", ".join(beside[:5]) + (", ..." if len(beside) > 5 else "")
    verb = "is" if len(beside) == 1 else "are"
    return f"a plugin may be missing: beside the scenario {verb} {files} (load it with --plugin {beside[0]})"


def build_rbt(
    scenario: Scenario,
    index: LtmIndex,
    registry: Registry,
    *,
    plans: Sequence[Plan | InstantiationError] | None = None,
) -> Rbt:
    """The RBT of ``scenario``: its task and subtasks compiled against ``registry`` and the vocabulary
    of the scenario's world kind (``plans``: the subtasks already compiled, :func:`compile_subtasks`).
    World-free: attach a world to run it (``Rbt.attach``)."""
    kind = registry.world_kind(scenario.kind)
    return Rbt(
        index,
        scenario.task,
        scenario.subtasks,
        registry,
        kind.vocabulary_for(scenario.world),
        mode=scenario.kind,
        preemption=scenario.preemption,
        priority=scenario.priority,
        where=str(scenario.path),
        sensed=[d.when for d in scenario.disturbances if d.when],
        presence_changes=any(d.kind in ("spawn", "remove") for d in scenario.disturbances)
        or not all(o.present for o in scenario.world.objects),
        plans=plans,
    )


def compile_scenario(scenario: Scenario, index: LtmIndex, registry: Registry) -> CompiledScenario:
    """A scenario built in code (a benchmark's scene, a test's), compiled as it is: no scenario checks
    run (they read a file; :func:`check_scenario`), so its world configuration is the caller's word."""
    return CompiledScenario(scenario, index, registry, build_rbt(scenario, index, registry))


def _ltm_paths(
    path: Path, data: dict[str, Any], override: Sequence[str | Path]
) -> tuple[tuple[Path, ...], list[Problem]]:
    """The LTMs to compose: ``--ltm`` (given), else the scenario's ``ltm`` (relative to the scenario
    file), else the usual lookup; and a problem for each entry that cannot name a file."""
    if override:
        return tuple(Path(p) for p in override), []
    named = data.get("ltm")
    if named is None:
        return (default_ltm(),), []
    out, problems = [], []
    texts = [named] if isinstance(named, str) else named
    for i, text in enumerate(texts):
        if why := unnameable(text):
            field = "ltm" if isinstance(named, str) else f"ltm[{i}]"
            problems.append(Problem(str(path), "", field, f"'{shorten(text, 60)}' {why}"))
            continue
        p = Path(text)
        out.append(p if text == SHIPPED or p.is_absolute() else (path.parent / p).resolve())
    return tuple(out), problems


def _load_ltm(shown: str, ltms: tuple[Path, ...]) -> tuple[LtmIndex | None, list[Problem]]:
    missing = [p for p in ltms if str(p) != SHIPPED and not p.exists()]
    if missing:
        hint = f' (for the LTM shipped with rbt, write "ltm": "{SHIPPED}")'
        return None, [Problem(shown, "", "ltm", f"the LTM '{p}' does not exist{hint}") for p in missing]
    rep = check_ltms(ltms)
    if rep.errors or rep.index is None:
        names = " ".join(str(p) for p in ltms)
        message = f"the LTM '{rep.source}' is invalid ({len(rep.errors)} errors; run: rbt validate {names})"
        return None, [Problem(shown, "", "ltm", message), *rep.errors]
    return rep.index, []


def _scenario(
    path: Path,
    data: dict[str, Any],
    ltm: tuple[Path, ...],
    task: str,
    config: WorldConfig,
    subtasks: tuple[SubtaskSpec, ...],
    disturbances: tuple[Disturbance, ...],
    kind: str,
) -> Scenario:
    """The checked parts, with the scenario's defaults for what it leaves out."""
    pre, budget = data.get("preemption", {}), data.get("budget", {})
    return Scenario(
        path=path,
        name=data.get("name", path.stem),
        ltm=ltm,
        task=task,
        world=config,
        subtasks=subtasks,
        priority=data.get("priority", {}).get("function", "eps"),
        preemption=Preemption(
            pre.get("policy", "hysteresis"),
            float(pre.get("margin", 0.1)),
            bool(pre.get("while_holding", False)),
        ),
        budget=Budget(int(budget.get("ticks", 20_000)), float(budget.get("sim_time_s", 600.0))),
        disturbances=disturbances,
        description=data.get("description", ""),
        kind=kind,
    )


def _unmentioned(shown: str, config: WorldConfig, subtasks: tuple[SubtaskSpec, ...]) -> list[Problem]:
    """A warning for each object that no subtask binds or names: nothing will move it (a run that
    reaches its goal leaves it where it is, which may not be what was meant)."""
    said = " ".join(lbl for st in subtasks for lbl in (*st.pre, *st.post))
    bound = {v for st in subtasks for _, v in st.bindings}
    out = []
    for i, o in enumerate(config.objects):
        if o.name not in bound and o.name not in said.split():
            message = "no subtask binds or names it: nothing moves it, the goal leaves it where it is"
            out.append(Problem(shown, o.name, f"world.objects[{i}]", message, severity="warning"))
    return out


def check_scenario(
    path: str | Path,
    registry: Registry,
    *,
    kind: str | None = None,
    seed: int | None = None,
    ltm_override: Sequence[str | Path] = (),
    index: LtmIndex | None = None,
    preemption: PreemptionPolicyName | None = None,
) -> ScenarioReport:
    """Check a scenario file for world kind ``kind`` (default :data:`DEFAULT_KIND`), its LTMs (or those
    of ``ltm_override``), and its whole RBT against ``registry``, compiling it once (the report's
    ``compiled``). Runs nothing. ``index``: the LTMs, already loaded and checked (a sweep's worker
    loads them once for all its seeds). ``preemption``: a policy in place of the scenario's."""
    path = Path(path)
    shown = str(path)
    report = ScenarioReport(shown, None, None)
    world_kind = registry.world_kind(kind or DEFAULT_KIND)
    checks: ScenarioChecks = world_kind.scenario or GENERIC
    data, problems = document.read(path)
    if problems:
        report.errors.extend(problems)
        report.hint = _shipped_hint(path)
        return report
    report.errors.extend(document.schema_problems(shown, data, registry.worlds))
    if report.errors:  # the other checks still run on what is valid: every problem at once
        data = document.without_invalid(data, registry.worlds)
        if data is None:
            return report
    ltm, problems = _ltm_paths(path, data, ltm_override)
    if problems:
        index = None  # the LTM cannot be composed as the scenario says
    elif index is None:
        index, problems = _load_ltm(shown, ltm)
    report.errors.extend(problems)
    report.index = index
    task = data.get("task", "rbt_root")
    if index is not None and task not in index.nodes:
        report.errors.append(Problem(shown, "", "task", f"no task '{task}' in the LTM '{index.source}'"))
    elif index is not None and (message := task_problem(index, task)) is not None:
        report.errors.append(Problem(shown, task, "task", message))
    try:  # a plugin world's check, vocabulary and accept run here: their fault is a located problem
        config, problems = checks.parse_world(shown, data.get("world", {}), world_kind, seed)
        report.errors.extend(problems)
        vocabulary = world_kind.vocabulary_for(config)

        def senses(kind: SensedKind, label: str) -> bool:
            return registry.senses(kind, label, vocabulary)

        patterns = {
            "condition": [*world_kind.conditions, *registry.sensed_patterns("condition")],
            "value": [*world_kind.values, *registry.sensed_patterns("value")],
        }
        subtasks, problems = checks.parse_subtasks(
            shown, data["subtasks"], index, vocabulary, senses, world=config, patterns=patterns, task=task
        )
        report.errors.extend(problems)
        plans = compile_subtasks(index, subtasks) if index is not None else None
        shapes = [p.root if isinstance(p, Plan) else None for p in plans or [None] * len(subtasks)]
        for problem in checks.check_tasks(shown, config, subtasks, shapes, world_kind.accept):
            (report.warnings if problem.severity == "warning" else report.errors).append(problem)
        disturbances, problems = checks.parse_disturbances(
            shown,
            data.get("disturbances", []),
            vocabulary,
            senses,
            world=config,
            region=checks.region_of(data.get("world", {})),
            accept=world_kind.accept,
        )
        report.errors.extend(problems)
        problems, warnings = checks.check_destinations(shown, config, disturbances, world_kind)
        report.errors.extend(problems)
        report.warnings.extend(warnings)
        budget_s = float(data.get("budget", {}).get("sim_time_s", 600.0))
        problems, warnings = checks.goal_problems(shown, subtasks, disturbances, config, budget_s)
        report.errors.extend(problems)
        report.warnings.extend(warnings)
        report.warnings.extend(_unmentioned(shown, config, subtasks))
        scenario = _scenario(path, data, ltm, task, config, subtasks, disturbances, world_kind.name)
        if preemption is not None:
            scenario = replace(scenario, preemption=replace(scenario.preemption, policy=preemption))
        if not report.errors and index is not None:
            try:  # unknown leaves, stimuli, priority functions: now
                rbt = build_rbt(scenario, index, registry, plans=plans)
                report.compiled = CompiledScenario(scenario, index, registry, rbt)
            except RbtError as e:
                report.errors.extend(replace(p, file=p.file or shown) for p in e.problems)
    except PluginFault as e:
        report.errors.append(Problem(shown, "", e.path or "world", e.problems[0].message))
        report.errors.sort(key=Problem.sort_key)  # each key made once, not at every comparison
        return report
    if not report.errors:
        report.scenario = scenario
    report.errors.sort(key=Problem.sort_key)
    report.hint = plugin_hint(path, report.errors, registry.host.files.values())
    return report


def load_scenario(
    path: str | Path,
    registry: Registry,
    *,
    kind: str | None = None,
    seed: int | None = None,
    ltm_override: Sequence[str | Path] = (),
    index: LtmIndex | None = None,
) -> tuple[Scenario, LtmIndex]:
    """Load and check a scenario; raise ScenarioError with every problem."""
    report = check_scenario(path, registry, kind=kind, seed=seed, ltm_override=ltm_override, index=index)
    return report.loaded()
