# One way to build and test. Everything goes into a virtual environment in .venv,
# made from the project's own files: nothing installed by hand is assumed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
# Reinstall (an incremental CMake build in build/) whenever the C++ core or the build
# description changes. Python sources are installed in editable mode.
STAMP  := $(VENV)/.apfc-installed
CORE_SOURCES := CMakeLists.txt pyproject.toml $(shell find cpp -type f)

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
	cmake -S . -B $(CPP_BUILD) -DCMAKE_BUILD_TYPE=Release \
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

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): $(CORE_SOURCES) | $(BIN)/python
	$(BIN)/python tools/build_requires.py build/requirements-build.txt
	$(BIN)/python -m pip install -q -r build/requirements-build.txt
	$(BIN)/python -m pip install -q --no-build-isolation -e ".[test]"
	touch $@

clean:
	rm -rf build $(VENV) out
