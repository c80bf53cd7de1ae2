# The two commands of the README: `make demo` and `make test`. Both create .venv when it is
# missing and (re)install the project when pyproject.toml changes; both are quiet when nothing
# needs installing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-quick lint bench clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@$(BIN)/python -m pip install --quiet --disable-pip-version-check --upgrade pip
	@$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	@touch $(STAMP)

demo: $(STAMP)
	@$(BIN)/python tools/demo.py

lint: $(STAMP)
	@$(BIN)/ruff check --quiet .
	@$(BIN)/ruff format --check --quiet .
	@$(BIN)/mypy --no-error-summary companion sitl_bridge

# One worker per core; a test file stays on one worker (module fixtures such as the SITL
# mission runs are built once). Every SITL test paces on simulated time, not the host's.
test: lint
	@$(BIN)/pytest -q -n auto --dist loadfile

test-quick: lint
	@$(BIN)/pytest -q -m "not sim"

bench: $(STAMP)
	@$(BIN)/python tools/bench.py

clean:
	rm -rf $(VENV) .mypy_cache .pytest_cache .ruff_cache
