r"""Settings of the kinematics optimizer (the ``kinematics:`` section of a motion file).

Weights are those of the quadratic costs of problems (17a) and (18a). Every
residual is normalized so that one set of defaults serves a 2.5 kg quadruped
and a 90 kg humanoid:

- CoM and effector positions in metres, effector orientations in radians
  (``log3`` of the orientation error, never Euler angles);
- momenta divided by the robot mass (l/m in m/s, k/m in m^2/s);
- posture in radians (joint coordinates), base orientation in radians;
- joint/base velocities in rad/s or m/s, accelerations in rad/s^2 or m/s^2.

A file without a ``kinematics:`` section uses the defaults below, which
converge on every shipped motion.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from kd_core.errors import InvalidMotion
from kd_planner.kinematics.obstacles import Obstacle, obstacle_from_dict


@dataclass(frozen=True)
class KinematicsSettings:
    """Weights, limits and iteration counts of the kinematics optimizer.

    Attributes:
        weight_com: CoM tracking [1/m^2].
        weight_lmom, weight_amom: momentum tracking, mass-normalized residuals.
        weight_contact: stance effector position (slip) [1/m^2].
        weight_contact_orientation: stance orientation of flat effectors [1/rad^2].
        weight_swing: swing effector position tracking [1/m^2].
        weight_swing_orientation: swing orientation of flat effectors [1/rad^2].
        weight_posture: joint posture toward the initial posture [1/rad^2].
        weight_base_orientation: base orientation toward the initial one [1/rad^2].
        weight_velocity: joint velocity regularization.
        weight_base_velocity: base velocity regularization.
        weight_acceleration: acceleration regularization (all of v), the
            smoothness term of (18a).
        damping: Levenberg-Marquardt damping on the step [-].
        swing_height_m: apex of a swing above the higher of its two contacts [m].
        hand_swing_height_m: the same for effectors whose role is "hand" [m].
        ik_max_iterations: iterations k of problem (17) per knot.
        ik_tolerance: stop (17) when the step infinity-norm is below [rad or m].
        ik_cost_tolerance: stop (17) at a knot when the model-predicted relative cost decrease
            is below this (the precise start, used when no horizon problem follows or with
            obstacles).
        ik_cost_tolerance_before_horizon: the same when (18) follows and only needs (17) as a
            starting point.
        horizon: run the time-horizon problem (18) after (17).
        horizon_max_iterations: sequential convex iterations of (18).
        horizon_tolerance: relative cost decrease below which (18) stops.
        horizon_corrections: chord corrections per (18) iteration, reusing its factorization.
        enforce_velocity_limits: joint velocity limits as QP inequalities.
        velocity_limit_scale: fraction of robot.v_max used as the limit.
        reach_tolerance_m: a stance effector farther than this from its contact
            after optimization makes the problem ``InfeasibleProblem``.
        obstacles: boxes and spheres the swing effectors must avoid (Sec. 4.2.3).
        obstacle_margin_m: clearance kept from obstacles [m].
        consensus_max_iterations: ADMM iterations (19a)-(19c).
        consensus_rho: ADMM penalty rho (weight of the consensus targets) [1/m^2].
        via_points: effector -> list of (t [s], x, y, z [m]) the swing must pass.
    """

    weight_com: float = 1e5
    weight_lmom: float = 1e2
    weight_amom: float = 1e2
    weight_contact: float = 1e6
    weight_contact_orientation: float = 1e4
    weight_swing: float = 1e4
    weight_swing_orientation: float = 1e2
    weight_posture: float = 3e-1
    weight_base_orientation: float = 1e0
    weight_velocity: float = 1e-3
    weight_base_velocity: float = 1e-3
    weight_acceleration: float = 1e-5
    damping: float = 1e-6
    swing_height_m: float = 0.05
    hand_swing_height_m: float = 0.0
    ik_max_iterations: int = 6
    ik_tolerance: float = 1e-5
    ik_cost_tolerance: float = 1e-10
    ik_cost_tolerance_before_horizon: float = 1e-4
    horizon: bool = True
    horizon_max_iterations: int = 6
    horizon_tolerance: float = 1e-3
    horizon_corrections: int = 3
    enforce_velocity_limits: bool = True
    velocity_limit_scale: float = 1.0
    reach_tolerance_m: float = 0.02
    obstacles: tuple[Obstacle, ...] = ()
    obstacle_margin_m: float = 0.01
    consensus_max_iterations: int = 10
    consensus_rho: float = 1e4
    via_points: dict[str, tuple[tuple[float, float, float, float], ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name.startswith("weight_") or f.name in ("damping",):
                _check_range(f.name, value, 0.0, 1e12)
        _check_range("swing_height_m", self.swing_height_m, 0.0, 1.0)
        _check_range("hand_swing_height_m", self.hand_swing_height_m, 0.0, 1.0)
        _check_int("ik_max_iterations", self.ik_max_iterations, 1, 1000)
        _check_range("ik_tolerance", self.ik_tolerance, 1e-12, 1.0)
        _check_range("ik_cost_tolerance", self.ik_cost_tolerance, 0.0, 1.0)
        _check_range("ik_cost_tolerance_before_horizon", self.ik_cost_tolerance_before_horizon, 0.0, 1.0)
        _check_int("horizon_corrections", self.horizon_corrections, 0, 100)
        _check_int("horizon_max_iterations", self.horizon_max_iterations, 0, 1000)
        _check_range("horizon_tolerance", self.horizon_tolerance, 0.0, 1.0)
        _check_range("velocity_limit_scale", self.velocity_limit_scale, 1e-3, 10.0)
        _check_range("reach_tolerance_m", self.reach_tolerance_m, 1e-4, 10.0)
        _check_range("obstacle_margin_m", self.obstacle_margin_m, 0.0, 1.0)
        _check_int("consensus_max_iterations", self.consensus_max_iterations, 1, 1000)
        _check_range("consensus_rho", self.consensus_rho, 1e-6, 1e12)
        for name, points in self.via_points.items():
            for point in points:
                if len(point) != 4:
                    raise InvalidMotion(
                        f"kinematics.via_points.{name}: each via point is [t, x, y, z], got {list(point)}"
                    )

    @staticmethod
    def from_dict(d: dict[str, Any] | None) -> KinematicsSettings:
        """Parse the ``kinematics:`` section of a motion file.

        Raises:
            InvalidMotion: an unknown key (the message lists the valid keys), a
                value of the wrong type or out of its range.
        """
        if d is None:
            return KinematicsSettings()
        if not isinstance(d, dict):
            raise InvalidMotion(f"kinematics: expected a mapping, got {type(d).__name__}")
        names = {f.name: f for f in dataclasses.fields(KinematicsSettings)}
        kwargs: dict[str, Any] = {}
        for key, value in d.items():
            if key not in names:
                raise InvalidMotion(f"kinematics: unknown key {key!r}; valid keys: {sorted(names)}")
            if key == "obstacles":
                if not isinstance(value, list):
                    raise InvalidMotion("kinematics.obstacles: expected a list of {type, ...} mappings")
                kwargs[key] = tuple(obstacle_from_dict(item, i) for i, item in enumerate(value))
            elif key == "via_points":
                if not isinstance(value, dict):
                    raise InvalidMotion("kinematics.via_points: expected {effector: [[t, x, y, z], ...]}")
                kwargs[key] = {
                    str(e): tuple(tuple(float(x) for x in p) for p in pts) for e, pts in value.items()
                }
            else:
                kwargs[key] = _coerce(key, value, names[key].default)
        return KinematicsSettings(**kwargs)


def _coerce(key: str, value: Any, default: Any) -> Any:
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise InvalidMotion(f"kinematics.{key}: expected true or false, got {value!r}")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise InvalidMotion(f"kinematics.{key}: expected an integer, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidMotion(f"kinematics.{key}: expected a number, got {value!r}")
    return float(value)


def _check_range(name: str, value: float, low: float, high: float) -> None:
    if not (low <= value <= high):
        raise InvalidMotion(f"kinematics.{name}={value!r} is out of range [{low:g}, {high:g}]")


def _check_int(name: str, value: int, low: int, high: int) -> None:
    if not (low <= value <= high):
        raise InvalidMotion(f"kinematics.{name}={value!r} is out of range [{low}, {high}]")
