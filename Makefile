# SpectraCAD: every target sets up what it needs on a fresh machine.
PY      ?= python3
VENV    ?= .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
TSTAMP  := $(VENV)/.installed-test
GUI_DEBS := xvfb xauth libxkbcommon-x11-0 libxcb-cursor0 libxcb-icccm4 libxcb-keysyms1 \
            libxcb-shape0 libxcb-render-util0 libxcb-image0 libegl1 libgl1
export PIP_DISABLE_PIP_VERSION_CHECK=1

.PHONY: demo test gui screenshots bench lint clean debs fuzz

$(BIN)/python:
	$(PY) -m venv $(VENV)

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q -e .
	touch $@

$(TSTAMP): pyproject.toml $(STAMP)
	$(BIN)/pip install -q -e '.[test]'
	touch $@

## make demo: headless spectral render of the bundled demo scene to out/demo*.png
demo: $(STAMP)
	$(BIN)/spectracad demo --out-dir out

## make test: install the test extra and the Debian packages the GUI tests need, run everything under Xvfb
test: $(TSTAMP) debs
	xvfb-run -a -s "-screen 0 1920x1080x24" $(BIN)/python -m pytest -p no:xvfb -q

debs:
	@missing=""; for p in $(GUI_DEBS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	  else echo "run as root, or install:$$missing" >&2; exit 1; fi; \
	fi

## make gui: the desktop application with the demo scene
gui: $(STAMP) debs
	$(BIN)/spectracad gui

screenshots: $(TSTAMP) debs
	xvfb-run -a -s "-screen 0 1920x1080x24" $(BIN)/python docs/make_screenshots.py

bench: $(STAMP)
	$(BIN)/python -m bench.geometry

## make fuzz: the hostile corpus (tests/data/fuzz) and MINUTES of random mutations through the CLI
MINUTES ?= 10
fuzz: $(STAMP)
	mkdir -p out && $(BIN)/python -m tools.fuzz.campaign tests/data/fuzz --minutes $(MINUTES) --json out/fuzz.json

## make lint: ruff, the import contracts (forbid by default) and the import-circle check
lint: | $(TSTAMP)
	$(BIN)/ruff check app cad spectral rig tests bench tools
	$(BIN)/lint-imports --no-cache
	$(BIN)/python -m tools.import_cycles

clean:
	rm -rf out build *.egg-info
