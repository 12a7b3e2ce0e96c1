"""A stop signal that lands in a run's last tick: the run ended on its own, but the stop is still owed
(a bench or a sweep between runs would otherwise swallow it and go on, exit 0)."""

from __future__ import annotations

import os
import signal
from typing import Any

import pytest

from rbt_cli.bench.results import Row
from rbt_cli.builtin import builtin_registry
from rbt_cli.events import Outcome
from rbt_cli.runtime import run_scenario
from rbt_cli.runtime.observers import Observer
from rbt_cli.runtime.records import TickRecord


class _SignalOnLastTick(Observer):
    """Sends ``signum`` to this process while the run's last tick is being recorded."""

    def __init__(self, signum: int) -> None:
        self.signum = signum

    def ticked(self, record: TickRecord) -> None:
        if record.status == "SUCCESS":
            os.kill(os.getpid(), self.signum)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_a_signal_in_the_last_tick_is_kept_with_the_whole_run(load_shipped: Any, signum: int) -> None:
    # an inherited "ignore" (nohup ignores SIGHUP) is kept by the run, as it should be: not this case
    previous = signal.signal(signum, lambda *_: None)
    sc, index = load_shipped("case1", kind="instant")
    try:
        result = run_scenario(sc, index, builtin_registry(), observers=[_SignalOnLastTick(signum)])
    finally:
        signal.signal(signum, previous)
    assert result.outcome is Outcome.GOAL
    assert result.signal == signum


def test_a_bench_stops_when_the_signal_lands_in_a_run_s_last_tick(
    load_shipped: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    from rbt_cli.bench import measure

    sc, index = load_shipped("case1", kind="instant")
    real = measure.run_scenario

    def with_signal(*args: Any, **kw: Any) -> Any:
        return real(*args, **kw, observers=[_SignalOnLastTick(signal.SIGTERM)])

    monkeypatch.setattr(measure, "run_scenario", with_signal)
    cfg = measure._Config(Row("RBT", 1, 3, "instant"), sc, index, repeat=1)
    with pytest.raises(measure.BenchInterrupted, match="interrupted by SIGTERM: the bench stopped, no table"):
        measure._one_run(cfg, "instant", builtin_registry())
