"""Joint logs as CSV.

Columns (comma-separated, one header row, one row per sample, in any order):

- ``time``: seconds, strictly increasing (any origin);
- per joint ``<joint>/position`` (rad or m), ``<joint>/velocity`` (rad/s or m/s) and
  ``<joint>/effort`` (N m or N, the applied torque): required for every joint;
- optional, for every joint or for none: ``<joint>/desired_position``,
  ``<joint>/desired_velocity`` and ``<joint>/command_effort`` (the commanded torque);
- optional ``estimate/<name>``: the controller's estimates (m, I, ...).

The joint is everything before the last "/", so joint names may hold "/" themselves.
Numbers are written with 17 significant digits (a written log reads back bit for bit).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pandas as pd

from apfc.errors import LogError
from apfc.logs import JointLog, match_names

REQUIRED = ("position", "velocity", "effort")
DESIRED = ("desired_position", "desired_velocity", "command_effort")


def write(path: Path, log: JointLog) -> None:
    columns = {"time": log.t}
    for field in REQUIRED + DESIRED:
        array = getattr(log, field)
        if array is None:
            continue
        for j, name in enumerate(log.joint_names):
            columns[f"{name}/{field}"] = array[:, j]
    for k, name in enumerate(log.estimate_names):
        columns[f"estimate/{name}"] = log.estimates[:, k]
    arrays = [np.asarray(column) for column in columns.values()]
    if not all(a.dtype == np.float64 and np.isfinite(a).all() for a in arrays):
        # pandas writes NaN as an empty cell and non-float columns in their own way
        pd.DataFrame(columns).to_csv(path, index=False, float_format="%.17g")
        return
    # The same text as pandas' to_csv(float_format="%.17g") above (its header through the
    # csv module, each number by "%.17g"), with one formatting operation per row: pandas
    # formats value by value, 5 s for a 110,000-sample log of 13 columns.
    row = ",".join(["%.17g"] * len(arrays)) + "\n"
    with open(path, "w", newline="") as stream:
        csv.writer(stream, lineterminator="\n").writerow(list(columns))
        stream.writelines(row % values for values in zip(*(a.tolist() for a in arrays)))


def read(path: Path, joints: tuple[str, ...], ignore: tuple[str, ...]) -> JointLog:
    where = f"log {path}"
    try:
        # Numbers parse in C; a column that does not is read again as text to name the cell.
        table = pd.read_csv(path, skipinitialspace=True, na_filter=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError,
            OSError) as error:
        raise LogError(f"{where}: not a readable CSV file ({_one_line(error)})") from None
    header = [str(c).strip() for c in table.columns]
    table.columns = header
    if "time" not in header:
        raise LogError(f"{where}: no 'time' column")
    fields: dict[str, dict[str, str]] = {}
    estimates: list[str] = []
    for column in header:
        if column == "time":
            continue
        if column.startswith("estimate/"):
            estimates.append(column)
            continue
        joint, _, field = column.rpartition("/")
        if not joint or field not in REQUIRED + DESIRED:
            raise LogError(f"{where}: unknown column {column!r} (expected time, "
                           "<joint>/position, /velocity, /effort, /desired_position, "
                           "/desired_velocity, /command_effort or estimate/<name>)")
        fields.setdefault(field, {})[joint] = column
    if "effort" not in fields:
        raise LogError(f"{where}: no effort columns (<joint>/effort: the applied torque)")
    for field in REQUIRED:
        if field not in fields:
            raise LogError(f"{where}: no {field} columns (<joint>/{field})")
    values = _numbers(table, where)
    arrays = {}
    for field, by_joint in fields.items():
        names = list(by_joint)
        order = match_names(names, joints, ignore, f"{where}, {field} columns")
        arrays[field] = np.column_stack([values[by_joint[names[i]]] for i in order])
    present = [f for f in DESIRED if f in arrays]
    return JointLog(
        joint_names=joints, t=values["time"], position=arrays["position"],
        velocity=arrays["velocity"], effort=arrays["effort"],
        desired_position=arrays.get("desired_position"),
        desired_velocity=arrays.get("desired_velocity"),
        command_effort=arrays.get("command_effort"),
        estimate_names=tuple(c.removeprefix("estimate/") for c in estimates),
        estimates=np.column_stack([values[c] for c in estimates]) if estimates else None,
        source=str(path), extra={"desired_fields": present})


def _numbers(table: pd.DataFrame, where: str) -> dict[str, np.ndarray]:
    values = {}
    for column in table.columns:
        if pd.api.types.is_float_dtype(table[column]) or pd.api.types.is_integer_dtype(table[column]):
            values[column] = table[column].to_numpy(dtype=float)
            continue
        text = table[column].astype(str)
        converted = pd.to_numeric(text.str.strip(), errors="coerce")
        bad = np.flatnonzero(converted.isna().to_numpy())
        if bad.size:
            k = int(bad[0])
            raise LogError(f"{where}, line {k + 2}, column {column!r}: "
                           f"{text.iloc[k]!r} is not a number")
        values[column] = converted.to_numpy(dtype=float)
    return values


def _one_line(error: Exception) -> str:
    return " ".join(str(error).split())
