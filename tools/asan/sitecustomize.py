"""Loaded at start-up by every Python process of `make test-asan` (its PYTHONPATH): puts the
sanitized build of apfc._core (AddressSanitizer, UBSan; build/asan) in sys.modules before
apfc is imported, so that the tests, and the subprocesses they start, run the sanitized
core. The process must have libasan preloaded (LD_PRELOAD, set by the Makefile)."""

import importlib.util
import os
import sys

_path = os.environ.get("APFC_SANITIZED_CORE")
if _path:
    _spec = importlib.util.spec_from_file_location("apfc._core", _path)
    _module = importlib.util.module_from_spec(_spec)
    sys.modules["apfc._core"] = _module
    _spec.loader.exec_module(_module)
