r"""A MuJoCo simulation of a kd_core robot seen in pinocchio conventions.

``Simulator`` is the library-level robot: the bridge node wraps it in ROS, and
closed-loop tests of controllers use it directly (no ROS). Everything it
exchanges is in the conventions of ARCHITECTURE.md §4: ``q`` with the base
quaternion (x, y, z, w), ``v`` with the base twist in the base frame, joints in
``robot.joint_names`` order, world frame z up, SI units.

One ``step(tau)`` advances ``timestep`` seconds with the joint torques ``tau``
held constant (zero-order hold), then the contact forces of the new state are
what ``contact_wrenches`` reports: the constraint forces MuJoCo solved for the
step that led to the current state, i.e. the forces that acted during it.

Rendering (offscreen, no GPU): set ``MUJOCO_GL=osmesa`` before importing
mujoco (``scripts/env.sh`` does), then::

    renderer = simulator.make_renderer(640, 480)
    camera = simulator.tracking_camera()
    renderer.update_scene(simulator.data, camera)
    rgb = renderer.render()              # (480, 640, 3) uint8
    renderer.close()                     # before the interpreter exits

A renderer is tied to ``simulator.model``; make a new one after a
``reset(terrain=...)``, which rebuilds the model.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from kd_core.robots import RobotModel
from kd_core.terrain import Terrain
from kd_mujoco_bridge.errors import InvalidCommand, UnknownBody
from kd_mujoco_bridge.model import BridgeModel, ContactParameters, build_model
from kd_mujoco_bridge.state import mujoco_to_pinocchio, pinocchio_to_mujoco, validate_state


@dataclass(frozen=True)
class ContactWrench:
    """The contact wrench on one effector.

    Attributes:
        force: (3,) force ON the robot, world frame [N].
        torque: (3,) torque ON the robot about the effector frame origin, world frame [N m].
        in_contact: the effector's geoms touch something.
    """

    force: np.ndarray
    torque: np.ndarray
    in_contact: bool

    def __iter__(self):  # type: ignore[no-untyped-def]
        # lets callers unpack ``force, torque, in_contact = wrenches[name]``
        return iter((self.force, self.torque, self.in_contact))


def _cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (k, 3) arrays (np.cross costs ~30 us of overhead per call)."""
    return np.stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ],
        axis=1,
    )


@dataclass
class _Push:
    body_id: int
    wrench: np.ndarray  # (6,) force, torque in world frame at the body CoM
    steps_left: int


class Simulator:
    """MuJoCo simulation of ``robot`` on ``terrain`` (see the module docstring).

    Args:
        robot: a ``kd_core.robots.RobotModel``.
        terrain: surfaces of the world (``None``: a floor plane at z = 0).
        timestep: integration step [s].
        contact: contact and solver settings (``ContactParameters``).
        body_collisions: let the URDF collision geoms touch the terrain too.
    """

    def __init__(
        self,
        robot: RobotModel,
        terrain: Terrain | None = None,
        timestep: float = 1e-3,
        contact: ContactParameters | None = None,
        body_collisions: bool = False,
    ) -> None:
        self.robot = robot
        self._timestep = float(timestep)
        self._contact = contact or ContactParameters()
        self._body_collisions = body_collisions
        self._build(terrain)
        self.reset()

    # ------------------------------------------------------------------ model
    def _build(self, terrain: Terrain | None) -> None:
        self.bridge_model: BridgeModel = build_model(
            self.robot, terrain, self._timestep, self._contact, self._body_collisions
        )
        self.model: mujoco.MjModel = self.bridge_model.model
        self.data: mujoco.MjData = mujoco.MjData(self.model)
        self._geom_effector = np.full(self.model.ngeom, -1, dtype=int)
        self._effector_names = list(self.robot.effector_names)
        for index, name in enumerate(self._effector_names):
            for gid in self.bridge_model.effectors[name].geom_ids:
                self._geom_effector[gid] = index
        self._effector_sites = np.array(
            [self.bridge_model.effectors[name].site_id for name in self._effector_names], dtype=int
        )
        self._pushes: list[_Push] = []
        self._last_torque = np.zeros(self.robot.num_joints)

    @property
    def terrain(self) -> Terrain | None:
        return self.bridge_model.terrain

    @property
    def timestep(self) -> float:
        """Integration step [s]."""
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulated time since the last reset [s]."""
        return float(self.data.time)

    @property
    def last_torque(self) -> np.ndarray:
        """(n,) joint torques applied during the last step (after clamping) [N m]."""
        return self._last_torque.copy()

    def body_names(self) -> list[str]:
        return self.bridge_model.body_names()

    # ------------------------------------------------------------------ state
    def reset(
        self, q: np.ndarray | None = None, v: np.ndarray | None = None, terrain: Terrain | None = None
    ) -> None:
        """Restart at (q, v), time 0, no pushes; rebuild the world if ``terrain`` is given.

        Args:
            q: (nq,) configuration; ``None``: ``robot.standing_configuration()``
               (feet on z = 0).
            v: (nv,) velocity; ``None``: zero.
            terrain: replaces the current terrain (the MjModel is rebuilt).

        Raises:
            InvalidState: bad q or v (nothing is changed then).
        """
        q0 = self.robot.standing_configuration() if q is None else q
        q_checked, v_checked = validate_state(q0, v, self.robot.nq, self.robot.nv)
        if terrain is not None:
            self._build(terrain)
        mujoco.mj_resetData(self.model, self.data)
        self._pushes.clear()
        self._last_torque = np.zeros(self.robot.num_joints)
        self._write_state(q_checked, v_checked)

    def set_state(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Overwrite the state (time and pushes unchanged).

        Raises:
            InvalidState: wrong size, non-finite entries, quaternion norm off 1 by > 1e-6.
        """
        q_checked, v_checked = validate_state(q, v, self.robot.nq, self.robot.nv)
        self._write_state(q_checked, v_checked)

    def _write_state(self, q: np.ndarray, v: np.ndarray) -> None:
        q = q.copy()
        q[3:7] /= np.linalg.norm(q[3:7])
        qpos, qvel = pinocchio_to_mujoco(q, v, self.bridge_model.qpos_address, self.bridge_model.dof_address)
        self.data.qpos[:] = qpos
        self.data.qvel[:] = qvel
        self.data.qacc_warmstart[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q (nq,), v (nv,)) in pinocchio conventions (copies)."""
        return mujoco_to_pinocchio(
            self.data.qpos, self.data.qvel, self.bridge_model.qpos_address, self.bridge_model.dof_address
        )

    # ------------------------------------------------------------------ step
    def clamp(self, tau: np.ndarray) -> tuple[np.ndarray, bool]:
        """(tau clipped to [-tau_max, tau_max], whether any entry was clipped)."""
        limit = self.robot.tau_max
        clipped = np.clip(tau, -limit, limit)
        return clipped, bool(np.any(clipped != tau))

    def step(self, tau: np.ndarray) -> np.ndarray:
        """Advance one timestep with joint torques ``tau`` (robot.joint_names order).

        Torques are clamped to ``robot.tau_max``.

        Returns:
            (n,) the torques applied [N m].

        Raises:
            InvalidCommand: wrong length or non-finite entries (nothing is stepped).
        """
        tau = np.asarray(tau, dtype=float).reshape(-1)
        n = self.robot.num_joints
        if tau.size != n:
            raise InvalidCommand(f"torque command has {tau.size} entries, expected {n} (robot.joint_names)")
        bad = np.flatnonzero(~np.isfinite(tau))
        if bad.size:
            raise InvalidCommand(f"torque command is not finite at indices {bad.tolist()}")
        applied, _ = self.clamp(tau)
        self.data.ctrl[:] = applied
        self._apply_pushes()
        mujoco.mj_step(self.model, self.data)
        self._last_torque = applied
        return applied.copy()

    # ------------------------------------------------------------ contacts
    def contact_wrenches(self) -> dict[str, ContactWrench]:
        r"""Per-effector contact wrench, summed over the effector's contacts.

        For each MuJoCo contact i involving an effector geom, with contact frame
        rows (n, t1, t2) = ``contact.frame`` and ``mj_contactForce`` giving
        f_c = (f_n, f_t1, f_t2, tau_n, tau_t1, tau_t2) that geom1 exerts on geom2:

            f_i = C^T f_c[0:3],  tau_i = C^T f_c[3:6]     (world frame, on geom2)

        (negated when the effector geom is geom1), and

            F = sum_i f_i,   T = sum_i tau_i + (p_i - o) x f_i

        with p_i the contact point and o the effector frame origin (its site).
        """
        names = self._effector_names
        forces = np.zeros((len(names), 3))
        torques = np.zeros((len(names), 3))
        touching = np.zeros(len(names), dtype=bool)
        ncon = int(self.data.ncon)
        if ncon:
            contacts = self.data.contact
            owners = self._geom_effector[contacts.geom[:ncon]]  # (ncon, 2) effector index or -1
            rows = np.flatnonzero(np.any(owners >= 0, axis=1))
            local = np.zeros((rows.size, 6))
            for k, i in enumerate(rows):
                mujoco.mj_contactForce(self.model, self.data, int(i), local[k])
            frames = contacts.frame[rows].reshape(-1, 3, 3)  # rows of each frame: n, t1, t2
            force = np.einsum("kij,ki->kj", frames, local[:, 0:3])  # C^T f
            torque = np.einsum("kij,ki->kj", frames, local[:, 3:6])
            points = contacts.pos[rows]
            for side, sign in ((1, 1.0), (0, -1.0)):  # force on geom2 is +f, on geom1 is -f
                index = owners[rows, side]
                mine = index >= 0
                if not np.any(mine):
                    continue
                effector = index[mine]
                f = sign * force[mine]
                lever = points[mine] - self.data.site_xpos[self._effector_sites[effector]]
                np.add.at(forces, effector, f)
                np.add.at(torques, effector, sign * torque[mine] + _cross_rows(lever, f))
                touching[effector] = True
        return {
            name: ContactWrench(forces[k].copy(), torques[k].copy(), bool(touching[k]))
            for k, name in enumerate(names)
        }

    def effector_positions(self) -> dict[str, np.ndarray]:
        """World position of every effector frame origin [m]."""
        return {
            name: self.data.site_xpos[geometry.site_id].copy()
            for name, geometry in self.bridge_model.effectors.items()
        }

    # ------------------------------------------------------ external wrench
    def body_id(self, body: str) -> int:
        """MuJoCo id of a robot body ("" = the base).

        Raises:
            UnknownBody: listing the valid names.
        """
        name = body or self.robot.base_frame
        bid = int(mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name))
        if bid <= 0:
            raise UnknownBody(f"unknown body {body!r}; valid bodies: {self.body_names()}")
        return bid

    def apply_external_wrench(
        self, body: str, force: ArrayLike, torque: ArrayLike, duration_sec: float
    ) -> None:
        """Apply ``(force, torque)`` (world frame, at the body's CoM) for ``duration_sec``.

        The wrench acts during the next ``round(duration_sec / timestep)`` steps
        (at least one), so the impulse is exactly ``force * steps * timestep``.
        Several pushes add up.

        Raises:
            UnknownBody: ``body`` is not a robot body.
            InvalidCommand: non-finite wrench or duration not in (0, 60] s.
        """
        wrench = np.concatenate(
            [np.asarray(force, dtype=float).reshape(3), np.asarray(torque, dtype=float).reshape(3)]
        )
        if not np.all(np.isfinite(wrench)):
            raise InvalidCommand(f"wrench must be finite, got {wrench.tolist()}")
        if not (np.isfinite(duration_sec) and 0.0 < duration_sec <= 60.0):
            raise InvalidCommand(f"duration_sec={duration_sec} must be in (0, 60] s")
        bid = self.body_id(body)
        steps = max(1, int(round(duration_sec / self.timestep)))
        self._pushes.append(_Push(bid, wrench, steps))

    def _apply_pushes(self) -> None:
        self.data.xfrc_applied[:] = 0.0
        for push in self._pushes:
            self.data.xfrc_applied[push.body_id] += push.wrench
            push.steps_left -= 1
        self._pushes = [p for p in self._pushes if p.steps_left > 0]

    # ------------------------------------------------------------ rendering
    def make_renderer(self, width: int = 640, height: int = 480) -> mujoco.Renderer:
        """An offscreen ``mujoco.Renderer`` of this model (close it when done).

        ``width`` x ``height`` must not exceed 1920 x 1080 (the model's offscreen buffer).
        """
        return mujoco.Renderer(self.model, height=height, width=width)

    def tracking_camera(
        self, distance: float | None = None, azimuth: float = 135.0, elevation: float = -20.0
    ) -> mujoco.MjvCamera:
        """A camera following the base; ``distance`` [m] defaults to 3 robot heights."""
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        camera.trackbodyid = self.bridge_model.base_body_id
        if distance is None:
            height = float(self.robot.standing_configuration()[2])
            distance = max(1.0, 3.0 * height)
        camera.distance = distance
        camera.azimuth = azimuth
        camera.elevation = elevation
        return camera
