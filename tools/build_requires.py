"""Write the [build-system] requirements of pyproject.toml as a requirements file (the first
argument), for a build without isolation; with a second argument, also the [project]
dependencies and the test and lint extras there (the Makefile installs them before the
package itself, which it then installs with --no-deps)."""

import sys
import tomllib
from pathlib import Path

pyproject = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text())


def write(path, requirements):
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(requirements) + "\n")


write(sys.argv[1], pyproject["build-system"]["requires"])
if len(sys.argv) > 2:
    project = pyproject["project"]
    extras = project["optional-dependencies"]
    write(sys.argv[2], project["dependencies"] + extras["test"] + extras["lint"])
