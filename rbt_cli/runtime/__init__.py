"""Running a scenario: the tick loop (``loop``), the decision when a run ends (``outcome``), what a run
records and returns (``records``), and the observers that watch it (``observers``). Returns plain data."""

from rbt_cli.runtime.loop import RunOptions, open_world, run_compiled, run_scenario
from rbt_cli.runtime.observers import Observer
from rbt_cli.runtime.records import FORMAT_VERSION, RunResult, SubtaskSummary, TickRecord

__all__ = [
    "FORMAT_VERSION",
    "Observer",
    "RunOptions",
    "RunResult",
    "SubtaskSummary",
    "TickRecord",
    "open_world",
    "run_compiled",
    "run_scenario",
]
