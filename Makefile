# Every target builds .venv from nothing when it is missing or pyproject.toml changed.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test test-fast lint bench agreement figures clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev,plot,cluster,video,mujoco]'
	@touch $(STAMP)

run: $(STAMP)
	$(BIN)/rbt run scenarios/case2.json --snapshots out/snapshots

# The whole suite, as CI runs it: two workers, then, alone, the few tests that send a signal at a set
# moment (marked serial: a loaded machine moves their moment).
test: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python -m pytest -q -n 2 -m "not serial"
	MUJOCO_GL=egl $(BIN)/python -m pytest -q -m serial

# No physics, no browser, nothing slow (marked in pyproject.toml [tool.pytest.ini_options]); pybullet's
# import fails in this lane (tests/no_physics/sitecustomize.py), so an unmarked physics test says so.
test-fast: $(STAMP)
	PYTHONPATH=tests/no_physics $(BIN)/python -m pytest -q -n 2 -m "not sim and not browser and not slow and not serial"

# ruff (lint, format), mypy --strict, and the import layers of pyproject.toml [tool.importlinter].
lint: $(STAMP)
	$(BIN)/ruff check rbt_cli tests
	$(BIN)/ruff format --check rbt_cli tests
	$(BIN)/mypy
	$(BIN)/lint-imports

# Table I and the instant-mode sweep (the BT stops at the node limit; the RBT goes on to 1,000 boxes),
# then the same trees in the simulator with a 20-layout success-rate sweep; big scenes (validate of
# 1,000-20,000 crowded objects, the simulator with 3-240 resting ones), every shipped task over 20
# seeds in pybullet beside MuJoCo (bench/engines.json, the mujoco extra) and what each engine's tick is
# made of (bench/breakdown.json), then the agreement benchmark below. About 30 minutes on 2 cores.
bench: $(STAMP)
	@mkdir -p bench
	$(BIN)/rbt bench case1 case2 --boxes 3 4 5 6 7 10 30 100 300 1000 --format json --plot bench/scaling.png > bench/results.json
	$(BIN)/rbt bench case1 case2 --mode sim --boxes 3 4 5 --seeds 20 --jobs 2 --format json > bench/sim.json
	$(BIN)/python -m rbt_cli.bench.overhead > bench/overhead.json
	$(BIN)/python -m rbt_cli.sweep.throughput > bench/sweep.json
	$(BIN)/python -m rbt_cli.bench.crowd validate > bench/crowd-validate.json
	$(BIN)/python -m rbt_cli.bench.crowd physics > bench/crowd-physics.json
	$(BIN)/python -m rbt_cli.bench.figures engines > bench/engines.json
	$(BIN)/python -m rbt_cli.bench.figures breakdown > bench/breakdown.json
	$(MAKE) agreement

# The checks against the simulator (rbt_cli/bench/agreement.py): random tabletop tasks of seeds 0-199
# validated, those accepted run in the simulator and judged from the final poses, 40 refusals for room
# or reach run with those checks off. About 8 minutes at nice 10 on 2 shared cores (load average 8).
agreement: $(STAMP)
	@mkdir -p bench
	nice -n 10 $(BIN)/python -m rbt_cli.bench.agreement --seeds 200 --refusals 40 --jobs 2 -o bench/agreement.json

# The README's other measured figures (rbt_cli/bench/figures.py): the four tasks over 20 seeds, the
# placement error, what bins take, the physics and tick rates, validating many objects, rbt report and
# its page in Chromium, case 2's real-time factor, filming case 2. Measured at nice 10 on 2 shared
# cores: tasks 18 minutes, rates 4, the others under 2 each.
figures: $(STAMP)
	@mkdir -p bench
	$(BIN)/python -m rbt_cli.bench.figures tasks > bench/tasks.json
	$(BIN)/python -m rbt_cli.bench.figures placement > bench/placement.json
	$(BIN)/python -m rbt_cli.bench.figures capacity > bench/capacity.json
	$(BIN)/python -m rbt_cli.bench.figures rates > bench/rates.json
	$(BIN)/python -m rbt_cli.bench.figures validate > bench/validate.json
	$(BIN)/python -m rbt_cli.bench.figures report > bench/report.json
	$(BIN)/python -m rbt_cli.bench.figures realtime > bench/realtime.json
	$(BIN)/python -m rbt_cli.bench.figures video > bench/video.json

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .mypy_cache .ruff_cache
