"""Sweep results: one row per run, and their Parquet store.

Columns: run_id; every axis value (named as the axis); controller, plant; status ("ok",
"tracking_lost" or "estimates_runaway" for a finished run by apfc.simulation.status' rule, "diverged"
or "error") and message (the rule's reason for a finished run); E_A, E_A_per_joint (list),
rms_error, max_error,
friction_share; the adaptive controllers' final estimates m_hat, I_hat, theta_FS_hat
(nv x 8, row-major) and theta_FD_hat (nv x 2); wall_time_s and cpu_time_s (the run's wall
and CPU time, on its worker; on a shared machine the two differ by what others took) and
worker (host:pid). Metrics are NaN (lists empty) where a run did not finish.

The store (`--out DIR`): DIR/sweep.json names the spec and its fingerprint; DIR/parts/
holds one Parquet file per finished batch, written to a temporary name and renamed, so a
part is whole or absent; DIR/results.parquet holds every row once the sweep ends.
"""

from __future__ import annotations

import json
import math
import os
import uuid
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from apfc.sweep.spec import Run, SweepSpec

STATUSES = ("ok", "tracking_lost", "estimates_runaway", "diverged", "error")
FINISHED = ("ok", "tracking_lost", "estimates_runaway")  # runs with metrics
# The metrics columns of a row: NaN and [] for a run without metrics (apfc.sweep.plots
# reads them as the non-point columns).
FLOAT_COLUMNS = ("E_A", "rms_error", "max_error", "friction_share", "m_hat", "I_hat",
           "friction_tracking", "plant_tolerance_missed", "wall_time_s", "cpu_time_s")
LIST_COLUMNS = ("E_A_per_joint", "theta_FS_hat", "theta_FD_hat")


def ok_row(run: Run, result) -> dict:
    metrics = result.metrics
    final = metrics.get("final_estimates")
    row = _base_row(run, metrics.get("status", "ok"), metrics.get("status_reason", ""))
    row.update(E_A=metrics["E_A"], E_A_per_joint=list(metrics["per_joint"]["E_A"]),
               rms_error=metrics["rms_error"], max_error=metrics["max_error"],
               friction_share=metrics["friction_share"])
    # the largest joint's relative friction-tracking error at the end of a drifting run
    tracking = [x for x in metrics.get("friction_tracking") or [] if x is not None]
    if tracking:
        row["friction_tracking"] = max(tracking)
    # substeps whose plant missed timing.plant_tolerance (docs/method.md §2.1; NaN: none set)
    if metrics.get("plant_tolerance"):
        row["plant_tolerance_missed"] = float(metrics["plant_tolerance"]["missed"])
    if final:
        row.update(m_hat=final["m"], I_hat=final["I"],
                   theta_FS_hat=[x for line in final["theta_FS"] for x in line],
                   theta_FD_hat=[x for line in final["theta_FD"] for x in line])
    return row


def failed_row(run: Run, status: str, error: BaseException) -> dict:
    message = " ".join(f"{type(error).__name__}: {error}".split())
    return _base_row(run, status, message[:500])


def _base_row(run: Run, status: str, message: str) -> dict:
    row = {"run_id": run.run_id, **run.values, "controller": run.controller,
           "plant": run.plant, "status": status, "message": message}
    row.update({key: math.nan for key in FLOAT_COLUMNS})
    row.update({key: [] for key in LIST_COLUMNS})
    row["worker"] = ""
    row["same_as"] = run.same_as
    return row


def copied_row(run: Run, row: dict) -> dict:
    """The row of `run` (whose same_as is row's run): row's results under run's id and
    point, with no time of its own (nothing ran) and same_as naming the run it copies."""
    return {**row, "run_id": run.run_id, **run.values, "same_as": run.same_as,
            "wall_time_s": 0.0, "cpu_time_s": 0.0, "worker": ""}


def schema(spec: SweepSpec) -> pa.Schema:
    fields = [pa.field("run_id", pa.string())]
    for axis in spec.axes:
        fields.append(pa.field(axis.name, _axis_type(axis)))
    fields += [pa.field("controller", pa.string()), pa.field("plant", pa.string()),
               pa.field("status", pa.string()), pa.field("message", pa.string())]
    fields += [pa.field(key, pa.float64()) for key in ("E_A",)]
    fields.append(pa.field("E_A_per_joint", pa.list_(pa.float64())))
    fields += [pa.field(key, pa.float64()) for key in ("rms_error", "max_error",
                                                        "friction_share", "m_hat", "I_hat",
                                                        "friction_tracking",
                                                        "plant_tolerance_missed")]
    fields += [pa.field(key, pa.list_(pa.float64())) for key in ("theta_FS_hat", "theta_FD_hat")]
    fields += [pa.field("wall_time_s", pa.float64()), pa.field("cpu_time_s", pa.float64()),
               pa.field("worker", pa.string()), pa.field("same_as", pa.string())]
    return pa.schema(fields)


def _axis_type(axis) -> pa.DataType:
    values = axis.values if axis.values is not None else ()
    if axis.distribution == "integers" or (values and all(
            isinstance(v, int) and not isinstance(v, bool) for v in values)):
        return pa.int64()
    if values and all(isinstance(v, bool) for v in values):
        return pa.bool_()
    if values and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return pa.float64()
    if axis.is_random:
        return pa.float64()
    return pa.string()  # anything else (a list, a name) is kept as its JSON text


def table(spec: SweepSpec, rows: list[dict]) -> pa.Table:
    target = schema(spec)
    strings = {f.name for f in target if f.type == pa.string()}
    prepared = [{k: (json.dumps(v) if k in strings and not isinstance(v, str) else v)
                 for k, v in row.items()} for row in rows]
    return pa.Table.from_pylist(prepared, schema=target)


def frame(spec: SweepSpec, rows: list[dict]) -> pd.DataFrame:
    """The rows as a DataFrame in the spec's run order (one row per run id)."""
    order = {run.run_id: i for i, run in enumerate(spec.runs())}
    rows = sorted((r for r in rows if r["run_id"] in order), key=lambda r: order[r["run_id"]])
    return table(spec, rows).to_pandas().reset_index(drop=True)


class Store:
    """The results directory of one sweep."""

    def __init__(self, directory, spec: SweepSpec):
        self.directory = Path(directory)
        self.parts = self.directory / "parts"
        self.spec = spec

    def open(self, resume: bool) -> list[dict]:
        """Prepare the directory; with resume, return the rows already done (of this spec's
        runs, each once). A row whose status is "error" (its worker died, a bug) is not
        done: it is left out, so that the run is retried, and a later row of the same run
        that is not an error wins over it. A "diverged" row is a result, and is done."""
        manifest = self.directory / "sweep.json"
        existing = sorted(self.parts.glob("*.parquet")) if self.parts.is_dir() else []
        if existing and not resume:
            raise ValueError(f"--out {self.directory} already holds results of a sweep; give "
                             "--resume to complete it, or another --out")
        if resume and manifest.is_file():
            previous = json.loads(manifest.read_text())
            if previous.get("fingerprint") != self.spec.fingerprint():
                raise ValueError(f"--resume: {self.directory} holds a sweep of another base "
                                 f"scenario or other axes ({previous.get('spec')!r}); give "
                                 "another --out")
        self.parts.mkdir(parents=True, exist_ok=True)
        manifest.write_text(json.dumps({"spec": self.spec.name,
                                        "spec_path": str(self.spec.spec_path or ""),
                                        "fingerprint": self.spec.fingerprint(),
                                        "runs": len(self.spec.runs())}, indent=2) + "\n")
        rows: dict[str, dict] = {}
        for part in existing:
            for row in pq.read_table(part).to_pylist():
                kept = rows.get(row["run_id"])
                if kept is None or (kept["status"] == "error" and row["status"] != "error"):
                    rows[row["run_id"]] = row
        return [row for row in rows.values() if row["status"] != "error"]

    def write_part(self, rows: list[dict]) -> Path:
        name = f"part-{uuid.uuid4().hex}.parquet"
        temporary = self.parts / f".{name}.tmp"
        pq.write_table(table(self.spec, rows), temporary)
        os.replace(temporary, self.parts / name)
        return self.parts / name

    def write_all(self, frame: pd.DataFrame) -> Path:
        path = self.directory / "results.parquet"
        temporary = self.directory / ".results.parquet.tmp"
        pa_table = pa.Table.from_pandas(frame, schema=schema(self.spec), preserve_index=False)
        pq.write_table(pa_table, temporary)
        os.replace(temporary, path)
        return path


def read(directory) -> pd.DataFrame:
    """All rows of a results directory: results.parquet, else the part files."""
    directory = Path(directory)
    if (directory / "results.parquet").is_file():
        return pd.read_parquet(directory / "results.parquet")
    parts = sorted((directory / "parts").glob("*.parquet"))
    if not parts:
        raise ValueError(f"{directory} holds no sweep results")
    return pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True)
