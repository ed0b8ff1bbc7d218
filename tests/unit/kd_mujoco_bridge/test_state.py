"""(q, v) pinocchio <-> (qpos, qvel) MuJoCo: exact both ways, frames checked against both libraries."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from kd_core.robots import RobotModel
from kd_mujoco_bridge.errors import InvalidState
from kd_mujoco_bridge.simulator import Simulator
from kd_mujoco_bridge.state import (
    mujoco_to_pinocchio,
    pinocchio_to_mujoco,
    rotation_from_xyzw,
    validate_state,
)


def random_state(robot: RobotModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = robot.standing_configuration()
    quaternion = rng.standard_normal(4)
    q[3:7] = quaternion / np.linalg.norm(quaternion)
    q[7:] = rng.uniform(robot.q_lower, robot.q_upper)
    return q, rng.standard_normal(robot.nv)


def test_roundtrip_is_exact(robot: RobotModel) -> None:
    simulator = Simulator(robot)
    qpos_address, dof_address = simulator.bridge_model.qpos_address, simulator.bridge_model.dof_address
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, v = random_state(robot, rng)
        qpos, qvel = pinocchio_to_mujoco(q, v, qpos_address, dof_address)
        q_back, v_back = mujoco_to_pinocchio(qpos, qvel, qpos_address, dof_address)
        np.testing.assert_array_equal(q_back, q)  # pure permutation: bit-exact
        np.testing.assert_allclose(v_back, v, rtol=0.0, atol=1e-14 * max(1.0, np.abs(v).max()))
        simulator.set_state(q, v)
        q_sim, v_sim = simulator.state()
        np.testing.assert_allclose(q_sim, q, rtol=0.0, atol=1e-15)
        np.testing.assert_allclose(v_sim, v, rtol=0.0, atol=1e-14 * max(1.0, np.abs(v).max()))


def test_quaternion_order_and_joint_order(robot: RobotModel) -> None:
    simulator = Simulator(robot)
    q = robot.standing_configuration()
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.3, -0.2, 0.5)).coeffs()  # x, y, z, w
    simulator.set_state(q)
    data, model = simulator.data, simulator.model
    np.testing.assert_allclose(data.qpos[3:7], [q[6], q[3], q[4], q[5]])
    np.testing.assert_allclose(
        data.xmat[simulator.bridge_model.base_body_id].reshape(3, 3),
        pin.rpy.rpyToMatrix(0.3, -0.2, 0.5),
        atol=1e-15,
    )
    for i, name in enumerate(robot.joint_names):
        joint = model.joint(name)
        assert data.qpos[joint.qposadr[0]] == q[7 + i]


def test_base_velocity_is_in_base_frame(robot: RobotModel) -> None:
    """MuJoCo's world-frame base twist equals R (v_B, w_B) with pinocchio's v = (v_B, w_B)."""
    simulator = Simulator(robot)
    rng = np.random.default_rng(2)
    pdata = robot.model.createData()
    for _ in range(5):
        q, v = random_state(robot, rng)
        simulator.set_state(q, v)
        base = simulator.bridge_model.base_body_id
        twist = np.zeros(6)  # (angular, linear), world orientation, linear at the body CoM
        mujoco.mj_objectVelocity(simulator.model, simulator.data, mujoco.mjtObj.mjOBJ_BODY, base, twist, 0)
        linear_at_origin = twist[3:6] + np.cross(
            twist[0:3], simulator.data.xpos[base] - simulator.data.xipos[base]
        )
        rotation = rotation_from_xyzw(q[3:7])
        np.testing.assert_allclose(rotation.T @ linear_at_origin, v[0:3], atol=1e-12)
        np.testing.assert_allclose(rotation.T @ twist[0:3], v[3:6], atol=1e-12)
        pin.forwardKinematics(robot.model, pdata, q, v)
        np.testing.assert_allclose(pdata.v[1].linear, v[0:3], atol=1e-12)  # pinocchio: base twist = v[0:6]
        # every effector's velocity agrees (joint mapping of velocities)
        pin.updateFramePlacements(robot.model, pdata)
        for name, geometry in simulator.bridge_model.effectors.items():
            velocity = pin.getFrameVelocity(robot.model, pdata, robot.frame_id(name), pin.LOCAL_WORLD_ALIGNED)
            site = np.zeros(6)
            mujoco.mj_objectVelocity(
                simulator.model, simulator.data, mujoco.mjtObj.mjOBJ_SITE, geometry.site_id, site, 0
            )
            np.testing.assert_allclose(site[3:6], velocity.linear, atol=1e-10)
            np.testing.assert_allclose(site[0:3], velocity.angular, atol=1e-10)


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda q, v: (q[:-1], v), "q has"),
        (lambda q, v: (q, v[:-1]), "v has"),
        (lambda q, v: (np.where(np.arange(q.size) == 9, np.nan, q), v), r"q is not finite at indices \[9\]"),
        (lambda q, v: (q, np.where(np.arange(v.size) == 2, np.inf, v)), r"v is not finite at indices \[2\]"),
        (lambda q, v: (np.concatenate([q[:3], 2 * q[3:7], q[7:]]), v), "quaternion"),
    ],
)
def test_validate_state_rejects(mutate, message: str) -> None:  # type: ignore[no-untyped-def]
    q = np.array([0, 0, 0.3, 0, 0, 0, 1] + [0.1] * 12, dtype=float)
    v = np.zeros(18)
    bad_q, bad_v = mutate(q, v)
    with pytest.raises(InvalidState, match=message):
        validate_state(bad_q, bad_v, 19, 18)
