"""Pacing a run to the wall clock (``rbt run --speed X``): an observer that sleeps after each tick until
the wall time since the first tick reaches the sim time divided by ``speed``.

``speed`` 1 is real time, 2 twice as fast, 0 unpaced (no sleeping). The sleeps are the observer's
``seconds``, which the run's wall time and real-time factor leave out.
"""

from __future__ import annotations

import time

from rbt_cli.runtime.observers import Observer
from rbt_cli.runtime.records import TickRecord
from rbt_cli.scenario.model import Scenario


class Pacer(Observer):
    def __init__(self, speed: float) -> None:
        if speed < 0:
            raise ValueError("speed must be >= 0 (0: unpaced)")
        self.speed = speed
        self.slept_s = 0.0
        self._start: float | None = None
        self._t0 = 0.0

    def started(self, scenario: Scenario) -> None:
        self._start = None

    def ticked(self, record: TickRecord) -> None:
        if self.speed == 0:
            return
        now = time.perf_counter()
        if self._start is None:  # the first tick sets the origin of both clocks
            self._start, self._t0 = now, record.time
            return
        wait = self._start + (record.time - self._t0) / self.speed - now
        if wait > 0:
            time.sleep(wait)
            self.slept_s += wait
            self.seconds = self.slept_s
