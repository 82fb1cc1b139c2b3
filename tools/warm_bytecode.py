"""Write the bytecode (.pyc) of what apfc and its tests import, once, at `make install`.

Where PYTHONDONTWRITEBYTECODE=1 is set, no Python process writes a .pyc, so without them
every process (each pytest worker, each CLI run, each Dask worker) compiles numpy, scipy,
pandas, distributed, ... from source again. `uv pip install --compile-bytecode` compiled
every file of every dependency (about 98,000 files, 30 s of a fresh clone's install on the
2 cores); the modules apfc and its tests import are about 2 % of them and compile in about
10 s (docs/build.md, "Bytecode"). This script imports exactly those, with writing switched
on for itself alone: the modules named by an import statement anywhere in src/apfc and
tests/ (found with ast, the imports inside functions included), and every module of apfc.
A module that a library imports only later, at run time, is compiled in memory then, as
before; a module that fails to import is skipped (this is a cache, not a check).
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import pkgutil
import sys
from pathlib import Path

sys.dont_write_bytecode = False  # this process only: the environment may say otherwise

ROOT = Path(__file__).resolve().parent.parent


def imported_names(paths) -> set[str]:
    """Every absolute module name an import statement in the files names (`import a.b`
    gives a.b, `from a.b import c` gives a.b)."""
    names = set()
    for path in paths:
        try:
            tree = ast.parse(path.read_text(), str(path))
        except (SyntaxError, UnicodeDecodeError):
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names.add(node.module)
    return names


def warm(name: str) -> bool:
    try:
        if importlib.util.find_spec(name.split(".")[0]) is None:
            return False
        importlib.import_module(name)
        return True
    except Exception:  # noqa: BLE001 - a cache: an unimportable module is simply not warmed
        return False


def main() -> int:
    files = [*ROOT.joinpath("src", "apfc").rglob("*.py"), *ROOT.joinpath("tests").rglob("*.py")]
    outside = sorted(n for n in imported_names(files) if n.split(".")[0] not in {"apfc", "tests"})
    warmed = sum(warm(name) for name in outside)
    import apfc

    own = [m.name for m in pkgutil.walk_packages(apfc.__path__, "apfc.")
           if not m.name.endswith("__main__")]
    warmed += sum(warm(name) for name in own)
    print(f"apfc: bytecode written for {warmed} imported modules and what they import "
          f"({len(sys.modules)} modules loaded)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
