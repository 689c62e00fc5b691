# uavfleet: every target sets up what it needs in .venv on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.stamp-$(shell cat pyproject.toml constraints.txt | cksum | cut -d' ' -f1)
PLUGIN := $(VENV)/.plugin-$(shell cksum tests/plugin_example/pyproject.toml | cut -d' ' -f1)
EXTRAS ?= dev,viz,mavlink,geo,campaign,bus,jsbsim,web

.PHONY: demo test lint typecheck pytest bench install clean images sysdeps

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml constraints.txt
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[$(EXTRAS)]'
	rm -f $(VENV)/.stamp-*
	touch $(STAMP)

# The example plugin package (tests/plugin_example) that the plugin tests load through
# entry points, as a third-party package would be.
$(PLUGIN): $(STAMP) tests/plugin_example/pyproject.toml
	$(BIN)/python -m pip install --quiet --no-deps -e tests/plugin_example
	rm -f $(VENV)/.plugin-*
	touch $(PLUGIN)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/uavfleet demo
	$(BIN)/uavfleet reproduce --out out/paper

# The README's pictures of the paper simulation (committed; rerun after changing the look).
images: $(STAMP)
	$(BIN)/python -m uavfleet.reproduce docs/images

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks

typecheck: $(STAMP)
	$(BIN)/mypy

# Independent tests run on every core (pytest-xdist); tests wait on readiness, not on time.
pytest: $(STAMP) $(PLUGIN)
	$(BIN)/python -m pytest -n auto

# System packages some tests drive for real: a headless browser and its WebDriver (the HTML
# report, the live map) and an MP4 encoder (animations). Installed with Debian's apt when missing and we are root;
# otherwise those tests skip and say why.
sysdeps:
	@if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1 || ! command -v ffmpeg >/dev/null 2>&1; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing chromium, chromium-driver and ffmpeg (apt-get)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver ffmpeg >/dev/null; \
	  else echo "note: chromium, chromedriver or ffmpeg missing: the browser and MP4 tests will skip"; fi; \
	fi

test: sysdeps lint typecheck pytest

bench: $(STAMP)
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[$(EXTRAS),bench]'
	$(BIN)/python -m pip install --quiet --no-deps -r benchmarks/requirements-nodeps.txt
	for f in benchmarks/*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done
	@echo "== the sequence planner against PyVRP given 60 CPU s, per task distribution"
	$(BIN)/python benchmarks/task_assignment.py --dist uniform,clustered,one_base,many_tasks --anchor-s 60 --anchor-clock cpu

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
