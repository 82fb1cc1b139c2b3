"""The C++ formatting check of `.ci/run` (`make lint`): clang-format (pinned in pyproject's
`lint` extra) with the repository's .clang-format, on every C++ file git tracks.

Every file must be formatted. NOT_YET_FORMATTED held the files that were unformatted when
the check came in (formatting them in one sweep would have collided with every branch in
flight); they were formatted in one commit when no branch was open, and the list is empty.
A file put back on it is reported (how many lines clang-format would change), never
silently skipped.

    python tools/check_format.py [--fix FILE ...]
"""

from __future__ import annotations

import argparse
import difflib
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NOT_YET_FORMATTED: set[str] = set()


def cpp_files() -> list[str]:
    listed = subprocess.run(["git", "ls-files", "*.cpp", "*.hpp", "*.h", "*.cc"], cwd=ROOT,
                            check=True, capture_output=True, text=True).stdout.split()
    return sorted(listed)


def changed_lines(clang_format: str, path: str) -> int:
    """How many lines clang-format would change in `path` (0: formatted)."""
    original = (ROOT / path).read_text().splitlines()
    formatted = subprocess.run([clang_format, "--style=file", path], cwd=ROOT, check=True,
                               capture_output=True, text=True).stdout.splitlines()
    return sum(1 for line in difflib.unified_diff(original, formatted, lineterm="", n=0)
               if line.startswith("+") and not line.startswith("+++"))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fix", nargs="+", metavar="FILE", default=None,
                        help="format these files in place instead of checking")
    args = parser.parse_args(argv)
    clang_format = shutil.which("clang-format", path=str(Path(sys.executable).parent)) \
        or shutil.which("clang-format")
    if clang_format is None:
        print("check_format: clang-format not found (pip install -e '.[lint]')", file=sys.stderr)
        return 2
    if args.fix:
        subprocess.run([clang_format, "--style=file", "-i", *args.fix], cwd=ROOT, check=True)
        return 0
    failures, pending, done = [], [], []
    for path in cpp_files():
        lines = changed_lines(clang_format, path)
        if path in NOT_YET_FORMATTED:
            (pending if lines else done).append((path, lines))
        elif lines:
            failures.append((path, lines))
    for path, lines in pending:
        print(f"check_format: not yet formatted (listed): {path}: {lines} line(s) to change")
    for path, _ in done:
        print(f"check_format: {path} is formatted now: remove it from NOT_YET_FORMATTED")
    for path, lines in failures:
        print(f"check_format: {path}: {lines} line(s) not formatted; run "
              f"`python tools/check_format.py --fix {path}`", file=sys.stderr)
    checked = len(cpp_files()) - len(pending) - len(done)
    print(f"check_format: {checked} file(s) checked, {len(failures)} unformatted; "
          f"{len(pending)} listed as not yet formatted")
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
