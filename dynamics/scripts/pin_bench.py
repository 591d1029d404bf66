#!/usr/bin/env python3
"""Times Pinocchio (PyPI `pin`) on OUR A1 URDF, µs per call with the Python call overhead
subtracted; prints ONE JSON object. Called by `examples/bench.rs --pinocchio` between its own
runs so that both are measured in the same machine phase.

    python3 dynamics/scripts/pin_bench.py [calls]
"""
import json
import os
import sys
import time

import numpy as np
import pinocchio as pin

HERE = os.path.dirname(os.path.abspath(__file__))
model = pin.buildModelFromUrdf(os.path.join(HERE, "..", "urdf", "a1.urdf"), pin.JointModelFreeFlyer())
model.armature[6:] = 0.01
data = model.createData()
fids = [model.getFrameId(n) for n in ["FR_foot", "FL_foot", "RR_foot", "RL_foot"]]
calls = int(sys.argv[1]) if len(sys.argv) > 1 else 10000
rng = np.random.default_rng(1)
q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
v, a = rng.normal(size=model.nv), rng.normal(size=model.nv)
tau = np.concatenate([np.zeros(6), rng.uniform(-20, 20, 12)])


def bench(f):
    runs = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(calls):
            f()
        runs.append((time.perf_counter() - t) / calls * 1e6)
    return float(np.median(runs))


overhead = bench(lambda: pin.neutral(model))
# FK of the feet = forwardKinematics + 4 frame updates; each frame update is one SE3 product, so
# its cost through Python is almost all call overhead: count it as 4 × (update − overhead).
frame = bench(lambda: pin.updateFramePlacement(model, data, fids[0]))
print(json.dumps({
    "rnea_us": bench(lambda: pin.rnea(model, data, q, v, a)) - overhead,
    "crba_us": bench(lambda: pin.crba(model, data, q)) - overhead,
    "aba_us": bench(lambda: pin.aba(model, data, q, v, tau)) - overhead,
    "fk_feet_us": bench(lambda: pin.forwardKinematics(model, data, q)) - overhead + 4 * max(frame - overhead, 0.0),
    "rnea_derivatives_us": bench(lambda: pin.computeRNEADerivatives(model, data, q, v, a)) - overhead,
    "aba_derivatives_us": bench(lambda: pin.computeABADerivatives(model, data, q, v, tau)) - overhead,
    "python_call_overhead_us": overhead,
}))
