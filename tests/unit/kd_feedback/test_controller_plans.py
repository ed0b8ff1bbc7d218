"""Hand-built, physically consistent motion plans for the controller tests (no planner needed; no tests here).

Each knot: a base position offset, foot targets (stance feet fixed, a swing foot lifted),
joints from a per-leg Newton IK, q̇ and q̈ by finite differences on the configuration
manifold, centroidal momenta from the centroidal momentum matrix, and the minimum-norm
contact forces that produce the momentum rate (sum f = l̇ − m g, sum (p − r) × f = k̇).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kd_core.plan import MotionPlan


def _solve_feet(robot, q, targets, iterations=30):
    model = robot.model
    data = model.createData()
    q = q.copy()
    for _ in range(iterations):
        pin.framesForwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        err, rows = [], []
        for name, target in targets.items():
            fid = robot.frame_id(name)
            err.append(target - data.oMf[fid].translation)
            rows.append(pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3, 6:])
        e = np.concatenate(err)
        if np.abs(e).max() < 1e-10:
            break
        J = np.vstack(rows)
        q[7:] += np.linalg.lstsq(J, e, rcond=None)[0]
    return q


def build_plan(robot, base_offset, foot_offset, duration, knots=101, robot_name=None):
    """A plan with base position q0 + base_offset(s) and feet at their standing spots + foot_offset(name, s).

    s in [0, 1] is the normalized time; foot_offset returns (offset (3,), in_contact).
    """
    q0 = robot.standing_configuration()
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q0)
    feet = [e.name for e in robot.end_effectors if e.role == "foot"]
    home = {n: data.oMf[robot.frame_id(n)].translation.copy() for n in feet}
    times = np.linspace(0.0, duration, knots)
    qs, contact = [], []
    q = q0.copy()
    for t in times:
        s = t / duration
        q[:3] = q0[:3] + base_offset(s)
        targets, active = {}, []
        for n in feet:
            off, on = foot_offset(n, s)
            targets[n] = home[n] + off
            active.append(on)
        q = _solve_feet(robot, q, targets)
        qs.append(q.copy())
        contact.append(active)
    qs = np.array(qs)
    dt = times[1] - times[0]
    vs = np.zeros((knots, model.nv))
    for k in range(knots - 1):
        vs[k] = pin.difference(model, qs[k], qs[k + 1]) / dt
    vs[-1] = 0.0
    vs[0] = 0.0
    accs = np.zeros_like(vs)
    accs[:-1] = (vs[1:] - vs[:-1]) / dt
    com, lmom, amom, positions = [], [], [], []
    for k in range(knots):
        pin.ccrba(model, data, qs[k], vs[k])
        com.append(pin.centerOfMass(model, data, qs[k]).copy())
        h = data.hg.vector.copy()
        lmom.append(h[:3])
        amom.append(h[3:])
        pin.framesForwardKinematics(model, data, qs[k])
        positions.append([data.oMf[robot.frame_id(n)].translation.copy() for n in feet])
    com, lmom, amom, positions = map(np.array, (com, lmom, amom, positions))
    contact = np.array(contact, dtype=bool)
    hdot = np.gradient(np.concatenate([lmom, amom], axis=1), times, axis=0)
    mass = robot.mass
    forces = np.zeros((knots, len(feet), 3))
    for k in range(knots):
        idx = np.flatnonzero(contact[k])
        if idx.size == 0:
            continue
        G = np.zeros((6, 3 * idx.size))
        for j, e in enumerate(idx):
            G[:3, 3 * j : 3 * j + 3] = np.eye(3)
            G[3:, 3 * j : 3 * j + 3] = pin.skew(positions[k, e] - com[k])
        target = hdot[k] - np.concatenate([mass * np.array([0.0, 0.0, -9.81]), np.zeros(3)])
        f = np.linalg.lstsq(G, target, rcond=None)[0].reshape(-1, 3)
        forces[k, idx] = f
    orientations = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (knots, len(feet), 1))
    return MotionPlan(
        robot=robot_name or robot.name,
        times=times,
        com=com,
        lmom=lmom,
        amom=amom,
        effectors=tuple(feet),
        forces=forces,
        torques=np.zeros_like(forces),
        cops=positions.copy(),
        effector_positions=positions,
        effector_orientations=orientations,
        contact_active=contact,
        joint_names=tuple(robot.joint_names),
        q=qs,
        v=vs,
        a=accs,
        motion_name="test",
    )


def sway_plan(robot, amplitude=0.02, duration=2.0, knots=101):
    """Lateral base sway y = A sin(2π s) with every foot in contact."""

    def base(s):
        return np.array([0.0, amplitude * np.sin(2.0 * np.pi * s), 0.0])

    def foot(name, s):
        return np.zeros(3), True

    return build_plan(robot, base, foot, duration, knots)


def swing_plan(robot, swing_foot="HR_FOOT", height=0.03, duration=2.4, knots=121):
    """Shift the base toward the opposite foot, lift ``swing_foot`` by ``height`` in the middle, come back."""

    def smooth(x):
        x = min(max(x, 0.0), 1.0)
        return x * x * (3.0 - 2.0 * x)

    def base(s):
        w = smooth(s / 0.3) - smooth((s - 0.7) / 0.3)
        return np.array([0.03, 0.03, 0.0]) * w

    def foot(name, s):
        if name != swing_foot or not 0.35 < s < 0.65:
            return np.zeros(3), True
        u = (s - 0.35) / 0.3
        return np.array([0.0, 0.0, height * np.sin(np.pi * u)]), False

    return build_plan(robot, base, foot, duration, knots)


def trot_plan(robot, height=0.04, duration=1.0, knots=101):
    """Trot in place: FL+HR swing on s in (0.2, 0.45), FR+HL on (0.55, 0.8), all feet down otherwise.

    The standing CoM lies on both diagonals, so each diagonal support is balanced.
    """
    pairs = ({"FL_FOOT", "HR_FOOT"}, {"FR_FOOT", "HL_FOOT"})
    windows = ((0.2, 0.45), (0.55, 0.8))

    def base(s):
        return np.zeros(3)

    def foot(name, s):
        for pair, (a, b) in zip(pairs, windows):
            if name in pair and a < s < b:
                u = (s - a) / (b - a)
                return np.array([0.0, 0.0, height * np.sin(np.pi * u) ** 2]), False
        return np.zeros(3), True

    return build_plan(robot, base, foot, duration, knots)
