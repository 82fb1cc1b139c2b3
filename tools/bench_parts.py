"""Where the recommended law's step spends its time: the soak's variants that add one part
of the law at a time (docs/method.md §9), on apfc bench's states, interleaved per repeat in
one process, each as a ratio to the paper's law of the same repeats.

    python tools/bench_parts.py REPEATS ITERATIONS [scara,panda]
"""
import sys

import numpy as np

from apfc import _core
from apfc.scenario import Scenario
from apfc.studies import bench, soak

repeats, iterations = int(sys.argv[1]), int(sys.argv[2])
robots = sys.argv[3].split(",") if len(sys.argv) > 3 else ["scara", "panda"]

def build(scenario, name, **over):
    s = soak.variant_scenario(scenario, name, "coarse")
    if over:
        doc = s.model_dump(exclude={"source"})
        doc["controllers"]["adaptive"].update(over)
        s = Scenario.from_dict(doc, source=s.source)
    return s.build().controller("adaptive_paper")

for name in robots:
    rng = np.random.default_rng(bench.SEED)
    scenario = bench.scenario_for(name)
    q, v, q_d, v_d, a_d = bench._states(scenario, rng)
    laws = {
        "paper": build(scenario, "paper"),
        "desired": build(scenario, "desired"),
        "composite(meas.reg, grad)": build(scenario, "composite"),
        "recommended_gradient": build(scenario, "recommended_gradient"),
        "recommended_friction": build(scenario, "recommended_friction"),
        "recommended": build(scenario, "recommended"),
        "recommended w/o forgetting": build(scenario, "recommended", composite_forgetting=0.0),
    }
    times = {k: [] for k in laws}
    for _ in range(repeats):  # interleaved
        for k, c in laws.items():
            times[k] += _core.bench.controller_step_us(c, q, v, q_d, v_d, a_d, 1, iterations)
    base = np.median(times["paper"])
    print(f"{name}: (median of {repeats} x {iterations} steps)")
    for k in laws:
        t = np.median(times[k])
        print(f"  {k:30s} {t:7.3f} us  {t / base:5.2f}x paper")
