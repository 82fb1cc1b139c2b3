"""A recorded motion as a reference (`[reference] kind = "log"` in a scenario).

The log's time is shifted to start at 0 and the positions are resampled onto the control
period's grid (linear interpolation). `source = "measured"` takes the measured positions,
smoothed by a zero-phase 4th-order Butterworth low-pass at `cutoff` Hz (so that encoder
steps do not become velocity and acceleration spikes), then v and a as their
second-order finite differences (numpy.gradient); `source = "desired"` takes the log's
desired position, and its desired velocity when present (a from its difference).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfiltfilt

from apfc import trajectory
from apfc.errors import LogError
from apfc.logs import read_log


def reference_from_log(path, joints, dt: float, duration: float, source: str = "measured",
                       cutoff: float = 10.0, ignore=()) -> trajectory.Reference:
    log = read_log(path, joints, ignore)
    if log.duration + 1e-9 < duration:
        raise LogError(f"log {path}: lasts {log.duration:.6g} s, shorter than "
                       f"timing.duration = {duration:g} s")
    steps = int(round(duration / dt))
    grid = dt * np.arange(steps + 1)
    t = log.t - log.t[0]
    if source == "desired":
        if log.desired_position is None:
            raise LogError(f"log {path}: has no desired state (reference.source = \"desired\"); "
                           "use source = \"measured\"")
        q = _resample(grid, t, log.desired_position)
        v = (_resample(grid, t, log.desired_velocity) if log.desired_velocity is not None
             else np.gradient(q, dt, axis=0, edge_order=2))
    else:
        rate = 1.0 / float(np.median(np.diff(t)))
        if not 0 < cutoff < rate / 2:
            raise LogError(f"log {path}: reference.cutoff {cutoff} Hz must be between 0 and "
                           f"half the log's sample rate ({rate / 2:.4g} Hz)")
        smooth = sosfiltfilt(butter(4, cutoff, fs=rate, output="sos"), log.position, axis=0)
        q = _resample(grid, t, smooth)
        v = np.gradient(q, dt, axis=0, edge_order=2)
    a = np.gradient(v, dt, axis=0, edge_order=2)
    return trajectory.Reference(grid, q, v, a)


def _resample(grid, t, values):
    return np.column_stack([np.interp(grid, t, values[:, j]) for j in range(values.shape[1])])
