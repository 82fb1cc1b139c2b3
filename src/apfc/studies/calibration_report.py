"""The calibration figures of a scenario file, recomputed: what its comments quote.

    python -m apfc.studies.calibration_report src/apfc/scenario/shipped/panda.toml [--plant mujoco]

Prints, on the scenario's reference:
- payload mass / links' mass, payload inertia / links' inertia (apfc.studies.reproduce.calibration);
- the mean loaded joint inertia H_ii along the reference and K_S / H_ii (the bandwidth);
- the mean of sum_i Y_i^2 / K_S,i for Y_m and Y_I, and the adaptation rates the file's
  gamma_m and gamma_I give with it;
- the friction share of the effort of every controller;
- E_A of the PID for T_i in {0.01, 0.02, 0.05, 0.1, 0.2, 0.5, inf} (K_I = K_P / T_i),
  and whether its integral limit binds.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from apfc.controllers import per_joint
from apfc.studies.reproduce import calibration, run_all
from apfc.scenario import Scenario
from apfc.simulation import SimulationDiverged, simulate
from apfc.robot.units import fmt

T_I_GRID = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, math.inf)


def loaded_inertia_and_excitation(scenario: Scenario, stride: int = 10):
    """Mean diag H (with the true payload), mean sum_i Y_m,i^2/K_S,i and Y_I likewise,
    along the reference with e = 0 (qr = q_d)."""
    robot = scenario.robot_model()
    reference = scenario.reference_samples()
    K_S = per_joint(scenario.controllers.K_S, robot.nv, "K_S")
    m, I = scenario.payload.mass, scenario.payload.inertia
    H, ym, yi = [], [], []
    for q, v, a in zip(reference.q[::stride], reference.v[::stride], reference.a[::stride]):
        terms = robot.terms(q, v)
        H.append(np.diag(terms.H_R + m * terms.H_m + I * terms.H_I))
        _, Y_m, Y_I = robot.regressors(q, v, vr=v, ar=a)
        ym.append(np.sum(Y_m**2 / K_S))
        yi.append(np.sum(Y_I**2 / K_S))
    return np.mean(H, axis=0), float(np.mean(ym)), float(np.mean(yi))


def with_integral_time(scenario: Scenario, T_i: float) -> Scenario:
    document = scenario.model_dump(exclude={"source"})
    pid = document["controllers"]["pid"]
    Kp = per_joint(pid["Kp"], scenario.robot_model().nv, "Kp")
    pid["Ki"] = [0.0] * len(Kp) if math.isinf(T_i) else (Kp / T_i).tolist()
    return Scenario.from_dict(document, source=scenario.source)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", help="scenario TOML file")
    parser.add_argument("--plant", default=None, choices=("pinocchio", "mujoco"),
                        help="the simulated arm (default: the scenario's)")
    args = parser.parse_args(argv)
    try:
        return report(Scenario.from_toml(args.scenario), args.plant)
    except ValueError as error:
        print(f"calibration_report: error: {error}", file=sys.stderr)
        return 2


def report(scenario: Scenario, plant: str | None) -> int:
    """Print the report; a diverging controller is named, and the report goes on."""
    robot = scenario.robot_model()
    np.set_printoptions(precision=3, suppress=True, linewidth=120)

    H, ym, yi = loaded_inertia_and_excitation(scenario)
    K_S = per_joint(scenario.controllers.K_S, robot.nv, "K_S")
    a = scenario.controllers.adaptive
    print(f"scenario {scenario.name} ({', '.join(robot.joint_names)})")
    print(f"  mean loaded H_ii   {H}")
    print(f"  K_S / H_ii [rad/s] {K_S / H}")
    print(f"  mean sum Y_m^2/K_S {fmt(ym)} -> gamma_m rate {fmt(a.gamma_m * ym, 3)} /s")
    print(f"  mean sum Y_I^2/K_S {fmt(yi)} -> gamma_I rate {fmt(a.gamma_I * yi, 3)} /s")

    results, diverged = run_all(scenario, plant)
    for name, message in diverged.items():
        print(f"  {name}: diverged ({message})")
    c = calibration(scenario, results)
    print(f"  payload mass / links' mass       {fmt(c['payload_mass_ratio'], 3)} "
          f"({scenario.payload.mass} / {fmt(c['link_mass'])} kg)")
    print(f"  payload inertia / links' inertia {fmt(c['payload_inertia_ratio'], 3)} "
          f"({scenario.payload.inertia} / {fmt(c['link_inertia'])} kg m^2)")
    print("  friction share of the effort     " + ", ".join(
        f"{name} {fmt(share, 3)}" for name, share in c["friction_share_by_controller"].items()))
    print("  E_A              " + ", ".join(
        f"{name} {fmt(r.metrics['E_A'], 5)}" for name, r in results.items()))

    print("PID integral time T_i (K_I = K_P / T_i):")
    pid = scenario.controllers.pid
    limit = per_joint(pid.integral_limit, robot.nv, "integral_limit")
    for T_i in T_I_GRID:
        try:
            result = simulate(with_integral_time(scenario, T_i), "pid", plant)
        except SimulationDiverged as error:
            print(f"  T_i = {T_i:<5}: diverged ({error})")
            continue
        Ki = 0.0 if math.isinf(T_i) else per_joint(pid.Kp, robot.nv, "Kp") / T_i
        integral = np.abs(Ki * np.cumsum(result.q - result.q_d, axis=0)
                          * scenario.timing.control_period).max(axis=0)
        binds = bool(np.any(integral > limit))
        print(f"  T_i = {T_i:<5}: E_A {fmt(result.metrics['E_A'], 5)}"
              f"{'  (the unclamped integral would exceed the limit)' if binds else ''}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
