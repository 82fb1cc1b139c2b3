"""Loaded at start-up by every Python process of `make test-asan` (its PYTHONPATH): makes
the import of apfc._core load the sanitized build (AddressSanitizer, UBSan; build/asan), so
that the tests, and the subprocesses they start, run the sanitized core. A finder on
sys.meta_path rather than an entry in sys.modules: the import system then binds the module
to the package as well (`apfc._core`), as for the installed one. The process must have
libasan preloaded (LD_PRELOAD, set by the Makefile)."""

import importlib.abc
import importlib.util
import os
import sys

_path = os.environ.get("APFC_SANITIZED_CORE")


class _SanitizedCore(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "apfc._core":
            return importlib.util.spec_from_file_location(name, _path)
        return None


if _path:
    sys.meta_path.insert(0, _SanitizedCore())
