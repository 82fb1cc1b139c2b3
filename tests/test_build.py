"""The build: one build of the C++ core serves the Python package and the C++ tests, apfc's
own sources compile with -Wall -Wextra (CI adds -Werror: APFC_WERROR), and configuring the
project prints no CMake warning of its own.

Reads the package's build tree (scikit-build-core's build/<wheel tag>, made by `make
install`) and configures a fresh one in a temporary directory (about 15 s)."""

from __future__ import annotations

import re
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
TREES = sorted(REPO.glob("build/cp*/build.ninja"))
# The one CMake warning left is a dependency's: coal's config (found by pinocchio's) calls
# the deprecated write_file. Any other warning fails.
THIRD_PARTY = re.compile(r"cmeel\.prefix/lib/cmake/coal/")

needs_tree = pytest.mark.skipif(not TREES, reason="no package build tree (make install)")


@needs_tree
def test_the_package_build_tree_holds_the_cpp_tests():
    """`make test-cpp` builds apfc_cpp_tests in the package's own tree: the core is not
    compiled a second time (it was, in build/cpp)."""
    ninja = TREES[0].read_text()
    assert re.search(r"^build apfc_cpp_tests: phony", ninja, flags=re.M)
    for program in ("apfc_test_realtime", "apfc_scara_adaptive", "apfc_test_mujoco_realtime"):
        assert re.search(rf"^build {program}: ", ninja, flags=re.M), program
    makefile = (REPO / "Makefile").read_text()
    recipe = makefile.split("\ntest-cpp:", 1)[1].split("\n\n", 1)[0]
    assert "cmake -S" not in recipe and "--target apfc_cpp_tests" in recipe


@needs_tree
def test_apfc_sources_compile_with_all_and_extra_warnings():
    text = TREES[0].read_text()
    blocks = re.findall(r"^build (\S+\.o): CXX_COMPILER\S* (\S+)[^\n]*\n((?:  .*\n)+)", text,
                        flags=re.M)
    ours = [(source, body) for _, source, body in blocks
            if "/cpp/" in source or "/tests/cpp/" in source or "/examples/cpp/" in source]
    assert len(ours) >= 20
    for source, body in ours:
        flags = re.search(r"FLAGS = (.*)", body).group(1)
        assert "-Wall" in flags and "-Wextra" in flags, source


def test_configuring_prints_no_cmake_warning_of_its_own(tmp_path):
    python = Path(sys.executable)
    result = subprocess.run(
        ["cmake", "-S", str(REPO), "-B", str(tmp_path / "tree"), "-DAPFC_BUILD_PYTHON=ON",
         "-DAPFC_BUILD_EXAMPLES=ON", f"-DPython_EXECUTABLE={python}",
         f"-DCMAKE_PREFIX_PATH={sysconfig.get_paths()['purelib']}"],
        capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-2000:]
    log = result.stdout + result.stderr
    warnings = [block for block in re.split(r"\n(?=CMake )", log)
                if re.match(r"CMake (Deprecation )?Warning", block) and not THIRD_PARTY.search(block)]
    assert not warnings, "\n\n".join(warnings)
