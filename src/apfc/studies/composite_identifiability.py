"""Can two cycles of data identify the payload, and which estimator gets there?
(docs/soak.md, "Why the UR5's Î stayed at 0"; docs/method.md §9.5.)

Runs a variant (default recommended_friction: diagonal gains) for two cycles with ideal
sensing, stepping the C++ controller and plant from Python, and records the composite rows
X_k = (W_k, F[xi_FS]) and the target y_k that the controller forms. Then, on that record:

- the batch weighted least-squares fit of x = (m, I, theta_FS) to y, and of the friction-model
  error alone (F[tau_F] - F[xi_FS] theta_true, with the plant's true friction torque);
- recursive least squares over the rows, started at P = dt Gamma, with the full P and with
  a block-diagonal P (no payload-friction cross terms).

    python -m apfc.studies.composite_identifiability src/apfc/scenario/shipped/ur5.toml
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from apfc import controllers, simulation
from apfc.friction import xi_FS
from apfc.studies import soak
from apfc.scenario import Scenario
from apfc.robot.units import fmt


def record(scenario: Scenario, variant: str, cycles: int = 2):
    document = soak.variant_scenario(scenario, variant, "ideal").model_dump(exclude={"source"})
    document["reference"]["period"] = (document["reference"].get("period")
                                       or document["timing"]["duration"])
    document["timing"]["duration"] = cycles * document["reference"]["period"]
    experiment = Scenario.from_dict(document, source=Path(scenario.source)).build()
    law = experiment.controller("adaptive_paper")
    n, dt = experiment.robot.nv, experiment.timing.control_period
    plant = simulation.build_plant(experiment)  # at rest at q_d(0)
    ref = experiment.reference
    W, eps, estimates, xi, friction = [], [], [], [], []
    a = experiment.scenario.controllers.adaptive
    v_sw = controllers.per_joint_rows(a.v_sw, n, 2, "v_sw")
    desired = a.regressor == "desired"
    for k in range(len(ref.q) - 1):
        m, inertia, theta_FS, _ = law.estimates
        estimates.append((m, inertia, np.array(theta_FS)))
        speed = ref.v[k] if desired else plant.v
        xi.append(np.array([xi_FS(speed[i], (v_sw[i, 0], v_sw[i, 1]))
                            for i in range(n)]))
        tau, _ = law.step(k * dt, plant.q.copy(), plant.v.copy(), ref.q[k], ref.v[k], ref.a[k])
        W.append(np.array(law.composite_regressor))
        eps.append(np.array(law.prediction_error))
        torque = np.zeros(n)
        for _ in range(experiment.timing.substeps):
            plant.substep(tau)
            torque += np.array(plant.friction_torque) / experiment.timing.substeps
        friction.append(torque)
    return experiment, np.array(W), np.array(eps), estimates, np.array(xi), np.array(friction)


def analyse(scenario: Scenario, variant: str = "recommended_friction", skip: float = 0.2,
            cycles: int = 2) -> dict:
    """On the record of `cycles` cycles (the first `skip` seconds left out of the batch fits):
    the law's final (m, I), the batch LS fit of y and of the model error alone, with the
    rows' condition number, and recursive LS with the full and the block-diagonal P."""
    experiment, W, eps, estimates, xi, friction = record(scenario, variant, cycles)
    a = experiment.scenario.controllers.adaptive
    n, dt = experiment.robot.nv, experiment.timing.control_period
    beta = -np.expm1(-dt / a.composite_time_constant)
    phi, state = np.zeros_like(xi), np.zeros_like(xi[0])
    for k in range(len(xi)):  # F[xi_FS], the controller's filter
        state = state + beta * (xi[k] - state)
        phi[k] = state
    # y as the controller forms it: W p^_k + phi theta^_k - eps_k (estimates before the step)
    y = np.array([W[k] @ np.array(estimates[k][:2]) + np.einsum("ij,ij->i", phi[k], estimates[k][2])
                  - eps[k] for k in range(len(W))])
    filtered_friction, state = np.zeros_like(friction), np.zeros(n)
    for k in range(1, len(friction)):  # acted over the previous period, like tau
        state = state + beta * (friction[k - 1] - state)
        filtered_friction[k] = state
    model_error = filtered_friction - np.einsum("kij,ij->ki", phi, experiment.true_theta_FS)
    R = np.asarray(a.composite_weight, float) * np.ones(n)
    N = 2 + 8 * n
    X = np.zeros((len(W), n, N))
    X[:, :, :2] = W
    for i in range(n):
        X[:, i, 2 + 8 * i:2 + 8 * (i + 1)] = phi[:, i]
    start = int(round(skip / dt))

    def batch(target):
        rows = X[start:].transpose(1, 0, 2).reshape(-1, N) * np.sqrt(np.repeat(R, len(W) - start))[:, None]
        keep = np.abs(rows).sum(axis=0) > 0
        solution, *_ = np.linalg.lstsq(rows[:, keep], target[start:].T.reshape(-1)
                                       * np.sqrt(np.repeat(R, len(W) - start)), rcond=None)
        singular = np.linalg.svd(rows[:, keep], compute_uv=False)
        return solution[:2], singular[0] / singular[-1]

    fit, condition = batch(y)
    bias, _ = batch(model_error)
    P0 = dt * np.concatenate([[a.gamma_m, a.gamma_I],
                              controllers.per_joint_rows(a.Gamma_FS, n, 8, "Gamma_FS").ravel()])
    blocks = np.zeros((N, N), bool)  # the block-diagonal pattern: (m, I), then each joint's 8
    blocks[:2, :2] = True
    for i in range(n):
        blocks[2 + 8 * i:2 + 8 * (i + 1), 2 + 8 * i:2 + 8 * (i + 1)] = True
    recursive = {}
    for name, pattern in (("full P", np.ones((N, N), bool)), ("block-diagonal P", blocks)):
        P, x = np.diag(P0 + 1e-15), np.zeros(N)
        for k in range(len(W)):
            for i in range(n):  # one row at a time, weight R_i, P kept to the pattern
                row = X[k, i]
                u = P @ row
                d = 1.0 / R[i] + row @ u
                x = x - u * (row @ x - y[k, i]) / d
                P = P - pattern * np.outer(u, u) / d
        recursive[name] = x
    return {"truth": np.array([scenario.payload.mass, scenario.payload.inertia]),
            "unknowns": N, "condition": condition, "final": np.array(estimates[-1][:2]),
            "fit": fit, "bias": bias, "recursive": recursive,
            "rows": X, "y": y, "weight": R, "start": start, "P0": P0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--variant", default="recommended_friction")
    parser.add_argument("--skip", type=float, default=0.2, help="seconds left out at the start")
    args = parser.parse_args()
    scenario = Scenario.from_toml(args.scenario)
    found = analyse(scenario, args.variant, args.skip)
    truth = found["truth"]
    print(f"{scenario.name}, {args.variant}, two cycles, {found['unknowns']} unknowns, "
          f"condition {fmt(found['condition'], 3)}")

    def errors(x, minus=1.0):  # the relative errors of m and I
        return (f"m {fmt(x[0] / truth[0] - minus, 3, signed=True)}  "
                f"I {fmt(x[1] / truth[1] - minus, 3, signed=True)}")
    print(f"  the law in the loop:          {errors(found['final'])}")
    print(f"  batch LS of the loop's y:     {errors(found['fit'])}")
    print(f"  batch LS of the model error:  {errors(found['bias'], 0.0)}  (its bias alone)")
    for name, x in found["recursive"].items():
        print(f"  recursive LS, {name + ':':17s} {errors(x)}")


if __name__ == "__main__":
    main()
