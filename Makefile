# ftlog: `make demo` sets up and converts the bundled samples; `make test` sets up and runs every check.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup browser demo test test-fast lint typecheck pytest bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[dev]"
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	rm -rf demo-dataset
	$(BIN)/ftlog convert samples -o demo-dataset
	$(BIN)/ftlog info demo-dataset

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

# converters/ and blueprints/ are ftlog.converters and ftlog.blueprints through links in ftlog/.
typecheck: $(STAMP)
	$(BIN)/mypy -p ftlog

# The browser test drives Debian's chromium through playwright (no browser download).
browser:
	@command -v chromium >/dev/null || { \
		sudo=$$( [ "$$(id -u)" -eq 0 ] || echo sudo ); \
		$$sudo apt-get update -qq && $$sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; }

pytest: $(STAMP) browser
	$(BIN)/pytest

test: lint typecheck pytest

# The edit loop: everything but the tests marked slow (browser, training commands, wheel), under a minute.
test-fast: $(STAMP)
	$(BIN)/pytest -m "not slow" -q

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_csv.py

clean:
	rm -rf build dist demo-dataset *.egg-info
