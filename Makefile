# One way to build and test. Everything goes into a virtual environment in .venv,
# made from the project's own files: nothing installed by hand is assumed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
# Reinstall (an incremental CMake build in build/) whenever the C++ core or the build
# description changes. Python sources are installed in editable mode.
STAMP  := $(VENV)/.apfc-installed
CORE_SOURCES := CMakeLists.txt pyproject.toml $(shell find cpp -type f)
# The editable install maps the package's module files when it is made: a Python module
# added, moved or removed needs a reinstall too, so the listing of src/ is a prerequisite
# (rewritten only when it changes).
PY_LISTING := $(shell mkdir -p build && find src -name '*.py' | sort > build/py-files.new && \
  (cmp -s build/py-files.new build/py-files.txt || mv build/py-files.new build/py-files.txt) && \
  echo build/py-files.txt)

# The C++ tests build in the package's own build tree (scikit-build-core's build/<wheel
# tag>, found by its CMakeCache.txt): on the apfc_core the package was built with, so that
# `make test-cpp` compiles only the three test programs, not the core a second time.
PY_BUILD = $(patsubst %/CMakeCache.txt,%,$(firstword $(wildcard build/cp*/CMakeCache.txt)))

.PHONY: reproduce demo test test-cpp lint stubs install plot-friction bench clean

# The main job: the paper's experiment, its table and figures (out/reproduce-paper_scara/).
reproduce: $(STAMP)
	$(BIN)/apfc reproduce

demo: $(STAMP)
	$(BIN)/apfc demo

test: $(STAMP)
	$(BIN)/python -m pytest -q
	$(MAKE) test-cpp

# The examples and real-time tests (ctest), with the MuJoCo plant's, in the package's
# build tree; its MJCF of the SCARA comes from apfc.mujoco_model.
test-cpp: $(STAMP)
	@test -n "$(PY_BUILD)" || { echo "apfc: no build tree build/cp*/ (make install)"; exit 1; }
	$(BIN)/python -c "import sys, apfc; from apfc import mujoco_model as mm; \
	  sys.stdout.write(mm.build_mjcf(apfc.robots.scara(), 2.34, 0.0243))" > $(PY_BUILD)/scara_paper.xml
	cmake --build $(PY_BUILD) --target apfc_cpp_tests --parallel 2
	cd $(PY_BUILD) && ctest --output-on-failure

# Python lint (ruff, pyproject's [tool.ruff]) and C++ formatting (.clang-format; which
# files are checked and why: tools/check_format.py).
lint: $(STAMP)
	$(BIN)/ruff check src tests tools
	$(BIN)/python tools/check_format.py

# The type stubs of the C++ extension, from nanobind's stubgen (tests/test_stubs.py checks
# that the committed file is what it generates).
stubs: $(STAMP)
	$(BIN)/python -m nanobind.stubgen -q -m apfc._core -o src/apfc/_core.pyi

bench: $(STAMP)
	$(BIN)/apfc bench --json out/bench.json

plot-friction: $(STAMP)
	$(BIN)/apfc plot-friction --out out/fig1_friction.png

install: $(STAMP)

# Each stage says what it does and how long it takes: pip is quiet (-q), and the first
# build of the C++ core is a minute or more of silence otherwise.
$(BIN)/python:
	@echo "apfc: creating the virtual environment $(VENV) (a few seconds)"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): $(CORE_SOURCES) $(PY_LISTING) | $(BIN)/python
	@echo "apfc: installing the build requirements into $(VENV) (under a minute)"
	$(BIN)/python tools/build_requires.py build/requirements-build.txt
	$(BIN)/python -m pip install -q -r build/requirements-build.txt
	@echo "apfc: compiling the C++ core and installing apfc: about 1-2 min on 2 cores the first"
	@echo "      time (longer if the machine is busy), seconds after a small C++ change"
	@start=$$(date +%s); \
	  $(BIN)/python -m pip install -q --no-build-isolation -e ".[test,lint]" && \
	  echo "apfc: core built and installed in $$(( $$(date +%s) - start )) s"
	touch $@

clean:
	rm -rf build $(VENV) out
