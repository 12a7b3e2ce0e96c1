"""What ``rbt bench`` is asked to measure (a frozen options object, checked before anything runs)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from rbt_cli.bench.scenes import (
    CASES,
    METHODS,
    PAPER_BOXES,
    PHYSICS,
    SIM_MAX_BOXES,
    SIM_SPACING,
    Method,
)
from rbt_cli.errors import UsageError
from rbt_cli.tree.baselines import Case

#: Default repetitions: instant runs are milliseconds, sim runs about a second of wall time each.
DEFAULT_REPEAT: dict[str, int] = {"instant": 100, "sim": 5, "mujoco": 5}
#: With the default repeat, a configuration whose runs are slow gets at most this many seconds of
#: repetitions (but never fewer than MIN_REPEAT); an explicit --repeat is always honoured.
TIME_BUDGET_S = 4.0
MIN_REPEAT = 5


#: progress(label, done, total): called after every run (``total`` shrinks once warm-ups show slow runs).
Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class BenchOptions:
    """What to measure. ``repeat=None``: :data:`DEFAULT_REPEAT` for the mode, capped by
    :data:`TIME_BUDGET_S` per configuration for slow runs. ``seeds``: also run each configuration on
    that many random layouts (seeds 0..N-1), spread over ``jobs`` processes, for success rates."""

    cases: tuple[Case, ...] = CASES
    methods: tuple[Method, ...] = METHODS
    boxes: tuple[int, ...] = (PAPER_BOXES,)
    mode: str = "instant"
    repeat: int | None = None
    seeds: int = 0
    jobs: int = 1
    ltm: Path = Path("ltm")

    def check(self) -> None:
        """Raise UsageError for options that cannot be run, before anything runs."""
        if not self.cases or not self.methods or not self.boxes:
            raise UsageError("nothing to run: give at least one case, method and number of boxes")
        if any(n < 1 for n in self.boxes):
            raise UsageError(f"--boxes must be at least 1, got {min(self.boxes)}")
        if self.repeat is not None and self.repeat < 1:
            raise UsageError(f"--repeat must be at least 1, got {self.repeat}")
        if self.seeds < 0 or self.jobs < 1:
            raise UsageError("--seeds must be >= 0 and --jobs >= 1")
        if self.mode in PHYSICS and max(self.boxes) > SIM_MAX_BOXES:
            raise UsageError(
                f"{self.mode} mode fits at most {SIM_MAX_BOXES} boxes on the table, "
                f"{SIM_SPACING * 100:.0f} cm apart; got --boxes {max(self.boxes)}. Larger sweeps are "
                "instant mode only."
            )
