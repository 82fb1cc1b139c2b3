"""Where the adaptive law's torque variation comes from (docs/soak.md): a short soak run
through apfc.simulate (every sample logged), the torque's total variation split into the
feedback -K_S S, the switching term -(tau^_FD + D_FM) sat(S/Phi), and the rest (Y_R, the
payload and friction compensation), for PID and an adaptive variant, under each sensing.

    python -m apfc.studies.soak_torque_variation src/apfc/scenario/shipped/paper_scara.toml \\
        --seconds 60 --variants recommended,composite_explicit
"""

from __future__ import annotations

import argparse

import numpy as np

from apfc import controllers
from apfc.studies import soak
from apfc.scenario import Scenario
from apfc.simulation import simulate
from apfc.robot.units import fmt


def variation(x: np.ndarray) -> float:
    return float(np.abs(np.diff(x, axis=0)).sum())


def shares(scenario: Scenario, variant: str, sensing: str, seconds: float, tau_max) -> dict:
    run_scenario = soak.soak_scenario(scenario, variant, sensing, seconds / 3600.0, tau_max)
    result = simulate(run_scenario, "adaptive_paper")
    n = result.q.shape[1]
    gains = run_scenario.controllers
    K_S = controllers.per_joint(gains.K_S, n, "K_S")
    Phi = controllers.per_joint(gains.adaptive.Phi, n, "Phi")
    D_FM = controllers.per_joint(gains.adaptive.D_FM, n, "D_FM")
    # The logs hold the estimates before each step's update; the torque used the updated
    # ones, so the split is exact up to one step's change of theta^_FD.
    theta_FD = result.estimates[:, 2 + 8 * n:].reshape(-1, n, 2)
    speed = (np.abs(run_scenario.build().reference.v) if gains.adaptive.regressor == "desired"
             else np.abs(result.v_measured))
    feedback = -K_S * result.S
    switching = -(theta_FD[:, :, 0] + theta_FD[:, :, 1] * speed + D_FM) * np.clip(
        result.S / Phi, -1.0, 1.0)
    rest = result.tau - feedback - switching
    return {"applied": variation(result.tau_applied), "feedback": variation(feedback),
            "switching": variation(switching), "rest": variation(rest),
            "E_A": float(np.abs(result.e).mean())}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--variants", default="recommended,composite_explicit")
    parser.add_argument("--sensing", default="ideal,good,coarse")
    args = parser.parse_args(argv)
    scenario = Scenario.from_toml(args.scenario)
    tau_max = soak.torque_limits(scenario)
    print(f"{'sensing':8s} {'controller':20s} {'TV/PID':>7s} {'-K_S S':>8s} {'switching':>9s} "
          f"{'rest':>8s} {'E_A':>9s}   (shares of the summed parts' TV)")
    for sensing in args.sensing.split(","):
        pid = simulate(soak.soak_scenario(scenario, "pid", sensing, args.seconds / 3600.0,
                                          tau_max), "pid")
        reference = variation(pid.tau_applied)
        print(f"{sensing:8s} {'pid':20s} {fmt(1.0):>7} {'':8s} {'':9s} {'':8s} "
              f"{fmt(np.abs(pid.e).mean(), 3):>9}")
        for variant in args.variants.split(","):
            s = shares(scenario, variant, sensing, args.seconds, tau_max)
            parts = s["feedback"] + s["switching"] + s["rest"]
            print(f"{sensing:8s} {variant:20s} {fmt(s['applied'] / reference, 3):>7} "
                  f"{fmt(s['feedback'] / parts, 3):>8} {fmt(s['switching'] / parts, 3):>9} "
                  f"{fmt(s['rest'] / parts, 3):>8} {fmt(s['E_A'], 3):>9}")


if __name__ == "__main__":
    main()
