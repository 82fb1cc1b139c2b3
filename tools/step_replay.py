"""Open-loop replay of the controllers' steps, to compare two builds of the core (issue 23):
the same inputs for every build, so that a change of rounding in a law shows in its own
outputs and is not grown by the plant (docs/performance.md, "The runs are the same").

    python tools/step_replay.py record FILE.npz      # on each build
    python tools/step_replay.py compare A.npz B.npz  # bit for bit, or max |diff| / max |x|

Each law (the paper's, recommended_gradient, the recommended variant with either form of
its least-squares gain, and the default law "adaptive") steps through STEPS steps along the
shipped scenario's reference of paper_scara and panda, with a seeded tracking error
(q + N(0, 2e-3), v + N(0, 2e-2)); tau and the estimates of every step are recorded.
"""
import sys
import numpy as np
from apfc.studies import bench, soak
from apfc.simulation import build_controller

LAWS = ("paper", "gradient", "least_squares", "information")
STEPS = 3000


def laws(scenario):
    for law in LAWS:
        if law == "paper":
            yield law, build_controller(scenario, "adaptive_paper")
        elif law == "gradient":
            variant = soak.variant_scenario(scenario, "recommended_gradient", "coarse")
            yield law, variant.build().controller("adaptive_paper")
        else:
            yield law, bench._recommended_with_gain(scenario, law)
    yield "default", build_controller(scenario, "adaptive")


def record(path):
    out = {}
    for robot in ("scara", "panda"):
        scenario = bench.scenario_for(robot)
        ref = scenario.reference_samples()
        rng = np.random.default_rng(7)
        K = min(STEPS, ref.q.shape[0])
        q = ref.q[:K] + rng.normal(scale=2e-3, size=ref.q[:K].shape)
        v = ref.v[:K] + rng.normal(scale=2e-2, size=ref.q[:K].shape)
        for law, c in laws(scenario):
            taus, ests = [], []
            for k in range(K):
                tau, status = c.step(1e-3 * k, q[k], v[k], ref.q[k], ref.v[k], ref.a[k])
                taus.append(tau.copy())
                ests.append(c.estimates_vector().copy())
            out[f"{robot}.{law}.tau"] = np.array(taus)
            out[f"{robot}.{law}.est"] = np.array(ests)
    np.savez(path, **out)


def compare(a, b):
    A, B = np.load(a), np.load(b)
    for key in A.files:
        x, y = A[key], B[key]
        same = np.array_equal(x, y)
        rel = np.abs(x - y).max() / max(np.abs(x).max(), 1e-300)
        print(f"{key:28s} {'bit for bit' if same else f'max |diff| / max |x| = {rel:.2e}'}")


if __name__ == "__main__":
    record(sys.argv[2]) if sys.argv[1] == "record" else compare(sys.argv[2], sys.argv[3])
