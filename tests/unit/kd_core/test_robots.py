"""Robot registry: masses, sizes, effector frames, limits, bad names."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kd_core import UnknownRobot, load_robot, robot_names


def test_registry_lists_both_robots() -> None:
    assert {"solo12", "talos"} <= set(robot_names())


@pytest.mark.parametrize(
    ("name", "mass", "nq", "nv", "n_effectors"),
    [("solo12", 2.5, 19, 18, 4), ("talos", 90.27, 39, 38, 4)],
)
def test_robot_sizes_and_mass(name: str, mass: float, nq: int, nv: int, n_effectors: int) -> None:
    robot = load_robot(name)
    assert robot.mass == pytest.approx(mass, rel=2e-3)
    assert (robot.nq, robot.nv) == (nq, nv)
    assert robot.num_joints == nq - 7 == len(robot.joint_names)
    assert len(robot.end_effectors) == n_effectors
    for effector in robot.end_effectors:
        assert robot.model.existFrame(effector.frame)
        assert effector.contact in ("point", "flat")
        if effector.contact == "flat":
            assert min(effector.half_size) > 0.0


@pytest.mark.parametrize("name", ["solo12", "talos"])
def test_limits_finite_and_ordered(name: str) -> None:
    robot = load_robot(name)
    for values in (robot.q_lower, robot.q_upper, robot.v_max, robot.tau_max):
        assert values.shape == (robot.num_joints,)
        assert np.all(np.isfinite(values))
    assert np.all(robot.q_lower < robot.q_upper)
    assert np.all(robot.v_max > 0.0) and np.all(robot.tau_max > 0.0)
    q = robot.q_reference[7:]
    assert np.all(q >= robot.q_lower - 1e-9) and np.all(q <= robot.q_upper + 1e-9)


@pytest.mark.parametrize("name", ["solo12", "talos"])
def test_standing_configuration_puts_feet_on_the_ground(name: str) -> None:
    robot = load_robot(name)
    q = robot.standing_configuration()
    assert np.linalg.norm(q[3:7]) == pytest.approx(1.0)
    placements = robot.effector_placements(q)
    for effector in robot.end_effectors:
        if effector.role != "foot":
            continue
        z = placements[effector.name].translation[2]
        bottom = z - effector.radius if effector.contact == "point" else z
        assert bottom == pytest.approx(0.0, abs=2e-3)
    assert robot.com(q)[2] > 0.1


def test_talos_sole_frames_point_up_in_half_sitting() -> None:
    robot = load_robot("talos")
    placements = robot.effector_placements(robot.standing_configuration())
    for sole in ("left_sole", "right_sole"):
        z_axis = placements[sole].rotation[:, 2]
        assert z_axis @ np.array([0.0, 0.0, 1.0]) == pytest.approx(1.0, abs=1e-5)


def test_model_limits_match_robot_limits() -> None:
    robot = load_robot("solo12")
    assert np.allclose(robot.model.effortLimit[6:], robot.tau_max)
    assert np.allclose(robot.model.lowerPositionLimit[7:], robot.q_lower)
    assert pin.isNormalized(robot.model, robot.q_reference)


def test_unknown_robot_lists_valid_names() -> None:
    with pytest.raises(UnknownRobot, match="solo12") as info:
        load_robot("atlas")
    assert "atlas" in str(info.value) and "talos" in str(info.value)
