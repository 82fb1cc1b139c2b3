"""Joint logs in and out: what an arm's driver records, as CSV or as a ROS 2 bag.

A `JointLog` holds, per sample and by joint name: the time, the measured position, the
measured (or estimated) velocity and the applied torque; optionally the desired state
(position, velocity, and the commanded torque) and the controller's estimates.

`write_log(path, log)` and `read_log(path, joints)` choose the format by the suffix:

- ``.csv``: one header row, then one row per sample (apfc.logs.csv_log documents the
  columns: ``time``, then ``<joint>/position``, ``<joint>/velocity``, ``<joint>/effort``,
  optionally ``<joint>/desired_position``, ``<joint>/desired_velocity``,
  ``<joint>/command_effort`` and ``estimate/<name>``);
- ``.mcap`` or ``.db3``: a ROS 2 bag's storage file (MCAP or sqlite3), written and read
  with the `rosbags` library and its standard ROS 2 Humble type definitions (the same
  definitions as Jazzy's for these types). Three topics, each
  ``sensor_msgs/msg/JointState``: ``/joint_states`` (position, velocity, effort: what the
  arm measured and got), ``/joint_states_desired`` (the reference's position and velocity,
  and the commanded torque as effort) and ``/apfc/estimates`` (the controller's estimates,
  one named entry each, the value in ``position``). A reader also takes a rosbag2
  directory (with its metadata.yaml).

The reader matches joints by name in any order. It refuses, with one line naming the file
and the problem (apfc.errors.LogError): a missing or unreadable file, a bag without
``/joint_states``, a message or a column set that lacks a joint or names an unknown one,
a missing effort field, NaN or infinite values, and a time that does not strictly
increase.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from apfc.errors import LogError

JOINT_STATES = "/joint_states"
DESIRED = "/joint_states_desired"
ESTIMATES = "/apfc/estimates"
FORMATS = (".csv", ".mcap", ".db3")


@dataclass(frozen=True, eq=False)
class JointLog:
    """Samples of one run, joints in `joint_names` order. Arrays (N,) or (N, n)."""

    joint_names: tuple[str, ...]
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    desired_position: np.ndarray | None = None
    desired_velocity: np.ndarray | None = None
    command_effort: np.ndarray | None = None
    estimate_names: tuple[str, ...] = ()
    estimates: np.ndarray | None = None  # (N, len(estimate_names)) at the times t
    source: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if self.n_samples else 0.0

    def has_desired(self) -> bool:
        return self.desired_position is not None


def log_format(path) -> str:
    """The log format of `path` by its suffix (a directory: a rosbag2 bag)."""
    path = Path(path)
    if path.is_dir():
        return "bag"
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise LogError(f"log {path}: unknown format {suffix or '(no suffix)'!r}; "
                       f"give a file ending in {', '.join(FORMATS)}")
    return "csv" if suffix == ".csv" else "bag"


def write_log(path, log: JointLog) -> Path:
    """Write `log` to `path` (.csv, .mcap or .db3); an existing file is replaced."""
    path = Path(path)
    kind = log_format(path) if not path.is_dir() else None
    if kind is None:
        raise LogError(f"log {path}: is a directory; give a file name")
    check_log(log, str(path))
    if kind == "csv":
        from apfc.logs import csv_log

        csv_log.write(path, log)
    else:
        from apfc.logs import bag

        bag.write(path, log)
    return path


def read_log(path, joints, ignore=(), desired: bool = True) -> JointLog:
    """The log at `path`, its joints in the order of `joints` (names). Names in `ignore`
    (joints the scenario locks) may appear and are dropped; any other name is an error.
    desired=False skips a bag's desired-state topic (faster when it is not needed)."""
    path = Path(path)
    if not path.exists():
        raise LogError(f"log {path}: does not exist")
    kind = log_format(path)
    joints = tuple(joints)
    if kind == "csv":
        from apfc.logs import csv_log

        log = csv_log.read(path, joints, tuple(ignore))
    else:
        from apfc.logs import bag

        log = bag.read(path, joints, tuple(ignore), desired=desired)
    check_log(log, str(path))
    return log


def match_names(names, joints, ignore, where: str) -> list[int]:
    """For each name of `joints`, its index in `names`. LogError for a missing joint, an
    unknown name or a repeated one."""
    names = list(names)
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise LogError(f"{where}: joint(s) {', '.join(repeated)} appear more than once")
    missing = [j for j in joints if j not in names]
    if missing:
        raise LogError(f"{where}: missing joint(s) {', '.join(missing)} (it has "
                       f"{', '.join(names) or 'none'})")
    unknown = [n for n in names if n not in joints and n not in ignore]
    if unknown:
        raise LogError(f"{where}: unknown joint(s) {', '.join(unknown)}; the robot's joints "
                       f"are {', '.join(joints)}")
    return [names.index(j) for j in joints]


def check_log(log: JointLog, where: str) -> None:
    """Finite values, shapes that agree, a time that strictly increases."""
    n = len(log.joint_names)
    if log.n_samples < 2:
        raise LogError(f"log {where}: has {log.n_samples} sample(s); at least 2 are needed")
    for name in ("position", "velocity", "effort", "desired_position", "desired_velocity",
                 "command_effort"):
        array = getattr(log, name)
        if array is None:
            continue
        if array.shape != (log.n_samples, n):
            raise LogError(f"log {where}: {name} has shape {array.shape}, expected "
                           f"({log.n_samples}, {n})")
        bad = np.argwhere(~np.isfinite(array))
        if bad.size:
            k, j = bad[0]
            raise LogError(f"log {where}: {name} of joint {log.joint_names[j]} is not finite "
                           f"({array[k, j]}) at sample {k} (t = {log.t[k]:.6g} s)")
    bad = np.flatnonzero(~np.isfinite(log.t))
    if bad.size:
        raise LogError(f"log {where}: time is not finite at sample {bad[0]}")
    steps = np.diff(log.t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        what = "repeats" if steps[k - 1] == 0 else "goes back"
        raise LogError(f"log {where}: time {what} at sample {k} ({log.t[k]!r} s after "
                       f"{log.t[k - 1]!r} s); it must strictly increase")
    if log.estimates is not None:
        if log.estimates.shape != (log.n_samples, len(log.estimate_names)):
            raise LogError(f"log {where}: estimates have shape {log.estimates.shape}, expected "
                           f"({log.n_samples}, {len(log.estimate_names)})")


def from_result(result, reference=None) -> JointLog:
    """What the arm's driver would have recorded in a simulated run (apfc.Result): the
    measured position and velocity (the true ones on a loop without sensing logs), the
    applied torque (the commanded one when not logged), and the desired state (`reference`
    gives the desired velocity) with the commanded torque. The estimates, named."""
    q = result.q_measured if result.q_measured is not None else result.q
    v = result.v_measured if result.v_measured is not None else result.v
    tau = result.tau_applied if result.tau_applied is not None else result.tau
    samples = len(result.t)
    desired_velocity = None
    if reference is not None:
        desired_velocity = np.asarray(reference.v)[:samples]
    names, estimates = estimate_columns(result)
    return JointLog(
        joint_names=tuple(result.joint_names), t=np.asarray(result.t, dtype=float),
        position=np.asarray(q, dtype=float), velocity=np.asarray(v, dtype=float),
        effort=np.asarray(tau, dtype=float), desired_position=np.asarray(result.q_d, dtype=float),
        desired_velocity=desired_velocity, command_effort=np.asarray(result.tau, dtype=float),
        estimate_names=names, estimates=estimates)


def estimate_columns(result) -> tuple[tuple[str, ...], np.ndarray | None]:
    """Names and columns of the adaptive estimates: m, I, <joint>/theta_FS<k>,
    <joint>/theta_FD<k> (docs/method.md §6); none for a controller without estimates."""
    estimates = np.asarray(result.estimates)
    if estimates.ndim != 2 or estimates.shape[1] == 0:
        return (), None
    names = ["m", "I"]
    names += [f"{j}/theta_FS{k}" for j in result.joint_names for k in range(8)]
    names += [f"{j}/theta_FD{k}" for j in result.joint_names for k in range(2)]
    if len(names) != estimates.shape[1]:
        return (), None
    return tuple(names), estimates.astype(float)


__all__ = ["DESIRED", "ESTIMATES", "FORMATS", "JOINT_STATES", "JointLog", "from_result",
           "log_format", "read_log", "write_log"]
