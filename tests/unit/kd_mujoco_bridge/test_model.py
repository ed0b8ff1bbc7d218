"""Parity of the MuJoCo model with the pinocchio robot, and the geometry it adds.

Tolerances: pinocchio and MuJoCo evaluate the same sums (masses, composite
inertias, kinematic chains of at most ~10 joints) in double precision, so the
only differences are rounding (~1e-16 relative per operation); 1e-12 absolute
for positions [m] and 1e-10 relative to the largest entry of M leave three or
more orders of margin for rounding, while any modelling difference (an
inertia balanced by the importer, a bounded mass, a fused frame placed
elsewhere, an armature term of 1e-6 kg m^2) exceeds them by orders.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from kd_core.robots import RobotModel, load_robot
from kd_core.terrain import Terrain
from kd_mujoco_bridge.errors import InvalidModel
from kd_mujoco_bridge.model import ContactParameters, build_model, build_spec
from kd_mujoco_bridge.simulator import Simulator
from kd_mujoco_bridge.state import rotation_from_xyzw

NUM_CONFIGURATIONS = 20


def random_configuration(robot: RobotModel, rng: np.random.Generator) -> np.ndarray:
    q = np.empty(robot.nq)
    q[0:3] = rng.uniform(-1.0, 1.0, 3)
    quaternion = rng.standard_normal(4)
    q[3:7] = quaternion / np.linalg.norm(quaternion)
    q[7:] = rng.uniform(robot.q_lower, robot.q_upper)
    return q


def velocity_map(simulator: Simulator, q: np.ndarray) -> np.ndarray:
    """T with qvel_mujoco = T v_pinocchio."""
    nv = simulator.robot.nv
    T = np.zeros((nv, nv))
    T[0:3, 0:3] = rotation_from_xyzw(q[3:7])
    T[3:6, 3:6] = np.eye(3)
    T[simulator.bridge_model.dof_address, 6 + np.arange(nv - 6)] = 1.0
    return T


def test_total_mass_equal(robot: RobotModel) -> None:
    model = build_model(robot).model
    assert abs(float(np.sum(model.body_mass)) - robot.mass) <= 1e-9 * robot.mass


def test_import_does_not_alter_inertias(robot: RobotModel) -> None:
    spec, _ = build_spec(robot)
    compiler = spec.compiler
    assert compiler.balanceinertia is False or int(compiler.balanceinertia) == 0
    assert int(compiler.inertiafromgeom) == int(mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE)
    assert compiler.boundmass == 0.0 and compiler.boundinertia == 0.0
    assert not compiler.alignfree
    model = spec.compile()
    assert np.all(model.dof_armature == 0.0)
    assert np.all(model.dof_damping == 0.0)
    assert np.all(model.dof_frictionloss == 0.0)


def test_com_and_mass_matrix_match_pinocchio(robot: RobotModel) -> None:
    simulator = Simulator(robot)
    model, data = simulator.model, simulator.data
    pdata = robot.model.createData()
    rng = np.random.default_rng(7)
    M = np.zeros((model.nv, model.nv))
    for _ in range(NUM_CONFIGURATIONS):
        q = random_configuration(robot, rng)
        simulator.set_state(q, np.zeros(robot.nv))
        com_pinocchio = pin.centerOfMass(robot.model, pdata, q)
        com_mujoco = data.subtree_com[simulator.bridge_model.base_body_id]
        np.testing.assert_allclose(com_mujoco, com_pinocchio, rtol=0.0, atol=1e-12)
        mujoco.mj_fullM(model, data, M)
        T = velocity_map(simulator, q)
        M_pinocchio = pin.crba(robot.model, pdata, q)
        M_pinocchio = np.triu(M_pinocchio) + np.triu(M_pinocchio, 1).T
        # equal kinetic energy for every v: v^T M_pin v = (T v)^T M_mj (T v)
        np.testing.assert_allclose(T.T @ M @ T, M_pinocchio, rtol=0.0, atol=1e-10 * np.abs(M_pinocchio).max())


def test_effector_frames_where_pinocchio_says(robot: RobotModel) -> None:
    simulator = Simulator(robot)
    pdata = robot.model.createData()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = random_configuration(robot, rng)
        simulator.set_state(q)
        pin.framesForwardKinematics(robot.model, pdata, q)
        for name, geometry in simulator.bridge_model.effectors.items():
            placement = pdata.oMf[robot.frame_id(name)]
            np.testing.assert_allclose(
                simulator.data.site_xpos[geometry.site_id], placement.translation, atol=1e-12
            )
            rotation = simulator.data.site_xmat[geometry.site_id].reshape(3, 3)
            np.testing.assert_allclose(rotation, placement.rotation, atol=1e-9)


def test_actuators_are_torque_motors_in_pinocchio_order(robot: RobotModel) -> None:
    model = build_model(robot).model
    assert model.nu == robot.num_joints
    for i, name in enumerate(robot.joint_names):
        assert model.actuator(i).name == name
        joint = model.actuator_trnid[i, 0]
        assert model.joint(joint).name == name
        np.testing.assert_allclose(model.actuator_ctrlrange[i], [-robot.tau_max[i], robot.tau_max[i]])
        assert model.actuator_gear[i, 0] == 1.0
        np.testing.assert_allclose(model.jnt_range[joint], [robot.q_lower[i], robot.q_upper[i]])


def test_effector_contact_geoms() -> None:
    solo = build_model(load_robot("solo12"))
    for effector in solo.robot.end_effectors:
        gid = solo.effectors[effector.name].geom_ids[0]
        assert solo.model.geom_type[gid] == mujoco.mjtGeom.mjGEOM_SPHERE
        assert solo.model.geom_size[gid, 0] == effector.radius
        assert solo.model.geom_condim[gid] == 3
    talos_robot = load_robot("talos")
    talos = build_model(talos_robot)
    data = mujoco.MjData(talos.model)
    mujoco.mj_forward(talos.model, data)
    for name in ("left_sole", "right_sole"):
        effector = talos_robot.effector(name)
        gid = talos.effectors[name].geom_ids[0]
        assert talos.model.geom_type[gid] == mujoco.mjtGeom.mjGEOM_BOX
        np.testing.assert_allclose(talos.model.geom_size[gid, :2], effector.half_size)
        # bottom face centre = sole frame origin, box axes = sole axes
        site = talos.effectors[name].site_id
        rotation = data.geom_xmat[gid].reshape(3, 3)
        bottom = data.geom_xpos[gid] - rotation[:, 2] * talos.model.geom_size[gid, 2]
        np.testing.assert_allclose(bottom, data.site_xpos[site], atol=1e-12)
        np.testing.assert_allclose(rotation, data.site_xmat[site].reshape(3, 3), atol=1e-12)
    for name in ("left_hand", "right_hand"):
        gid = talos.effectors[name].geom_ids[0]
        assert talos.model.geom_type[gid] == mujoco.mjtGeom.mjGEOM_SPHERE


def test_only_effectors_collide_with_the_world(robot: RobotModel) -> None:
    bridge = build_model(robot)
    model = bridge.model
    effector_geoms = {g for e in bridge.effectors.values() for g in e.geom_ids}
    for gid in range(model.ngeom):
        touches_terrain = model.geom_contype[gid] & 1 or model.geom_conaffinity[gid] & 2
        if model.geom_bodyid[gid] == 0:
            continue
        assert bool(touches_terrain) == (gid in effector_geoms), model.geom(gid).name


def test_terrain_surfaces_become_geoms() -> None:
    terrain = Terrain.from_dicts(
        [
            {
                "name": "step",
                "vertices": [[0, 0, 0.1], [0.4, 0, 0.1], [0.4, 1, 0.1], [0, 1, 0.1]],
                "friction": 0.4,
            },
            {
                "name": "tilted",
                "vertices": [[1, 0, 0], [1.5, 0, 0.1], [1.5, 1, 0.1], [1, 1, 0]],
                "friction": 0.25,
            },
            {"name": "triangle", "vertices": [[2, 0, 0.2], [3, 0, 0.2], [2.5, 1, 0.2]]},
        ]
    )
    bridge = build_model(load_robot("solo12"), terrain, contact=ContactParameters(surface_thickness=0.05))
    model = bridge.model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert bridge.floor_height == pytest.approx(-0.05)
    for surface in terrain:
        gid = bridge.surface_geom_ids[surface.name]
        assert model.geom_friction[gid, 0] == surface.friction
        expected = mujoco.mjtGeom.mjGEOM_MESH if surface.name == "triangle" else mujoco.mjtGeom.mjGEOM_BOX
        assert model.geom_type[gid] == expected
        # the top of the solid is the surface polygon: rays from above the centroid and from just inside
        # every corner hit it after 0.5 m; rays just outside the corners miss it
        inside = surface.centroid + 0.98 * (surface.vertices - surface.centroid)
        outside = surface.centroid + 1.05 * (surface.vertices - surface.centroid)
        for point in [surface.centroid, *inside]:
            geomid = np.array([-1], dtype=np.int32)
            distance = mujoco.mj_ray(
                model, data, point + 0.5 * surface.normal, -surface.normal, None, 1, -1, geomid
            )
            assert geomid[0] == gid
            assert distance == pytest.approx(0.5, abs=1e-9)
        for point in outside:
            geomid = np.array([-1], dtype=np.int32)
            mujoco.mj_ray(model, data, point + 0.5 * surface.normal, -surface.normal, None, 1, -1, geomid)
            assert geomid[0] != gid


def test_bad_timestep_is_rejected() -> None:
    with pytest.raises(InvalidModel, match="timestep"):
        build_model(load_robot("solo12"), timestep=0.5)


def test_body_collisions_touch_the_terrain_but_not_the_robot() -> None:
    """With body_collisions, a Solo12 lying upside down rests on its base, not on its (effector) feet."""
    robot = load_robot("solo12")
    simulator = Simulator(robot, body_collisions=True)
    model = simulator.model
    effector_geoms = {g for e in simulator.bridge_model.effectors.values() for g in e.geom_ids}
    body_geoms = [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] > 0 and model.geom_contype[g] and g not in effector_geoms
    ]
    assert body_geoms
    assert all(model.geom_conaffinity[g] == 2 for g in body_geoms)  # robot geoms never touch each other
    q = robot.standing_configuration()
    q[3:7] = [1.0, 0.0, 0.0, 0.0]  # 180 deg about x: legs up
    q[2] = 0.3
    simulator.reset(q)
    for _ in range(800):
        simulator.step(np.zeros(robot.num_joints))
    touching = {int(simulator.data.contact[i].geom[k]) for i in range(simulator.data.ncon) for k in (0, 1)}
    assert touching & set(body_geoms)
    assert simulator.state()[0][2] > 0.0  # did not fall through the floor


def test_bias_forces_match_pinocchio(robot: RobotModel) -> None:
    r"""Gravity + Coriolis/centrifugal forces agree, which checks the velocity conventions dynamically.

    With qvel = T(q) v: M_mj (T vdot + Tdot v) + c_mj = tau_mj, and projecting with T^T,
    c_pin = T^T (c_mj + M_mj Tdot v), where Tdot v = (R (w_B x v_B), 0, 0) for the free flyer.
    """
    simulator = Simulator(robot)
    model, data = simulator.model, simulator.data
    pdata = robot.model.createData()
    rng = np.random.default_rng(11)
    M = np.zeros((model.nv, model.nv))
    for _ in range(NUM_CONFIGURATIONS):
        q = random_configuration(robot, rng)
        v = rng.standard_normal(robot.nv)
        simulator.set_state(q, v)
        mujoco.mj_fullM(model, data, M)
        T = velocity_map(simulator, q)
        rotation = rotation_from_xyzw(q[3:7])
        Tdot_v = np.zeros(robot.nv)
        Tdot_v[0:3] = rotation @ np.cross(v[3:6], v[0:3])
        bias_mujoco = T.T @ (data.qfrc_bias + M @ Tdot_v)
        bias_pinocchio = pin.nonLinearEffects(robot.model, pdata, q, v)
        scale = max(1.0, float(np.abs(bias_pinocchio).max()))
        np.testing.assert_allclose(bias_mujoco, bias_pinocchio, rtol=0.0, atol=1e-9 * scale)
