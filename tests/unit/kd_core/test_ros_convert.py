"""Message round trips for every converted type, lossless, including empty and 2,000-knot plans."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("kd_msgs.msg")

from rclpy.serialization import deserialize_message, serialize_message

import kd_msgs.msg as m
from kd_core import (
    ContactPhase,
    ContactPlan,
    FeedbackGains,
    InvalidPlan,
    MotionPlan,
    PlanStats,
    Surface,
    Terrain,
)
from kd_core import ros_convert as rc

from .test_plan import make_plan


def through_wire(msg: object, msg_type: type) -> object:
    return deserialize_message(serialize_message(msg), msg_type)


def assert_plans_equal(a: MotionPlan, b: MotionPlan) -> None:
    for name in ("times", "com", "lmom", "amom", "forces", "torques", "cops", "effector_positions",
                 "effector_orientations", "contact_active", "q", "v", "a"):  # fmt: skip
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.effectors == b.effectors and a.joint_names == b.joint_names
    assert (a.robot, a.motion_name, a.plan_id) == (b.robot, b.motion_name, b.plan_id)
    assert a.stats == b.stats
    assert a.contact_plan.phases == b.contact_plan.phases
    assert a.terrain.names() == b.terrain.names()


@pytest.mark.parametrize("knots", [1, 7, 2000])
def test_motion_plan_round_trip(knots: int) -> None:
    plan = make_plan(n=knots, e=4, joints=12, seed=knots)
    plan.motion_name = "jump"
    plan.contact_plan = ContactPlan(
        (ContactPhase("e0", 0.0, 0.3, [1.0, 2.0, 3.0], [0.0, 0.0, 0.6, 0.8], "ground"),), robot="test"
    )
    plan.terrain = Terrain.flat_ground(friction=0.4)
    plan.stats = PlanStats(status="converged", kd_iterations=2, dynamics_sec=0.25, extra={"nodes": 3.0})
    msg = through_wire(rc.motion_plan_to_msg(plan), m.MotionPlan)
    assert_plans_equal(plan, rc.motion_plan_from_msg(msg))


def test_empty_plan_round_trip() -> None:
    plan = MotionPlan.empty("solo12")
    again = rc.motion_plan_from_msg(through_wire(rc.motion_plan_to_msg(plan), m.MotionPlan))
    assert again.num_knots == 0 and again.robot == "solo12"


def test_truncated_plan_message_names_the_field() -> None:
    msg = rc.motion_plan_to_msg(make_plan())
    msg.forces = msg.forces[:-1]
    with pytest.raises(InvalidPlan, match="forces"):
        rc.motion_plan_from_msg(msg)


def test_gains_round_trip_and_bad_size() -> None:
    rng = np.random.default_rng(2)
    gains = FeedbackGains(
        "abc", np.linspace(0, 1, 11), {"K_lambda": rng.standard_normal((11, 24, 9)),
                                       "K_q": rng.standard_normal((11, 12, 36))},
        {"K_lambda": "wrench from centroidal error"},
    )  # fmt: skip
    again = rc.gains_from_msg(through_wire(rc.gains_to_msg(gains), m.FeedbackGains))
    assert again.plan_id == "abc" and np.array_equal(again.times, gains.times)
    for name, value in gains.gains.items():
        assert np.array_equal(again.gains[name], value)
    assert again.descriptions["K_lambda"] == "wrench from centroidal error"
    msg = rc.gains_to_msg(gains)
    msg.gains[0].rows = 23
    with pytest.raises(InvalidPlan, match="K_lambda"):
        rc.gains_from_msg(msg)


def test_terrain_and_contact_plan_round_trip() -> None:
    terrain = Terrain(
        (Surface("step", np.array([[0, 0, 0.1], [1, 0, 0.1], [1, 1, 0.1], [0, 1, 0.1]]), 0.35),)
    )
    again = rc.terrain_from_msg(through_wire(rc.terrain_to_msg(terrain), m.Terrain))
    assert np.array_equal(again.surface("step").vertices, terrain.surface("step").vertices)
    assert again.surface("step").friction == 0.35
    plan = ContactPlan((ContactPhase("FL_FOOT", 0.1, 0.9, [0.2, 0.1, 0.0], surface="step"),), robot="solo12")
    back = rc.contact_plan_from_msg(through_wire(rc.contact_plan_to_msg(plan), m.ContactPlan))
    assert back.robot == "solo12" and back.phases[0].surface == "step"
    assert np.array_equal(back.phases[0].position, plan.phases[0].position)
