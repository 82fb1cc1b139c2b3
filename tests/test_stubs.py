"""src/apfc/_core.pyi is what nanobind's stubgen makes of the built extension (`make
stubs`): a binding added, renamed or retyped without regenerating the stubs fails here."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

STUBS = Path(__file__).resolve().parent.parent / "src" / "apfc" / "_core.pyi"


def test_core_stubs_are_what_stubgen_generates(tmp_path):
    fresh = tmp_path / "_core.pyi"
    subprocess.run([sys.executable, "-m", "nanobind.stubgen", "-q", "-m", "apfc._core",
                    "-o", str(fresh)], check=True)
    assert STUBS.read_text() == fresh.read_text(), "src/apfc/_core.pyi is stale: run `make stubs`"


def test_the_stubs_name_the_bindings():
    # The stubs are of this extension: every public class and function it exports.
    from apfc import _core

    text = STUBS.read_text()
    public = [name for name in dir(_core) if not name.startswith("_")]
    assert public
    for name in public:
        # a submodule (apfc._core.bench, the timing helpers) is named by an import
        assert (f"class {name}" in text or f"def {name}(" in text or f"{name}:" in text
                or f"import {name} as {name}" in text or f" {name} as {name}" in text), name
