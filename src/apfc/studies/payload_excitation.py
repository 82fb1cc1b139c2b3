"""How well a scenario's reference excites its payload, against the friction model's error.

The default law regresses the payload (m, I) and the two-line friction theta_FS together
(docs/method.md §9.5). Even with exact data, a parameter whose torque along the motion is
nearly a combination of the other columns cannot be told apart from them, and the part of
the true friction that the two lines cannot represent (LuGre's Stribeck curve, §3) then
lands on it. This study measures that floor with no controller in the loop: the batch
least-squares fit of the law's model,

    tau - Y_R = m Y_m + I Y_I + sum_j xi_FS(q_d,j') theta_FS,j,

to the exact torque of the desired motion (the true payload, the true static friction
tau_FS(q_d') of each joint's LuGre model, §2), every sample of the reference over the
scenario's duration stacked over the joints. Its errors on m and I are what the structure of the
problem allows at best; a law fed noisy, filtered and delayed data does not do better.

For each of m and I it also reports the rms torque that no other column can take (the
column's residual after projecting out all the others, times the true value) against the
rms of the friction the two lines leave (the fit's residual): below 1, the friction
model's own error is larger than all that is left of the parameter's signature.

    python -m apfc.studies.payload_excitation SCENARIO.toml [...]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from apfc.friction import xi_FS
from apfc.robot.units import fmt
from apfc.scenario import Scenario


def regression_rows(scenario: Scenario):
    """(columns, target): the law's regressor columns (Y_m, Y_I, then 8 theta_FS columns
    per joint on that joint's rows) and the exact torque tau - Y_R they should explain,
    stacked over the reference's samples over the scenario's duration and the joints
    (a joint's rows where it is at rest left out)."""
    experiment = scenario.build()
    robot = scenario.robot_model()
    samples = scenario.reference_samples()
    n = robot.nv
    q, v, a = samples.q, samples.v, samples.a
    T = q.shape[0]
    columns = np.zeros((T, n, 2 + 8 * n))
    friction = np.empty((T, n))
    for k in range(T):
        _, Y_m, Y_I = robot.regressors(q[k], v[k], v[k], a[k])
        columns[k, :, 0], columns[k, :, 1] = Y_m, Y_I
    for j, lugre in enumerate(experiment.friction):
        columns[:, j, 2 + 8 * j: 10 + 8 * j] = xi_FS(v[:, j], tuple(experiment.v_sw[j]))
        friction[:, j] = lugre.static_torque(v[:, j])
    truth = np.array([scenario.payload.mass, scenario.payload.inertia])
    target = columns[:, :, :2] @ truth + friction
    # A joint at rest holds a torque its bristles set (anywhere in [-Fs, Fs], §2), not the
    # static curve: its rows at v = 0 are left out.
    moving = (v != 0.0).reshape(T * n)
    return columns.reshape(T * n, -1)[moving], target.reshape(T * n)[moving], truth


def _residual(matrix, vector):
    solution = np.linalg.lstsq(matrix, vector, rcond=None)[0]
    return vector - matrix @ solution


def excitation(scenario: Scenario) -> dict:
    """{"m_error", "I_error": the batch fit's relative errors; "m_ratio", "I_ratio": the
    parameter's own rms torque over the friction model's residual rms; "residual_rms"}.
    Columns that are zero throughout (a joint that never moves) are left out."""
    X, y, truth = regression_rows(scenario)
    used = np.flatnonzero(np.abs(X).max(axis=0) > 0.0)
    X = X[:, used]
    fit = np.linalg.lstsq(X, y, rcond=None)[0]
    residual_rms = float(np.sqrt(np.mean((y - X @ fit) ** 2)))
    out = {"residual_rms": residual_rms}
    for index, name in enumerate(("m", "I")):
        position = int(np.flatnonzero(used == index)[0]) if index in used else None
        if position is None:
            out[f"{name}_error"], out[f"{name}_ratio"] = float("nan"), 0.0
            continue
        others = np.delete(X, position, axis=1)
        own = _residual(others, X[:, position]) * truth[index]
        out[f"{name}_error"] = float(fit[position] / truth[index] - 1.0)
        own_rms = float(np.sqrt(np.mean(own ** 2)))
        out[f"{name}_ratio"] = own_rms / residual_rms if residual_rms > 0 else float("inf")
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="+")
    args = parser.parse_args(argv)
    for path in args.scenarios:
        result = excitation(Scenario.from_toml(path))
        print(f"{path}: batch fit m {fmt(100 * result['m_error'])} %, I "
              f"{fmt(100 * result['I_error'])} %; own torque over the friction model's "
              f"residual: m {fmt(result['m_ratio'])}, I {fmt(result['I_ratio'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
