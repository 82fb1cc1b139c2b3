"""Running a scenario: `simulate(scenario, controller, plant)` builds the controller in
the C++ core and the plant, runs the closed loop, and returns a Result with the logs and
the metrics. On the "pinocchio" plant the whole loop is one C++ call (GIL released); on
the "mujoco" plant (apfc.mujoco_plant) the same controller drives MuJoCo from Python,
with the same logs."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from apfc import _core, controllers
from apfc.metrics import friction_share, tracking_metrics
from apfc.scenario import Scenario

CONTROLLERS = ("pid", "model_based", "adaptive", "adaptive_robust")
PLANTS = ("pinocchio", "mujoco")
RUNAWAY_SPEED = 1e3  # rad/s or m/s: beyond this a run counts as diverged

SimulationDiverged = _core.SimulationDiverged
"""Raised when a run diverges, on either plant (the MuJoCo plant raises a subclass)."""


@dataclass
class Result:
    """One run: logs at the control instants, and metrics."""

    scenario: str
    controller: str
    plant: str
    joint_names: list[str]
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_d: np.ndarray
    tau: np.ndarray
    tau_F: np.ndarray
    S: np.ndarray
    V: np.ndarray
    estimates: np.ndarray  # (samples, 2 + 10 nv): m, I, theta_FS row-major, theta_FD row-major
    truth: dict
    metrics: dict = field(default_factory=dict)
    v_sw: list = field(default_factory=list)  # the adaptive controller's guess, per joint (+, -)

    @property
    def e(self) -> np.ndarray:
        return self.q - self.q_d

    def estimate_history(self) -> dict[str, np.ndarray]:
        """m^, I^ (samples,), theta^_FS (samples, nv, 8), theta^_FD (samples, nv, 2)."""
        n = len(self.joint_names)
        if self.estimates.shape[1] == 0:
            return {}
        return {
            "m": self.estimates[:, 0],
            "I": self.estimates[:, 1],
            "theta_FS": self.estimates[:, 2:2 + 8 * n].reshape(-1, n, 8),
            "theta_FD": self.estimates[:, 2 + 8 * n:].reshape(-1, n, 2),
        }

    def save(self, directory) -> list[Path]:
        """Write <scenario>_<controller>.npz (all logs) and .json (the metrics)."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        stem = directory / f"{self.scenario}_{self.controller}_{self.plant}"
        arrays = {name: getattr(self, name) for name in
                  ("t", "q", "v", "q_d", "tau", "tau_F", "S", "V", "estimates")}
        np.savez_compressed(stem.with_suffix(".npz"), joint_names=np.array(self.joint_names),
                            **arrays)
        summary = {"scenario": self.scenario, "controller": self.controller, "plant": self.plant,
                   "joint_names": self.joint_names, "metrics": self.metrics, "truth": self.truth}
        stem.with_suffix(".json").write_text(json.dumps(summary, indent=2))
        return [stem.with_suffix(".npz"), stem.with_suffix(".json")]


def build_controller(scenario: Scenario, name: str):
    """The C++ controller `name` with the scenario's gains."""
    robot = scenario.robot_model()
    gains = scenario.controllers
    dt = scenario.timing.control_period
    if name == "pid":
        p = gains.pid
        return controllers.pid(robot.nv, p.Kp, p.Ki, p.Kd, p.integral_limit, dt)
    if name == "model_based":
        return controllers.model_based(robot, gains.Lambda, gains.K_S)
    if name in ("adaptive", "adaptive_robust"):
        a = gains.adaptive
        return controllers.adaptive(
            robot, gains.Lambda, gains.K_S, a.Phi, a.D_FM, a.gamma_m, a.gamma_I, a.Gamma_FS,
            a.Gamma_FD, a.v_sw, adaptation="robust" if name == "adaptive_robust" else "paper",
            friction_velocity=a.friction_velocity, dt=dt, include_C_I=a.include_C_I,
            **a.modifications())
    raise ValueError(f"unknown controller {name!r}; known: {', '.join(CONTROLLERS)}")


def simulate(scenario: Scenario, controller: str = "adaptive", plant: str | None = None) -> Result:
    """Run `controller` on a plant from rest at q_d(0): `plant` is "pinocchio" (the C++
    plant, the whole loop in C++) or "mujoco" (apfc.mujoco_plant: MuJoCo with the same
    friction step, the loop in Python around the same C++ controller); None takes the
    scenario's `plant` field. Raises apfc.SimulationDiverged (naming the time and the
    joint) if the run diverges, on either plant."""
    plant = plant or scenario.plant
    if plant not in PLANTS:
        raise ValueError(f"unknown plant {plant!r}; known: {', '.join(PLANTS)}")
    robot = scenario.robot_model()
    reference = scenario.reference_samples()
    timing = scenario.timing
    law = build_controller(scenario, controller)
    friction = [lugre.core for lugre in scenario.friction_models()]
    truth_FS, truth_FD = scenario.true_friction_parameters()
    truth = (scenario.payload.mass, scenario.payload.inertia, truth_FS, truth_FD)

    if plant == "mujoco":
        from apfc import mujoco_plant

        plant_model = mujoco_plant.MujocoPlant(robot, scenario.payload.mass,
                                               scenario.payload.inertia, friction,
                                               timing.plant_step)
        run_closed_loop = mujoco_plant.run_closed_loop
    else:
        plant_model = _core.PinocchioPlant(robot.core, scenario.payload.mass, scenario.payload.inertia,
                                  friction, timing.plant_step)
        run_closed_loop = _core.run_closed_loop
    plant_model.reset(reference.q[0], np.zeros(robot.nv))
    log = run_closed_loop(
        plant_model, law, reference.q, reference.v, reference.a, timing.control_period,
        timing.substeps, RUNAWAY_SPEED, truth if controller.startswith("adaptive") else None)

    result = Result(
        scenario=scenario.name, controller=controller, plant=plant,
        joint_names=robot.joint_names, truth={
            "m": scenario.payload.mass, "I": scenario.payload.inertia,
            "theta_FS": truth_FS.tolist(), "theta_FD": truth_FD.tolist()},
        **{key: np.asarray(value) for key, value in log.items()})
    if controller.startswith("adaptive"):
        v_sw = controllers.per_joint_rows(scenario.controllers.adaptive.v_sw, robot.nv, 2, "v_sw")
        result.v_sw = v_sw.tolist()
    result.metrics = {
        **tracking_metrics(result.t, result.q, result.q_d),
        "friction_share": friction_share(result.t, result.tau_F, result.tau),
    }
    history = result.estimate_history()
    if history:
        result.metrics["final_estimates"] = {
            "m": float(history["m"][-1]), "I": float(history["I"][-1]),
            "m_true": scenario.payload.mass, "I_true": scenario.payload.inertia,
            "theta_FS": history["theta_FS"][-1].tolist(),
            "theta_FS_true": truth_FS.tolist(),
            "theta_FD": history["theta_FD"][-1].tolist(),
        }
    return result
