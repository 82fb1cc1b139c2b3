"""`apfc --help` and `import apfc` stay light: the command line builds its parser (every
command's options) without matplotlib, the sweep's dask and pandas, MuJoCo or
scipy.optimize, each of which costs up to a second (docs/build.md). Checked on the modules a
fresh interpreter has loaded, not on a time."""

import json
import subprocess
import sys

HEAVY = ("matplotlib", "dask", "distributed", "pandas", "pyarrow", "mujoco", "scipy.optimize")


def _loaded_after(code: str) -> list[str]:
    probe = (f"import sys, json\n{code}\n"
             f"print(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True).stdout
    return json.loads(out.splitlines()[-1])


def test_the_parser_of_every_command_loads_no_heavy_module():
    assert _loaded_after("from apfc.cli import build_parser\nbuild_parser()") == []


def test_import_apfc_loads_no_heavy_module():
    assert _loaded_after("import apfc") == []


def test_the_probe_sees_a_heavy_module_when_one_is_loaded():
    assert _loaded_after("import scipy.optimize") == ["scipy.optimize"]
