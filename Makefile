# ftlog: `make demo` sets up, converts, segments and shows the bundled samples; `make test` runs every check.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup browser demo test test-rerun-newest test-fast lint typecheck pytest bench clean

# constraints.txt pins every version (dev tools too): a fresh machine checks with what passed here.
$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt -e ".[dev]"
	touch $(STAMP)

setup: $(STAMP)

# The demo: the samples converted, segmented and summed up, then written as one Rerun file to look at.
demo: $(STAMP)
	rm -rf demo-dataset demo.rrd build/demo
	$(BIN)/ftlog convert samples -o demo-dataset
	$(BIN)/ftlog segment demo-dataset --dataset demo-dataset
	$(BIN)/ftlog info demo-dataset
	mkdir -p build/demo
	$(BIN)/ftlog view demo-dataset --blueprint overview --save build/demo/overview.rrd
	$(BIN)/ftlog view demo-dataset --save build/demo/trials.rrd
	# joined in this order (rrd filter keeps it): the viewer opens on the last recording, the overview
	RUST_LOG=warn $(BIN)/rerun rrd filter build/demo/trials.rrd build/demo/overview.rrd -o demo.rrd
	@echo "demo.rrd: the overview and every trial. Look at it with:"
	@echo "  $(BIN)/ftlog view demo.rrd        (add --web where there is no display)"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

# ftlog/converters and ftlog/blueprints are real folders; converters/ and blueprints/ link to them.
typecheck: $(STAMP)
	$(BIN)/mypy -p ftlog

# The browser test drives Debian's chromium through playwright (no browser download).
browser:
	@command -v chromium >/dev/null || { \
		sudo=$$( [ "$$(id -u)" -eq 0 ] || echo sudo ); \
		$$sudo apt-get update -qq && $$sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; }

# Two workers (this machine's two cores): 15 min instead of 19.5, the browser tests being most of it.
pytest: $(STAMP) browser
	$(BIN)/pytest -n 2

test: lint typecheck pytest

# The newest rerun-sdk ftlog takes (0.41 is pinned), in a virtualenv of its own: the tests that touch
# Rerun (recordings, views, the web viewer, the API, `ftlog view`, live sessions). Not the notebook:
# rerun-notebook stops at 0.41 on the package index. Not the screenshots of one layout each (marked
# `layout`): the blueprints are read back on both versions, and the viewer's own behaviour (switching
# recordings, linked zoom, the recording it opens on, live drawing) is still looked at.
RERUN_NEWEST ?= 0.47.0
NEWEST := .venv-rerun-newest
test-rerun-newest: browser
	$(PYTHON) -m venv $(NEWEST)
	$(NEWEST)/bin/pip install --quiet --upgrade pip
	grep -v '^rerun-sdk==' constraints.txt > $(NEWEST)/constraints.txt
	$(NEWEST)/bin/pip install --quiet -c $(NEWEST)/constraints.txt -e ".[dev]" "rerun-sdk==$(RERUN_NEWEST)"
	$(NEWEST)/bin/python -c "import rerun; assert rerun.__version__ == '$(RERUN_NEWEST)', rerun.__version__"
	$(NEWEST)/bin/pytest -p no:cacheprovider -q -n 2 -m "not layout" tests/view/test_recording.py tests/view/test_views.py \
		tests/view/test_view_registry.py tests/view/test_comparison.py tests/view/test_browser.py \
		tests/test_api.py tests/cli/test_view.py tests/live

# The edit loop: everything but the tests marked slow (browser, training commands, wheel), on every core.
test-fast: $(STAMP)
	$(BIN)/pytest -m "not slow" -q -n auto

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_csv.py

clean:
	rm -rf build dist demo-dataset demo.rrd *.egg-info
