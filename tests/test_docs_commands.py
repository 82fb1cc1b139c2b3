"""Every command the docs and the README name exists: a `python -m apfc.X` is an importable
module that runs as a script, and an `apfc COMMAND` in backticks is a subcommand of the CLI. A module
moved without its docs (docs/ablation.md named `apfc.ablation` after the studies' move) fails
here."""

import importlib
import re
from pathlib import Path

import pytest

from apfc.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]
PLACEHOLDERS = {"apfc.studies.NAME"}


def _named(pattern: str) -> set[tuple[str, str]]:
    found = set()
    for page in PAGES:
        for name in re.findall(pattern, page.read_text()):
            found.add((name.rstrip("."), page.name))
    return found


def _subcommands() -> set[str]:
    parser = build_parser()
    actions = [a for a in parser._actions if a.choices and a.dest != "help"]
    return {name for action in actions for name in action.choices}


@pytest.mark.parametrize("module, page", sorted(_named(r"python -m (apfc[\w.]*)")))
def test_every_python_m_module_in_the_docs_exists(module, page):
    if module in PLACEHOLDERS:
        return
    imported = importlib.import_module(module)
    runs = Path(imported.__file__).read_text().count('__name__ == "__main__"') == 1
    assert runs, f"{page} names `python -m {module}`, which does not run as a script"


def test_every_apfc_command_in_the_docs_is_a_subcommand():
    subcommands = _subcommands()
    assert {"simulate", "init", "sweep"} <= subcommands
    missing = {(name, page) for name, page in _named(r"`apfc ([a-z][a-z-]+)")
               if name not in subcommands}
    assert not missing, f"pages name commands the CLI lacks: {sorted(missing)}"


SCRIPT = r"python3? ((?:tools|tests|examples|src)/[\w./-]+\.py)"


@pytest.mark.parametrize("script, page", sorted(_named(SCRIPT)))
def test_every_script_the_docs_run_exists(script, page):
    # tools/ keeps the developer scripts only; a study moved out of it must take its docs along
    assert (ROOT / script).is_file(), f"{page} runs `python {script}`, which does not exist"
