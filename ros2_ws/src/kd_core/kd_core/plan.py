r"""Plans exchanged between the planner, the feedback designer and the controller.

Conventions (ARCHITECTURE.md §4): SI units, world frame z up, quaternions
(x, y, z, w), centroidal state h = (r, l, k) with r the CoM [m], l the linear
momentum [kg m/s] and k the angular momentum about the CoM [kg m^2/s].
Knot 0 is the initial state at ``times[0]``; there are N knots in all.

Interpolation at any time t between knots i and i+1, with s = (t - t_i)/(t_{i+1} - t_i):
vectors are linear, quaternions follow the spherical interpolation
slerp(q_i, q_{i+1}, s) (shortest arc), and a free-flyer configuration
q = (p, quat, joints) interpolates p and joints linearly and quat by slerp.
Outside [t_0, t_{N-1}] the first or last knot is held.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from kd_core.errors import InvalidPlan
from kd_core.terrain import Terrain


def slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions (x, y, z, w), shortest arc."""
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    dot = float(q0 @ q1)
    if dot < 0.0:
        q1 = -q1
        dot = -dot
    if dot > 0.9995:
        out = q0 + s * (q1 - q0)
        return out / np.linalg.norm(out)
    theta = np.arccos(min(dot, 1.0))
    sin_theta = np.sin(theta)
    out = (np.sin((1.0 - s) * theta) * q0 + np.sin(s * theta) * q1) / sin_theta
    return out / np.linalg.norm(out)


def _bracket(times: np.ndarray, t: float) -> tuple[int, float]:
    """Index i and fraction s with times[i] <= t <= times[i+1] (clamped)."""
    n = times.shape[0]
    if n == 1 or t <= times[0]:
        return 0, 0.0
    if t >= times[-1]:
        return n - 2, 1.0
    i = int(np.searchsorted(times, t, side="right") - 1)
    dt = times[i + 1] - times[i]
    return i, float((t - times[i]) / dt) if dt > 0 else 0.0


def interpolate_configuration(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Free-flyer configuration interpolation: position and joints linear, base slerp."""
    out = (1.0 - s) * q0 + s * q1
    out[3:7] = slerp(q0[3:7], q1[3:7], s)
    return out


@dataclass(frozen=True, eq=False)
class ContactPhase:
    """One effector in contact over [t_start, t_end] at a fixed pose.

    Attributes:
        effector: end-effector name from the robot model.
        t_start, t_end: contact interval [s].
        position: (3,) contact frame origin in the world frame [m].
        orientation: (4,) contact frame orientation, quaternion (x, y, z, w).
        surface: name of the terrain surface it lies on ("" if unknown).
    """

    effector: str
    t_start: float
    t_end: float
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    surface: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", np.asarray(self.position, dtype=float).reshape(3))
        object.__setattr__(self, "orientation", np.asarray(self.orientation, dtype=float).reshape(4))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ContactPhase):
            return NotImplemented
        return (
            (self.effector, self.t_start, self.t_end, self.surface)
            == (other.effector, other.t_start, other.t_end, other.surface)
            and np.array_equal(self.position, other.position)
            and np.array_equal(self.orientation, other.orientation)
        )

    def __hash__(self) -> int:
        return hash((self.effector, self.t_start, self.t_end, self.surface))

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    def is_active(self, t: float) -> bool:
        return self.t_start <= t <= self.t_end


@dataclass(frozen=True)
class ContactPlan:
    """All contact phases of a motion, any order, any effectors."""

    phases: tuple[ContactPhase, ...] = ()
    robot: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "phases", tuple(sorted(self.phases, key=lambda p: (p.effector, p.t_start))))

    def effectors(self) -> list[str]:
        return sorted({p.effector for p in self.phases})

    def phases_of(self, effector: str) -> list[ContactPhase]:
        return [p for p in self.phases if p.effector == effector]

    def active_phase(self, effector: str, t: float) -> ContactPhase | None:
        for p in self.phases:
            if p.effector == effector and p.is_active(t):
                return p
        return None

    def is_active(self, effector: str, t: float) -> bool:
        return self.active_phase(effector, t) is not None

    def validate(self, valid_effectors: list[str] | None = None, horizon: float | None = None) -> None:
        """Raise ``InvalidPlan`` naming the first inconsistent phase."""
        for p in self.phases:
            where = f"contact phase {p.effector}[{p.t_start:g}, {p.t_end:g}]"
            if valid_effectors is not None and p.effector not in valid_effectors:
                raise InvalidPlan(f"{where}: unknown effector {p.effector!r}; valid: {valid_effectors}")
            if not (np.isfinite(p.t_start) and np.isfinite(p.t_end)):
                raise InvalidPlan(f"{where}: times must be finite")
            if p.t_end <= p.t_start:
                raise InvalidPlan(f"{where}: t_end={p.t_end} must be > t_start={p.t_start}")
            if p.t_start < 0.0 or (horizon is not None and p.t_end > horizon + 1e-9):
                raise InvalidPlan(f"{where}: must lie inside the horizon [0, {horizon}]")
            if not np.all(np.isfinite(p.position)) or not np.all(np.isfinite(p.orientation)):
                raise InvalidPlan(f"{where}: position and orientation must be finite")
            if abs(np.linalg.norm(p.orientation) - 1.0) > 1e-6:
                raise InvalidPlan(f"{where}: orientation quaternion must have unit norm")
        for e in self.effectors():
            phases = self.phases_of(e)
            for a, b in zip(phases, phases[1:], strict=False):
                if b.t_start < a.t_end:
                    raise InvalidPlan(
                        f"contact phases of {e!r} overlap: [{a.t_start:g}, {a.t_end:g}] "
                        f"and [{b.t_start:g}, {b.t_end:g}]"
                    )


@dataclass
class PlanStats:
    """Solver statistics of a motion plan (figures a user or benchmark reads)."""

    status: str = ""
    kd_iterations: int = 0
    dynamics_iterations: int = 0
    dynamics_sec: float = 0.0
    kinematics_sec: float = 0.0
    total_sec: float = 0.0
    dynamics_residual: float = 0.0
    objective: float = 0.0
    com_error_max_m: float = 0.0
    lmom_error_max: float = 0.0
    amom_error_max: float = 0.0
    extra: dict[str, float] = field(default_factory=dict)


class PlanSample(NamedTuple):
    """A motion plan evaluated at one time (interpolated)."""

    t: float
    com: np.ndarray  # (3,)
    lmom: np.ndarray  # (3,)
    amom: np.ndarray  # (3,)
    forces: np.ndarray  # (E, 3)
    torques: np.ndarray  # (E, 3)
    cops: np.ndarray  # (E, 3)
    effector_positions: np.ndarray  # (E, 3)
    effector_orientations: np.ndarray  # (E, 4)
    contact_active: np.ndarray  # (E,) bool
    q: np.ndarray  # (nq,)
    v: np.ndarray  # (nv,)
    a: np.ndarray  # (nv,)


@dataclass
class MotionPlan:
    """A kino-dynamic motion plan: centroidal trajectory, wrenches and whole body.

    Attributes (N knots, E effectors):
        times: (N,) knot times [s], strictly increasing.
        com, lmom, amom: (N, 3) centroidal state h = (r, l, k).
        effectors: names, the order of the E axis.
        forces: (N, E, 3) contact force in the world frame [N].
        torques: (N, E, 3) contact torque about the CoP, world frame [N m].
        cops: (N, E, 3) center of pressure in the world frame [m].
        effector_positions, effector_orientations: (N, E, 3), (N, E, 4) poses.
        contact_active: (N, E) bool.
        joint_names: actuated joint names, the order of q[7:], v[6:].
        q: (N, nq) pinocchio free-flyer configuration (base pose in world).
        v, a: (N, nv) velocity and acceleration (base part in the base frame).
    """

    robot: str
    times: np.ndarray
    com: np.ndarray
    lmom: np.ndarray
    amom: np.ndarray
    effectors: tuple[str, ...]
    forces: np.ndarray
    torques: np.ndarray
    cops: np.ndarray
    effector_positions: np.ndarray
    effector_orientations: np.ndarray
    contact_active: np.ndarray
    joint_names: tuple[str, ...]
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    contact_plan: ContactPlan = field(default_factory=ContactPlan)
    terrain: Terrain = field(default_factory=Terrain)
    stats: PlanStats = field(default_factory=PlanStats)
    motion_name: str = ""
    plan_id: str = field(default_factory=lambda: uuid.uuid4().hex)

    @property
    def num_knots(self) -> int:
        return int(self.times.shape[0])

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0]) if self.num_knots else 0.0

    def validate(self) -> None:
        """Raise ``InvalidPlan`` naming the first field with a wrong shape or value."""
        n = self.num_knots
        e = len(self.effectors)
        if n == 0:
            raise InvalidPlan("motion plan: times is empty; a plan needs at least one knot")
        nq = self.q.shape[1] if self.q.ndim == 2 else -1
        nv = self.v.shape[1] if self.v.ndim == 2 else -1
        expected = {
            "com": (n, 3), "lmom": (n, 3), "amom": (n, 3),
            "forces": (n, e, 3), "torques": (n, e, 3), "cops": (n, e, 3),
            "effector_positions": (n, e, 3), "effector_orientations": (n, e, 4),
            "contact_active": (n, e), "q": (n, nq), "v": (n, nv), "a": (n, nv),
        }  # fmt: skip
        for name, shape in expected.items():
            value = getattr(self, name)
            if value.shape != shape:
                raise InvalidPlan(f"motion plan: {name} has shape {value.shape}, expected {shape}")
            if value.dtype != bool and not np.all(np.isfinite(value)):
                raise InvalidPlan(f"motion plan: {name} holds NaN or inf")
        if not np.all(np.isfinite(self.times)) or np.any(np.diff(self.times) <= 0.0):
            raise InvalidPlan("motion plan: times must be finite and strictly increasing")
        if nq != len(self.joint_names) + 7 or nv != len(self.joint_names) + 6:
            raise InvalidPlan(
                f"motion plan: q and v must have 7 + {len(self.joint_names)} and "
                f"6 + {len(self.joint_names)} columns (free flyer + joints), got {nq} and {nv}"
            )

    def sample(self, t: float) -> PlanSample:
        """The plan at time t [s], interpolated as described in the module docstring."""
        i, s = _bracket(self.times, t)
        j = min(i + 1, self.num_knots - 1)

        def lin(x: np.ndarray) -> np.ndarray:
            return (1.0 - s) * x[i] + s * x[j]

        orientations = np.array(
            [
                slerp(self.effector_orientations[i, k], self.effector_orientations[j, k], s)
                for k in range(len(self.effectors))
            ]
        ).reshape(len(self.effectors), 4)
        if self.contact_plan.phases:
            active = np.array([self.contact_plan.is_active(e, t) for e in self.effectors], dtype=bool)
        else:
            active = self.contact_active[i if s < 0.5 else j].copy()
        return PlanSample(
            t=float(t),
            com=lin(self.com), lmom=lin(self.lmom), amom=lin(self.amom),
            forces=lin(self.forces), torques=lin(self.torques), cops=lin(self.cops),
            effector_positions=lin(self.effector_positions),
            effector_orientations=orientations,
            contact_active=active,
            q=interpolate_configuration(self.q[i], self.q[j], s),
            v=lin(self.v), a=lin(self.a),
        )  # fmt: skip

    @staticmethod
    def empty(robot: str = "") -> MotionPlan:
        """A plan with zero knots (valid as a message, not executable)."""
        return MotionPlan(
            robot=robot, times=np.zeros(0), com=np.zeros((0, 3)), lmom=np.zeros((0, 3)),
            amom=np.zeros((0, 3)), effectors=(), forces=np.zeros((0, 0, 3)),
            torques=np.zeros((0, 0, 3)), cops=np.zeros((0, 0, 3)),
            effector_positions=np.zeros((0, 0, 3)), effector_orientations=np.zeros((0, 0, 4)),
            contact_active=np.zeros((0, 0), dtype=bool), joint_names=(),
            q=np.zeros((0, 7)), v=np.zeros((0, 6)), a=np.zeros((0, 6)),
        )  # fmt: skip


@dataclass
class FeedbackGains:
    """Time-indexed feedback gain matrices for one motion plan.

    Attributes:
        plan_id: the ``MotionPlan.plan_id`` these gains were computed for.
        times: (N,) knot times [s] (usually the plan's).
        gains: name -> (N, rows, cols) array; names used by the stack:
            ``K_lambda`` (wrench correction from centroidal error, Fig. 31),
            ``K_h`` (momentum-rate correction, Fig. 31) and
            ``K_q`` (joint torque/acceleration correction, Fig. 32).
        descriptions: name -> text saying what the rows and columns are.
    """

    plan_id: str
    times: np.ndarray
    gains: dict[str, np.ndarray]
    descriptions: dict[str, str] = field(default_factory=dict)

    def validate(self) -> None:
        n = self.times.shape[0]
        if n and (not np.all(np.isfinite(self.times)) or np.any(np.diff(self.times) <= 0.0)):
            raise InvalidPlan("feedback gains: times must be finite and strictly increasing")
        for name, value in self.gains.items():
            if value.ndim != 3 or value.shape[0] != n:
                raise InvalidPlan(
                    f"feedback gains: {name} has shape {value.shape}, expected ({n}, rows, cols)"
                )
            if not np.all(np.isfinite(value)):
                raise InvalidPlan(f"feedback gains: {name} holds NaN or inf")

    def at(self, name: str, t: float) -> np.ndarray:
        """Gain ``name`` at time t [s], linearly interpolated between knots."""
        value = self.gains[name]
        i, s = _bracket(self.times, t)
        j = min(i + 1, value.shape[0] - 1)
        return (1.0 - s) * value[i] + s * value[j]
