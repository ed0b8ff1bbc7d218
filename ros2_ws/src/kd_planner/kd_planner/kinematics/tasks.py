r"""Kinematic quantities of one configuration and their analytic derivatives.

Everything the costs of (17a)/(18a) need at a configuration q, from pinocchio:

- the centroidal momentum matrix A(q) (``ccrba``), h = A(q) v = (l, k) with l
  the linear momentum and k the angular momentum about the CoM, world axes
  (constraints (17e)/(18e));
- the CoM r(q) and its Jacobian J_com = A_lin(q) / m (the linear rows of A are
  m J_com, so one call gives both);
- d(A(q) v)/dq at fixed v (``computeCentroidalDynamicsDerivatives``), used to
  linearize the momentum of (17e)/(18e) in q;
- every effector placement and its frame Jacobian: positions with the
  LOCAL_WORLD_ALIGNED Jacobian, orientation errors e = log3(R_ref^T R(q)) with
  de = Jlog3(e) J_local^ang dq (SO(3), no Euler angles).

Perturbations are tangent-space steps q (+) dq (pinocchio ``integrate``), so
every Jacobian here is with respect to dq in R^nv.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from kd_core.robots import RobotModel


@dataclass
class KnotKinematics:
    """Kinematics of configuration q (and momentum derivative at velocity v).

    Attributes:
        q: (nq,); com: (3,); J_com: (3, nv); A: (6, nv) centroidal momentum matrix.
        dh_dq: (6, nv) derivative of A(q) v with respect to q at the given v.
        positions: (E, 3) effector frame origins; rotations: (E, 3, 3).
        J_pos: (E, 3, nv) world-aligned linear Jacobians;
        J_rot: (E, 3, nv) angular Jacobians in the local frame.
    """

    q: np.ndarray
    com: np.ndarray
    J_com: np.ndarray
    A: np.ndarray
    dh_dq: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    J_pos: np.ndarray
    J_rot: np.ndarray


class KinematicsEvaluator:
    """Evaluates ``KnotKinematics`` for a fixed robot and effector list (one pinocchio Data)."""

    def __init__(self, robot: RobotModel, effectors: tuple[str, ...]) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.effectors = tuple(effectors)
        self.frame_ids = [robot.frame_id(e) for e in effectors]
        self.mass = robot.mass

    def evaluate(
        self, q: np.ndarray, v: np.ndarray | None = None, derivatives: bool = True
    ) -> KnotKinematics:
        """Kinematics at q; with ``derivatives`` also dh/dq at velocity v and the frame Jacobians.

        Without ``derivatives`` (cost evaluations, forward kinematics) ``dh_dq``,
        ``J_pos`` and ``J_rot`` are zero; ``J_com`` and ``A`` are always exact.
        """
        model, data = self.model, self.data
        nv = model.nv
        v = np.zeros(nv) if v is None else v
        if derivatives:
            dh_dq = np.array(pin.computeCentroidalDynamicsDerivatives(model, data, q, v, np.zeros(nv))[0])
        else:
            dh_dq = np.zeros((6, nv))
        A = np.array(pin.ccrba(model, data, q, v))
        com = np.array(data.com[0])
        if derivatives:
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
        else:
            pin.framesForwardKinematics(model, data, q)
        e_count = len(self.frame_ids)
        positions = np.zeros((e_count, 3))
        rotations = np.zeros((e_count, 3, 3))
        J_pos = np.zeros((e_count, 3, nv))
        J_rot = np.zeros((e_count, 3, nv))
        for i, fid in enumerate(self.frame_ids):
            placement = data.oMf[fid]
            positions[i] = placement.translation
            rotations[i] = placement.rotation
            if derivatives:
                J_pos[i] = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
                J_rot[i] = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[3:]
        return KnotKinematics(
            q=q.copy(),
            com=com,
            J_com=A[:3] / self.mass,
            A=A,
            dh_dq=dh_dq,
            positions=positions,
            rotations=rotations,
            J_pos=J_pos,
            J_rot=J_rot,
        )

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """h = A(q) v = (l, k) [kg m/s, kg m^2/s] (17e)."""
        return np.array(pin.ccrba(self.model, self.data, q, v)) @ v


def orientation_error(rotation: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """e = log3(R_ref^T R) [rad], the rotation vector from the reference to R (local frame)."""
    return np.array(pin.log3(reference.T @ rotation))


def orientation_error_jacobian(
    rotation: np.ndarray, reference: np.ndarray, J_rot_local: np.ndarray
) -> np.ndarray:
    """de/d(dq) = Jlog3(e) J_local^ang, with J_local^ang the (3, nv) local angular Jacobian."""
    return np.array(pin.Jlog3(reference.T @ rotation)) @ J_rot_local


def configuration_difference(robot: RobotModel, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """q1 (-) q0 in the tangent space (pinocchio ``difference``), (nv,)."""
    return np.array(pin.difference(robot.model, q0, q1))


def difference_jacobians(robot: RobotModel, q0: np.ndarray, q1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(D0, D1): derivatives of q1 (-) q0 with respect to steps q0 (+) d0 and q1 (+) d1."""
    D0 = np.array(pin.dDifference(robot.model, q0, q1, pin.ARG0))
    D1 = np.array(pin.dDifference(robot.model, q0, q1, pin.ARG1))
    return D0, D1


def integrate(robot: RobotModel, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """q (+) dq on the configuration Lie group (pinocchio ``integrate``)."""
    return np.array(pin.integrate(robot.model, q, dq))
