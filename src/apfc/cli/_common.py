"""What several commands share: loading a scenario, checking an output before a run."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from apfc.errors import OutputError


def load_scenario(path):
    """The scenario at `path` (None: the paper's); Scenario.from_toml says what is wrong
    with a missing file, a directory or an invalid file."""
    from apfc.scenario import Scenario
    from apfc.scenario.shipped import PAPER_SCARA

    if path is None:
        return Scenario.from_toml(PAPER_SCARA)
    return Scenario.from_toml(Path(path))


def check_writable_directory(directory, option: str = "--out") -> Path:
    """Make `directory` (and its parents) and prove a file can be written in it, so that
    an unwritable output fails before a run, not after it."""
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise OutputError(f"{option} {directory}: exists and is not a directory")
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError as error:
        raise OutputError(f"{option} {directory}: cannot write there "
                          f"({error.strerror or error})") from None
    return directory


def check_writable_file(path, option: str) -> Path:
    """The same for a file: its directory must be writable and the file, if it exists,
    must be a writable regular file."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{option} {path}: is a directory; give a file name")
    check_writable_directory(path.parent if str(path.parent) else Path("."), option)
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(f"{option} {path}: the file exists and is not writable")
    return path
