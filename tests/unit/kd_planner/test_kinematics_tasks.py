"""Finite-difference checks of every analytic derivative of the kinematics optimizer.

Central differences on the Lie group, q (+) (+-h e_i), step h = 1e-6; tolerances
are stated per quantity (relative to the derivative's magnitude).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kd_core import ContactPhase, ContactPlan, load_robot
from kd_planner.kinematics import KinematicsSettings, build_kinematic_problem, centroidal_from_configurations
from kd_planner.kinematics.obstacles import Obstacle, projection_objective
from kd_planner.kinematics.tasks import (
    KinematicsEvaluator,
    configuration_difference,
    difference_jacobians,
    integrate,
    orientation_error,
    orientation_error_jacobian,
)

STEP = 1e-6
TOL = 1e-5  # relative to max |derivative|


def _fd(fun, robot, q):
    cols = []
    for e in np.eye(robot.nv):
        cols.append((fun(integrate(robot, q, STEP * e)) - fun(integrate(robot, q, -STEP * e))) / (2 * STEP))
    return np.stack(cols, axis=-1)


def _close(analytic, numeric, tol=TOL):
    scale = max(1.0, float(np.max(np.abs(numeric))))
    assert float(np.max(np.abs(analytic - numeric))) <= tol * scale


@pytest.fixture(params=["solo12", "talos"])
def robot(request):
    return load_robot(request.param)


def _random_configuration(robot, seed):
    rng = np.random.default_rng(seed)
    q = integrate(robot, robot.q_reference, 0.2 * rng.normal(size=robot.nv))
    q[7:] = np.clip(q[7:], robot.q_lower, robot.q_upper)
    return q, rng.normal(size=robot.nv)


def test_com_momentum_and_effector_jacobians(robot) -> None:
    q, v = _random_configuration(robot, 1)
    ev = KinematicsEvaluator(robot, tuple(robot.effector_names))
    kin = ev.evaluate(q, v)
    _close(kin.J_com, _fd(lambda x: ev.evaluate(x, derivatives=False).com, robot, q))
    _close(kin.dh_dq, _fd(lambda x: ev.momentum(x, v), robot, q))
    np.testing.assert_allclose(kin.A @ v, ev.momentum(q, v), atol=1e-12)
    for e in range(len(robot.effector_names)):
        _close(kin.J_pos[e], _fd(lambda x, e=e: ev.evaluate(x, derivatives=False).positions[e], robot, q))
        R_ref = pin.exp3(np.array([0.1, -0.2, 0.3])) @ kin.rotations[e]
        jac = orientation_error_jacobian(kin.rotations[e], R_ref, kin.J_rot[e])
        num = _fd(
            lambda x, e=e, R_ref=R_ref: orientation_error(
                ev.evaluate(x, derivatives=False).rotations[e], R_ref
            ),
            robot,
            q,
        )
        _close(jac, num)


def test_difference_jacobians(robot) -> None:
    q0, _ = _random_configuration(robot, 2)
    q1, _ = _random_configuration(robot, 3)
    D0, D1 = difference_jacobians(robot, q0, q1)
    _close(D0, _fd(lambda x: configuration_difference(robot, x, q1), robot, q0))
    _close(D1, _fd(lambda x: configuration_difference(robot, q0, x), robot, q1))


def test_residual_block_jacobians_of_problem_17_18() -> None:
    """Every block of (17a)/(18a) against FD in the steps of knots t-2, t-1, t."""
    robot = load_robot("talos")  # flat feet: orientation blocks included
    n = 6
    times = np.linspace(0.0, 0.25, n)
    rng = np.random.default_rng(4)
    q = np.array([robot.standing_configuration()] * n)
    for k in range(1, n):
        q[k] = integrate(robot, q[k - 1], 0.02 * rng.normal(size=robot.nv))
        q[k, 7:] = np.clip(q[k, 7:], robot.q_lower, robot.q_upper)
    active = np.ones((n, 4), dtype=bool)
    active[2:4, 0] = False  # a swing of the left sole
    active[:, 2:] = False
    centroidal = centroidal_from_configurations(robot, times, q, active)
    centroidal.com[:] += 0.01  # non-zero residuals everywhere
    centroidal.lmom[:] += 1.0
    plan = ContactPlan((ContactPhase("left_sole", 0.0, 0.05), ContactPhase("right_sole", 0.0, 0.25)), "talos")
    settings = KinematicsSettings(weight_acceleration=1e-2, weight_velocity=1e-1)
    problem = build_kinematic_problem(robot, centroidal, plan, q[0], settings)
    qp = q.copy()
    qp[1:] = [integrate(robot, x, 0.05 * rng.normal(size=robot.nv)) for x in q[1:]]
    t = 4
    kin = problem.evaluator.evaluate(qp[t], problem.velocity(qp[t - 1], qp[t], t))
    blocks = problem.blocks(t, qp, kin)
    names = {b.name.split("[")[0] for b in blocks}
    assert {"com", "momentum", "position", "orientation", "posture", "velocity", "acceleration"} <= names

    def residuals(traj):
        v_t = problem.velocity(traj[t - 1], traj[t], t)
        kk = problem.evaluator.evaluate(traj[t], v_t, derivatives=False)
        return [b.residual for b in problem.blocks(t, traj, kk)]

    for knot in (t - 2, t - 1, t):
        for i in range(robot.nv):
            plus, minus = qp.copy(), qp.copy()
            e = np.zeros(robot.nv)
            e[i] = STEP
            plus[knot] = integrate(robot, qp[knot], e)
            minus[knot] = integrate(robot, qp[knot], -e)
            for b, rp, rm in zip(blocks, residuals(plus), residuals(minus)):
                numeric = (rp - rm) / (2 * STEP)
                analytic = b.jacobians.get(knot, np.zeros((b.residual.shape[0], robot.nv)))[:, i]
                scale = max(1.0, float(np.max(np.abs(numeric))))
                assert np.max(np.abs(analytic - numeric)) <= 1e-4 * scale, (b.name, knot, i)


def test_obstacle_distance_gradient_and_projection_objective_gradient() -> None:
    rng = np.random.default_rng(5)
    box = Obstacle("box", (0.1, 0.0, 0.05), half_size=(0.05, 0.1, 0.05))
    sphere = Obstacle("sphere", (0.0, 0.2, 0.1), radius=0.05)
    pts = rng.uniform(-0.1, 0.3, size=(40, 3))
    for o in (box, sphere):
        grad = o.distance_gradient(pts)
        for i in range(3):
            e = np.zeros(3)
            e[i] = STEP
            num = (o.distance(pts + e) - o.distance(pts - e)) / (2 * STEP)
            np.testing.assert_allclose(grad[:, i], num, atol=1e-5)
    y = rng.uniform(0.0, 0.2, size=(8, 3))
    z = y + 0.01 * rng.normal(size=y.shape)
    fixed = np.zeros(8, dtype=bool)
    fixed[0] = True
    value, grad = projection_objective(z.ravel(), y, (box, sphere), 0.02, 0.5, 1e3, fixed)
    num = np.zeros_like(grad)
    for i in range(z.size):
        e = np.zeros(z.size)
        e[i] = STEP
        fp, _ = projection_objective(z.ravel() + e, y, (box, sphere), 0.02, 0.5, 1e3, fixed)
        fm, _ = projection_objective(z.ravel() - e, y, (box, sphere), 0.02, 0.5, 1e3, fixed)
        num[i] = (fp - fm) / (2 * STEP)
    num[:3] = 0.0  # the fixed point's gradient is zeroed on purpose
    np.testing.assert_allclose(grad, num, atol=1e-4 * max(1.0, np.max(np.abs(num))))
