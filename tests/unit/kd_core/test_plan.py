"""Plans: interpolation on vectors and on the manifold, validation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kd_core import (
    ContactPhase,
    ContactPlan,
    FeedbackGains,
    InvalidPlan,
    MotionPlan,
    interpolate_configuration,
    load_robot,
    slerp,
)


def random_quaternion(rng: np.random.Generator) -> np.ndarray:
    q = rng.standard_normal(4)
    return q / np.linalg.norm(q)


def make_plan(n: int = 5, e: int = 2, joints: int = 3, seed: int = 0) -> MotionPlan:
    rng = np.random.default_rng(seed)
    q = rng.standard_normal((n, 7 + joints))
    q[:, 3:7] = [random_quaternion(rng) for _ in range(n)]
    orientations = np.array([[random_quaternion(rng) for _ in range(e)] for _ in range(n)])
    return MotionPlan(
        robot="test", times=np.linspace(0.0, 1.0, n), com=rng.standard_normal((n, 3)),
        lmom=rng.standard_normal((n, 3)), amom=rng.standard_normal((n, 3)),
        effectors=tuple(f"e{i}" for i in range(e)), forces=rng.standard_normal((n, e, 3)),
        torques=rng.standard_normal((n, e, 3)), cops=rng.standard_normal((n, e, 3)),
        effector_positions=rng.standard_normal((n, e, 3)), effector_orientations=orientations,
        contact_active=rng.random((n, e)) > 0.5, joint_names=tuple(f"j{i}" for i in range(joints)),
        q=q, v=rng.standard_normal((n, 6 + joints)), a=rng.standard_normal((n, 6 + joints)),
    )  # fmt: skip


def test_slerp_endpoints_unit_norm_and_constant_speed() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        q0, q1 = random_quaternion(rng), random_quaternion(rng)
        assert np.allclose(slerp(q0, q1, 0.0), q0)
        assert abs(abs(slerp(q0, q1, 1.0) @ q1) - 1.0) < 1e-12
        angles = []
        for s in np.linspace(0.0, 1.0, 6):
            q = slerp(q0, q1, s)
            assert np.linalg.norm(q) == pytest.approx(1.0)
            angles.append(q)
        steps = [2 * np.arccos(min(1.0, abs(a @ b))) for a, b in zip(angles, angles[1:], strict=False)]
        assert np.allclose(steps, steps[0], atol=1e-6)


def test_configuration_interpolation_matches_pinocchio_on_the_base_rotation() -> None:
    """Base orientation follows the geodesic: same rotation as pinocchio's SO(3) interpolation."""
    robot = load_robot("solo12")
    rng = np.random.default_rng(4)
    q0 = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
    q1 = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
    for s in rng.uniform(0.0, 1.0, 5):
        ours = interpolate_configuration(q0, q1, s)
        theirs = pin.interpolate(robot.model, q0, q1, s)
        rot_ours = pin.Quaternion(ours[3:7]).toRotationMatrix()
        rot_theirs = pin.Quaternion(theirs[3:7]).toRotationMatrix()
        assert np.allclose(rot_ours, rot_theirs, atol=1e-9)
        assert np.allclose(ours[7:], theirs[7:])


def test_sample_hits_knots_and_interpolates_linearly() -> None:
    plan = make_plan()
    plan.validate()
    for i, t in enumerate(plan.times):
        sample = plan.sample(t)
        assert np.allclose(sample.com, plan.com[i])
        assert np.allclose(sample.forces, plan.forces[i])
        assert np.allclose(sample.q[7:], plan.q[i, 7:])
    mid = 0.5 * (plan.times[1] + plan.times[2])
    assert np.allclose(plan.sample(mid).lmom, 0.5 * (plan.lmom[1] + plan.lmom[2]))
    assert np.allclose(plan.sample(-1.0).com, plan.com[0])
    assert np.allclose(plan.sample(9.0).com, plan.com[-1])


def test_contact_activity_from_contact_plan() -> None:
    plan = make_plan()
    plan.contact_plan = ContactPlan((ContactPhase("e0", 0.0, 0.4), ContactPhase("e1", 0.3, 1.0)))
    assert list(plan.sample(0.2).contact_active) == [True, False]
    assert list(plan.sample(0.35).contact_active) == [True, True]
    assert list(plan.sample(0.8).contact_active) == [False, True]


def test_validate_names_the_bad_field() -> None:
    plan = make_plan()
    plan.com = plan.com[:-1]
    with pytest.raises(InvalidPlan, match="com"):
        plan.validate()
    plan = make_plan()
    plan.q[2, 0] = np.nan
    with pytest.raises(InvalidPlan, match="q holds NaN"):
        plan.validate()
    plan = make_plan()
    plan.times[3] = plan.times[1]
    with pytest.raises(InvalidPlan, match="increasing"):
        plan.validate()
    with pytest.raises(InvalidPlan, match="at least one knot"):
        MotionPlan.empty().validate()


def test_contact_plan_validation() -> None:
    ok = ContactPlan((ContactPhase("a", 0.0, 0.5), ContactPhase("a", 0.6, 1.0)))
    ok.validate(["a"], horizon=1.0)
    with pytest.raises(InvalidPlan, match="overlap"):
        ContactPlan((ContactPhase("a", 0.0, 0.5), ContactPhase("a", 0.4, 1.0))).validate()
    with pytest.raises(InvalidPlan, match="t_end"):
        ContactPlan((ContactPhase("a", 0.5, 0.5),)).validate()
    with pytest.raises(InvalidPlan, match="unknown effector"):
        ok.validate(["b"])
    with pytest.raises(InvalidPlan, match="horizon"):
        ok.validate(["a"], horizon=0.8)


def test_gains_interpolation_and_validation() -> None:
    times = np.array([0.0, 1.0, 2.0])
    gains = FeedbackGains("p", times, {"K": np.stack([np.eye(2) * k for k in (1.0, 3.0, 5.0)])})
    gains.validate()
    assert np.allclose(gains.at("K", 0.5), 2.0 * np.eye(2))
    assert np.allclose(gains.at("K", 7.0), 5.0 * np.eye(2))
    gains.gains["K"][1, 0, 0] = np.inf
    with pytest.raises(InvalidPlan, match="NaN or inf"):
        gains.validate()
