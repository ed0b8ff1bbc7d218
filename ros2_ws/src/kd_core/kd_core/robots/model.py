r"""Robot models: a pinocchio free-flyer model plus what the planner needs.

A robot is described by data (a YAML file in ``kd_core/robots/data``): the
example-robot-data URDF and SRDF, the reference posture, the end effectors
(frame, contact type, sole rectangle or contact radius) and limit overrides.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from kd_core.errors import KdError


def example_robot_data_dir() -> Path:
    """The ``robots`` folder of the installed example-robot-data package."""
    env = os.environ.get("KD_EXAMPLE_ROBOT_DATA")
    if env:
        return Path(env)
    import cmeel  # type: ignore[import-untyped]  # noqa: F401

    for base in map(Path, __import__("sys").path):
        candidate = base / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    raise KdError("example-robot-data is not installed (no cmeel.prefix/share/example-robot-data)")


@dataclass(frozen=True)
class EndEffector:
    """A contact-capable end effector.

    Attributes:
        name: effector name used in plans and messages.
        frame: pinocchio frame name; the contact frame (z along the sole normal).
        contact: ``"point"`` (3D force) or ``"flat"`` (6D wrench with CoP).
        role: ``"foot"`` or ``"hand"``.
        half_size: (2,) sole half-lengths along the frame x and y [m] (flat only).
        radius: contact sphere radius [m] (point only; the frame is the sphere centre).
    """

    name: str
    frame: str
    contact: str
    role: str
    half_size: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.0


@dataclass
class RobotModel:
    """A robot of the registry (see ``kd_core.robots.load_robot``).

    Attributes:
        name: registry name.
        urdf_path, srdf_path: files it was built from.
        model: pinocchio model, free-flyer root joint (nq = 7 + n, nv = 6 + n).
        end_effectors: contact-capable effectors, in file order.
        q_reference: (nq,) reference configuration from the SRDF posture.
        joint_names: actuated joints in pinocchio order (q[7:], v[6:]).
        q_lower, q_upper: (n,) joint position limits [rad].
        v_max: (n,) joint speed limits [rad/s]; tau_max: (n,) torque limits [N m].
        base_frame: name of the base link frame.
    """

    name: str
    urdf_path: Path
    srdf_path: Path
    model: pin.Model
    end_effectors: tuple[EndEffector, ...]
    q_reference: np.ndarray
    joint_names: tuple[str, ...]
    q_lower: np.ndarray
    q_upper: np.ndarray
    v_max: np.ndarray
    tau_max: np.ndarray
    base_frame: str
    mass: float = field(init=False)

    def __post_init__(self) -> None:
        self.mass = float(sum(inertia.mass for inertia in self.model.inertias))

    @property
    def nq(self) -> int:
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        return int(self.model.nv)

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @property
    def effector_names(self) -> list[str]:
        return [e.name for e in self.end_effectors]

    def effector(self, name: str) -> EndEffector:
        for e in self.end_effectors:
            if e.name == name:
                return e
        raise KdError(f"robot {self.name!r} has no end effector {name!r}; valid: {self.effector_names}")

    def frame_id(self, effector: str) -> int:
        return int(self.model.getFrameId(self.effector(effector).frame))

    def create_data(self) -> pin.Data:
        return self.model.createData()

    def com(self, q: np.ndarray) -> np.ndarray:
        """Center of mass at configuration q, world frame [m]."""
        return np.array(pin.centerOfMass(self.model, self.create_data(), q))

    def effector_placements(self, q: np.ndarray) -> dict[str, pin.SE3]:
        """World placements of every effector frame at configuration q."""
        data = self.create_data()
        pin.framesForwardKinematics(self.model, data, q)
        return {e.name: data.oMf[self.frame_id(e.name)].copy() for e in self.end_effectors}

    def standing_configuration(self, ground_height: float = 0.0) -> np.ndarray:
        """Reference posture translated so the lowest foot contact touches the ground."""
        q = self.q_reference.copy()
        placements = self.effector_placements(q)
        lows = []
        for e in self.end_effectors:
            if e.role != "foot":
                continue
            z = placements[e.name].translation[2]
            lows.append(z - e.radius if e.contact == "point" else z)
        q[2] += ground_height - min(lows)
        return q


@functools.cache
def _build_model(urdf_path: str) -> pin.Model:
    return pin.buildModelFromUrdf(urdf_path, pin.JointModelFreeFlyer())


def build_robot(description: dict) -> RobotModel:
    """Build a ``RobotModel`` from a parsed robot data file (see data/*.yaml)."""
    root = example_robot_data_dir()
    urdf = root / description["urdf"]
    srdf = root / description["srdf"]
    model = _build_model(str(urdf)).copy()
    pin.loadReferenceConfigurations(model, str(srdf), False)
    posture = description["reference_posture"]
    try:
        q_reference = np.array(model.referenceConfigurations[posture])
    except Exception as exc:  # pinocchio raises a plain KeyError-like error
        raise KdError(f"robot {description['name']!r}: SRDF has no posture {posture!r}") from exc
    n = model.nq - 7
    joint_names = tuple(model.names[2:])
    limits = description.get("limits") or {}

    def override(key: str, current: np.ndarray) -> np.ndarray:
        spec = limits.get(key)
        if not spec:
            return current
        out = current.copy()
        for i, jn in enumerate(joint_names):
            value = spec.get(jn, spec.get("default"))
            if value is not None:
                out[i] = value if np.ndim(value) == 0 else value
        return out

    q_lower = model.lowerPositionLimit[7:].copy()
    q_upper = model.upperPositionLimit[7:].copy()
    position = limits.get("position")
    if position:
        for i, jn in enumerate(joint_names):
            lo_hi = position.get(jn, position.get("default"))
            if lo_hi is not None:
                q_lower[i], q_upper[i] = float(lo_hi[0]), float(lo_hi[1])
    v_max = override("velocity", model.velocityLimit[6:].copy())
    tau_max = override("torque", model.effortLimit[6:].copy())
    model.lowerPositionLimit[7:] = q_lower
    model.upperPositionLimit[7:] = q_upper
    model.velocityLimit[6:] = v_max
    model.effortLimit[6:] = tau_max
    effectors = []
    for item in description["end_effectors"]:
        if not model.existFrame(item["frame"]):
            raise KdError(f"robot {description['name']!r}: no frame {item['frame']!r} in the URDF")
        effectors.append(
            EndEffector(
                name=item["name"],
                frame=item["frame"],
                contact=item["contact"],
                role=item["role"],
                half_size=tuple(item.get("half_size", (0.0, 0.0))),  # type: ignore[arg-type]
                radius=float(item.get("radius", 0.0)),
            )
        )
    assert len(joint_names) == n
    return RobotModel(
        name=description["name"],
        urdf_path=urdf,
        srdf_path=srdf,
        model=model,
        end_effectors=tuple(effectors),
        q_reference=q_reference,
        joint_names=joint_names,
        q_lower=q_lower,
        q_upper=q_upper,
        v_max=v_max,
        tau_max=tau_max,
        base_frame=description.get("base_frame", "base_link"),
    )
