"""Sweeps at scale on Dask distributed: `apfc sweep SPEC.toml` and `apfc.sweep(spec)`.

- apfc.sweep.spec: the TOML spec (base scenario, axes by dotted path, grids and seeded
  random draws, controllers and plants) and its checks;
- apfc.sweep.engine: batches of runs as Dask tasks, on a LocalCluster or an existing
  scheduler, with a progress bar; rows written as they arrive, `resume`;
- apfc.sweep.results: the rows and their Parquet store;
- apfc.sweep.plots: heat maps of E_A ratios over two axes, distributions over draws;
- apfc.sweep.command: the `apfc sweep` command line.

See docs/sweeps.md.
"""

import sys
import types

from apfc.sweep.spec import Axis, Run, SweepSpec

__all__ = ["Axis", "Run", "SweepSpec", "read", "run_batch", "sweep"]


def __getattr__(name):  # the engine (pandas, pyarrow, Dask) is imported on first use
    if name in ("sweep", "run_batch"):
        from apfc.sweep import engine

        return getattr(engine, name)
    if name == "read":
        from apfc.sweep import results

        return results.read
    raise AttributeError(f"module 'apfc.sweep' has no attribute {name!r}")


class _SweepModule(types.ModuleType):
    """`apfc.sweep(spec, client=None)` runs a sweep, and apfc.sweep.spec etc. stay modules."""

    def __call__(self, spec, client=None, **options):
        from apfc.sweep.engine import sweep

        return sweep(spec, client, **options)


sys.modules[__name__].__class__ = _SweepModule
