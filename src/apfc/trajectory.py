"""Sampled joint reference trajectories (docs/method.md §8): the container `Reference`, its CSV
form, and the paper-style back-and-forth profile `back_and_forth`.

CSV format (`Reference.to_csv` writes it, `Reference.from_csv` reads it):

- comma-separated, one header row, then one row per sample, no index column;
- the header names the columns ``t, q0, ..., q{n-1}, v0, ..., v{n-1}, a0, ..., a{n-1}``
  (joint index from 0): time [s], then desired position, velocity and acceleration of
  each joint (joint units: rad or m, per s, per s^2);
- the reader matches columns by name (surrounding spaces are ignored, order is free, no
  other column is allowed); ``t`` and ``q0..q{n-1}`` are required, and ``v*`` and ``a*``
  are either both complete or both absent;
- t starts at 0 and is uniformly spaced (relative tolerance 1e-9);
- `to_csv` writes every number with Python's shortest round-trip repr, so a written file
  reads back bit for bit.

A file with only ``t`` and ``q*`` columns gets v and a from second-order finite
differences, with no smoothing: v = numpy.gradient(q, dt, edge_order=2) and
a = numpy.gradient(v, dt, edge_order=2) along time (central differences inside,
one-sided second-order ones at the two ends). Noise in q is amplified by 1/dt in v and by
1/dt^2 in a, so this is meant for smooth, finely sampled positions.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
import stat
from typing import Sequence

import numpy as np

from apfc import _core
from apfc.errors import as_number, as_vector

__all__ = ["Reference", "back_and_forth", "peak_speed"]

#: Relative tolerance on the uniformity of the time grid and on dt | duration.
TIME_RTOL = 1e-9
MAX_CSV_BYTES = 64 * 2**20  # a reference CSV (docs/reliability.md, "Limits")


def _time_problem(t: np.ndarray) -> tuple[int, str] | None:
    """The first index of `t` that breaks "starts at 0, strictly increasing, uniform"
    (with its description), or None. `t` is finite and has at least 2 entries."""
    steps = np.diff(t)
    decreasing = np.flatnonzero(steps <= 0.0)
    if decreasing.size:
        k = int(decreasing[0]) + 1
        return k, f"is not strictly increasing ({t[k]!r} after {t[k - 1]!r})"
    # the nominal step is the median one, so that a single displaced sample is the one named
    dt = float(np.median(steps))
    if abs(t[0]) > TIME_RTOL * dt:
        return 0, f"must be 0 (the reference starts at t = 0), got {t[0]!r}"
    uneven = np.flatnonzero(np.abs(steps - dt) > TIME_RTOL * dt)
    if uneven.size:
        k = int(uneven[0]) + 1
        return k, (
            f"is not uniformly spaced: step {t[k] - t[k - 1]!r} from {t[k - 1]!r} to "
            f"{t[k]!r}, median step {dt!r} (relative tolerance {TIME_RTOL:g})"
        )
    return None


def _first_nonfinite(array: np.ndarray) -> tuple[int, ...] | None:
    bad = np.argwhere(~np.isfinite(array))
    return tuple(int(i) for i in bad[0]) if bad.size else None


def _as_float_array(value, name: str) -> np.ndarray:
    try:
        return np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be an array of numbers: {error}") from None


class Reference:
    """A desired joint trajectory sampled on a uniform time grid.

    t: shape (N,), t[0] = 0, strictly increasing with a uniform step (relative tolerance
    1e-9), N >= 2. q, v, a: shape (N, n), n >= 1: desired position, velocity and
    acceleration of the n joints at the times t. All entries must be finite. The arrays
    are copied and stored read-only. Bad input raises ValueError naming the array and the
    first bad index.
    """

    def __init__(self, t, q, v, a):
        t = _as_float_array(t, "t")
        if t.ndim != 1:
            raise ValueError(f"t must be one-dimensional, got shape {t.shape}")
        if t.shape[0] < 2:
            raise ValueError(f"t must have at least 2 samples, got {t.shape[0]}")
        arrays = {"q": q, "v": v, "a": a}
        for name in arrays:
            array = _as_float_array(arrays[name], name)
            if array.ndim != 2 or array.shape[0] != t.shape[0] or array.shape[1] < 1:
                raise ValueError(
                    f"{name} must have shape (N, n) = ({t.shape[0]}, n) with n >= 1 "
                    f"(one row per time sample), got shape {array.shape}"
                )
            arrays[name] = array
        n = arrays["q"].shape[1]
        for name in ("v", "a"):
            if arrays[name].shape[1] != n:
                raise ValueError(
                    f"{name} has {arrays[name].shape[1]} joints (columns) but q has {n}"
                )
        bad = _first_nonfinite(t)
        if bad is not None:
            raise ValueError(f"t[{bad[0]}] is not finite ({t[bad]})")
        for name, array in arrays.items():
            bad = _first_nonfinite(array)
            if bad is not None:
                raise ValueError(
                    f"{name}[{bad[0]}, {bad[1]}] (sample {bad[0]}, joint {bad[1]}) is not "
                    f"finite ({array[bad]})"
                )
        problem = _time_problem(t)
        if problem is not None:
            raise ValueError(f"t[{problem[0]}] {problem[1]}")
        for array in (t, *arrays.values()):
            array.setflags(write=False)
        self._t = t
        self._q, self._v, self._a = arrays["q"], arrays["v"], arrays["a"]

    # ------------------------------------------------------------------ accessors

    @property
    def t(self) -> np.ndarray:
        """Sample times [s], shape (N,)."""
        return self._t

    @property
    def q(self) -> np.ndarray:
        """Desired positions, shape (N, n)."""
        return self._q

    @property
    def v(self) -> np.ndarray:
        """Desired velocities, shape (N, n)."""
        return self._v

    @property
    def a(self) -> np.ndarray:
        """Desired accelerations, shape (N, n)."""
        return self._a

    @property
    def n_joints(self) -> int:
        return int(self._q.shape[1])

    @property
    def n_samples(self) -> int:
        return int(self._t.shape[0])

    @property
    def duration(self) -> float:
        """t[-1] - t[0] = t[-1]."""
        return float(self._t[-1] - self._t[0])

    @property
    def dt(self) -> float:
        """The sample step, duration / (N - 1)."""
        return self.duration / (self.n_samples - 1)

    def __len__(self) -> int:
        return self.n_samples

    def __repr__(self) -> str:
        return (
            f"Reference(n_joints={self.n_joints}, n_samples={self.n_samples}, "
            f"duration={self.duration!r}, dt={self.dt!r})"
        )

    # ------------------------------------------------------------------------ CSV

    def repeated(self, times: int) -> "Reference":
        """The reference played `times` times in a row. It must end where it starts, at
        rest (as `back_and_forth` does), so that q, v and a stay continuous."""
        if not (isinstance(times, int) and times >= 1):
            raise ValueError(f"times must be a positive integer, got {times!r}")
        if times == 1:
            return self
        for name, array in (("q", self.q[-1] - self.q[0]), ("v", self.v[-1]), ("v", self.v[0])):
            if np.abs(array).max() > 1e-12 * max(1.0, np.abs(self.q).max()):
                raise ValueError(f"only a reference that ends where it starts, at rest, can be "
                                 f"repeated ({name} differs)")
        return RepeatedReference(self, times)

    def column_names(self) -> list[str]:
        """The CSV header: t, q0..q{n-1}, v0..v{n-1}, a0..a{n-1}."""
        n = self.n_joints
        return ["t"] + [f"{kind}{j}" for kind in "qva" for j in range(n)]

    def to_csv(self, path) -> None:
        """Write the reference as CSV (format in the module docstring); numbers are
        written with their shortest round-trip repr, so `from_csv` reads them back
        exactly."""
        columns = [self._t, *self._q.T, *self._v.T, *self._a.T]
        row = ",".join(["%r"] * len(columns)) + "\n"  # one formatting operation a row
        with open(path, "w", newline="") as stream:
            stream.write(",".join(self.column_names()) + "\n")
            stream.writelines(row % values for values in zip(*(c.tolist() for c in columns)))

    @classmethod
    def from_csv(cls, path, dt: float | None = None) -> "Reference":
        """Read a reference from CSV (format in the module docstring).

        With only t and q columns, v and a are the second-order finite differences of q
        (numpy.gradient, edge_order=2, no smoothing; at least 3 rows are needed). If `dt`
        is given, the file's sample step must equal it (relative tolerance 1e-9).
        Unreadable, empty or malformed files (bad header, wrong number of cells,
        non-numeric or non-finite cells, t not starting at 0 or not uniform) raise
        ValueError naming the file and, where there is one, the line and column.
        """
        name = os.fspath(path)
        if dt is not None:
            dt = as_number(dt, "dt")
            if not (math.isfinite(dt) and dt > 0.0):
                raise ValueError(f"dt must be positive and finite, got {dt}")
        data = _read_csv_bytes(path, name)
        fast = _plain_table(data)
        if fast is not None:  # data row r is on line r + 2
            header, table = fast
            columns = _parse_header(name, 1, header)
            line_of = (lambda r: r + 2)  # noqa: E731
        else:
            # Line numbers are 1-based file lines; blank lines are skipped.
            numbered = [(k + 1, row) for k, row in enumerate(_csv_rows(data, name))
                        if any(map(str.strip, row))]
            if not numbered:
                raise ValueError(f"reference CSV {name!r} is empty (no header row)")
            header_line, header = numbered[0]
            columns = _parse_header(name, header_line, [c.strip() for c in header])
            rows = numbered[1:]
            if not rows:
                raise ValueError(f"reference CSV {name!r} has a header but no data rows")
            table = _parse_cells(name, header, rows)
            line_of = (lambda r: rows[r][0])  # noqa: E731

        t = table[:, columns["t"]]
        step = _sample_step(name, t, line_of, dt)
        q = table[:, columns["q"]]
        if "v" in columns:
            v = table[:, columns["v"]]
            a = table[:, columns["a"]]
        else:
            if t.size < 3:
                raise ValueError(
                    f"reference CSV {name!r} has only t and q columns and {t.size} data "
                    "rows; at least 3 are needed to differentiate q"
                )
            v = np.gradient(q, step, axis=0, edge_order=2)
            a = np.gradient(v, step, axis=0, edge_order=2)
        return cls(t, q, v, a)


def _read_csv_bytes(path, name: str) -> bytes:
    """The CSV file's bytes. Only a regular file of bounded size: /dev/zero or a pipe
    would be read until memory runs out (or forever)."""
    try:
        status = os.stat(path)
    except OSError as error:
        raise ValueError(f"cannot read reference CSV {name!r}: "
                         f"{error.strerror or error}") from None
    if stat.S_ISDIR(status.st_mode):
        raise ValueError(f"cannot read reference CSV {name!r}: it is a directory")
    if not stat.S_ISREG(status.st_mode):
        raise ValueError(f"reference CSV {name!r} is not a regular file (a device or a pipe)")
    if status.st_size > MAX_CSV_BYTES:
        raise ValueError(f"reference CSV {name!r} is {status.st_size / 2**20:.3g} MiB, over "
                         f"the limit of {MAX_CSV_BYTES // 2**20} MiB (MAX_CSV_BYTES)")
    try:
        with open(path, "rb") as stream:
            return stream.read()
    except OSError as error:
        raise ValueError(f"cannot read reference CSV {name!r}: {error}") from None


def _csv_rows(data: bytes, name: str) -> list[list[str]]:
    """The CSV's rows of cells (the csv module: quotes, any line ending)."""
    try:
        return list(csv.reader(io.StringIO(data.decode("utf-8"), newline="")))
    except (UnicodeDecodeError, csv.Error) as error:
        raise ValueError(f"cannot read reference CSV {name!r}: {error}") from None


_PLAIN_BYTES = re.compile(rb"^[0-9eE.+\-,\n]*$")  # numbers, commas and newlines only


def _plain_table(data: bytes) -> tuple[list[str], np.ndarray] | None:
    """(header, table) of a CSV as `to_csv` writes it, parsed by numpy's C reader
    (np.loadtxt, whose numbers are those float() gives): an ASCII header line, then rows of
    exactly as many plain numbers, no blank line, no quote, no space, no non-finite value.
    None for any other file, which the csv module then reads cell by cell (and names the
    first bad cell): from_csv of apfc excite's 220,500 rows took 2.2 s of CPU that way, 0.8 s
    this way."""
    head, newline, body = data.partition(b"\n")
    if not newline or not body or not _PLAIN_BYTES.match(body) or b"\n\n" in body:
        return None
    try:
        header = head.decode("ascii").split(",")
    except UnicodeDecodeError:
        return None
    if any(not cell or cell != cell.strip() or '"' in cell for cell in header):
        return None
    lines = body.count(b"\n") + (not body.endswith(b"\n"))
    try:  # numpy's C reader; a row of another length raises
        table = np.loadtxt(io.BytesIO(body), delimiter=",", dtype=float, ndmin=2)
    except ValueError:
        return None
    if table.shape != (lines, len(header)) or not np.isfinite(table).all():
        return None
    return header, table


def _parse_cells(name: str, header: list[str], rows: list[tuple[int, list[str]]]) -> np.ndarray:
    """The data rows (line, cells) as a table of finite numbers, one column per header cell.

    A row whose cells all convert and whose sum is finite (so is each cell) is stored whole;
    any other row is read cell by cell, which raises at its first bad cell. The first error
    in file order is raised, as a reading cell by cell would (a 220 s excitation's 220,500
    rows took 8 s that way, building a message for every cell)."""
    table = np.empty((len(rows), len(header)))
    for r, (line, row) in enumerate(rows):
        if len(row) != len(header):
            raise ValueError(
                f"reference CSV {name!r}, line {line}: {len(row)} cells, the header "
                f"has {len(header)}"
            )
        try:
            values = [float(cell) for cell in row]
        except ValueError:
            values = None
        if values is not None and math.isfinite(sum(values)):
            table[r] = values
            continue
        for c, cell in enumerate(row):
            at = f"reference CSV {name!r}, line {line}, column {header[c].strip()!r}"
            try:
                value = float(cell)
            except ValueError:
                raise ValueError(
                    f"{at}: {cell!r} is not a number"
                ) from None
            if not math.isfinite(value):
                raise ValueError(
                    f"{at}: {cell!r} is not finite"
                )
            table[r, c] = value
    return table


def _sample_step(name: str, t: np.ndarray, line_of, dt: float | None) -> float:
    """The uniform sample step of the column t (from 0, at least 2 rows), equal to dt if
    given. line_of(r): the file line of data row r."""
    if t.size < 2:
        raise ValueError(
            f"reference CSV {name!r} has {t.size} data row; at least 2 are needed"
        )
    problem = _time_problem(t)
    if problem is not None:
        raise ValueError(
            f"reference CSV {name!r}, line {line_of(problem[0])}: t {problem[1]}"
        )
    step = (t[-1] - t[0]) / (t.size - 1)
    if dt is not None and abs(step - dt) > TIME_RTOL * dt:
        raise ValueError(
            f"reference CSV {name!r} has sample step {step!r}, expected dt = {dt!r}"
        )
    return step


_COLUMN = re.compile(r"^([qva])(0|[1-9][0-9]*)$")


def _parse_header(name: str, line: int, header: list[str]) -> dict[str, object]:
    """Column indices: {"t": int, "q": [..], and optionally "v": [..], "a": [..]}."""
    where = f"reference CSV {name!r}, header (line {line})"
    found: dict[str, dict[int, int]] = {"q": {}, "v": {}, "a": {}}
    t_index = None
    for c, label in enumerate(header):
        if label == "t":
            if t_index is not None:
                raise ValueError(f"{where}: column 't' appears twice")
            t_index = c
            continue
        match = _COLUMN.match(label)
        if match is None:
            raise ValueError(
                f"{where}: unknown column {label!r} (expected t, q0.., v0.., a0..)"
            )
        kind, joint = match.group(1), int(match.group(2))
        if joint in found[kind]:
            raise ValueError(f"{where}: column {label!r} appears twice")
        found[kind][joint] = c
    if t_index is None:
        raise ValueError(f"{where}: missing column 't'")
    if not found["q"]:
        raise ValueError(f"{where}: missing position columns q0..")
    n = max(found["q"]) + 1
    columns: dict[str, object] = {"t": t_index}
    for kind in "qva":
        if kind != "q" and not found[kind]:
            continue
        missing = [f"{kind}{j}" for j in range(n) if j not in found[kind]]
        extra = [f"{kind}{j}" for j in sorted(found[kind]) if j >= n]
        if missing:
            raise ValueError(f"{where}: missing column(s) {', '.join(missing)}")
        if extra:
            raise ValueError(
                f"{where}: column(s) {', '.join(extra)} without matching q columns"
            )
        columns[kind] = [found[kind][j] for j in range(n)]
    if ("v" in columns) != ("a" in columns):
        have, lack = ("v", "a") if "v" in columns else ("a", "v")
        raise ValueError(
            f"{where}: has {have} columns but no {lack} columns (give both or neither)"
        )
    return columns


# ------------------------------------------------------------- back-and-forth profile


def back_and_forth(
    start: Sequence[float],
    amplitude: Sequence[float],
    duration: float = 2.2,
    dt: float = 1e-3,
    accel_fraction: float = 0.25,
) -> Reference:
    """The docs/method.md §8 reference: every joint goes out and back, with acceleration,
    constant-velocity and deceleration phases in both directions, within `duration`.

    Joint i moves from start[i] to start[i] + amplitude[i] in [0, T/2] and back to
    start[i] in [T/2, T], T = duration. Each move (length D = amplitude[i], time
    Tm = T/2) is rest to rest: a smooth acceleration phase of length Ta =
    accel_fraction * Tm, a cruise at Vc = D / (Tm - Ta), and a deceleration phase that
    mirrors the acceleration. The acceleration phase is a raised cosine,
    a = A (1 - cos(2 pi tau / Ta)) / 2 with A = 2 Vc / Ta, so q, v and a are continuous,
    |a| <= A and the jerk is bounded by pi A / Ta (and is itself continuous: it is 0 at
    every phase boundary). v is 0 at t = 0, T/2 and T. q, v, a are evaluated in closed
    form (see `_unit_move`). With accel_fraction = 0.5 there is no cruise; a negative
    amplitude moves the joint down first; a zero amplitude leaves the joint at rest at
    start[i] (v = a = 0 throughout).

    Samples: t = 0, dt, ..., T (T / dt + 1 of them); dt must divide T into an integer
    number of steps (relative tolerance 1e-9), and the step used is T / round(T / dt).
    ValueError for non-finite or mismatched start/amplitude, duration <= 0, dt <= 0, dt
    not dividing duration, accel_fraction outside (0, 0.5].
    """
    start = as_vector(start, "start")
    amplitude = as_vector(amplitude, "amplitude")
    duration = as_number(duration, "duration")
    dt = as_number(dt, "dt")
    accel_fraction = as_number(accel_fraction, "accel_fraction")
    # The profile and its checks are the C++ core's (apfc::backAndForth), the one C++
    # programs use too; std::invalid_argument arrives here as ValueError.
    q, v, a = _core.back_and_forth(start, amplitude, duration, dt, accel_fraction)
    t = np.linspace(0.0, duration, q.shape[0])
    return Reference(t, q, v, a)


def peak_speed(reference: Reference) -> np.ndarray:
    """max_t |v| of each joint, shape (n,) (e.g. to choose v_max of the friction model)."""
    if not isinstance(reference, Reference):
        raise ValueError(f"reference must be a Reference, got {type(reference).__name__}")
    return np.max(np.abs(reference.v), axis=0)


class RepeatedReference(Reference):
    """`times` plays of one cycle (Reference.repeated). The tiled arrays are made only when
    t, q, v or a are read: a caller that repeats the cycle itself (the hour of apfc.studies.soak,
    ClosedLoop's `samples`) reads `cycle` and `n_samples` and never holds the hour."""

    def __init__(self, cycle: Reference, times: int):
        self.cycle, self.times = cycle, times
        self._tiled: Reference | None = None

    def _materialized(self) -> Reference:
        if self._tiled is None:
            times, cycle = self.times, self.cycle
            n = cycle.n_samples - 1  # the last sample of a cycle is the first of the next
            t = np.arange(times * n + 1) * cycle.dt
            tile = lambda x: np.vstack([np.tile(x[:-1], (times, 1)), x[-1:]])  # noqa: E731
            self._tiled = Reference(t, tile(cycle.q), tile(cycle.v), tile(cycle.a))
        return self._tiled

    # The base class reads these four; they are the tiled arrays.
    _t = property(lambda self: self._materialized().t)
    _q = property(lambda self: self._materialized().q)
    _v = property(lambda self: self._materialized().v)
    _a = property(lambda self: self._materialized().a)

    @property
    def n_joints(self) -> int:
        return self.cycle.n_joints

    @property
    def n_samples(self) -> int:
        return self.times * (self.cycle.n_samples - 1) + 1

    @property
    def duration(self) -> float:
        # As the tiled t[-1]: (times n) dt, n steps per cycle.
        return float((self.times * (self.cycle.n_samples - 1)) * self.cycle.dt)

    def one_cycle_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, v, a of the first cycle as the tiled arrays hold them (its last row is the
        next cycle's first), contiguous: what ClosedLoop repeats for `samples` rows."""
        return tuple(np.ascontiguousarray(np.vstack([x[:-1], x[:1]]))
                     for x in (self.cycle.q, self.cycle.v, self.cycle.a))
