"""``rbt bench``: the paper's Table I measured on this machine, RBT beside the standard BT, and how both
scale with the number of objects. Orchestration only; returns plain data (rendering is the command's).

Protocols (``mode``):

* ``instant`` -- the paper's: every action succeeds at once and the execution time is the sum of the
  tree's tick times (``rbt_cli.run``'s ``tick_ns``: the tree tick alone, sensing excluded) until the
  goal is reached. The RBT needs 2N+1 ticks (load, sort, load, sort, ..., goal); the BT of either case
  reaches its goal in its first tick, because every action succeeds inside that tick.
* ``sim`` -- the same trees driving the pybullet Panda. Still only tick compute time is summed (physics
  excluded, the paper's definition), over every tick until the goal or the budget; success and sim time
  are reported beside it.

Every repetition builds a fresh tree and world (``run_scenario``), after one untimed warm-up run per
configuration. Repetitions of the configurations compared with each other (same number
of objects) are interleaved, so a slow phase of the machine hits all of them alike. Timing is always
measured sequentially in this process; only ``seeds`` runs (success rates) go to worker processes.

Scenarios are built here, not read from files: N boxes on a grid on the table inside the Panda's reach
(the paper's layout of ``scenarios/case1.json`` for N = 3), targets in a storage area to the robot's
right, one subtask ``sort <box>`` per box with the sort-box template. Case 1 chains preconditions (box k
needs every earlier box placed); case 2 has none. Above :data:`SIM_MAX_BOXES` the grid is denser than
the boxes are wide, which only the kinematic instant world tolerates.

Limits: the case-2 BT has N! stumps and is built only while the Instantiator accepts it (NODE_LIMIT;
N <= 6); case 1 is swept up to :data:`CASE1_MAX_BOXES` objects, because its chained preconditions hold
N(N-1)/2 condition leaves and the Emphasizer checks them every tick, so beyond that the sweep measures
the precondition encoding rather than the tree.

Modules: ``scenes`` (scenarios and LTMs for N objects), ``options``, ``measure`` (timed runs),
``seeds`` (success-rate sweeps in worker processes), ``results`` (rows, the report, the paper's
Table I), ``plot``.
"""

from rbt_cli.bench.measure import run_bench
from rbt_cli.bench.options import DEFAULT_REPEAT, BenchOptions, Progress
from rbt_cli.bench.plot import plot
from rbt_cli.bench.results import PAPER, BenchReport, Row, Stats, machine_info
from rbt_cli.bench.scenes import CASE1_MAX_BOXES, bench_index, layout, scenario
from rbt_cli.bench.seeds import seed_run

__all__ = [
    "CASE1_MAX_BOXES",
    "DEFAULT_REPEAT",
    "PAPER",
    "BenchOptions",
    "BenchReport",
    "Progress",
    "Row",
    "Stats",
    "bench_index",
    "layout",
    "machine_info",
    "plot",
    "run_bench",
    "scenario",
    "seed_run",
]
