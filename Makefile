# ftcgen: `make demo` generates and compiles the SEA controller, `make test` runs every test.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
CFLAGS_STRICT = $(shell $(BIN)/python -m ftcgen.util.cflags) -O2

.PHONY: demo test firmware-check regen paper bench docs clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,plot,control,distributed,docs]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/ftcgen sea.yaml -o generated
	gcc $(CFLAGS_STRICT) -c generated/sea.c -o $(VENV)/sea.o
	@echo "compiled generated/sea.c -> $(VENV)/sea.o; link with -lm and call sea_step() at 1 kHz"
	@echo ""
	@echo 'The C API is in generated/sea.h (sea_init, sea_set_params, sea_step, ...). Next, after ". $(BIN)/activate":'
	@echo "  ftcgen check sea.yaml                        # closed-loop poles, damping, ZOH radius at 1 kHz"
	@echo "  ftcgen simulate sea.yaml --plot sea.png      # the generated C against the true plant"
	@echo "  ftcgen report sea.yaml --html report.html    # model, design, simulation, firmware, C API on one page"
	@echo "  ftcgen init my_plant --states x,v --input u  # your own model, then fill in its dynamics"

# The lowest versions pyproject.toml allows of SymPy, mpmath, NumPy, SciPy and Jinja2, beside the
# venv's, for tests/codegen/test_version_independence.py (every golden byte under both sets).
MINPINS := $(VENV)/minpins
$(MINPINS)/.stamp: pyproject.toml tools/min_pins.py $(STAMP)
	rm -rf $(MINPINS)
	$(BIN)/python tools/min_pins.py $(MINPINS)
	touch $@

# The firmware tests first (they install the Cortex-M4F toolchain, QEMU and cppcheck
# when run as root), then everything else. Both run on one pytest-xdist worker per core
# (at most 4: each test also starts compilers and child processes), whole files in collection
# order (tests/conftest.py puts the slowest first); TEST_JOBS=0 runs serially.
TEST_JOBS ?= auto
PYTEST_JOBS = -n $(TEST_JOBS) --maxprocesses=4 --dist loadfile --no-loadscope-reorder
test: firmware-check $(MINPINS)/.stamp
	$(BIN)/lint-imports
	$(BIN)/mypy
	$(BIN)/python -m pytest $(PYTEST_JOBS) --ignore=tests/firmware

firmware-check: $(STAMP)
	$(BIN)/python tools/firmware_check.py $(PYTEST_JOBS)

# Refresh the checked-in output: generated/ for sea.yaml, the shipped JSON Schema of the model
# file and the golden records of every variant under tests/golden/ (tests fail while any of them is stale).
regen: $(STAMP)
	$(BIN)/ftcgen sea.yaml -o generated
	$(BIN)/ftcgen schema -o ftcgen/frontend/model.schema.json
	$(BIN)/python -m pytest -q tests/codegen/test_golden.py --update-golden
	$(BIN)/ftcgen report sea.yaml --markdown generated/REPORT.md

# The paper's Sec. IV-D/E experiments in simulation: paper/README.md, figures, paper/robustness.json.
# The published tables use 10^4 Monte Carlo samples per controller (12 to 21 min here); PAPER_SAMPLES=1000 is quicker.
PAPER_SAMPLES ?= 10000
paper: $(STAMP)
	$(BIN)/python -m paper.reproduce --samples $(PAPER_SAMPLES)

# Benchmarks (instruction counts, ratios) -> BENCHMARKS.md; casadi is a bench-only extra.
bench: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[bench,distributed]'
	$(BIN)/python bench/run_all.py
	$(BIN)/python bench/montecarlo_speed.py --markdown BENCHMARKS.md  # its own section, after run_all's
	$(BIN)/python bench/estimators.py --markdown BENCHMARKS.md        # issue 11: estimator table and cost
	$(BIN)/python bench/drive_features.py --markdown BENCHMARKS.md    # drive features, implicit law, encoder counts

# The documentation site (Sphinx + myst-parser), warnings as errors; open docs/_build/html/index.html.
docs: $(STAMP)
	$(BIN)/python -m sphinx -W --keep-going -b html docs docs/_build/html

clean:
	rm -rf $(VENV) build dist *.egg-info .pytest_cache docs/_build docs/_generated
