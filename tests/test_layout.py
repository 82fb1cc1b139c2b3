"""The house's layout (docs: README "Layout"): arrows point down only, cli -> studies -> library.

Walks src/apfc with ast, so an import hidden inside a function counts as well as one at the top.
"""

from __future__ import annotations

import ast
import re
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


# -- sizes ----------------------------------------------------------------------------------
MAX_FUNCTION_LINES = 80
# What is left above the limit (issue 22: compute apart from render): each entry would be a
# function to split, and the set may only shrink. Every function is within the limit now.
LONG_FUNCTIONS: set[str] = set()  # none is left
# Issue 22's goal: at most 14 top-level modules (a package counts as one): errors, robot/,
# friction, trajectory, controllers/, gains/, scenario/, simulation/, figures, identify/,
# logs/, sweep/ (library), studies/, cli/.
MAX_TOP_LEVEL_MODULES = 14


def functions(tree: ast.AST, prefix: str):
    """(qualified name, lines) of every function and method, nested ones included."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            name = f"{prefix}.{node.name}"
            yield name, node.end_lineno - node.lineno + 1
            yield from functions(node, name)
        elif isinstance(node, ast.ClassDef):
            yield from functions(node, f"{prefix}.{node.name}")


def all_functions():
    for path in sorted(PACKAGE.rglob("*.py")):
        module = "apfc." + ".".join(path.relative_to(PACKAGE).with_suffix("").parts)
        yield from functions(ast.parse(path.read_text()), module.removesuffix(".__init__"))


def test_no_function_is_longer_than_the_limit_but_the_listed_ones():
    long = {name: lines for name, lines in all_functions() if lines > MAX_FUNCTION_LINES}
    assert set(long) <= LONG_FUNCTIONS, {n: long[n] for n in set(long) - LONG_FUNCTIONS}
    # An entry that is short now leaves the list.
    assert LONG_FUNCTIONS <= set(long), LONG_FUNCTIONS - set(long)


def test_the_function_walker_counts_methods_and_nested_functions():
    tree = ast.parse("class A:\n    def f(self):\n        def g():\n            pass\n"
                     "        return g\n")
    assert dict(functions(tree, "m")) == {"m.A.f": 4, "m.A.f.g": 2}


def test_the_top_level_modules_do_not_grow():
    modules = [p for p in PACKAGE.iterdir()
               if (p.suffix == ".py" and p.name != "__init__.py")
               or (p.is_dir() and (p / "__init__.py").is_file())]
    assert len(modules) <= MAX_TOP_LEVEL_MODULES, sorted(p.name for p in modules)


# -- the upper wings use the library's public names ----------------------------------------
# The studies drive the core through apfc.simulation (build_plant, closed_loop); only the
# three whose subject is the core itself (the benchmark, its instruction counts, and the
# fuzzer of its bindings) import it.
CORE_SUBJECTS = {"apfc.studies.bench", "apfc.studies.fuzz_core", "apfc.studies.step_instructions"}


def upper_modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE)
        if relative.parts[0] in UPPER_WINGS:
            module = "apfc." + ".".join(relative.with_suffix("").parts)
            yield path, module.removesuffix(".__init__")


def private_uses(tree: ast.AST) -> set[str]:
    """`module._name` on a module imported from apfc, and `from apfc.x import _name`
    (dunders and apfc._core itself excepted: the latter is counted apart)."""
    private = lambda name: name.startswith("_") and not name.startswith("__")  # noqa: E731
    modules, found = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("apfc"):
            for alias in node.names:
                if private(alias.name) and alias.name != "_core":
                    found.add(f"{node.module}.{alias.name}")
                modules.add(alias.asname or alias.name)
        elif isinstance(node, ast.Import):
            modules.update(a.asname or a.name for a in node.names if a.name.startswith("apfc"))
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in modules and private(node.attr)
                and node.value.id != "_core"):
            found.add(f"{node.value.id}.{node.attr}")
    return found


def test_studies_and_commands_use_no_private_name_of_the_library():
    uses = {module: sorted(found) for path, module in upper_modules()
            if (found := private_uses(ast.parse(path.read_text())))}
    assert not uses, uses


def test_library_modules_use_no_private_name_of_another_module():
    # the library's own layers too: what one module needs of another is part of its API
    uses = {module: sorted(found) for path, module in library_modules()
            if (found := private_uses(ast.parse(path.read_text())))}
    assert not uses, uses


def test_only_the_core_s_own_studies_import_the_compiled_core():
    users = {module for path, module in upper_modules()
             if "apfc._core" in imported_modules(ast.parse(path.read_text()), module)}
    assert users <= CORE_SUBJECTS, users - CORE_SUBJECTS


def test_the_studies_import_no_command():
    # cli -> studies -> library: a study that runs a command does so in its own process
    # (`python -m apfc.cli ...`), and the CLI's own harnesses live in apfc.cli.
    offenders = []
    for path, module in upper_modules():
        if not module.startswith("apfc.studies"):
            continue
        for name in imported_modules(ast.parse(path.read_text()), module):
            if name == "apfc.cli" or name.startswith("apfc.cli."):
                offenders.append(f"{module} imports {name}")
    assert not offenders, offenders


def test_the_private_name_walker_sees_attributes_and_imports():
    tree = ast.parse("from apfc.sweep import plots\nfrom apfc.robot import _cache\n"
                     "plots._colorbar(1)\nplots.save(2)\nx._y\n")
    assert private_uses(tree) == {"plots._colorbar", "apfc.robot._cache"}


# -- every study has a test of its own (issue 22: a reduced-size run of each) ----------------
# Tests that name every module for another reason (the layout, the printed-number rule, the
# docs' commands) do not count.
NOT_A_STUDY_TEST = {"test_layout.py", "test_printed_numbers.py", "test_docs_commands.py"}


def test_every_study_module_is_imported_by_a_test_of_its_own():
    tests = PACKAGE.parent.parent / "tests"
    imported = set()
    for path in tests.glob("test_*.py"):
        if path.name in NOT_A_STUDY_TEST:
            continue
        text = path.read_text()
        imported |= imported_modules(ast.parse(text), "tests." + path.stem)
        # a study run by its name (runpy.run_module, `python -m` in a subprocess)
        imported |= set(re.findall(r"[\"'](apfc\.studies\.\w+)[\"']", text))
    studies = {module for path, module in upper_modules()
               if module.startswith("apfc.studies.") and path.name != "__init__.py"}
    untested = sorted(m for m in studies
                      if m not in imported and not any(n.startswith(m + ".") for n in imported))
    assert not untested, untested
