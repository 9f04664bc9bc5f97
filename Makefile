# Two commands for a newcomer: `make demo` and `make test`. Both create .venv when missing.
PYTHON ?= python3
# one venv per interpreter: .venv for the default python3, .venv-python3.12 for PYTHON=python3.12
VENV   ?= .venv$(if $(filter-out python3,$(PYTHON)),-$(notdir $(PYTHON)))
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.etv-installed

# Keep DDS discovery on this host unless the user chose otherwise, and let the
# PyPI ROS wheels find their ament index inside the venv.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export AMENT_PREFIX_PATH ?= $(abspath $(VENV))
export MPLBACKEND ?= Agg
# The loop's matrices are 2x2 to 6x6: OpenBLAS's worker threads only hand them off (a 6x6
# expm took 10-24 ms under load instead of 0.03 ms); one thread gives the same bits.
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: demo test smoke lint install bench clean

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	@touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/etv-demo

test: $(STAMP) lint
	$(PY) -m pytest

# A quick subset for a second interpreter (CI runs it on Python 3.12 when the machine has it):
# every package's unit tests, the package graph, and one lockstep run through the ROS nodes.
smoke: $(STAMP)
	$(PY) -m pytest -q ros_ws/src/*/test etv_plant/test etv_reference/test etv_observer/test \
		etv_controller/test tests/test_workspace.py::test_layers_have_no_cycles_and_keep_their_roles \
		"tests/test_run.py::test_lockstep_is_bit_for_bit_reproducible_and_equals_the_pure_cores"

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

bench: $(STAMP)
	@for b in benchmarks/*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info
