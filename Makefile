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

# The C++ core alone (no Python), its example and real-time tests, in their own build tree;
# with the MuJoCo plant when the venv has mujoco.
CPP_BUILD := build/cpp

.PHONY: reproduce demo test test-cpp install plot-friction bench clean

# The main job: the paper's experiment, its table and figures (out/reproduce-paper_scara/).
reproduce: $(STAMP)
	$(BIN)/apfc reproduce

demo: $(STAMP)
	$(BIN)/apfc demo

test: $(STAMP)
	$(BIN)/python -m pytest -q
	$(MAKE) test-cpp

# pinocchio comes from the pin wheel in .venv: its cmeel prefix is the CMAKE_PREFIX_PATH.
test-cpp: $(STAMP)
	mkdir -p $(CPP_BUILD)
	$(BIN)/python -c "import sys, apfc; from apfc import mujoco_model as mm; \
	  sys.stdout.write(mm.build_mjcf(apfc.robots.scara(), 2.34, 0.0243))" > $(CPP_BUILD)/scara_paper.xml
	cmake -S . -B $(CPP_BUILD) -DCMAKE_BUILD_TYPE=Release \
	  -DAPFC_SCARA_MJCF="$(abspath $(CPP_BUILD))/scara_paper.xml" \
	  -DCMAKE_PREFIX_PATH="$$($(BIN)/python -m cmeel cmake)" \
	  -DAPFC_BUILD_PYTHON=OFF -DAPFC_BUILD_EXAMPLES=ON \
	  -DAPFC_MUJOCO_DIR="$$($(BIN)/python -c 'import mujoco, os; print(os.path.dirname(mujoco.__file__))' 2>/dev/null)"
	cmake --build $(CPP_BUILD) --parallel 2
	cd $(CPP_BUILD) && ctest --output-on-failure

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
	  $(BIN)/python -m pip install -q --no-build-isolation -e ".[test]" && \
	  echo "apfc: core built and installed in $$(( $$(date +%s) - start )) s"
	touch $@

clean:
	rm -rf build $(VENV) out
