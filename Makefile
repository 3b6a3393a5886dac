# Quick start: `make grid` (main job) and `make test` (test suite). Each installs what it needs into .venv/
# (the editable install puts the `jaxplan` command into .venv/bin/).
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install grid test mutation bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV) || python3 -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# CPU torch first (lies on this machine's disk); otherwise pytorch-kinematics pulls a CUDA build.
	$(BIN)/python -m pip install --quiet torch==2.13.0
	$(BIN)/python -m pip install --quiet -e '.[dev,ray]'
	# Debian's chromium for the set-up app's browser test (Playwright is pointed at it, it downloads no browser) and
	# valgrind for the OMPL memory-safety test; installed only as root where apt-get exists, otherwise
	# tests/test_setup_gui.py and tests/test_planning_ompl.py say what is missing and skip those tests.
	{ command -v chromium >/dev/null && command -v valgrind >/dev/null; } || { [ "$$(id -u)" = 0 ] && \
		command -v apt-get >/dev/null && apt-get update && apt-get install -y chromium valgrind; } || \
		echo "chromium / valgrind not installed: the browser test / the OMPL memory test will skip"
	touch $(STAMP)

install: $(STAMP)

grid: $(STAMP)
	$(BIN)/jaxplan grid --robot ur10 --rrd grids/ur10_default.rrd

# Two worker processes (this machine has 2 cores), each test file whole on one of them (its module fixtures
# are computed once); the 15 slowest tests listed before the summary line, to see where the suite's time goes.
test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadfile --durations=15

mutation: $(STAMP)
	$(BIN)/python scripts/mutation_check.py --json benchmarks/mutation.json

bench: $(STAMP)
	$(BIN)/python scripts/benchmark.py kinematics --json benchmarks/kinematics.json

clean:
	rm -rf $(VENV) .pytest_cache
