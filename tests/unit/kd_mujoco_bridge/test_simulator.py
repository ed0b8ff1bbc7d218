"""Simulator: standing rest, contact wrenches, pushes, commands, resets, rendering."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kd_core.robots import RobotModel, load_robot
from kd_core.terrain import Terrain
from kd_mujoco_bridge.errors import InvalidCommand, InvalidState, UnknownBody
from kd_mujoco_bridge.posture_hold import PostureHold
from kd_mujoco_bridge.simulator import Simulator

GRAVITY = 9.81


def hold(simulator: Simulator, controller: PostureHold, steps: int) -> list[float]:
    heights = []
    for _ in range(steps):
        q, v = simulator.state()
        simulator.step(controller.compute_torques(q, v))
        heights.append(simulator.state()[0][2])
    return heights


def test_standing_configuration_rests_without_drop(robot: RobotModel) -> None:
    """Feet start on the ground: the base moves < 1 mm (soft-contact penetration only)."""
    simulator = Simulator(robot)
    q0 = robot.standing_configuration()
    simulator.reset(q0)
    heights = hold(simulator, PostureHold.for_robot(robot), 1000)
    assert max(abs(h - q0[2]) for h in heights) < 1e-3
    q, v = simulator.state()
    assert np.abs(v).max() < 1e-2


def test_contact_wrenches_balance_gravity_at_rest(robot: RobotModel) -> None:
    r"""At rest: sum F_i = m g e_z (1 %), sum (o_i - c) x F_i + T_i = 0 (torques about the effector origins)."""
    simulator = Simulator(robot)
    hold(simulator, PostureHold.for_robot(robot), 1000)
    wrenches = simulator.contact_wrenches()
    positions = simulator.effector_positions()
    q, _ = simulator.state()
    com = pin.centerOfMass(robot.model, robot.model.createData(), q)
    total_force = sum(w.force for w in wrenches.values())
    weight = robot.mass * GRAVITY
    np.testing.assert_allclose(total_force, [0.0, 0.0, weight], atol=0.01 * weight)
    moment = sum(np.cross(positions[n] - com, w.force) + w.torque for n, w in wrenches.items())
    assert np.linalg.norm(moment) < 0.01 * weight * 0.1  # 1 % of the weight times a 10 cm lever
    for effector in robot.end_effectors:
        assert wrenches[effector.name].in_contact == (effector.role == "foot")
        if effector.role != "foot":
            assert np.all(wrenches[effector.name].force == 0.0)


def test_sole_wrench_carries_the_centre_of_pressure() -> None:
    """A TALOS sole's torque about its frame puts the CoP inside the sole rectangle."""
    robot = load_robot("talos")
    simulator = Simulator(robot)
    hold(simulator, PostureHold.for_robot(robot), 500)
    for name in ("left_sole", "right_sole"):
        wrench = simulator.contact_wrenches()[name]
        rotation = simulator.data.site_xmat[simulator.bridge_model.effectors[name].site_id].reshape(3, 3)
        force, torque = rotation.T @ wrench.force, rotation.T @ wrench.torque
        cop = np.array([-torque[1] / force[2], torque[0] / force[2]])
        half = np.array(robot.effector(name).half_size)
        assert np.all(np.abs(cop) <= half + 1e-9)


def test_push_in_the_air_changes_com_velocity_by_impulse_over_mass(robot: RobotModel) -> None:
    simulator = Simulator(robot)
    q = robot.standing_configuration()
    q[2] += 2.0
    simulator.reset(q)
    controller = PostureHold.for_robot(robot, q)
    force = np.array([2.0, -1.0, 0.5]) * robot.mass  # accelerations 2, -1, 0.5 m/s^2
    duration = 0.1
    simulator.apply_external_wrench("", force, np.zeros(3), duration)
    steps = 150
    for _ in range(steps):
        qk, vk = simulator.state()
        simulator.step(controller.compute_torques(qk, vk))
    q1, v1 = simulator.state()
    data = robot.model.createData()
    pin.centerOfMass(robot.model, data, q1, v1)
    expected = force * duration / robot.mass + np.array([0.0, 0.0, -GRAVITY]) * steps * simulator.timestep
    np.testing.assert_allclose(data.vcom[0], expected, rtol=0.0, atol=0.01 * np.abs(expected).max())


def test_bad_commands_are_rejected(robot: RobotModel) -> None:
    simulator = Simulator(robot)
    n = robot.num_joints
    with pytest.raises(InvalidCommand, match=f"expected {n}"):
        simulator.step(np.zeros(n + 1))
    tau = np.zeros(n)
    tau[3] = np.nan
    with pytest.raises(InvalidCommand, match=r"not finite at indices \[3\]"):
        simulator.step(tau)
    assert simulator.time == 0.0
    applied = simulator.step(np.full(n, 1e4))
    np.testing.assert_array_equal(applied, robot.tau_max)
    np.testing.assert_array_equal(simulator.last_torque, robot.tau_max)
    assert simulator.time == pytest.approx(simulator.timestep)


def test_bad_reset_keeps_the_state() -> None:
    robot = load_robot("solo12")
    simulator = Simulator(robot)
    for _ in range(3):
        simulator.step(np.zeros(robot.num_joints))
    q_before, _ = simulator.state()
    bad = robot.standing_configuration()
    bad[3:7] = [0.0, 0.0, 0.5, 0.5]
    with pytest.raises(InvalidState, match="norm"):
        simulator.reset(bad)
    with pytest.raises(InvalidState, match="nq=19"):
        simulator.reset(np.zeros(5))
    np.testing.assert_array_equal(simulator.state()[0], q_before)


def test_unknown_body_lists_valid_ones() -> None:
    simulator = Simulator(load_robot("solo12"))
    with pytest.raises(UnknownBody, match="base_link"):
        simulator.apply_external_wrench("no_such_link", np.ones(3), np.zeros(3), 0.1)
    with pytest.raises(InvalidCommand, match="duration_sec"):
        simulator.apply_external_wrench("", np.ones(3), np.zeros(3), 0.0)


def test_reset_with_terrain_rebuilds_the_world() -> None:
    robot = load_robot("solo12")
    simulator = Simulator(robot)
    height = 0.2
    platform = Terrain.from_dicts(
        [
            {
                "name": "platform",
                "vertices": [[-1, -1, height], [1, -1, height], [1, 1, height], [-1, 1, height]],
            }
        ]
    )
    q0 = robot.standing_configuration(ground_height=height)
    simulator.reset(q0, terrain=platform)
    assert simulator.time == 0.0
    assert simulator.terrain is platform
    heights = hold(simulator, PostureHold.for_robot(robot, q0), 500)
    assert abs(heights[-1] - q0[2]) < 1e-3
    total = np.sum([w.force for w in simulator.contact_wrenches().values()], axis=0)
    assert total[2] == pytest.approx(robot.mass * GRAVITY, rel=0.01)


def test_friction_comes_from_the_surface() -> None:
    """Every contact uses the surface's mu; on a 30 deg incline mu = 0.1 slides (a = g (sin - mu cos))."""
    robot = load_robot("solo12")
    slope = np.tan(np.radians(30.0))
    vertices = [[-2, -2, -2 * slope], [2, -2, -2 * slope], [2, 2, 2 * slope], [-2, 2, 2 * slope]]
    displacement = {}
    for mu in (0.1, 1.0):
        terrain = Terrain.from_dicts([{"name": "incline", "vertices": vertices, "friction": mu}])
        surface = terrain.surfaces[0]
        simulator = Simulator(robot, terrain)
        q0 = robot.standing_configuration()
        q0[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(np.radians(30.0), 0.0, 0.0)).coeffs()  # base z = normal
        gaps = [
            surface.normal @ p.translation - surface.offset - 0.0175
            for p in robot.effector_placements(q0).values()
        ]
        q0[0:3] -= (min(gaps) - 1e-4) * surface.normal
        simulator.reset(q0)
        hold(simulator, PostureHold.for_robot(robot, q0), 500)
        assert simulator.data.ncon > 0
        for i in range(simulator.data.ncon):
            assert simulator.data.contact[i].friction[0] == mu
        displacement[mu] = float(np.linalg.norm(simulator.state()[0][:3] - q0[:3]))
    free_slide = 0.5 * GRAVITY * (0.5 - 0.1 * np.sqrt(3) / 2) * 0.5**2  # 0.5 s from rest
    assert displacement[0.1] > 0.7 * free_slide
    assert displacement[1.0] < 0.2 * free_slide


def test_renderer_draws_the_robot() -> None:
    simulator = Simulator(load_robot("solo12"))
    try:
        renderer = simulator.make_renderer(64, 48)
    except Exception as exc:  # no offscreen GL in this environment (set MUJOCO_GL=osmesa)
        pytest.skip(f"no offscreen OpenGL context: {exc}")
    try:
        renderer.update_scene(simulator.data, simulator.tracking_camera())
        image = renderer.render()
    finally:
        renderer.close()
    assert image.shape == (48, 64, 3)
    assert image.std() > 1.0


def test_push_on_a_leg_body_moves_the_whole_robot() -> None:
    """A wrench on any robot body: linear momentum changes by the impulse (in the air, gravity removed)."""
    robot = load_robot("solo12")
    simulator = Simulator(robot)
    q = robot.standing_configuration()
    q[2] += 2.0
    simulator.reset(q)
    controller = PostureHold.for_robot(robot, q)
    force = np.array([0.0, 1.5, 0.0])
    simulator.apply_external_wrench("FL_LOWER_LEG", force, np.zeros(3), 0.05)
    for _ in range(100):
        qk, vk = simulator.state()
        simulator.step(controller.compute_torques(qk, vk))
    q1, v1 = simulator.state()
    data = robot.model.createData()
    pin.centerOfMass(robot.model, data, q1, v1)
    np.testing.assert_allclose(
        data.vcom[0][:2], force[:2] * 0.05 / robot.mass, atol=0.01 * 1.5 * 0.05 / robot.mass
    )


def test_sticking_feet_do_not_creep_on_an_incline() -> None:
    """Solo12 held on a 15 deg incline with mu = 0.7: the feet move < 2 mm in 2 s (5.3 mm with impratio = 1)."""
    robot = load_robot("solo12")
    angle = np.radians(15.0)
    slope = np.tan(angle)
    vertices = [[-2, -2, -2 * slope], [2, -2, -2 * slope], [2, 2, 2 * slope], [-2, 2, 2 * slope]]
    terrain = Terrain.from_dicts([{"name": "incline", "vertices": vertices, "friction": 0.7}])
    surface = terrain.surfaces[0]
    simulator = Simulator(robot, terrain)
    q0 = robot.standing_configuration()
    q0[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(angle, 0.0, 0.0)).coeffs()
    gaps = [
        surface.normal @ p.translation - surface.offset - 0.0175
        for p in robot.effector_placements(q0).values()
    ]
    q0[0:3] -= (min(gaps) - 1e-4) * surface.normal
    simulator.reset(q0)
    controller = PostureHold.for_robot(robot, q0)
    hold(simulator, controller, 500)
    before = simulator.effector_positions()
    hold(simulator, controller, 2000)
    after = simulator.effector_positions()
    assert max(float(np.linalg.norm(after[n] - before[n])) for n in before) < 2e-3


def test_hand_contact_is_reported_on_the_hand() -> None:
    """A TALOS hand pushed down (30 N) onto a table: the hand reports the contact and its torque lever."""
    robot = load_robot("talos")
    q0 = robot.standing_configuration()
    hand = robot.effector_placements(q0)["left_hand"].translation
    radius = robot.effector("left_hand").radius
    top = hand[2] - radius  # the sphere touches the table top
    x, y = hand[0], hand[1]
    vertices = [
        [x - 0.1, y - 0.1, top],
        [x + 0.1, y - 0.1, top],
        [x + 0.1, y + 0.1, top],
        [x - 0.1, y + 0.1, top],
    ]
    ground = [[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]]
    terrain = Terrain.from_dicts(
        [{"name": "ground", "vertices": ground}, {"name": "table", "vertices": vertices}]
    )
    simulator = Simulator(robot, terrain)
    simulator.reset(q0)
    hand_body = simulator.model.body(simulator.bridge_model.effectors["left_hand"].body_id).name
    simulator.apply_external_wrench(hand_body, [0.0, 0.0, -30.0], np.zeros(3), 1.0)
    hold(simulator, PostureHold.for_robot(robot), 300)
    wrenches = simulator.contact_wrenches()
    left = wrenches["left_hand"]
    assert left.in_contact and left.force[2] > 5.0
    assert not wrenches["right_hand"].in_contact
    assert wrenches["left_sole"].in_contact and wrenches["right_sole"].in_contact
    # one contact point at the bottom of the sphere, below the hand frame origin o (to within the tiny
    # penetration and the sphere's tilt): torque about o = (p - o) x F with p - o = (0, 0, -r)
    lever = np.array([0.0, 0.0, -radius])
    np.testing.assert_allclose(
        left.torque, np.cross(lever, left.force), atol=float(0.05 * radius * np.linalg.norm(left.force))
    )
