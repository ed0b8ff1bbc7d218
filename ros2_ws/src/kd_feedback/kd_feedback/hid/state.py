r"""The dynamics quantities the inverse dynamics needs at one tick.

``DynamicsState.update(q, v)`` runs pinocchio once per tick (no large
allocations: every array is preallocated at construction):

- ``computeAllTerms``: joint-space inertia M(q) (symmetrized here, pinocchio fills
  the upper triangle), nonlinear effects n(q, q̇) = C(q, q̇) q̇ + g(q), joint
  Jacobians, CoM, centroidal momentum matrix A(q) and h = A(q) q̇;
- ``computeCentroidalMomentumTimeVariation`` with q̈ = 0: the bias Ȧ(q, q̇) q̇ of
  the momentum rate ḣ = A q̈ + Ȧ q̇, and (as a side effect) the zero-acceleration
  joint accelerations from which the frame biases J̇ q̇ are read.

Frames: effector Jacobians are expressed in LOCAL_WORLD_ALIGNED (origin at the
effector frame, axes of the world), so ``J.T @ [f; tau]`` is the generalized force
of a world-frame force f applied at the frame origin and a world-frame torque tau.
The centroidal quantities are at the CoM with world axes, rows [linear; angular].
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kd_core.robots import RobotModel

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class DynamicsState:
    """Preallocated per-tick dynamics of one robot (see the module docstring).

    Attributes (nv velocity dimension, n = nv - 6 joints):
        q (nq,), v (nv,): the state of the last ``update``.
        M (nv, nv): joint-space inertia; nle (nv,): n(q, q̇).
        A (6, nv): centroidal momentum matrix; dA_v (6,): Ȧ q̇; h (6,): A q̇ = [l; k].
        com (3,): CoM [m], world frame.
        base_rotation (3, 3): world rotation of the base (free-flyer joint).
    """

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.nv = int(robot.model.nv)
        self.nq = int(robot.model.nq)
        self.q = np.zeros(self.nq)
        self.v = np.zeros(self.nv)
        self.M = np.zeros((self.nv, self.nv))
        self.nle = np.zeros(self.nv)
        self.A = np.zeros((6, self.nv))
        self.dA_v = np.zeros(6)
        self.h = np.zeros(6)
        self.com = np.zeros(3)
        self.base_rotation = np.eye(3)
        self._zero = np.zeros(self.nv)
        self._lower = np.tri(self.nv, k=-1, dtype=bool)  # strictly lower triangle
        self.frame_ids = {e.name: robot.frame_id(e.name) for e in robot.end_effectors}
        self._jacobian = {name: np.zeros((6, self.nv)) for name in self.frame_ids}
        self._bias = {name: np.zeros(6) for name in self.frame_ids}
        self._fresh: set[str] = set()

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Recompute every quantity at (q, v) (pinocchio conventions, base twist in the base frame)."""
        self.q[:] = q
        self.v[:] = v
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, self.q, self.v)
        np.copyto(self.M, data.M)
        np.copyto(self.M, self.M.T, where=self._lower)
        self.nle[:] = data.nle
        self.A[:] = data.Ag
        self.com[:] = data.com[0]
        pin.computeCentroidalMomentumTimeVariation(model, data, self.q, self.v, self._zero)
        self.h[:] = data.hg.vector
        self.dA_v[:] = data.dhg.vector
        self.base_rotation[:] = data.oMi[1].rotation
        pin.updateFramePlacements(model, data)
        self._fresh.clear()

    def _compute_frame(self, name: str) -> None:
        fid = self.frame_ids[name]
        # the Jacobian is a fresh array owned by numpy: kept as it is; the bias is a view into a
        # temporary pinocchio Motion: copied
        self._jacobian[name] = pin.getFrameJacobian(self.model, self.data, fid, _LWA)
        self._bias[name][:] = pin.getFrameClassicalAcceleration(self.model, self.data, fid, _LWA).vector
        self._fresh.add(name)

    def jacobian(self, effector: str) -> np.ndarray:
        """(6, nv) LOCAL_WORLD_ALIGNED Jacobian of the effector frame (rows: linear, angular)."""
        if effector not in self._fresh:
            self._compute_frame(effector)
        return self._jacobian[effector]

    def bias_acceleration(self, effector: str) -> np.ndarray:
        """(6,) J̇ q̇ of the effector frame: classical linear and angular acceleration at q̈ = 0."""
        if effector not in self._fresh:
            self._compute_frame(effector)
        return self._bias[effector]

    def placement(self, effector: str) -> pin.SE3:
        """World placement of the effector frame."""
        return self.data.oMf[self.frame_ids[effector]]

    def frame_velocity(self, effector: str) -> np.ndarray:
        """(6,) [linear; angular] velocity of the effector frame origin, world axes."""
        return self.jacobian(effector) @ self.v
