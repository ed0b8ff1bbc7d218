r"""The MuJoCo model of a kd_core robot, built from the robot's own URDF.

The planner and the controller use the pinocchio model of ``kd_core.robots``;
the simulated robot must be the same rigid-body system. ``build_model``
therefore imports the very URDF file pinocchio was built from with
``mujoco.MjSpec`` and only *adds* what a simulator needs:

* a free joint on the root link (pinocchio's ``JointModelFreeFlyer``);
* one ``motor`` actuator per actuated joint, in ``robot.joint_names`` order,
  gear 1, ``ctrlrange = [-tau_max, tau_max]`` (so ``data.ctrl`` *is* the joint
  torque vector in pinocchio order);
* contact geoms at the end effectors (see :class:`ContactParameters`);
* the terrain: every ``kd_core.Surface`` becomes a static solid whose top face
  is the surface polygon, plus a floor plane below the lowest surface.

Parity with pinocchio (checked by tests/unit/kd_mujoco_bridge/test_model.py)
-------------------------------------------------------------------------
MuJoCo's URDF import may alter the inertial data; the import is configured so
that it does not (a ``<mujoco><compiler .../></mujoco>`` element injected into
the URDF text, which MuJoCo reads as compiler options of the URDF):

* ``inertiafromgeom="false"``: the URDF ``<inertial>`` is the only source of
  mass and inertia (geoms have no mass);
* ``balanceinertia="false"``: inertias violating the triangle inequality are
  kept as they are (pinocchio keeps them too);
* ``boundmass="0"``, ``boundinertia="0"``: no lower bound is imposed;
* ``alignfree="false"``: the free-joint body frame stays the URDF base frame
  (pinocchio's base frame), not the principal axes of the base inertia;
* ``fusestatic="true"``: links attached by fixed joints are merged into their
  parent body; the merge adds their inertias exactly (parallel-axis theorem),
  as pinocchio does when it appends fixed links to their parent joint. The
  effector frames we need are not taken from fused bodies: each effector frame
  is re-created as a site on the body of its pinocchio parent joint with the
  pinocchio frame placement, so it is exactly where pinocchio says it is;
* joint ``damping``, ``frictionloss`` (the TALOS URDF has ``<dynamics damping=1
  friction=1>``) and ``armature`` are set to 0: pinocchio's rigid-body model
  has none of them (``model.armature`` is zero), and a joint-space mass matrix
  with armature would differ from pinocchio's ``crba`` on the diagonal.

Joint position limits are ``robot.q_lower`` / ``robot.q_upper`` (the limit
overrides of the robot data file), enforced by MuJoCo limit constraints.

Collision model
---------------
Only the effector geoms touch the world. The URDF collision geoms are dropped
(``body_collisions=False``, the default) or, with ``body_collisions=True``,
kept and made to collide with the terrain (never with the robot itself), which
makes falls look physical but adds contacts that no effector wrench reports.
Geoms of the URDF visuals are kept for rendering only (group 1, no contact).
Collision bits: robot contact geoms ``contype=1, conaffinity=2``, terrain
``contype=2, conaffinity=1``; a pair collides iff ``contype_a & conaffinity_b``
or ``contype_b & conaffinity_a``, so robot-robot and terrain-terrain pairs never
collide.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import mujoco
import numpy as np
import pinocchio as pin

from kd_core.robots import RobotModel, example_robot_data_dir
from kd_core.terrain import Surface, Terrain
from kd_mujoco_bridge.errors import InvalidModel

ROBOT_CONTYPE = 1
ROBOT_CONAFFINITY = 2
TERRAIN_CONTYPE = 2
TERRAIN_CONAFFINITY = 1
VISUAL_GROUP = 1
TERRAIN_GROUP = 0
EFFECTOR_GROUP = 3  # hidden in default renders (mjvOption.geomgroup[3] = 1 shows them)
HIDDEN_GROUP = 3

_COMPILER_TAG = (
    '<mujoco><compiler fusestatic="true" discardvisual="false" balanceinertia="false" '
    'inertiafromgeom="false" boundmass="0" boundinertia="0" alignfree="false" '
    'strippath="false" autolimits="true" angle="radian"/></mujoco>'
)


@dataclass(frozen=True)
class ContactParameters:
    r"""Contact and integration settings of the simulated world.

    Integrator: ``implicitfast``. It integrates the velocity derivatives of
    the smooth forces (passive damping, actuator and tendon velocity terms)
    implicitly and drops only the Coriolis/centrifugal derivative, at about
    the cost of semi-implicit Euler; MuJoCo recommends it for most models. In
    this model (no passive joint damping, armature 0 for parity, torque motors
    without velocity terms) it behaves like Euler, and it stays stable if a
    user adds passive damping, armature or velocity-dependent actuators, where
    explicit handling at 1 ms would need small gains. RK4 would cost four
    force evaluations per step and buys nothing for contact-rich motion
    (contact forces are non-smooth). Note: the bridge's safety damping
    ``-d qdot`` is a torque command computed from the state (explicit), so its
    gain must respect d dt / I_joint < 2 (the defaults do).

    Friction cone: ``elliptic`` (a true second-order cone
    :math:`\|f_t\| \le \mu f_n`), the cone the planner and the controller
    approximate, solved by the Newton solver to ``tolerance``.

    Soft contact: ``solref = (timeconst, dampratio) = (0.005 s, 1)``: the
    contact behaves like a critically damped spring-damper with a 5 ms time
    constant, stiff but still 5 timesteps long (MuJoCo recommends a time
    constant of at least 2 timesteps for stability); ``solimp = (0.95, 0.99,
    0.001)``: impedance 0.95 at zero penetration rising to 0.99 at 1 mm, a hard
    contact with little constraint softness. Measured at rest under the
    posture hold (1 s): the feet penetrate 0.11 mm (Solo12) and 0.05 mm
    (TALOS); MuJoCo's defaults (0.02 s, solimp 0.9/0.95) give 1.6 mm and
    0.8 mm. The robot's standing configuration (feet exactly on z = 0 per
    pinocchio) therefore rests without a visible drop.

    Friction stiffness: ``impratio = 10``, the ratio of the frictional to the
    normal constraint impedance. MuJoCo's soft constraints let a contact
    "creep" under a tangential load that is well inside the cone; measured
    here with Solo12 held on a 15 deg incline with mu = 0.7 (tan 15 = 0.27),
    the feet slide 5.3 mm in 2 s with the default impratio = 1, 0.57 mm with
    10 and 0.09 mm with 100. 10 is the value MuJoCo's documentation suggests
    for elliptic cones (larger values slow the solver's convergence); the
    planner's sticking contacts then stay put to well under a millimetre over
    a motion (tests/unit/kd_mujoco_bridge/test_simulator.py checks < 2 mm).

    Contact dimensions: ``condim=3`` (normal force + 2D sliding friction) for
    every effector geom. A Solo12 foot is a point contact (a sphere of the
    robot's foot radius): the planner models a 3D force, so no torsional or
    rolling friction. A TALOS sole is a box whose bottom face is the sole
    rectangle; box-plane and box-box collisions produce up to 4 contact points
    at the sole corners, each with a 3D friction cone, so the sole transmits a
    full 6D wrench (centre of pressure inside the rectangle, yaw torque from
    the tangential corner forces), which is the flat-contact model of the
    thesis (force + torque with CoP constraints) without needing condim 6.

    Friction: MuJoCo takes the max of the two geoms' friction coefficients,
    so effector geoms carry ``friction = 0`` and the surface geom the
    surface's ``mu`` (``Surface.friction``): the coefficient of every contact
    is the terrain's.

    Attributes:
        solref: (timeconst [s], dampratio [-]).
        solimp: (dmin, dmax, width [m], midpoint, power).
        condim_point: condim of point-effector spheres (3).
        condim_flat: condim of sole boxes (3; 4 or 6 add torsional/rolling friction).
        sole_thickness: full height of a sole box [m], above the sole frame.
        floor_friction: friction of the floor plane [-].
        surface_thickness: minimum thickness of a terrain solid below its surface [m].
        impratio: frictional-to-normal impedance ratio (friction stiffness).
        tolerance: constraint solver tolerance.
        iterations: constraint solver iteration limit.
    """

    solref: tuple[float, float] = (0.005, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.95, 0.99, 0.001, 0.5, 2.0)
    condim_point: int = 3
    condim_flat: int = 3
    sole_thickness: float = 0.02
    floor_friction: float = 0.7
    surface_thickness: float = 0.05
    impratio: float = 10.0
    tolerance: float = 1e-10
    iterations: int = 100


@dataclass(frozen=True)
class EffectorGeometry:
    """Where an effector lives in the compiled MjModel.

    Attributes:
        name: effector name (``robot.effector_names``).
        body_id: MuJoCo body carrying the effector frame.
        site_id: site at the pinocchio effector frame (origin and axes).
        geom_ids: contact geoms of this effector.
    """

    name: str
    body_id: int
    site_id: int
    geom_ids: tuple[int, ...]


@dataclass(frozen=True)
class BridgeModel:
    """A compiled MuJoCo model and its index maps to the pinocchio robot.

    Attributes:
        robot: the kd_core robot it was built from.
        terrain: the terrain it contains (``None``: floor plane only).
        model: the compiled ``mujoco.MjModel``.
        base_body_id: body of the free joint (the robot's base frame).
        qpos_address: (n,) qpos index of each joint in ``robot.joint_names`` order.
        dof_address: (n,) qvel index of each joint in ``robot.joint_names`` order.
        effectors: effector geometry by effector name.
        floor_height: z of the floor plane [m].
        surface_geom_ids: geom of each terrain surface, by surface name.
    """

    robot: RobotModel
    terrain: Terrain | None
    model: mujoco.MjModel
    base_body_id: int
    qpos_address: np.ndarray
    dof_address: np.ndarray
    effectors: dict[str, EffectorGeometry]
    floor_height: float
    surface_geom_ids: dict[str, int] = field(default_factory=dict)

    def body_names(self) -> list[str]:
        """Names of every robot body of the compiled model (fused links excluded)."""
        return [self.model.body(i).name for i in range(1, self.model.nbody)]


def _urdf_text(robot: RobotModel) -> str:
    """The robot's URDF with mesh paths resolved and the compiler options injected."""
    text = robot.urdf_path.read_text()
    root = str(example_robot_data_dir()).rstrip("/") + "/"
    text = text.replace("package://example-robot-data/robots/", root)
    if "package://" in text:
        unresolved = sorted(set(re.findall(r"package://[^\"']*", text)))[:3]
        raise InvalidModel(f"robot {robot.name!r}: unresolved mesh paths in the URDF, e.g. {unresolved}")
    match = re.search(r"<robot\b[^>]*>", text)
    if match is None:
        raise InvalidModel(f"robot {robot.name!r}: {robot.urdf_path} has no <robot> element")
    return text[: match.end()] + _COMPILER_TAG + text[match.end() :]


def _quat_wxyz(rotation: np.ndarray) -> np.ndarray:
    """MuJoCo (w, x, y, z) quaternion of a rotation matrix."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.asarray(rotation, dtype=float).reshape(9))
    return quat


def _body_of_joint(spec: mujoco.MjSpec, joint_name: str) -> mujoco.MjsBody:
    for body in spec.bodies:
        if any(j.name == joint_name for j in body.joints):
            return body
    raise InvalidModel(f"joint {joint_name!r} of the pinocchio model is not in the MuJoCo model")


def _add_effectors(spec: mujoco.MjSpec, robot: RobotModel, base: mujoco.MjsBody, params: ContactParameters):
    pmodel = robot.model
    for effector in robot.end_effectors:
        frame = pmodel.frames[pmodel.getFrameId(effector.frame)]
        joint_id = int(frame.parentJoint)
        body = base if joint_id == 1 else _body_of_joint(spec, pmodel.names[joint_id])
        placement: pin.SE3 = frame.placement  # effector frame in the parent joint frame
        position = np.array(placement.translation)
        rotation = np.array(placement.rotation)
        site = body.add_site()
        site.name = f"{effector.name}_frame"
        site.pos = position
        site.quat = _quat_wxyz(rotation)
        site.size = np.array([0.005, 0.005, 0.005])
        site.group = HIDDEN_GROUP
        geom = body.add_geom()
        geom.name = f"{effector.name}_contact"
        geom.contype = ROBOT_CONTYPE
        geom.conaffinity = ROBOT_CONAFFINITY
        geom.friction = np.array([0.0, 0.0, 0.0])
        geom.solref = np.array(params.solref)
        geom.solimp = np.array(params.solimp)
        geom.group = EFFECTOR_GROUP
        geom.rgba = np.array([0.9, 0.4, 0.1, 0.6])
        if effector.contact == "flat":
            half_x, half_y = effector.half_size
            half_z = params.sole_thickness / 2.0
            if half_x <= 0.0 or half_y <= 0.0:
                raise InvalidModel(
                    f"flat effector {effector.name!r}: half_size {effector.half_size} must be > 0"
                )
            geom.type = mujoco.mjtGeom.mjGEOM_BOX
            geom.size = np.array([half_x, half_y, half_z])
            # bottom face on the sole frame's xy plane, box above it (inside the foot)
            geom.pos = position + rotation @ np.array([0.0, 0.0, half_z])
            geom.quat = _quat_wxyz(rotation)
            geom.condim = params.condim_flat
        else:
            if effector.radius <= 0.0:
                raise InvalidModel(f"point effector {effector.name!r}: radius {effector.radius} must be > 0")
            geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
            geom.size = np.array([effector.radius, 0.0, 0.0])
            geom.pos = position  # the effector frame is the sphere centre (kd_core convention)
            geom.condim = params.condim_point


def _is_rectangle(surface: Surface) -> bool:
    vertices = surface.vertices
    if vertices.shape[0] != 4:
        return False
    edges = np.roll(vertices, -1, axis=0) - vertices
    scale = float(np.max(np.linalg.norm(edges, axis=1)))
    for i in range(4):
        if abs(float(edges[i] @ edges[(i + 1) % 4])) > 1e-9 * scale * scale:
            return False
    return bool(np.linalg.norm(edges[0] + edges[2]) < 1e-9 * scale)


def _surface_thickness(surface: Surface, floor_height: float, params: ContactParameters) -> float:
    """A solid reaching down to the floor (stairs are blocks, not plates)."""
    lowest = float(np.min(surface.vertices[:, 2]))
    return max(params.surface_thickness, lowest - floor_height)


def _add_surface(spec: mujoco.MjSpec, surface: Surface, index: int, floor: float, params: ContactParameters):
    thickness = _surface_thickness(surface, floor, params)
    geom = spec.worldbody.add_geom()
    geom.name = f"surface_{index}_{surface.name}"
    geom.contype = TERRAIN_CONTYPE
    geom.conaffinity = TERRAIN_CONAFFINITY
    geom.friction = np.array([surface.friction, 0.005, 0.0001])
    geom.condim = 3
    geom.solref = np.array(params.solref)
    geom.solimp = np.array(params.solimp)
    geom.group = TERRAIN_GROUP
    geom.rgba = np.array([0.55, 0.6, 0.65, 1.0])
    normal = surface.normal
    if _is_rectangle(surface):
        # kd_core: rotation columns (t1, t2, n) with t1 along the first edge
        edges = np.roll(surface.vertices, -1, axis=0) - surface.vertices
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.size = np.array(
            [np.linalg.norm(edges[0]) / 2.0, np.linalg.norm(edges[1]) / 2.0, thickness / 2.0]
        )
        geom.pos = surface.centroid - normal * thickness / 2.0
        geom.quat = _quat_wxyz(surface.rotation)
        return
    # general convex polygon: vertical prism (convex hull of the polygon and its
    # copy moved down along -z); the polygon is its top face since n_z > 0.
    centroid = surface.centroid
    top = surface.vertices - centroid
    bottom = top - np.array([0.0, 0.0, thickness / max(normal[2], 1e-3)])
    mesh = spec.add_mesh()
    mesh.name = f"surface_mesh_{index}"
    mesh.uservert = np.vstack([top, bottom]).reshape(-1).tolist()
    geom.type = mujoco.mjtGeom.mjGEOM_MESH
    geom.meshname = mesh.name
    geom.pos = centroid


def floor_height_of(terrain: Terrain | None, params: ContactParameters) -> float:
    """z of the floor plane [m]: 0 without terrain, else below every surface solid."""
    if terrain is None or len(terrain) == 0:
        return 0.0
    lowest = min(float(np.min(s.vertices[:, 2])) for s in terrain)
    return min(0.0, lowest) - params.surface_thickness


def _add_world(spec: mujoco.MjSpec, terrain: Terrain | None, params: ContactParameters) -> float:
    floor = floor_height_of(terrain, params)
    texture = spec.add_texture()
    texture.name = "grid"
    texture.type = mujoco.mjtTexture.mjTEXTURE_2D
    texture.builtin = mujoco.mjtBuiltin.mjBUILTIN_CHECKER
    texture.rgb1 = np.array([0.25, 0.3, 0.35])
    texture.rgb2 = np.array([0.35, 0.4, 0.45])
    texture.width = 512
    texture.height = 512
    material = spec.add_material()
    material.name = "grid"
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    material.texrepeat = np.array([10.0, 10.0])
    material.texuniform = True
    plane = spec.worldbody.add_geom()
    plane.name = "floor"
    plane.type = mujoco.mjtGeom.mjGEOM_PLANE
    plane.size = np.array([0.0, 0.0, 0.05])
    plane.pos = np.array([0.0, 0.0, floor])
    plane.material = "grid"
    plane.contype = TERRAIN_CONTYPE
    plane.conaffinity = TERRAIN_CONAFFINITY
    plane.friction = np.array([params.floor_friction, 0.005, 0.0001])
    plane.condim = 3
    plane.solref = np.array(params.solref)
    plane.solimp = np.array(params.solimp)
    plane.group = TERRAIN_GROUP
    for index, surface in enumerate(terrain or ()):
        _add_surface(spec, surface, index, floor, params)
    light = spec.worldbody.add_light()
    light.name = "sun"
    light.pos = np.array([0.0, 0.0, 5.0])
    light.dir = np.array([0.0, 0.0, -1.0])
    light.castshadow = False
    spec.visual.global_.offwidth = 1920
    spec.visual.global_.offheight = 1080
    return floor


def build_spec(
    robot: RobotModel,
    terrain: Terrain | None = None,
    timestep: float = 1e-3,
    contact: ContactParameters | None = None,
    body_collisions: bool = False,
) -> tuple[mujoco.MjSpec, float]:
    """The ``MjSpec`` of ``robot`` on ``terrain`` (see the module docstring).

    Returns:
        (spec, floor_height [m]).

    Raises:
        InvalidModel: bad timestep, unresolved meshes, a joint or frame missing.
    """
    if not (np.isfinite(timestep) and 1e-5 <= timestep <= 1e-2):
        raise InvalidModel(f"timestep={timestep} s must be in [1e-5, 1e-2]")
    params = contact or ContactParameters()
    spec = mujoco.MjSpec.from_string(_urdf_text(robot))
    spec.modelname = robot.name
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.impratio = params.impratio
    spec.option.tolerance = params.tolerance
    spec.option.iterations = params.iterations
    spec.option.gravity = np.array([0.0, 0.0, -9.81])

    base = spec.worldbody.first_body()
    if base is None or base.name != robot.base_frame:
        found = None if base is None else base.name
        raise InvalidModel(
            f"robot {robot.name!r}: root link {found!r} is not the base frame {robot.base_frame!r}"
        )
    base.add_freejoint().name = "root_joint"

    effector_bodies = set()
    for effector in robot.end_effectors:
        frame = robot.model.frames[robot.model.getFrameId(effector.frame)]
        effector_bodies.add(robot.model.names[int(frame.parentJoint)])
    for geom in list(spec.geoms):
        is_collision = geom.contype != 0 or geom.conaffinity != 0
        if not is_collision:
            geom.group = VISUAL_GROUP
            continue
        parent = geom.parent
        joint_names = {j.name for j in parent.joints}
        if body_collisions and not (joint_names & effector_bodies):
            geom.contype = ROBOT_CONTYPE
            geom.conaffinity = ROBOT_CONAFFINITY
            geom.group = HIDDEN_GROUP
            geom.friction = np.array([0.0, 0.0, 0.0])
        else:
            spec.delete(geom)

    lower, upper = robot.q_lower, robot.q_upper
    for i, name in enumerate(robot.joint_names):
        joint = spec.joint(name)
        if joint is None:
            raise InvalidModel(f"robot {robot.name!r}: joint {name!r} is not in the MuJoCo model")
        joint.damping = np.zeros_like(np.asarray(joint.damping))
        joint.frictionloss = 0.0
        joint.armature = 0.0
        joint.range = np.array([lower[i], upper[i]])
        joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
        actuator = spec.add_actuator()
        actuator.name = name
        actuator.target = name
        actuator.trntype = mujoco.mjtTrn.mjTRN_JOINT
        actuator.set_to_motor()
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.ctrlrange = np.array([-robot.tau_max[i], robot.tau_max[i]])
    _add_effectors(spec, robot, base, params)
    floor = _add_world(spec, terrain, params)
    return spec, floor


def build_model(
    robot: RobotModel,
    terrain: Terrain | None = None,
    timestep: float = 1e-3,
    contact: ContactParameters | None = None,
    body_collisions: bool = False,
) -> BridgeModel:
    """Compile the MuJoCo model of ``robot`` on ``terrain`` and its index maps.

    Args:
        robot: a ``kd_core.robots.RobotModel``.
        terrain: surfaces that become static solids; ``None``: the floor plane at z = 0.
        timestep: integration step [s] (1 ms by default).
        contact: contact and solver settings (see ``ContactParameters``).
        body_collisions: keep the URDF collision geoms (terrain contacts only).

    Raises:
        InvalidModel: the URDF does not compile or does not match pinocchio's model.
    """
    spec, floor = build_spec(robot, terrain, timestep, contact, body_collisions)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise InvalidModel(f"robot {robot.name!r}: MuJoCo could not compile the model: {exc}") from exc
    base_body_id = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, robot.base_frame))
    root = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "root_joint"))
    if root < 0 or model.jnt_qposadr[root] != 0 or model.jnt_dofadr[root] != 0:
        raise InvalidModel("the free joint must be the first joint of the MuJoCo model")
    if model.nq != robot.nq or model.nv != robot.nv:
        raise InvalidModel(f"MuJoCo nq, nv = {model.nq}, {model.nv} but pinocchio has {robot.nq}, {robot.nv}")
    joint_ids = [int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)) for n in robot.joint_names]
    qpos_address = np.array([model.jnt_qposadr[j] for j in joint_ids], dtype=int)
    dof_address = np.array([model.jnt_dofadr[j] for j in joint_ids], dtype=int)
    effectors = {}
    for effector in robot.end_effectors:
        site_id = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{effector.name}_frame"))
        geom_id = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{effector.name}_contact"))
        effectors[effector.name] = EffectorGeometry(
            name=effector.name,
            body_id=int(model.site_bodyid[site_id]),
            site_id=site_id,
            geom_ids=(geom_id,),
        )
    surface_geom_ids = {}
    for index, surface in enumerate(terrain or ()):
        gid = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"surface_{index}_{surface.name}"))
        surface_geom_ids[surface.name] = gid
    return BridgeModel(
        robot=robot,
        terrain=terrain,
        model=model,
        base_body_id=base_body_id,
        qpos_address=qpos_address,
        dof_address=dof_address,
        effectors=effectors,
        floor_height=floor,
        surface_geom_ids=surface_geom_ids,
    )
