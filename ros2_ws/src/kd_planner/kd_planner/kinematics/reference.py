r"""Centroidal trajectory of a given whole-body motion (kinematically exact references).

For configurations q_0 ... q_{N-1} at times t_k, with v_t = (q_t (-) q_{t-1}) / Delta_t
(v_0 given), the centroidal quantities are r_t = r(q_t) and (l_t, k_t) = A(q_t) v_t,
exactly what problem (17e)/(18e) computes; effector poses come from forward
kinematics. Used to build references with a known whole-body solution (tests,
benchmarks) and to hand a kinematic momentum to the dynamics consensus.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kd_core.robots import RobotModel
from kd_planner.dynamics.trajectory import CentroidalTrajectory


def centroidal_from_configurations(
    robot: RobotModel,
    times: np.ndarray,
    q: np.ndarray,
    contact_active: np.ndarray,
    effectors: tuple[str, ...] | None = None,
    v0: np.ndarray | None = None,
) -> CentroidalTrajectory:
    """CentroidalTrajectory of the motion q (N, nq) at times (N,), activity (N, E).

    Forces/CoPs/torques are not computed (zeros); stance effector positions are the
    forward-kinematics positions at the first knot of each contact segment.
    """
    effectors = tuple(effectors or robot.effector_names)
    model = robot.model
    data = model.createData()
    n = q.shape[0]
    e_count = len(effectors)
    com = np.zeros((n, 3))
    h = np.zeros((n, 6))
    pos = np.zeros((n, e_count, 3))
    quat = np.zeros((n, e_count, 4))
    fids = [robot.frame_id(e) for e in effectors]
    v_prev = np.zeros(model.nv) if v0 is None else v0
    for k in range(n):
        v = v_prev if k == 0 else pin.difference(model, q[k - 1], q[k]) / (times[k] - times[k - 1])
        A = pin.ccrba(model, data, q[k], v)
        com[k] = data.com[0]
        h[k] = A @ v
        pin.framesForwardKinematics(model, data, q[k])
        for i, fid in enumerate(fids):
            pos[k, i] = data.oMf[fid].translation
            qq = pin.Quaternion(data.oMf[fid].rotation)
            quat[k, i] = [qq.x, qq.y, qq.z, qq.w]
    active = np.asarray(contact_active, dtype=bool)
    for i in range(e_count):
        for k in range(1, n):
            if active[k, i] and active[k - 1, i]:
                pos[k, i] = pos[k - 1, i]
                quat[k, i] = quat[k - 1, i]
    return CentroidalTrajectory(
        times=np.asarray(times, dtype=float),
        com=com,
        lmom=h[:, :3].copy(),
        amom=h[:, 3:].copy(),
        effectors=effectors,
        forces=np.zeros((n, e_count, 3)),
        cops=pos.copy(),
        torques=np.zeros((n, e_count, 3)),
        effector_positions=pos,
        effector_orientations=quat,
        contact_active=active,
        mass=robot.mass,
    )
