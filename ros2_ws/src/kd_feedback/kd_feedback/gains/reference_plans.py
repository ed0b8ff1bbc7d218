r"""Synthetic, dynamically consistent motion plans to exercise the gain designer without the planner.

``synthetic_plan`` integrates (4b) exactly as ``centroidal.CentroidalProblem`` does: for each knot
j >= 1, the total force :math:`m(\ddot r_j - g)` requested by a CoM acceleration profile is
distributed over the contacts active at knot j by least squares under the zero-moment condition
:math:`\sum_e (c_e - r_j)\times f_e + \tau_e = 0` (τ_e only for flat contacts); without contact
the force is zero (ballistic flight). l, r and k are then integrated with (4b), so the plan
satisfies the centroidal dynamics to round-off. The whole-body part translates the robot's
standing configuration with the CoM (base velocity and acceleration in the base frame); the
feet stay at their standing positions, which is kinematically approximate but enough for a
linearization.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kd_core.plan import MotionPlan
from kd_core.robots import RobotModel
from kd_feedback.gains.centroidal import GRAVITY, skew


def _contact_points(robot: RobotModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    placements = robot.effector_placements(q)
    positions, cops = [], []
    for e in robot.end_effectors:
        p = placements[e.name].translation.copy()
        positions.append(p)
        cops.append(p - np.array([0.0, 0.0, e.radius]) if e.contact == "point" else p)
    return np.array(positions), np.array(cops)


def synthetic_plan(
    robot: RobotModel,
    times: np.ndarray,
    active: np.ndarray,
    com_acceleration: np.ndarray,
    motion_name: str = "synthetic",
) -> MotionPlan:
    """A consistent plan (see the module docstring).

    Args:
        robot: the robot; effectors in robot order.
        times: (N,) knot times [s]; active: (N, E) contact activity; com_acceleration: (N, 3) [m/s^2].
    """
    N, E = times.shape[0], len(robot.end_effectors)
    m = robot.mass
    q_stand = robot.standing_configuration()
    positions, cops = _contact_points(robot, q_stand)
    flat = np.array([e.contact == "flat" for e in robot.end_effectors])
    com = np.zeros((N, 3))
    lmom = np.zeros((N, 3))
    amom = np.zeros((N, 3))
    forces = np.zeros((N, E, 3))
    torques = np.zeros((N, E, 3))
    com[0] = robot.com(q_stand)
    for j in range(N):
        dt = times[j] - times[j - 1] if j > 0 else (times[1] - times[0] if N > 1 else 0.01)
        idx = np.flatnonzero(active[j])
        total = m * (com_acceleration[j] - GRAVITY) if idx.size else np.zeros(3)
        l_next = (lmom[j - 1] if j > 0 else np.zeros(3)) + (m * GRAVITY + total) * dt
        r_next = (com[j - 1] + l_next * dt / m) if j > 0 else com[0]
        if idx.size:
            cols = []
            for e in idx:
                cols.append(("f", e))
                if flat[e]:
                    cols.append(("t", e))
            G = np.zeros((6, 3 * len(cols)))
            for c, (kind, e) in enumerate(cols):
                if kind == "f":
                    G[:3, 3 * c : 3 * c + 3] = np.eye(3)
                    G[3:, 3 * c : 3 * c + 3] = skew(cops[e] - r_next)
                else:
                    G[3:, 3 * c : 3 * c + 3] = np.eye(3)
            sol = np.linalg.lstsq(G, np.concatenate([total, np.zeros(3)]), rcond=None)[0]
            for c, (kind, e) in enumerate(cols):
                (forces if kind == "f" else torques)[j, e] = sol[3 * c : 3 * c + 3]
        if j > 0:
            F = forces[j].sum(axis=0)
            lmom[j] = lmom[j - 1] + (m * GRAVITY + F) * dt
            com[j] = com[j - 1] + lmom[j] * dt / m
            moment = np.cross(cops - com[j], forces[j]).sum(axis=0) + torques[j].sum(axis=0)
            amom[j] = amom[j - 1] + moment * dt
    nv = robot.nv
    q = np.tile(q_stand, (N, 1))
    v = np.zeros((N, nv))
    a = np.zeros((N, nv))
    rotation = pin.Quaternion(q_stand[6], *q_stand[3:6]).toRotationMatrix()
    ldot = np.gradient(lmom, times, axis=0) if N > 1 else np.zeros((N, 3))
    for j in range(N):
        q[j, :3] = q_stand[:3] + com[j] - com[0]
        v[j, :3] = rotation.T @ lmom[j] / m
        a[j, :3] = rotation.T @ ldot[j] / m
    return MotionPlan(
        robot=robot.name, times=np.asarray(times, dtype=float), com=com, lmom=lmom, amom=amom,
        effectors=tuple(robot.effector_names), forces=forces, torques=torques, cops=np.tile(cops, (N, 1, 1)),
        effector_positions=np.tile(positions, (N, 1, 1)),
        effector_orientations=np.tile([0.0, 0.0, 0.0, 1.0], (N, E, 1)),
        contact_active=np.asarray(active, dtype=bool), joint_names=tuple(robot.joint_names), q=q, v=v, a=a,
        motion_name=motion_name,
    )  # fmt: skip


def _feet(robot: RobotModel) -> np.ndarray:
    return np.array([e.role == "foot" for e in robot.end_effectors])


def standing_plan(robot: RobotModel, duration_sec: float = 1.0, dt: float = 0.01) -> MotionPlan:
    """Standing still on all feet, forces balancing gravity."""
    times = np.arange(int(round(duration_sec / dt)) + 1) * dt
    active = np.tile(_feet(robot), (times.size, 1))
    return synthetic_plan(robot, times, active, np.zeros((times.size, 3)), "standing")


def sway_plan(
    robot: RobotModel,
    duration_sec: float = 2.0,
    dt: float = 0.01,
    amplitude_m: float = 0.02,
    frequency_hz: float = 1.0,
) -> MotionPlan:
    r"""CoM sway :math:`x(t) = A \sin(2\pi f t)`-like (acceleration :math:`-A\omega^2\sin\omega t`) on all feet."""
    times = np.arange(int(round(duration_sec / dt)) + 1) * dt
    w = 2.0 * np.pi * frequency_hz
    acc = np.zeros((times.size, 3))
    acc[:, 0] = -amplitude_m * w**2 * np.sin(w * times)
    acc[:, 1] = -0.5 * amplitude_m * w**2 * np.cos(w * times)
    active = np.tile(_feet(robot), (times.size, 1))
    return synthetic_plan(robot, times, active, acc, "sway")


def jump_plan(robot: RobotModel, dt: float = 0.01, push_sec: float = 0.3, flight_sec: float = 0.2,
              landing_sec: float = 0.8, push_acceleration: float = 6.0) -> MotionPlan:  # fmt: skip
    """Push up on all feet, flight with every foot off (ballistic), landing and settling."""
    total = push_sec + flight_sec + landing_sec
    times = np.arange(int(round(total / dt)) + 1) * dt
    feet = _feet(robot)
    active = np.tile(feet, (times.size, 1))
    acc = np.zeros((times.size, 3))
    push = times <= push_sec
    flight = (times > push_sec) & (times <= push_sec + flight_sec)
    acc[push, 2] = push_acceleration
    active[flight] = False
    # Landing: cancel the vertical velocity accumulated by push and flight over the first half.
    v_land = push_acceleration * push_sec - 9.81 * flight_sec
    land = times > push_sec + flight_sec
    brake = land & (times <= push_sec + flight_sec + 0.5 * landing_sec)
    acc[brake, 2] = -v_land / (0.5 * landing_sec)
    return synthetic_plan(robot, times, active, acc, "jump")


def walking_plan(robot: RobotModel, steps: int = 4, step_sec: float = 0.8, dt: float = 0.01) -> MotionPlan:
    """Alternating single support on the first two feet (hands inactive), the CoM at rest.

    A contact-switching test case, not a walk: the stance foot carries the weight and, for flat
    feet, the torque that keeps the angular momentum constant (its CoP need not lie in the sole).
    """
    times = np.arange(int(round(steps * step_sec / dt)) + 1) * dt
    feet = np.flatnonzero(_feet(robot))[:2]
    active = np.zeros((times.size, len(robot.end_effectors)), dtype=bool)
    for j, t in enumerate(times):
        phase = int(t // step_sec)
        s = (t % step_sec) / step_sec
        active[j, feet] = True
        if 0.2 < s < 0.8 and 0 < phase < steps - 1:
            active[j, feet[(phase + 1) % 2]] = False
    return synthetic_plan(robot, times, active, np.zeros((times.size, 3)), "walk")
