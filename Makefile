# One way to build and test. Everything goes into a virtual environment in .venv,
# made from the project's own files: nothing installed by hand is assumed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
# The build requirements and the dependencies are installed by uv (a wheel, installed into
# the venv by its own pip): parallel downloads and unpacking, ~10 s of CPU where pip took
# ~75 s (docs/build.md, "Build and test times"). `make install INSTALLER=pip` uses pip alone.
# The package itself is installed by pip (an editable scikit-build-core build, --no-deps).
# uv, unlike pip, writes no .pyc files, and where PYTHONDONTWRITEBYTECODE=1 is set no
# process writes them: every pytest worker, CLI run and Dask worker compiled numpy, scipy,
# pandas, ... from source again, about 10 s of CPU each. tools/warm_bytecode.py writes the
# bytecode of what apfc and its tests import, after the install (about 14 s; uv's
# --compile-bytecode compiled every file of every dependency, about 35 s; docs/build.md).
INSTALLER ?= uv
ifeq ($(INSTALLER),uv)
INSTALLER_TOOL = $(BIN)/uv
INSTALL = $(BIN)/uv pip install -q --python $(BIN)/python
else
INSTALLER_TOOL =
INSTALL = $(BIN)/python -m pip install -q
endif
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

.PHONY: reproduce demo test test-cpp lint stubs install plot-friction bench clean asan-build \
  test-asan test-asan-fuzz

# The main job: the paper's experiment, its table and figures (out/reproduce-paper_scara/).
reproduce: $(STAMP)
	$(BIN)/apfc reproduce

demo: $(STAMP)
	$(BIN)/apfc demo

# pytest on every core (pytest-xdist; `make test PYTEST_WORKERS=0` runs it in one process);
# worksteal: the few long tests do not leave one worker idle at the end.
PYTEST_WORKERS ?= auto
test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(PYTEST_WORKERS) --dist worksteal
	$(MAKE) test-cpp

# The examples and real-time tests (ctest), with the MuJoCo plant's, in the package's
# build tree; its MJCF of the SCARA comes from apfc.simulation.mujoco_model.
test-cpp: $(STAMP)
	@test -n "$(PY_BUILD)" || { echo "apfc: no build tree build/cp*/ (make install)"; exit 1; }
	$(BIN)/python -c "import sys, apfc; from apfc.simulation import mujoco_model as mm; \
	  sys.stdout.write(mm.build_mjcf(apfc.robot.builtin.scara(), 2.34, 0.0243))" > $(PY_BUILD)/scara_paper.xml
	cmake --build $(PY_BUILD) --target apfc_cpp_tests --parallel 2
	cd $(PY_BUILD) && ctest --output-on-failure --parallel 2

# Python lint (ruff, pyproject's [tool.ruff]) and C++ formatting (.clang-format; which
# files are checked and why: tools/check_format.py).
lint: $(STAMP)
	$(BIN)/ruff check src tests tools
	$(BIN)/python tools/check_format.py

# The type stubs of the C++ extension, from nanobind's stubgen (tests/test_stubs.py checks
# that the committed file is what it generates).
stubs: $(STAMP)
	$(BIN)/python -m nanobind.stubgen -q -m apfc._core -o src/apfc/_core.pyi

# The core under AddressSanitizer and UndefinedBehaviorSanitizer (issue 18), in its own build
# tree: the C++ tests (ctest, but the allocation-counting ones, whose malloc replacement
# cannot coexist with ASan's) and the Python tests of the core's inputs, against the
# sanitized _core that tools/asan/sitecustomize.py loads in every Python process. Any
# finding aborts (-fno-sanitize-recover). The wheel's libpinocchio is not instrumented; no
# -march (docs/build.md). Timings: docs/reliability.md ("The C++ core").
ASAN_BUILD := build/asan
# EIGEN_MALLOC_ALREADY_ALIGNED=1: under ASan Eigen switches to its hand-made aligned malloc
# (a header before each block), which frees libpinocchio's plain blocks wrongly (ASan: a
# heap-buffer-overflow in ~ModelTpl); the wheel's libpinocchio uses plain malloc.
# -fno-sanitize=enum: pinocchio::Data's copy constructor copies an Eigen::LLT whose m_info
# the wheel's libpinocchio leaves uninitialized until compute() (UBSan: "load of value 32555,
# which is not a valid value for type 'ComputationInfo'", LLT.h:66, at every PyRobot move).
# -fno-sanitize=nonnull-attribute: nanobind's Eigen caster (eigen/dense.h:152) memcpys
# zero bytes from a null pointer for an empty array (a (0, 8) truth, UBSan abort); with it,
# test_core_input.py's empty-truth reproducers pass under the sanitizers (every .ci/run since).
ASAN_FLAGS := -fsanitize=address,undefined -fno-sanitize=enum,nonnull-attribute \
  -fno-sanitize-recover=all \
  -fno-omit-frame-pointer -DEIGEN_MALLOC_ALREADY_ALIGNED=1
# libstdc++ preloaded after libasan: python does not link it, and ASan's __cxa_throw
# interceptor must find the real one at start-up (else "CHECK failed ... real___cxa_throw").
ASAN_ENV = LD_PRELOAD="$$(gcc -print-file-name=libasan.so) $$(gcc -print-file-name=libstdc++.so.6)" \
  ASAN_OPTIONS=detect_leaks=0 \
  UBSAN_OPTIONS=print_stacktrace=1 PYTHONPATH="$(abspath tools/asan)" \
  APFC_SANITIZED_CORE="$$(ls $(abspath $(ASAN_BUILD))/_core.*.so)"
ASAN_PYTESTS := tests/test_core_input.py tests/test_core_fuzz.py tests/test_controllers.py \
  tests/test_adaptation_laws.py tests/test_closed_loop.py tests/test_lugre.py \
  tests/test_lugre_plant_step.py tests/test_sensing.py tests/test_actuation.py \
  tests/test_payload_dynamics.py tests/test_robot_input.py tests/test_payload_events.py \
  tests/test_mujoco_plant.py tests/test_trajectory.py tests/test_piecewise_friction.py

asan-build: $(STAMP)
	cmake -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DCMAKE_CXX_FLAGS="$(ASAN_FLAGS)" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g -DNDEBUG" \
	  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
	  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" \
	  -DCMAKE_MODULE_LINKER_FLAGS="-fsanitize=address,undefined" \
	  -DPython_EXECUTABLE="$(abspath $(BIN)/python)" -DAPFC_BUILD_PYTHON=ON \
	  -DAPFC_BUILD_EXAMPLES=ON
	cmake --build $(ASAN_BUILD) --parallel 2

test-asan: asan-build
	cd $(ASAN_BUILD) && ASAN_OPTIONS=detect_leaks=1 ctest --output-on-failure -E no_allocation
	$(ASAN_ENV) $(BIN)/python -c "import apfc._core as c; assert '$(ASAN_BUILD)' in c.__file__, c.__file__"
	@# --capture=sys: with fd capture an aborting sanitizer report would be swallowed
	$(ASAN_ENV) $(BIN)/python -m pytest -q -p no:cacheprovider --capture=sys $(ASAN_PYTESTS)

# The measurement of docs/reliability.md ("The C++ core"): 20,000 fuzzed _core calls under the sanitizers.
test-asan-fuzz: asan-build
	$(ASAN_ENV) $(BIN)/python -m apfc.studies.fuzz_core --calls 20000 --json out/fuzz_core_asan.json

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

# Its own rule, so that a venv made before uv was used gets it too.
$(BIN)/uv: | $(BIN)/python
	$(BIN)/python -m pip install -q uv

$(STAMP): $(CORE_SOURCES) $(PY_LISTING) | $(BIN)/python $(INSTALLER_TOOL)
	@echo "apfc: installing the build requirements and dependencies into $(VENV) (under a minute)"
	$(BIN)/python tools/build_requires.py build/requirements-build.txt build/requirements-run.txt
	$(INSTALL) --upgrade pip -r build/requirements-build.txt
	$(INSTALL) -r build/requirements-run.txt
	@echo "apfc: compiling the C++ core and installing apfc: about 2-4 min on 2 cores the first"
	@echo "      time (longer if the machine is busy), seconds from the compiler cache or after"
	@echo "      a small C++ change"
	@start=$$(date +%s); \
	  $(BIN)/python -m pip install -q --no-build-isolation --no-deps -e . && \
	  echo "apfc: core built and installed in $$(( $$(date +%s) - start )) s"
	$(BIN)/python tools/warm_bytecode.py
	touch $@

clean:
	rm -rf build $(VENV) out
