"""Shared fixtures: the shipped LTM and scenarios, and scripted worlds for physics-free runtime tests."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import settings

# Hypothesis profiles, chosen by HYPOTHESIS_PROFILE (default "ci", what `make test` runs). The fuzz tests
# ask for a multiple of the profile's max_examples: "ci" runs their full counts, derandomized (the same
# examples every run); "dev" a tenth of them, for quick local runs.
settings.register_profile("ci", max_examples=100, derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", max_examples=10, deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
# Hypothesis also draws the literal numbers and strings of every module of this checkout loaded so far
# (its "local constants"), so a derandomized test's examples would change with what the tests before it,
# in the same process, happened to import (a pytest-xdist worker's share of them): pinned empty, the
# examples depend on the test's own strategies alone.
try:
    from hypothesis.internal.conjecture import providers as _providers

    _providers._get_local_constants = lambda: _providers._local_constants
except (ImportError, AttributeError):  # another Hypothesis: its own default
    pass

ROOT = Path(__file__).resolve().parents[1]
LTM = ROOT / "ltm"
SCENARIOS = ROOT / "scenarios"


@pytest.fixture(scope="session")
def shipped_index():  # type: ignore[no-untyped-def]
    from rbt_cli.ltm.loader import load_ltm

    return load_ltm(LTM)


@pytest.fixture
def load_shipped():  # type: ignore[no-untyped-def]
    """load_shipped("case1", kind="sim") -> (Scenario, LtmIndex) from scenarios/, checked for that world."""
    from rbt_cli.builtin import builtin_registry
    from rbt_cli.scenario import load_scenario

    def load(name: str, kind: str = "sim", **kw):  # type: ignore[no-untyped-def]
        return load_scenario(SCENARIOS / f"{name}.json", builtin_registry(), kind=kind, **kw)

    return load


def _default_signals() -> None:
    import signal

    for sig in (signal.SIGINT, signal.SIGHUP, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)


@pytest.fixture
def default_signals():  # type: ignore[no-untyped-def]
    """A ``preexec_fn`` for a child a test will signal: default dispositions for SIGINT, SIGHUP and
    SIGTERM, which a harness may have set to "ignore" (a shell's background job ignores SIGINT; nohup,
    SIGHUP) and a child would inherit. rbt keeps an inherited "ignore", on purpose (a sweep's workers
    rely on it)."""
    return _default_signals


class Unprivileged:
    """Calls a function as a user the file modes apply to: this user, or ``nobody`` when the tests run
    as root (root reads and writes whatever the modes say, so a permission test would prove nothing).
    ``folder``: a scratch folder that user can reach."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    def call(self, fn: Callable[[], str]) -> str:
        """``fn()``, in a forked child that dropped root first (no exec: the interpreter may live where
        ``nobody`` cannot read; import what ``fn`` needs before calling this)."""
        if os.geteuid() != 0:
            return fn()
        import importlib.readers  # noqa: F401 -- what importlib.resources loads lazily, from the stdlib

        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # pragma: no cover -- the child
            code = 1
            try:
                os.close(read)
                os.setgroups([])
                os.setgid(65534)
                os.setuid(65534)
                os.write(write, fn().encode())
                code = 0
            except BaseException as e:
                os.write(write, f"{type(e).__name__}: {e}".encode())
            finally:
                os._exit(code)
        os.close(write)
        with os.fdopen(read, "rb") as f:
            said = f.read().decode()
        _, status = os.waitpid(pid, 0)
        assert os.waitstatus_to_exitcode(status) == 0, said
        return said


@pytest.fixture
def unprivileged():  # type: ignore[no-untyped-def]
    import shutil
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="rbt-perm-"))
    folder.chmod(0o777)
    try:
        yield Unprivileged(folder)
    finally:
        for p in [folder, *folder.rglob("*")]:
            if p.is_dir() and not p.is_symlink():
                p.chmod(0o755)
        shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture
def rail_scenario(tmp_path: Path) -> Path:
    """``tmp_path/rail.json``: two tokens for the rail world of ``tests/plugins/rail_world.py`` (``--mode
    rail``), with an LTM of the shipped generic RBT plus its one template in ``tmp_path/ltm``."""
    import json
    import shutil

    ltm = tmp_path / "ltm"
    ltm.mkdir()
    shutil.copy(LTM / "rbt.json", ltm / "rbt.json")
    template = [{"name": "home_token_root", "type": "fallback", "children": ["A(slide {tok})"],
                 "params": ["G_11", "{tok} home"]}]  # fmt: skip
    (ltm / "rail.json").write_text(json.dumps(template))
    doc = {
        "ltm": "ltm",
        "world": {
            "tick_hz": 10,
            "rail_speed": 0.1,
            "objects": [
                {"name": "near", "position": [0.2, 0, 0], "target": [0.0, 0, 0]},
                {"name": "far", "position": [0.5, 0, 0], "target": [0.8, 0, 0]},
            ],
        },
        "subtasks": [
            {"name": f"home {t}", "template": "home_token_root", "bind": {"tok": t}} for t in ("far", "near")
        ],
    }
    path = tmp_path / "rail.json"
    path.write_text(json.dumps(doc))
    return path
