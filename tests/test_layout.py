"""The house's layout (docs: README "Layout"): arrows point down only, cli -> studies -> library.

Walks src/apfc with ast, so an import hidden inside a function counts as well as one at the top.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "src" / "apfc"
UPPER_WINGS = ("studies", "cli")  # may import the library; the library may not import them


def imported_modules(tree: ast.AST, module: str) -> set[str]:
    """Every module an `import` or `from ... import` names, relative imports resolved."""
    names = set()
    package = module.rsplit(".", 1)[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
            names.add(base)
            names.update(f"{base}.{alias.name}" for alias in node.names)
    return names


def library_modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE)
        if relative.parts[0] in UPPER_WINGS:
            continue
        module = "apfc." + ".".join(relative.with_suffix("").parts)
        yield path, module.removesuffix(".__init__")


def test_the_library_imports_no_study_and_no_command():
    offenders = []
    for path, module in library_modules():
        tree = ast.parse(path.read_text(), filename=str(path))
        for name in imported_modules(tree, module):
            if any(name == f"apfc.{wing}" or name.startswith(f"apfc.{wing}.") for wing in UPPER_WINGS):
                offenders.append(f"{module} imports {name}")
    assert not offenders, offenders


def test_the_import_walker_sees_imports_inside_functions():
    # The walker itself, on a snippet with the two kinds of import it must catch.
    tree = ast.parse("def f():\n    from apfc.studies import soak\n    from ..cli import main\n")
    names = imported_modules(tree, "apfc.sweep.engine")
    assert "apfc.studies.soak" in names and "apfc.cli.main" in names
