r"""One control tick: measured state -> joint torques (thesis Sec. 5.5, Figs. 31-33).

At time t the controller

1. updates the whole-body dynamics at the measured (q, q̇) (one pinocchio pass);
2. samples the plan at the plan time τ = t − t_start (CoM, momenta, wrenches, effector
   poses, contact activity, q, q̇, q̈, all interpolated as in ``kd_core.plan``) and
   low-pass filters the feedforward controls (Sec. 5.5.3: "controls are interpolated
   and low-pass filtered"): the contact wrenches, the momentum rate and the joint
   accelerations pass a first-order filter y ← y + α (u − y), α = dt / (dt + 1/(2π f_c));
   feedback corrections are not filtered (a filter in the loop would only add lag);
3. applies the gains of ``kd_core.FeedbackGains`` (Fig. 31, 32), with the centroidal
   error δh = h_measured − h_plan = [δr; δl; δk]:
   - contact wrenches λ_ref = λ_plan + K_λ δh (λ stacked per plan effector as
     [f_e; τ_e], world axes, τ about the CoP; moved to the effector frame origin
     for the HID: τ_origin = τ_cop + (p_cop − p_frame) × f);
   - momentum rate ḣ_des = ḣ_plan + K_h δh with ḣ_plan = [m g + Σ f_e;
     Σ (p_cop,e − r) × f_e + τ_e] (the centroidal dynamics (3)-(4) of the plan);
   - joint acceleration q̈_ref += δq̈, with δτ = K_q δx, δx = [q_plan ⊖ q; q̇ − q̇_plan]
     (pinocchio.difference(q_plan, q)), converted to accelerations through the
     joint-space inverse inertia, δq̈ = [M(q)⁻¹ Sᵀ δτ]_joints, made contact consistent
     (the part of the acceleration the held stance contacts would cancel is removed, see
     ``_joint_correction``) and bounded per joint. Why: Fig. 32 defines K_q as "the torque
     gain premultiplied by the control transition matrix", i.e. the acceleration the
     torque correction produces; the HID then realizes that acceleration together with
     the contact constraints instead of adding raw torques that would bypass the
     hierarchy. Without the contact projection, light joints (arms) get corrections of
     tens of rad/s² from small torques that the stance contacts would absorb anyway.
   Without a gain matrix (empty ``FeedbackGains``) the same references get PD terms:
   l̇ += −m (K_p,r δr) − K_d,l δl, k̇ += −K_d,k δk, and the joint posture task keeps its
   own PD on q_plan, q̇_plan;
4. solves the hierarchical inverse dynamics (``kd_feedback.hid``) with the stance
   set of the plan at τ (effectors entering stance blend in: their normal force bound
   ramps from 0 over ``touchdown_blend_sec``; effectors out of stance have no force
   variable, hence zero commanded force); swing effectors of the plan track their
   planned poses;
5. returns the torques and a ``TickReport``.

Balance mode holds the stance and CoM captured when it is entered (at start, at the
end of a plan, on ``stop``, or after a jump of the measured state, e.g. a simulator
reset): the same HID with references CoM = captured CoM, momenta = 0, posture =
captured joints, base orientation = captured, force reference m g shared by the
stance feet. Feet that are airborne at the capture (``stop`` in the middle of a trot
swing, a plan ending with a foot in the air, a flight phase) are not left hanging:
holding them in the air would leave a quadruped on a line support (two diagonal feet)
and a biped on one foot. Each one gets a landing phase: a swing reference straight
down from where it was captured to the terrain below it (the highest surface of the
last plan's terrain under the foot, else the height of the lowest stance foot),
z(t) = z₀ + σ(t/T) (z_g − z₀) with the minimum-jerk σ of the planner's swings and
T = max(``landing_min_sec``, 1.875 |z_g − z₀| / ``landing_speed``) (1.875 is the peak
of σ', so the descent never exceeds ``landing_speed``), aiming
``landing_penetration`` below the surface so that the foot does press on it (and, when
it has not touched by then, reaching on down at half that speed by at most
``landing_reach``); flat
soles are levelled to the surface (current yaw kept). A landing foot joins the stance
when it touches (contact flag of the state, or its contact point within
``landing_contact_tolerance`` of the ground when the state has no flags), through the
same normal-force ramp as a planned touch-down (``touchdown_blend_sec``); the force
reference is then re-shared over all stance feet, and the posture reference follows
the measured joints until the CoM is back at its captured reference (then it is
re-captured): the landed leg is not pulled back to its mid-swing joints, and the body,
which sinks a little while it stands on the line support, is not held low. A QP failure never raises: the command falls back to the last valid
torques, decaying geometrically, plus joint damping, clipped to the limits, and is
counted.

The robot is seen through ``RobotInterface`` (read the state, apply torques for one
control period), so the controller runs the same against a simulator, a mock or ROS.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from kd_core.errors import InvalidPlan, KdError
from kd_core.plan import FeedbackGains, MotionPlan, PlanSample
from kd_core.robots import RobotModel
from kd_core.terrain import Terrain
from kd_feedback.hid import Contact, DynamicsState, HidSettings, HidSolution, HierarchicalInverseDynamics

GRAVITY = np.array([0.0, 0.0, -9.81])


class MeasuredState(NamedTuple):
    """What the controller reads each tick.

    Attributes:
        t: time [s] (simulation time).
        q: (nq,) pinocchio free-flyer configuration (base pose in world, quaternion x,y,z,w).
        v: (nv,) velocity (base twist in the base frame).
        contacts: effector name -> in contact (from the simulator / contact sensing), or
            None when unknown (then the controller estimates it from foot heights).
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    contacts: dict[str, bool] | None = None


class RobotInterface(ABC):
    """The robot seen by the controller (simulator, mock, ROS)."""

    robot: RobotModel

    @abstractmethod
    def read_state(self) -> MeasuredState:
        """The current state."""

    @abstractmethod
    def apply_torques(self, tau: np.ndarray) -> None:
        """Apply joint torques tau (n_joints,) [N m] for one control period, then advance."""


class SimulatorInterface(RobotInterface):
    """Adapter of ``kd_mujoco_bridge.Simulator`` (reset/step/state/contact_wrenches)."""

    def __init__(self, simulator, robot: RobotModel, dt: float = 0.001) -> None:  # type: ignore[no-untyped-def]
        self.simulator = simulator
        self.robot = robot
        self.dt = dt
        self.t = 0.0

    def read_state(self) -> MeasuredState:
        q, v = self.simulator.state()
        contacts = None
        try:
            wrenches = self.simulator.contact_wrenches()
            contacts = _contacts_from_wrenches(wrenches)
        except Exception:  # the simulator may not report contacts; estimate instead
            contacts = None
        return MeasuredState(self.t, np.asarray(q), np.asarray(v), contacts)

    def apply_torques(self, tau: np.ndarray) -> None:
        self.simulator.step(tau)
        self.t += self.dt


def _contacts_from_wrenches(wrenches) -> dict[str, bool] | None:  # type: ignore[no-untyped-def]
    """Contact flags from a simulator's contact report (dict name -> wrench or flag)."""
    if isinstance(wrenches, dict):
        out = {}
        for name, value in wrenches.items():
            if isinstance(value, bool):
                out[name] = value
            elif hasattr(value, "in_contact"):
                out[name] = bool(value.in_contact)
            else:
                arr = np.asarray(value, dtype=float).reshape(-1)
                out[name] = bool(arr.size >= 3 and np.linalg.norm(arr[:3]) > 1e-3)
        return out
    return None


@dataclass(frozen=True)
class ControllerSettings:
    """Gains and options of the controller (HID weights live in ``hid``).

    Attributes:
        dt: control period [s].
        com_kp [1/s²], lmom_kd [1/s], amom_kd [1/s]: PD on the centroidal state used when
            no K_h gain is given (and in balance).
        lowpass_cutoff_hz: cutoff of the feedforward filter (Sec. 5.5.3); <= 0 disables it.
        touchdown_blend_sec: normal-force ramp of an effector entering stance.
        friction: Coulomb coefficient when the plan's terrain does not give one.
        contact_height_tolerance: a foot is "in contact" (when the state has no contact
            flags) if its contact point is within this height of the lowest foot [m].
        jump_position: a base displacement between two states that differs from what the
            measured base velocity explains, ||Δp − R v Δt||, by more than this [m] is a state
            jump (e.g. a simulator reset) and re-captures balance. Real motion always matches
            its velocity to well under 1 mm per tick, while a reset of a few cm must be caught.
        fallback_decay: per failed tick factor on the last valid torques.
        fallback_damping: joint damping of the safe command [N m s/rad].
        joint_correction_limit: bound on each joint's K_q acceleration correction δq̈ [rad/s²]
            (<= 0: unbounded; None, the default: the robot's ``ROBOT_JOINT_CORRECTION_LIMITS``).
        contact_consistent_correction: map δτ = K_q δx to accelerations through the
            contact-constrained inverse inertia (True) or the free one, M⁻¹ (False).
        joint_gain_trust_m: (full, none) CoM errors [m] between which the K_q correction
            fades out (``Controller._joint_gain_trust``).
        landing_speed: peak descent speed of a landing foot in balance [m/s].
        landing_min_sec: shortest landing descent [s].
        landing_penetration: the landing target lies this far below the surface [m].
        landing_contact_tolerance: without contact flags, a landing foot whose contact
            point is within this height of its ground is in contact [m].
        landing_reach: a foot that has not touched at the end of its descent keeps
            reaching down at landing_speed / 2, at most this much deeper [m] (the ground
            may be lower than the terrain model says, or the body sank meanwhile).
        settle_max_sec: after a landing touch-down, longest time the balance posture
            reference follows the measured joints while the CoM returns [s].
        plan_swing_weight: weight of the swing-foot task while a plan executes (balance
            keeps ``hid.weight_swing``, which the landing of airborne feet needs). Measured
            with ``scripts/bench/execution.py``: at 1.0 the swing legs' accelerations win
            over the vertical momentum rate in Solo12's two-leg stances (pace carries 18 N
            of its 24.5 N weight and falls at 0.8 s); at 0.2 pace completes.
        feedforward_hold: the feedforward controls (wrenches, hence the plan momentum rate, and
            q̈) are held from the knot that ends the interval, as the planner's backward-Euler
            dynamics and kinematics define them (``_PlanData.sample_all``), instead of a linear
            blend of the two knots (half a knot late). ``scripts/bench/execution.py``: Solo12
            pace (with the Solo12 momentum weights of ``hid.ROBOT_MOMENTUM_WEIGHTS``) falls at
            2.33 s with the blend and completes held; Talos walk and stairs_up complete held.
    """

    dt: float = 0.001
    hid: HidSettings = field(default_factory=HidSettings)
    com_kp: float = 60.0
    lmom_kd: float = 15.0
    amom_kd: float = 10.0
    lowpass_cutoff_hz: float = 50.0
    touchdown_blend_sec: float = 0.02
    friction: float = 0.7
    contact_height_tolerance: float = 0.02
    jump_position: float = 0.005
    fallback_decay: float = 0.95
    fallback_damping: float = 0.1
    joint_correction_limit: float | None = None
    contact_consistent_correction: bool = True
    joint_gain_trust_m: tuple[float, float] = (0.02, 0.04)
    landing_speed: float = 0.6
    landing_min_sec: float = 0.06
    landing_penetration: float = 0.015
    landing_contact_tolerance: float = 0.003
    landing_reach: float = 0.05
    settle_max_sec: float = 1.0
    plan_swing_weight: float = 0.2
    feedforward_hold: bool = True

    def __post_init__(self) -> None:
        if not self.dt > 0.0:
            raise KdError(f"ControllerSettings.dt={self.dt} must be > 0")
        for name in ("landing_speed", "landing_min_sec"):
            if not getattr(self, name) > 0.0:
                raise KdError(f"ControllerSettings.{name}={getattr(self, name)} must be > 0")
        for name in (
            "touchdown_blend_sec", "com_kp", "lmom_kd", "amom_kd", "fallback_damping",
            "landing_penetration", "landing_contact_tolerance", "landing_reach", "settle_max_sec",
            "plan_swing_weight",
        ):  # fmt: skip
            if getattr(self, name) < 0.0:
                raise KdError(f"ControllerSettings.{name}={getattr(self, name)} must be >= 0")
        low, high = self.joint_gain_trust_m
        if not 0.0 <= low < high:
            raise KdError(
                f"ControllerSettings.joint_gain_trust_m={self.joint_gain_trust_m} needs 0 <= low < high"
            )
        if not 0.0 <= self.fallback_decay <= 1.0:
            raise KdError(f"ControllerSettings.fallback_decay={self.fallback_decay} must be in [0, 1]")

    def for_robot(self, robot_name: str) -> ControllerSettings:
        """These settings with ``joint_correction_limit`` = None set from
        ``ROBOT_JOINT_CORRECTION_LIMITS`` (robot ``robot_name``, else its ``"default"`` row)."""
        if self.joint_correction_limit is not None:
            return self
        limit = ROBOT_JOINT_CORRECTION_LIMITS.get(robot_name, ROBOT_JOINT_CORRECTION_LIMITS["default"])
        return replace(self, joint_correction_limit=limit)


#: Bound on the K_q joint-acceleration correction per robot [rad/s²], the one place it is set
#: (``scripts/bench/execution.py``, library MuJoCo loop, every shipped motion):
#: - default (Solo12): 50. At 10 Solo12 pace falls at 1.75 s (completes at 50).
#: - talos: 10. In walk_down_up the plan swings the arms through ~1 rad at up to 3.65 rad/s to
#:   make its angular momentum (peak 9.9 kg m²/s, 1.6 in walk); with the correction bounded at
#:   50 rad/s² the K_q term drives the saturated shoulders further and the robot falls at
#:   3.4 s; at 0.001 / 5 / 10 / 20 / 30 it completes (CoM rms 14-27 mm), walk and stairs_up
#:   still complete (CoM rms 3.0 / 7.4 mm).
ROBOT_JOINT_CORRECTION_LIMITS: dict[str, float] = {
    "default": 50.0,
    "talos": 10.0,
}


@dataclass(frozen=True)
class TickReport:
    """What one tick did.

    Attributes:
        t: state time [s]; mode: "balance" | "execute"; plan_id, plan_time_sec.
        tau: (n_joints,) command [N m]; success: HID solved (else ``fallback``).
        status: HID status or the failure in words; qp_time_us: HID solve time.
        stance: stance effectors used.
        com_error_m, lmom_error, amom_error: |measured − desired| of r, l, k.
        momentum_desired, momentum_measured: (6,) [l; k] desired and measured.
        saturated: torque limits hit or an unreachable reference (HID report).
        shortcut: the HID fast path was solved by its active-set shortcut (no proxsuite call).
    """

    t: float
    mode: str
    plan_id: str
    plan_time_sec: float
    tau: np.ndarray
    success: bool
    fallback: bool
    status: str
    qp_time_us: float
    stance: tuple[str, ...]
    com_error_m: float
    lmom_error: float
    amom_error: float
    momentum_desired: np.ndarray
    momentum_measured: np.ndarray
    saturated: bool
    shortcut: bool = False


def validate_execution(plan: MotionPlan, gains: FeedbackGains | None, robot: RobotModel) -> None:
    """Raise ``InvalidPlan`` naming the first reason ``plan`` (with ``gains``) cannot run on ``robot``."""
    if plan.robot != robot.name:
        raise InvalidPlan(f"plan.robot={plan.robot!r} but this controller runs robot {robot.name!r}")
    if plan.num_knots < 2:
        raise InvalidPlan(f"plan has {plan.num_knots} knots; an executable plan needs at least 2")
    plan.validate()
    if tuple(plan.joint_names) != tuple(robot.joint_names):
        raise InvalidPlan(
            f"plan.joint_names do not match robot {robot.name!r}: expected {list(robot.joint_names)}"
        )
    unknown = [e for e in plan.effectors if e not in robot.effector_names]
    if unknown:
        raise InvalidPlan(
            f"plan.effectors {unknown} are not effectors of {robot.name!r}: {robot.effector_names}"
        )
    if gains is None or not gains.gains:
        return
    if gains.plan_id != plan.plan_id:
        raise InvalidPlan(f"gains.plan_id={gains.plan_id!r} must equal plan.plan_id={plan.plan_id!r}")
    gains.validate()
    if gains.times.shape[0] < 1:
        raise InvalidPlan("gains.times is empty but gain matrices are given")
    n_e = len(plan.effectors)
    expected = {"K_lambda": (6 * n_e, 9), "K_h": (6, 9), "K_q": (robot.num_joints, 2 * robot.nv)}
    for name, value in gains.gains.items():
        if name in expected and value.shape[1:] != expected[name]:
            raise InvalidPlan(
                f"gains {name} has per-knot shape {value.shape[1:]}, expected {expected[name]} "
                f"({n_e} effectors, nv={robot.nv})"
            )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-vector cross product (np.cross costs ~10x more for one pair)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> list[float]:
    """``kd_core.plan.slerp`` (shortest arc, normalized) on Python floats: one quaternion pair costs
    a few numpy calls less, which counts in the 1 kHz tick."""
    a = q0.tolist()
    b = q1.tolist()
    dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
    if dot < 0.0:
        b = [-c for c in b]
        dot = -dot
    if dot > 0.9995:
        out = [x + s * (y - x) for x, y in zip(a, b)]
    else:
        theta = math.acos(min(dot, 1.0))
        sin_theta = math.sin(theta)
        wa = math.sin((1.0 - s) * theta) / sin_theta
        wb = math.sin(s * theta) / sin_theta
        out = [wa * x + wb * y for x, y in zip(a, b)]
    norm = math.sqrt(sum(c * c for c in out))
    return [c / norm for c in out]


def _plan_momentum_rate(sample: PlanSample, mass: float) -> list[float]:
    """ḣ_plan = [m g + Σ f_e; Σ (p_cop,e − r) × f_e + τ_e] over the active effectors (Python floats:
    a handful of effectors cost less than the numpy calls)."""
    fx, fy, fz = 0.0, 0.0, -9.81 * mass
    kx = ky = kz = 0.0
    active = sample.contact_active.tolist()
    if any(active):
        rx, ry, rz = sample.com.tolist()
        forces, cops, torques = sample.forces.tolist(), sample.cops.tolist(), sample.torques.tolist()
        for e, on in enumerate(active):
            if not on:
                continue
            f, p, t = forces[e], cops[e], torques[e]
            ax, ay, az = p[0] - rx, p[1] - ry, p[2] - rz
            fx += f[0]
            fy += f[1]
            fz += f[2]
            kx += ay * f[2] - az * f[1] + t[0]
            ky += az * f[0] - ax * f[2] + t[1]
            kz += ax * f[1] - ay * f[0] + t[2]
    return [fx, fy, fz, kx, ky, kz]


def _norm(x: np.ndarray) -> float:
    return math.sqrt(float(x @ x))


def _rotation(quaternion: np.ndarray) -> np.ndarray:
    x, y, z, w = quaternion
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


class _PlanData:
    """Per-plan precomputation: effector velocities/accelerations at the knots, contact frames,
    and every linearly interpolated knot quantity packed in one (N, D) array, so that a sample
    is one interpolation (plus the quaternion slerps) instead of one per field."""

    def __init__(self, plan: MotionPlan, robot: RobotModel, friction: float) -> None:
        self.plan = plan
        times = plan.times
        positions = plan.effector_positions  # (N, E, 3)
        if plan.num_knots >= 2:
            self.velocities = np.gradient(positions, times, axis=0)
            self.accelerations = np.gradient(self.velocities, times, axis=0)
        else:
            self.velocities = np.zeros_like(positions)
            self.accelerations = np.zeros_like(positions)
        self.kinds = [robot.effector(e).contact for e in plan.effectors]
        self.half_sizes = [robot.effector(e).half_size for e in plan.effectors]
        self.friction = friction
        self.surfaces = {s.name: s for s in plan.terrain.surfaces} if plan.terrain is not None else {}
        # contact intervals of all effectors stacked (same semantics as ContactPlan.is_active)
        starts, ends, owners = [], [], []
        for k, e in enumerate(plan.effectors):
            for phase in plan.contact_plan.phases_of(e):
                starts.append(phase.t_start)
                ends.append(phase.t_end)
                owners.append(k)
        self._starts = np.asarray(starts, dtype=float)
        self._ends = np.asarray(ends, dtype=float)
        self._owners = np.asarray(owners, dtype=int)
        self._phases = bool(plan.contact_plan.phases)
        self.flat = [k == "flat" for k in self.kinds]
        self._flat_indices = [k for k, flat in enumerate(self.flat) if flat]
        n = times.shape[0]
        e3 = (n, 3 * len(plan.effectors))
        fields = [
            ("com", plan.com, (3,)),
            ("lmom", plan.lmom, (3,)),
            ("amom", plan.amom, (3,)),
            ("forces", plan.forces.reshape(e3), plan.forces.shape[1:]),
            ("torques", plan.torques.reshape(e3), plan.torques.shape[1:]),
            ("cops", plan.cops.reshape(e3), plan.cops.shape[1:]),
            ("effector_positions", positions.reshape(e3), positions.shape[1:]),
            ("q", plan.q, plan.q.shape[1:]),
            ("v", plan.v, plan.v.shape[1:]),
            ("a", plan.a, plan.a.shape[1:]),
            ("effector_velocities", self.velocities.reshape(e3), positions.shape[1:]),
            ("effector_accelerations", self.accelerations.reshape(e3), positions.shape[1:]),
        ]
        self._packed = np.ascontiguousarray(np.concatenate([f[1].reshape(n, -1) for f in fields], axis=1))
        self._layout: list[tuple[str, slice, tuple[int, ...]]] = []
        start = 0
        for name, values, shape in fields:
            width = values.reshape(n, -1).shape[1]
            self._layout.append((name, slice(start, start + width), shape))
            start += width
        # Feedforward columns held from the knot that ends the interval (see ``sample_all``).
        held = [cols for name, cols, _ in self._layout if name in ("forces", "torques", "cops", "a")]
        self._held = np.concatenate([np.arange(c.start, c.stop) for c in held])

    def bracket(self, t: float) -> tuple[int, float]:
        """Knot index i and fraction s in [0, 1] of t in [times[i], times[i+1]] (clamped)."""
        times = self.plan.times
        if t <= times[0]:
            return 0, 0.0
        if t >= times[-1]:
            return times.shape[0] - 2, 1.0
        i = int(np.searchsorted(times, t, side="right")) - 1
        return i, float((t - times[i]) / (times[i + 1] - times[i]))

    def sample_all(self, t: float, hold: bool = False) -> tuple[PlanSample, np.ndarray, np.ndarray]:
        """(``MotionPlan.sample(t)``, effector velocities (E, 3), accelerations (E, 3)) at t.

        ``hold``: the feedforward controls (forces, torques, CoPs, q̈) are not interpolated but
        held from the knot that ends the interval, k = i + 1 for t in (t_i, t_{i+1}] (k = i at
        t = t_i): the planner's dynamics are backward Euler, l_{i+1} = l_i + Δ_i (m g + Σ f_{i+1})
        (``kd_planner.dynamics.residual``), and its kinematics likewise, v_{i+1} = (q_{i+1} ⊖ q_i)/Δ_i,
        a_{i+1} = (v_{i+1} − v_i)/Δ_i. So over (t_i, t_{i+1}] the momentum rate is the one of the
        wrenches of knot i + 1 and the acceleration is a_{i+1}, exactly the derivatives of the
        linearly interpolated momenta and velocities; a linear blend of knots i and i + 1 lags them
        by half a knot, and around a lift-off drops the force of the leaving foot a knot early.
        """
        plan = self.plan
        i, s = self.bracket(t)
        j = i + 1
        row = np.multiply(self._packed[i], 1.0 - s)
        row += s * self._packed[j]
        if hold:
            row[self._held] = self._packed[j if s > 0.0 else i, self._held]
        out = {name: row[cols].reshape(shape) for name, cols, shape in self._layout}
        orientations = plan.effector_orientations[i].copy()
        for k in self._flat_indices:
            orientations[k] = _slerp(plan.effector_orientations[i, k], plan.effector_orientations[j, k], s)
        if self._phases:
            active = np.zeros(len(plan.effectors), dtype=bool)
            active[self._owners[(self._starts <= t) & (t <= self._ends)]] = True
        else:
            active = plan.contact_active[i if s < 0.5 else j].copy()
        q = out["q"]
        q[3:7] = _slerp(plan.q[i, 3:7], plan.q[j, 3:7], s)
        sample = PlanSample(
            t=float(t),
            com=out["com"],
            lmom=out["lmom"],
            amom=out["amom"],
            forces=out["forces"],
            torques=out["torques"],
            cops=out["cops"],
            effector_positions=out["effector_positions"],
            effector_orientations=orientations,
            contact_active=active,
            q=q,
            v=out["v"],
            a=out["a"],
        )
        return sample, out["effector_velocities"], out["effector_accelerations"]

    def sample(self, t: float) -> PlanSample:
        """``MotionPlan.sample(t)`` (same interpolation rules), with less Python per call."""
        return self.sample_all(t)[0]

    def contact_frame(self, index: int, t: float, orientation: np.ndarray) -> tuple[np.ndarray, float]:
        """Contact frame rotation (column 2 = normal) and friction of effector ``index`` at t."""
        name = self.plan.effectors[index]
        phase = self.plan.contact_plan.active_phase(name, t) if self.plan.contact_plan.phases else None
        if phase is not None and phase.surface in self.surfaces:
            surface = self.surfaces[phase.surface]
            if self.kinds[index] == "flat":
                return _rotation(orientation), float(surface.friction)
            return np.asarray(surface.rotation, dtype=float), float(surface.friction)
        if self.kinds[index] == "flat":
            return _rotation(orientation), self.friction
        if phase is not None:
            return _rotation(phase.orientation), self.friction
        return np.eye(3), self.friction


class Controller:
    """The 1 kHz controller: plans and gains in, torques out (module docstring).

    Public API:
        tick(state) -> TickReport
        execute(plan, gains=None, start_delay_sec=0.0)   (raises InvalidPlan, KdError)
        stop()                                           back to balance at the next tick
        mode, plan, counters (ticks, failures, saturations)
    """

    def __init__(self, robot: RobotModel, settings: ControllerSettings | None = None) -> None:
        self.robot = robot
        self.settings = (settings or ControllerSettings()).for_robot(robot.name)
        self.hid = HierarchicalInverseDynamics(robot, self.settings.hid)
        self.state = DynamicsState(robot)
        self.n = robot.num_joints
        self.mass = robot.mass
        self.mode = "balance"
        self.plan: MotionPlan | None = None
        self.gains: FeedbackGains | None = None
        self._plan_data: _PlanData | None = None
        self._pending: tuple[MotionPlan, FeedbackGains | None, float] | None = None
        self._t_start = 0.0
        self._balance: dict | None = None
        self._last_tau = np.zeros(self.n)
        self._fail_streak = 0
        self._last_base: np.ndarray | None = None
        self._last_base_velocity = np.zeros(3)
        self._last_time = 0.0
        self._last_t = -math.inf
        self._stance_since: dict[str, float] = {}
        self._last_contacts: tuple[Contact, ...] | None = None
        self._contact_cache: dict[str, tuple[float, Contact]] = {}
        self._filter: dict[str, np.ndarray] = {}
        self.ticks = 0
        self.failures = 0
        self.saturations = 0
        self.last_message = ""
        fc = self.settings.lowpass_cutoff_hz
        self._alpha = 1.0 if fc <= 0.0 else self.settings.dt / (self.settings.dt + 1.0 / (2.0 * math.pi * fc))
        self._feet = [e for e in robot.end_effectors if e.role == "foot"]
        self._neg_tau_max = -np.asarray(robot.tau_max, dtype=float)
        self._terrain: Terrain | None = None  # of the last plan: where airborne feet land

    # -- commands ------------------------------------------------------------------------------

    def execute(
        self, plan: MotionPlan, gains: FeedbackGains | None = None, start_delay_sec: float = 0.0
    ) -> None:
        """Schedule ``plan`` (validated) to start ``start_delay_sec`` after the next tick.

        Raises:
            InvalidPlan: the plan or gains are inconsistent (message names the field).
            KdError: a plan is already executing, or start_delay_sec < 0.
        """
        if self.mode == "execute" or self._pending is not None:
            raise KdError("a plan is already executing; call stop() first")
        if not (start_delay_sec >= 0.0 and math.isfinite(start_delay_sec)):
            raise KdError(f"start_delay_sec={start_delay_sec} must be finite and >= 0")
        validate_execution(plan, gains, self.robot)
        self._pending = (plan, gains if gains is not None and gains.gains else None, float(start_delay_sec))

    def stop(self) -> None:
        """Abort any plan; balance around the measured state from the next tick."""
        self._pending = None
        if self.mode == "execute":
            self.last_message = "stopped; balancing"
        self.mode = "balance"
        self.plan = None
        self.gains = None
        self._balance = None

    @property
    def executing(self) -> bool:
        return self.mode == "execute" or self._pending is not None

    # -- tick ----------------------------------------------------------------------------------

    def tick(self, measured: MeasuredState) -> TickReport:
        """Torques for the measured state (never raises)."""
        self.ticks += 1
        try:
            return self._tick(measured)
        except Exception as exc:  # a tick must always answer
            self.failures += 1
            self.last_message = f"tick failed: {type(exc).__name__}: {exc}"
            tau = self._safe_command(np.asarray(measured.v)[6:] if len(measured.v) == self.robot.nv else None)
            zeros = np.zeros(6)
            return TickReport(
                float(measured.t), self.mode, self.plan.plan_id if self.plan else "", 0.0, tau, False, True,
                self.last_message, 0.0, (), 0.0, 0.0, 0.0, zeros, zeros, False,
            )  # fmt: skip

    def _safe_command(self, joint_velocity: np.ndarray | None) -> np.ndarray:
        self._fail_streak += 1
        tau = self._last_tau * (self.settings.fallback_decay**self._fail_streak)
        if joint_velocity is not None and np.all(np.isfinite(joint_velocity)):
            tau = tau - self.settings.fallback_damping * joint_velocity
        return np.clip(tau, -self.robot.tau_max, self.robot.tau_max)

    def _base_jumped(
        self, q: np.ndarray, v: np.ndarray, t: float, base_velocity: np.ndarray | None = None
    ) -> bool:
        """Base displacement since the last state not explained by the base velocity (trapezoid);
        ``base_velocity``: R v[:3] (world frame) when the caller has it."""
        assert self._last_base is not None
        if base_velocity is None:
            base_velocity = _rotation(q[3:7]) @ v[:3]
        dt = min(max(t - self._last_time, 0.0), 0.1)
        velocity = 0.5 * (self._last_base_velocity + base_velocity)
        return _norm(q[:3] - self._last_base - velocity * dt) > self.settings.jump_position

    def _tick(self, measured: MeasuredState) -> TickReport:
        q = np.asarray(measured.q, dtype=float)
        v = np.asarray(measured.v, dtype=float)
        if q.shape != (self.robot.nq,) or v.shape != (self.robot.nv,):
            raise KdError(
                f"state has q{q.shape}, v{v.shape}; expected ({self.robot.nq},), ({self.robot.nv},)"
            )
        if not math.isfinite(float(q.sum()) + float(v.sum())):  # NaN and inf propagate into the sums
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                raise KdError("state holds NaN or inf")
        t = float(measured.t)
        self.state.update(q, v)
        base_velocity = self.state.base_rotation @ v[:3]
        if self._last_base is not None and self._base_jumped(q, v, t, base_velocity):
            if self.mode == "balance":
                self._balance = None  # state jumped (e.g. reset): re-capture
                self.last_message = "state jump detected; balance re-captured"
        self._last_base = q[:3].copy()
        self._last_base_velocity = base_velocity
        self._last_time = t

        if self._pending is not None:
            plan, gains, delay = self._pending
            self._pending = None
            self.plan, self.gains = plan, gains
            self._plan_data = _PlanData(plan, self.robot, self.settings.friction)
            self._terrain = plan.terrain
            self._t_start = t + delay
            self._filter = {}
            self._stance_since = {}
            self._contact_cache = {}
            self.mode = "execute"
            self.last_message = f"executing plan {plan.plan_id}"

        plan_time = 0.0
        if self.mode == "execute" and self.plan is not None:
            plan_time = t - self._t_start
            if plan_time > self.plan.times[-1]:
                self.last_message = f"plan {self.plan.plan_id} finished; balancing"
                self.stop()
                self.last_message = f"plan finished at t={t:.3f}; balancing"
        if self.mode == "execute" and self.plan is not None and plan_time >= self.plan.times[0]:
            contacts, swing, h_des, h_meas, errors = self._execute_references(plan_time, measured)
            self.hid.swing.weight = self.settings.plan_swing_weight
        else:
            contacts, swing, h_des, h_meas, errors = self._balance_references(measured)
            self.hid.swing.weight = self.settings.hid.weight_swing
        solution = self.hid.solve(self.state, contacts, swing)
        return self._finish(t, plan_time, solution, h_des, h_meas, errors, v)

    def _finish(
        self,
        t: float,
        plan_time: float,
        solution: HidSolution,
        h_des: np.ndarray,
        h_meas: np.ndarray,
        errors: tuple[float, float, float],
        v: np.ndarray,
    ) -> TickReport:
        if solution.success and np.isfinite(solution.tau).all():
            tau = np.minimum(np.maximum(solution.tau, self._neg_tau_max), self.robot.tau_max)
            self._last_tau = tau
            self._fail_streak = 0
            fallback = False
        else:
            self.failures += 1
            self.last_message = f"HID failed ({solution.status}); safe command sent"
            tau = self._safe_command(v[6:])
            fallback = True
        if solution.saturated:
            self.saturations += 1
        return TickReport(
            t=t,
            mode=self.mode,
            plan_id=self.plan.plan_id if self.plan is not None and self.mode == "execute" else "",
            plan_time_sec=plan_time if self.mode == "execute" else 0.0,
            tau=tau,
            success=solution.success,
            fallback=fallback,
            status=solution.status,
            qp_time_us=solution.solve_time_us,
            stance=solution.stance,
            com_error_m=errors[0],
            lmom_error=errors[1],
            amom_error=errors[2],
            momentum_desired=h_des,
            momentum_measured=h_meas,
            saturated=solution.saturated,
            shortcut=solution.shortcut,
        )

    # -- references ----------------------------------------------------------------------------

    def _lowpass(self, key: str, value: np.ndarray) -> np.ndarray:
        y = self._filter.get(key)
        if y is None or y.shape != value.shape:
            y = value.copy()
            self._filter[key] = y
        else:
            y += self._alpha * (value - y)
        return y

    def _execute_references(self, tau_p: float, measured: MeasuredState):  # type: ignore[no-untyped-def]
        assert self.plan is not None and self._plan_data is not None
        plan, data, st, s = self.plan, self._plan_data, self.state, self.settings
        sample, effector_velocities, effector_accelerations = data.sample_all(tau_p, s.feedforward_hold)
        n_e = len(plan.effectors)
        com, h = st.com, st.h
        dh = np.empty(9)
        np.subtract(com, sample.com, out=dh[:3])
        np.subtract(h[:3], sample.lmom, out=dh[3:6])
        np.subtract(h[3:], sample.amom, out=dh[6:])
        # Feedforward [wrenches [f; τ_cop] per plan effector (6E); plan momentum rate (6); q̈ (nv)],
        # low-pass filtered as one vector.
        active = sample.contact_active
        ff = np.empty(6 * n_e + 6 + self.robot.nv)
        wrenches = ff[: 6 * n_e].reshape(n_e, 6)
        wrenches[:, :3] = sample.forces
        wrenches[:, 3:] = sample.torques
        ff[6 * n_e : 6 * n_e + 6] = _plan_momentum_rate(sample, self.mass)
        ff[6 * n_e + 6 :] = sample.a
        ff = self._lowpass("ff", ff)
        wrench_ff = ff[: 6 * n_e]
        hdot_ff = ff[6 * n_e : 6 * n_e + 6]
        a_ff = ff[6 * n_e + 6 :]
        gains = self.gains
        if gains is not None and "K_lambda" in gains.gains:
            wrench_ref = wrench_ff + gains.at("K_lambda", tau_p) @ dh
        else:
            wrench_ref = wrench_ff
        if gains is not None and "K_h" in gains.gains:
            hdot_des = hdot_ff + gains.at("K_h", tau_p) @ dh
        else:
            feedback = np.empty(6)
            np.multiply(dh[:3], -self.mass * s.com_kp, out=feedback[:3])
            feedback[:3] -= s.lmom_kd * dh[3:6]
            np.multiply(dh[6:9], -s.amom_kd, out=feedback[3:])
            hdot_des = hdot_ff + feedback
        # Stance and swing sets.
        contacts = []
        stance_wrench = []
        swing = []
        for e in range(n_e):
            name = plan.effectors[e]
            kind = data.kinds[e]
            if active[e]:
                since = self._stance_since.setdefault(name, tau_p)
                blend = 1.0
                if s.touchdown_blend_sec > 0.0 and since > plan.times[0]:
                    blend = min(1.0, (tau_p - since) / s.touchdown_blend_sec)
                cached = self._contact_cache.get(name)
                if cached is not None and cached[0] == since and blend >= 1.0:
                    contact = cached[1]  # same stance phase, fully blended: the frame does not change
                else:
                    rotation, mu = data.contact_frame(e, tau_p, sample.effector_orientations[e])
                    f_max = max(blend, 0.05) * 3.0 * self.mass * 9.81
                    contact = Contact(name, kind, rotation, mu, data.half_sizes[e], max_normal_force=f_max)
                    self._contact_cache[name] = (since, contact)
                contacts.append(contact)
                if kind == "flat":
                    w = wrench_ref[6 * e : 6 * e + 6].copy()
                    offset = sample.cops[e] - st.placement(name).translation
                    w[3:] += _cross(offset, w[:3])
                    stance_wrench.append(w)
                else:
                    stance_wrench.append(wrench_ref[6 * e : 6 * e + 3])
            else:
                self._stance_since.pop(name, None)
                swing.append(name)
                ref = self.hid.swing.references[name]
                ref.position[:] = sample.effector_positions[e]
                ref.velocity[:] = effector_velocities[e]
                ref.acceleration[:] = effector_accelerations[e]
                ref.rotation = _rotation(sample.effector_orientations[e]) if kind == "flat" else None
        self.hid.force.set_reference(np.concatenate(stance_wrench) if stance_wrench else np.zeros(0))
        self.hid.momentum.set_reference(hdot_des)
        contacts_tuple = self._reuse_contacts(tuple(contacts))
        R_plan = _rotation(sample.q[3:7])
        self.hid.base_orientation.set_reference(R_plan, R_plan @ sample.v[3:6], R_plan @ a_ff[3:6])
        correction = None
        trust = self._joint_gain_trust(errors_com := _norm(dh[:3]))
        if gains is not None and "K_q" in gains.gains and trust > 0.0:
            dx = np.concatenate([pin.difference(self.robot.model, sample.q, st.q), st.v - sample.v])
            correction = trust * self._joint_correction(gains.at("K_q", tau_p) @ dx, contacts_tuple)
        self.hid.posture.set_reference(sample.q[7:], sample.v[6:], a_ff[6:], correction)
        h_des = np.concatenate([sample.lmom, sample.amom])
        errors = (errors_com, _norm(dh[3:6]), _norm(dh[6:9]))
        return contacts_tuple, tuple(swing), h_des, h.copy(), errors

    def _joint_gain_trust(self, com_error: float) -> float:
        r"""Factor in [0, 1] on the K_q correction: 1 below ``joint_gain_trust_m[0]`` of CoM error,
        0 above ``joint_gain_trust_m[1]``, linear in between.

        K_q is a linearization of the optimal policy about the plan (Sec. 5.4): it is valid
        only near it. Measured on Talos ``stairs_up`` (library MuJoCo, gains of
        ``compute_gains``): when the CoM is 5-6 cm off the plan in single support, the K_q
        correction drives the robot further away (lateral CoM error 0.1 m in 0.5 s, fall at
        4.5 s), while the same run without K_q, or with this fade, completes; on the Solo12
        sway (errors < 2 mm) K_q halves the joint-velocity error. K_λ and K_h stay on: they
        act on the centroidal references, which the HID keeps feasible.
        """
        low, high = self.settings.joint_gain_trust_m
        if com_error <= low:
            return 1.0
        if com_error >= high:
            return 0.0
        return (high - com_error) / (high - low)

    def _joint_correction(self, dtau: np.ndarray, contacts: tuple[Contact, ...]) -> np.ndarray:
        r"""δq̈_joints of a torque correction δτ through the contact-consistent inverse inertia.

        Unconstrained, δq̈ = M⁻¹ Sᵀ δτ. With the stance contacts held (J_c δq̈ = 0, the rank-1
        task), the acceleration the torque produces is the constrained one
        δq̈ = (M⁻¹ − M⁻¹J_cᵀ (J_c M⁻¹ J_cᵀ)⁻¹ J_c M⁻¹) Sᵀ δτ (``contact_consistent_correction``);
        then each joint's value is bounded by ``joint_correction_limit``.
        """
        st, s = self.state, self.settings
        nv = self.robot.nv
        rows = (
            [st.jacobian(c.effector)[: c.dimension] for c in contacts]
            if s.contact_consistent_correction
            else []
        )
        rhs = np.zeros((nv, 1 + sum(r.shape[0] for r in rows)))
        rhs[6:, 0] = dtau
        if rows:
            Jc = np.vstack(rows)
            rhs[:, 1:] = Jc.T
        sol = np.linalg.solve(st.M, rhs)
        dqdd = sol[:, 0]
        if rows:
            MinvJt = sol[:, 1:]
            dqdd = dqdd - MinvJt @ np.linalg.lstsq(Jc @ MinvJt, Jc @ dqdd, rcond=1e-10)[0]
        correction = dqdd[6:].copy()
        limit = s.joint_correction_limit
        if limit is not None and limit > 0.0:  # a bad K_q cannot run away
            np.clip(correction, -limit, limit, out=correction)
        return correction

    def _reuse_contacts(self, contacts: tuple[Contact, ...]) -> tuple[Contact, ...]:
        """The previous tuple when equal by value (the HID then skips rebuilding the cone rows)."""
        last = self._last_contacts
        if last is not None and len(last) == len(contacts):
            same = all(
                a is b
                or (
                    a.effector == b.effector
                    and a.kind == b.kind
                    and a.friction == b.friction
                    and a.max_normal_force == b.max_normal_force
                    and np.array_equal(a.rotation, b.rotation)
                )
                for a, b in zip(last, contacts)
            )
            if same:
                return last
        self._last_contacts = contacts
        return contacts

    def _estimate_contacts(self, measured: MeasuredState) -> list[str]:
        if measured.contacts is not None:
            touching = [e.name for e in self._feet if measured.contacts.get(e.name, False)]
            if touching:
                return touching
        heights = {}
        for e in self._feet:
            z = self.state.placement(e.name).translation[2]
            heights[e.name] = z - e.radius if e.contact == "point" else z
        lowest = min(heights.values())
        return [n for n, z in heights.items() if z <= lowest + self.settings.contact_height_tolerance]

    def _capture_balance(self, measured: MeasuredState) -> dict:
        st = self.state
        stance = self._estimate_contacts(measured)
        contacts = [self._balance_contact(name, 1.0) for name in stance]
        stance_z = [self._contact_point_height(name) for name in stance]
        landing = {}
        for effector in self._feet:
            if effector.name in stance:
                continue
            placement = st.placement(effector.name)
            landing[effector.name] = self._landing_plan(
                effector.name, placement, min(stance_z) if stance_z else None, float(measured.t)
            )
        stance_contacts = tuple(contacts)
        balance: dict = {
            "contacts": stance_contacts,
            "com": st.com.copy(),
            "q": st.q[7:].copy(),
            "rotation": _rotation(st.q[3:7]),
            "landing": landing,
            "since": {},
        }
        balance["wrench"] = self._balance_wrench(stance_contacts)
        return balance

    def _balance_contact(self, name: str, blend: float) -> Contact:
        """Stance contact of ``name`` in balance; ``blend`` in (0, 1] scales the normal-force bound."""
        effector = self.robot.effector(name)
        rotation = self.state.placement(name).rotation.copy() if effector.contact == "flat" else np.eye(3)
        kwargs = {} if blend >= 1.0 else {"max_normal_force": max(blend, 0.05) * 3.0 * self.mass * 9.81}
        return Contact(name, effector.contact, rotation, self.settings.friction, effector.half_size, **kwargs)

    def _balance_wrench(self, contacts: tuple[Contact, ...]) -> np.ndarray:
        """Force reference m g shared equally by ``contacts`` along their normals."""
        wrench = []
        share = self.mass * 9.81 / max(len(contacts), 1)
        for c in contacts:
            w = np.zeros(c.dimension)
            w[:3] = share * c.rotation[:, 2]
            wrench.append(w)
        return np.concatenate(wrench) if wrench else np.zeros(0)

    def _contact_point_height(self, name: str) -> float:
        """z of the lowest point of effector ``name`` (sphere bottom, or sole plane) [m]."""
        effector = self.robot.effector(name)
        z = float(self.state.placement(name).translation[2])
        return z - effector.radius if effector.contact == "point" else z

    def _ground_below(self, x: float, y: float, z: float, fallback: float | None) -> tuple[float, np.ndarray]:
        """Height and normal of the ground under (x, y) for a contact point at height z.

        The highest surface of the last plan's terrain that contains the vertical
        projection and is not above z + 0.02 m (a foot lands on what is below it);
        else ``fallback`` (the lowest stance foot), else z (the foot stays where it is).
        """
        best: tuple[float, np.ndarray] | None = None
        if self._terrain is not None:
            for surface in self._terrain.surfaces:
                h = surface.height_at(x, y)
                if h > z + 0.02 or not surface.contains((x, y, h), tolerance=1e-3):
                    continue
                if best is None or h > best[0]:
                    best = (h, np.asarray(surface.normal, dtype=float))
        if best is not None:
            return best
        return (fallback if fallback is not None else z), np.array([0.0, 0.0, 1.0])

    def _landing_plan(self, name: str, placement: pin.SE3, stance_z: float | None, t: float) -> dict:
        """Landing reference of an airborne foot captured at ``placement`` (module docstring)."""
        s = self.settings
        effector = self.robot.effector(name)
        p0 = placement.translation.copy()
        offset = effector.radius if effector.contact == "point" else 0.0
        z_contact = float(p0[2]) - offset
        ground, normal = self._ground_below(float(p0[0]), float(p0[1]), z_contact, stance_z)
        z_goal = ground + offset - s.landing_penetration
        duration = max(s.landing_min_sec, 1.875 * abs(z_goal - float(p0[2])) / s.landing_speed)
        rotation = None
        if effector.contact == "flat":  # level the sole on the surface, keep its heading
            x_axis = placement.rotation[:, 0] - (placement.rotation[:, 0] @ normal) * normal
            if _norm(x_axis) < 1e-6:
                x_axis = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
            x_axis = x_axis / _norm(x_axis)
            rotation = np.column_stack([x_axis, _cross(normal, x_axis), normal])
        return {"p0": p0, "z_goal": z_goal, "ground": ground, "t0": t, "T": duration, "rotation": rotation}

    def _landing_step(self, measured: MeasuredState) -> tuple[str, ...]:
        """Move touched-down landing feet to the stance; set the swing references of the others."""
        b, s = self._balance, self.settings
        assert b is not None
        t = float(measured.t)
        touched = []
        for name, land in b["landing"].items():
            flag = None if measured.contacts is None else measured.contacts.get(name)
            if flag is None:
                flag = self._contact_point_height(name) <= land["ground"] + s.landing_contact_tolerance
            if flag:
                touched.append(name)
        if touched:
            for name in touched:
                del b["landing"][name]
                b["since"][name] = t
            b["settle_since"] = t  # see _balance_references
        contacts = list(b["contacts"])  # fully loaded stance
        for name, since in list(b["since"].items()):  # touch-downs ramping their force bound in
            blend = (t - since) / s.touchdown_blend_sec if s.touchdown_blend_sec > 0.0 else 1.0
            if blend >= 1.0:
                del b["since"][name]
                b["contacts"] = b["contacts"] + (self._balance_contact(name, 1.0),)
                contacts.append(b["contacts"][-1])
            else:
                contacts.append(self._balance_contact(name, blend))
        order = {e.name: i for i, e in enumerate(self._feet)}
        contacts.sort(key=lambda c: order.get(c.effector, len(order)))  # robot order, as at capture
        b["contacts"] = tuple(sorted(b["contacts"], key=lambda c: order.get(c.effector, len(order))))
        if touched or len(contacts) != len(b.get("wrench_contacts", ())):
            b["wrench"] = self._balance_wrench(tuple(contacts))
        b["wrench_contacts"] = tuple(contacts)
        swing = []
        for name, land in b["landing"].items():
            elapsed = t - land["t0"]
            u = min(max(elapsed / land["T"], 0.0), 1.0)
            d1, d2 = _minimum_jerk_derivatives(u)
            dz = land["z_goal"] - land["p0"][2]
            ref = self.hid.swing.references[name]
            ref.position[:] = land["p0"]
            ref.position[2] = land["p0"][2] + minimum_jerk_sigma(u) * dz
            ref.velocity[:] = 0.0
            ref.velocity[2] = d1 * dz / land["T"]
            ref.acceleration[:] = 0.0
            ref.acceleration[2] = d2 * dz / land["T"] ** 2
            if elapsed > land["T"]:  # no touch-down yet: keep reaching down slowly, bounded
                extra = min(0.5 * s.landing_speed * (elapsed - land["T"]), s.landing_reach)
                ref.position[2] -= extra
                ref.velocity[2] = -0.5 * s.landing_speed if extra < s.landing_reach else 0.0
            ref.rotation = land["rotation"]
            swing.append(name)
        return tuple(swing)

    def _posture_for_com_shift(self, shift: np.ndarray, contacts: tuple[Contact, ...]) -> np.ndarray:
        r"""Joints that move the base by ``shift`` (world, m) with the ``contacts`` held, first order.

        J_c [Rᵀ shift; 0; δq] = 0  ⇒  δq = −J_c,q⁺ J_c,lin-base Rᵀ shift (least squares, each
        joint bounded by 0.3 rad); the base translation approximates the CoM one.
        """
        st = self.state
        q_joints = st.q[7:].copy()
        if not contacts:
            return q_joints
        Jc = np.vstack([st.jacobian(c.effector)[: c.dimension] for c in contacts])
        base_shift = _rotation(st.q[3:7]).T @ shift
        dq = np.linalg.lstsq(Jc[:, 6:], -Jc[:, :3] @ base_shift, rcond=1e-6)[0]
        return q_joints + np.clip(dq, -0.3, 0.3)

    def _balance_references(self, measured: MeasuredState):  # type: ignore[no-untyped-def]
        if self._balance is None:
            self._balance = self._capture_balance(measured)
            self.hid.posture.set_reference(self._balance["q"], np.zeros(self.n), np.zeros(self.n))
        swing: tuple[str, ...] = ()
        contacts = self._balance["contacts"]
        if self._balance["landing"] or self._balance["since"]:
            swing = self._landing_step(measured)
            contacts = self._balance["wrench_contacts"]
        b, st, s = self._balance, self.state, self.settings
        h = st.h
        dr = st.com - b["com"]
        if "settle_since" in b:
            # After a touch-down the joints captured mid-swing (and the CoM height, which sank
            # while the robot stood on the line support) are inconsistent with the CoM
            # reference: a posture held at the touch-down joints fights the CoM task (measured
            # on Solo12: the body stays 2.4 cm low for good). Until the CoM is back within 5 mm
            # (at most settle_max_sec) the posture reference is the measured joints moved by
            # the first-order step that translates the base by −δr with the stance feet held,
            # then the settled posture is captured.
            b["q"] = self._posture_for_com_shift(-dr, contacts)
            if not b["landing"] and (
                _norm(dr) < 0.005 or float(measured.t) - b["settle_since"] > s.settle_max_sec
            ):
                del b["settle_since"]
        if contacts:
            hdot_des = np.concatenate([-self.mass * s.com_kp * dr - s.lmom_kd * h[:3], -s.amom_kd * h[3:]])
        else:  # nothing to push on: free fall is the only feasible linear momentum rate
            hdot_des = np.concatenate([self.mass * GRAVITY, -s.amom_kd * h[3:]])
        self.hid.momentum.set_reference(hdot_des)
        self.hid.force.set_reference(b["wrench"])
        self.hid.base_orientation.set_reference(b["rotation"], np.zeros(3), np.zeros(3))
        self.hid.posture.set_reference(b["q"], np.zeros(self.n), np.zeros(self.n))
        errors = (_norm(dr), _norm(h[:3]), _norm(h[3:]))
        return self._reuse_contacts(tuple(contacts)), swing, np.zeros(6), h.copy(), errors


def minimum_jerk_sigma(u: float) -> float:
    """σ(u) = 10 u³ − 15 u⁴ + 6 u⁵ on u ∈ [0, 1] (the planner's swing blend)."""
    return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)


def _minimum_jerk_derivatives(u: float) -> tuple[float, float]:
    """σ'(u) = 30 u² (1 − u)², σ''(u) = 60 u (1 − u)(1 − 2u); zero at both ends."""
    return 30.0 * u * u * (1.0 - u) ** 2, 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)


def run_closed_loop(
    controller: Controller, interface: RobotInterface, duration_sec: float, on_tick=None
) -> list[TickReport]:  # type: ignore[no-untyped-def]
    """Tick ``controller`` against ``interface`` for ``duration_sec``; returns the reports."""
    reports = []
    steps = int(round(duration_sec / controller.settings.dt))
    for _ in range(steps):
        state = interface.read_state()
        report = controller.tick(state)
        interface.apply_torques(report.tau)
        reports.append(report)
        if on_tick is not None:
            on_tick(state, report)
    return reports
