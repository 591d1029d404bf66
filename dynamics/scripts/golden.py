#!/usr/bin/env python3
"""Golden values from Pinocchio for the dynamics crate's tests (dev tool; CI never runs it).

Loads OUR URDF (dynamics/urdf/a1.urdf) with a free-flyer root, sets the armature the crate uses
(robot::ARMATURE = 0.01 on every joint), evaluates at seeded random states:
  foot positions, foot world-aligned Jacobians and J̇v (drift), RNEA, nonlinear effects, CRBA,
  ABA, RNEA and ABA derivatives (computeRNEADerivatives / computeABADerivatives), and stance dynamics / impact map for a random stance set (KKT solved with numpy from
  Pinocchio's M, b, J and J̇v),
and writes dynamics/tests/data/golden.json. Model order (Pinocchio's) is recorded as `joint_names`.

    pip install pin==4.1.0 numpy
    python3 dynamics/scripts/golden.py            # writes the data file
    python3 dynamics/scripts/golden.py --time     # also times Pinocchio (µs per call)
"""
import json
import os
import sys
import time

import numpy as np
import pinocchio as pin

HERE = os.path.dirname(os.path.abspath(__file__))
URDF = os.path.join(HERE, "..", "urdf", "a1.urdf")
OUT = os.path.join(HERE, "..", "tests", "data", "golden.json")
ARMATURE = 0.01
FEET = ["FR_foot", "FL_foot", "RR_foot", "RL_foot"]  # SDK leg order
N_STATES = 20


def load():
    model = pin.buildModelFromUrdf(URDF, pin.JointModelFreeFlyer())
    model.armature[6:] = ARMATURE
    return model


def random_state(model, rng):
    q = np.zeros(model.nq)
    q[:3] = rng.uniform(-1, 1, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    q[7:] = rng.uniform(lo, hi)
    v = rng.normal(size=model.nv)
    a = rng.normal(size=model.nv)
    tau = np.concatenate([np.zeros(6), rng.uniform(-20, 20, model.nv - 6)])
    return q, v, a, tau


def feet_terms(model, data, fids, q, v):
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    pos = [data.oMf[f].translation.copy() for f in fids]
    wa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    drift = np.concatenate([pin.getFrameClassicalAcceleration(model, data, f, wa).linear for f in fids])
    vel = np.concatenate([pin.getFrameVelocity(model, data, f, wa).linear for f in fids])
    pin.computeJointJacobians(model, data, q)
    jac = np.vstack([pin.getFrameJacobian(model, data, f, wa)[:3] for f in fids])
    return pos, vel, jac, drift


def main():
    model = load()
    data = model.createData()
    fids = [model.getFrameId(n) for n in FEET]
    rng = np.random.default_rng(20261212)
    states = []
    for s in range(N_STATES):
        q, v, a, tau = random_state(model, rng)
        pos, vel, jac, drift = feet_terms(model, data, fids, q, v)
        rnea = pin.rnea(model, data, q, v, a).copy()
        nle = pin.nonLinearEffects(model, data, q, v).copy()
        m = pin.crba(model, data, q).copy()
        m = np.triu(m) + np.triu(m, 1).T
        ddq = pin.aba(model, data, q, v, tau).copy()
        mask = int(rng.integers(1, 16))
        rows = [3 * i + c for i in range(4) if mask >> i & 1 for c in range(3)]
        jc = jac[rows]
        k = len(rows)
        kkt = np.block([[m, jc.T], [jc, np.zeros((k, k))]])
        sol = np.linalg.solve(kkt, np.concatenate([tau - nle, -drift[rows]]))
        stance_ddq, force = sol[: model.nv], np.zeros(12)
        force[rows] = -sol[model.nv:]
        minv = np.linalg.inv(m)
        g = jc @ minv @ jc.T
        impulse = np.zeros(12)
        lam = -np.linalg.solve(g, jc @ v)
        impulse[rows] = lam
        v_plus = v + minv @ jc.T @ lam
        com = pin.centerOfMass(model, data, q).copy()
        states.append({
            "q": q.tolist(), "v": v.tolist(), "a": a.tolist(), "tau": tau.tolist(),
            "foot_positions": np.concatenate(pos).tolist(), "foot_velocities": vel.tolist(),
            "foot_jacobians": jac.flatten().tolist(), "foot_drift": drift.tolist(),
            "rnea": rnea.tolist(), "nle": nle.tolist(), "mass_matrix": m.flatten().tolist(),
            "aba": ddq.tolist(), "stance_mask": mask, "stance_ddq": stance_ddq.tolist(),
            "stance_force": force.tolist(), "impact_v_plus": v_plus.tolist(), "impact_impulse": impulse.tolist(),
            "com": com.tolist(),
        })
    out = {
        "source": f"pinocchio {pin.__version__}, {os.path.basename(URDF)}, free-flyer, armature {ARMATURE}",
        "joint_names": [model.names[i] for i in range(2, model.njoints)],
        "total_mass": float(sum(model.inertias[i].mass for i in range(model.njoints))),
        "nq": model.nq, "nv": model.nv, "states": states,
    }
    out["arm"] = arm_golden(rng)
    out["lie"] = lie_golden(model, rng)
    # Last, so that the random stream of the sections above is unchanged.
    out["derivatives"] = derivatives_golden(model, data, rng)
    with open(OUT, "w") as f:
        json.dump(out, f, separators=(",", ":"))
    print(f"wrote {OUT}: {len(states)} states, {os.path.getsize(OUT)} bytes")
    if "--time" in sys.argv:
        time_pinocchio(model, data, fids, rng)


def derivatives_golden(model, data, rng, n=4):
    """computeRNEADerivatives and computeABADerivatives (tangent-space q derivatives) at n states."""
    out = []
    sym = lambda m: np.triu(m) + np.triu(m, 1).T
    for _ in range(n):
        q, v, a, tau = random_state(model, rng)
        dq, dv, _ = pin.computeRNEADerivatives(model, data, q, v, a)
        dq, dv = dq.copy(), dv.copy()
        aq, av, minv = pin.computeABADerivatives(model, data, q, v, tau)
        out.append({"q": q.tolist(), "v": v.tolist(), "a": a.tolist(), "tau": tau.tolist(),
                    "rnea_dq": dq.flatten().tolist(), "rnea_dv": dv.flatten().tolist(),
                    "aba_dq": aq.flatten().tolist(), "aba_dv": av.flatten().tolist(),
                    "minv": sym(minv).flatten().tolist()})
    return out


def lie_golden(model, rng):
    """SE(3) exp/log/Jexp6/Jlog6 and the configuration-space integrate/difference."""
    twists, configs = [], []
    for scale in (1e-7, 1e-3, 0.3, 1.0, 2.5):
        xi = rng.normal(size=6) * scale
        m = pin.exp6(pin.Motion(xi))
        twists.append({"xi": xi.tolist(), "rotation": m.rotation.flatten().tolist(),
                       "translation": m.translation.tolist(),
                       "jexp6": pin.Jexp6(pin.Motion(xi)).flatten().tolist(),
                       "jlog6": pin.Jlog6(m).flatten().tolist()})
    for _ in range(5):
        q0, v, _, _ = random_state(model, rng)
        q1 = pin.integrate(model, q0, v)
        q2, _, _, _ = random_state(model, rng)
        configs.append({"q0": q0.tolist(), "v": v.tolist(), "integrate": q1.tolist(),
                        "q2": q2.tolist(), "difference": pin.difference(model, q0, q2).tolist()})
    return {"twists": twists, "configs": configs}


def arm_golden(rng):
    """A non-A1 tree (tests/data/arm.urdf): fixed joints with rpy, an oblique continuous axis."""
    model = pin.buildModelFromUrdf(os.path.join(HERE, "..", "tests", "data", "arm.urdf"), pin.JointModelFreeFlyer())
    data = model.createData()
    states = []
    for _ in range(5):
        # Our layout has one angle per continuous joint; Pinocchio's has (cos, sin).
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        q[3:7] /= np.linalg.norm(q[3:7])
        ours = list(q[:7])
        for j in range(2, model.njoints):
            jm = model.joints[j]
            if jm.nq == 2:
                theta = rng.uniform(-3, 3)
                q[jm.idx_q:jm.idx_q + 2] = [np.cos(theta), np.sin(theta)]
                ours.append(theta)
            else:
                ours.append(q[jm.idx_q])
        v, a = rng.normal(size=model.nv), rng.normal(size=model.nv)
        tau = rng.normal(size=model.nv)
        m = pin.crba(model, data, q).copy()
        m = np.triu(m) + np.triu(m, 1).T
        states.append({"q": ours, "v": v.tolist(), "a": a.tolist(), "tau": tau.tolist(),
                       "rnea": pin.rnea(model, data, q, v, a).tolist(), "mass_matrix": m.flatten().tolist(),
                       "aba": pin.aba(model, data, q, v, tau).tolist()})
    return {"joint_names": [model.names[i] for i in range(2, model.njoints)], "states": states}


def time_pinocchio(model, data, fids, rng, calls=20000):
    """µs per call through Python, with the cost of an empty binding call subtracted."""
    qs = [random_state(model, rng) for _ in range(100)]
    q, v, a, tau = qs[0]

    def bench(f):
        best = []
        for _ in range(5):
            t = time.perf_counter()
            for _ in range(calls):
                f()
            best.append((time.perf_counter() - t) / calls * 1e6)
        return float(np.median(best))

    overhead = bench(lambda: pin.neutral(model))
    res = {
        "rnea_us": bench(lambda: pin.rnea(model, data, q, v, a)) - overhead,
        "crba_us": bench(lambda: pin.crba(model, data, q)) - overhead,
        "aba_us": bench(lambda: pin.aba(model, data, q, v, tau)) - overhead,
        "fk_feet_us": bench(lambda: (pin.forwardKinematics(model, data, q), [pin.updateFramePlacement(model, data, f) for f in fids])) - 5 * overhead,
    }
    print(json.dumps(res))


if __name__ == "__main__":
    main()
