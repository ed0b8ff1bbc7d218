#!/usr/bin/env python3
"""Benchmark of the 1 kHz hierarchical inverse dynamics controller (issue 6).

    python scripts/bench/hid.py --json out/bench/hid.json [--ticks 5000] [--ros-sim-sec 5] [--no-ros]

    python scripts/bench/hid.py --json /tmp/hid.json --no-ros --no-peer   # without the TSID peer

Writes {"ticks": [...], "peer": [...], "peer_info": {...}, "peer_hold": [...], "closed_loop": [...],
"machine": {...}}:

- ticks: per robot and contact configuration, percentiles (p50_us, p99_us, max_us: wall
  time; thread_cpu: CPU time of the ticking thread, which excludes preemption by other
  processes on a shared machine) of
  ``Controller.tick`` (state -> torques, everything included: pinocchio terms, plan
  sampling, references, the QP cascade, torque recovery) over >= ``--ticks`` ticks.
  "all_stance" is measured in closed loop against the MuJoCo ``Simulator`` (balance;
  only the tick is timed, not the simulation step). Configurations with a swing
  effector are measured by replaying the recorded closed-loop states into a second
  controller executing a static plan with that contact set (open loop: the QP has the
  swing configuration's size and sparsity, the states are realistic and vary smoothly,
  which is what warm starting sees).
- each tick entry also gives ``shortcut_fraction``: the share of ticks whose QP was solved by the
  active-set shortcut of the cascade (KKT system of the last working set, no proxsuite call).
- peer: the same ticks by TSID (stack-of-tasks ``tsid`` 1.10.0 Python bindings, a bench-only extra
  installed by ``scripts/bench/install_tsid.sh``; never in requirements.txt / CI). Per robot and
  configuration the equivalent TSID problem replays the very states our ticks saw (all_stance:
  the closed-loop states with our balance references; swing: the same states with the static
  plan's references), timed like ours (wall and thread CPU, p50/p90/p99/max) around
  ``computeProblemData + SolverHQuadProgFast.solve + getActuatorForces``; ``ratio_ours_over_tsid``
  gives our p50/p99 thread-CPU over TSID's. Sanity per entry (``sanity``): on the first replayed
  state the TSID contact forces against m g (the standing state: within 2 %) and against
  m (g + c̈_z) of TSID's own q̈ (Newton, every configuration), solver failures, and TSID's torques
  against ours on the same states (max |Δτ|/tau_max: when no inequality is active both solve the
  same objective, so they agree closely); ``peer_hold``: once per robot TSID alone balances the
  robot 1 s in the MuJoCo simulator. ``peer_info`` says whether TSID was usable; when tsid is
  missing, or a probe subprocess fails (the PyPI tsid wheel built against another pinocchio ABI
  imports, then aborts), the bench still runs, ``peer`` is empty and ``peer_info`` says why and
  how to install it.

  What is equivalent to our tick and what differs is written once, in ``PEER_NOTES`` (copied
  into ``peer_info.notes``): same states, contacts, gains, weights and references; TSID solves one
  weighted QP where ours is the 2-rank cascade, and a TSID sole is 4 corner forces.
- closed_loop: the real graph over ROS (bridge in lockstep + feedback node, real DDS
  on loopback): sim seconds advanced over wall seconds, per robot and per feedback
  executor kind ("split", "single", "multi").
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kd_core.plan import MotionPlan
from kd_core.robots import RobotModel, load_robot
from kd_feedback.controller import (
    Controller,
    ControllerSettings,
    MeasuredState,
    SimulatorInterface,
    _plan_momentum_rate,  # the exact feedforward our ticks use
    _rotation,  # (x, y, z, w) -> R, as our ticks convert
)

INSTALL_TSID = "scripts/bench/install_tsid.sh"
GRAVITY = 9.81


PEER_NOTES = {
    "equivalent": (
        "same recorded states and references as our ticks; contacts: 3D points (Solo12) / 6D soles "
        "(Talos), mu 0.7, normal force in [0, f_max], contact acceleration -10 J qdot as a hard "
        "equality (TSID contact Kp 0, Kd 10, priority 0 = our rank 1); force regularization toward the "
        "same m g share, weight 1e-2/m^2 (ours divides force rows by m); CoM task Kp com_kp, Kd lmom_kd, "
        "weight = our linear momentum-rate weight; TaskAMEquality Kp amom_kd, weight = our angular "
        "weight/m^2; posture Kp 100 Kd 20 w 0.05; base SE3 orientation-only mask Kp 100 Kd 20 w 0.1; "
        "swing SE3 (world axes, translation only for point feet) Kp 400 Kd 40 w plan_swing_weight; "
        "actuation bounds +-tau_max hard; CoM/AM references carry the plan's momentum-rate feedforward "
        "(swing); timed work: computeProblemData + SolverHQuadProgFast.solve + getActuatorForces"
    ),
    "different": (
        "TSID solves one weighted QP (hard level 0 + weighted level 1, eiquadprog) where ours is the "
        "strict 2-rank cascade (proxsuite, fast path and active-set shortcut); a TSID sole is 4 corner "
        "forces (12 variables, 4-facet pyramid per corner) where ours is one 6D wrench with a 4-facet "
        "pyramid, CoP box and yaw bound; TSID has no eps||Dx||^2 regularization; TSID references are "
        "constant (set once) while our tick recomputes them (plan sampling, PD references) and that "
        "work is inside our timing"
    ),
}


def percentiles(samples_us: list[float]) -> dict[str, float]:
    a = np.asarray(samples_us)
    return {
        "n": int(a.size),
        "p50_us": float(np.percentile(a, 50)),
        "p90_us": float(np.percentile(a, 90)),
        "p99_us": float(np.percentile(a, 99)),
        "max_us": float(a.max()),
        "mean_us": float(a.mean()),
    }


def static_plan(robot: RobotModel, q: np.ndarray, stance: list[str], duration: float) -> MotionPlan:
    """Two-knot plan holding q with the given stance set (swing effectors 2 cm above their spot)."""
    import pinocchio as pin

    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    feet = [e.name for e in robot.end_effectors if e.role == "foot"]
    com = pin.centerOfMass(model, data, q)
    n = 2
    e = len(feet)
    positions = np.array([[data.oMf[robot.frame_id(f)].translation for f in feet]] * n)
    orientations = np.zeros((n, e, 4))
    for k, f in enumerate(feet):
        rot = pin.Quaternion(data.oMf[robot.frame_id(f)].rotation).coeffs()  # x, y, z, w
        orientations[:, k] = rot
    active = np.array([[f in stance for f in feet]] * n)
    forces = np.zeros((n, e, 3))
    for k, f in enumerate(feet):
        if f in stance:
            forces[:, k, 2] = robot.mass * 9.81 / len(stance)
        else:
            positions[:, k, 2] += 0.02
    return MotionPlan(
        robot=robot.name,
        times=np.array([0.0, duration]),
        com=np.array([com, com]),
        lmom=np.zeros((n, 3)),
        amom=np.zeros((n, 3)),
        effectors=tuple(feet),
        forces=forces,
        torques=np.zeros((n, e, 3)),
        cops=positions.copy(),
        effector_positions=positions,
        effector_orientations=orientations,
        contact_active=active,
        joint_names=tuple(robot.joint_names),
        q=np.array([q, q]),
        v=np.zeros((n, robot.nv)),
        a=np.zeros((n, robot.nv)),
        motion_name="bench_static",
    )


# -- TSID peer --------------------------------------------------------------------------------------


def tsid_status() -> tuple[bool, str]:
    """(usable, detail): tsid imports and builds a RobotWrapper of a free-flyer model, probed in a
    subprocess (a TSID built against another pinocchio ABI aborts the interpreter)."""
    code = (
        "import warnings; warnings.simplefilter('ignore')\n"
        "import pinocchio as pin, tsid\n"
        "w = tsid.RobotWrapper(pin.buildSampleModelHumanoid(), False)\n"
        "assert w.na == w.nv - 6, (w.na, w.nv)\n"
        "print(tsid.__file__)"
    )
    try:
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return False, f"probe did not run: {exc}"
    if done.returncode != 0:
        tail = (done.stderr.strip().splitlines() or [f"exit code {done.returncode}"])[-1]
        return False, f"tsid probe failed ({tail})"
    return True, done.stdout.strip()


@dataclass
class PeerProblem:
    """References of one TSID problem, equal to those of our controller on the same ticks."""

    stance: list[str]
    com: np.ndarray
    posture: np.ndarray
    base_rotation: np.ndarray
    force_reference: dict[str, np.ndarray]
    max_normal_force: float
    swing: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)  # name: (p, R)
    swing_weight: float = 1.0
    momentum_rate_ff: np.ndarray = field(default_factory=lambda: np.zeros(6))  # plan's [l̇; k̇]


class TsidPeer:
    """The TSID formulation equivalent to our HID tick (module docstring: what matches, what not)."""

    def __init__(self, robot: RobotModel, problem: PeerProblem, q0: np.ndarray, v0: np.ndarray) -> None:
        import pinocchio as pin
        import tsid  # type: ignore[import-not-found, import-untyped, unused-ignore]

        settings = ControllerSettings()
        hs = settings.hid.for_robot(robot.name)
        assert hs.weight_momentum_linear is not None and hs.weight_momentum_angular is not None
        m = robot.mass
        self.robot = robot
        self.problem = problem
        self.wrapper = tsid.RobotWrapper(robot.model, False)
        if self.wrapper.na != robot.num_joints:
            raise RuntimeError(
                f"tsid sees {self.wrapper.na} actuated joints, the robot has {robot.num_joints}"
            )
        self.formulation = tsid.InverseDynamicsFormulationAccForce("kd_peer", self.wrapper, False)
        self._keep: list = []  # tasks, contacts and samples must outlive the formulation's references
        pin_data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, pin_data, q0)
        ones3, ones6 = np.ones(3), np.ones(6)
        kv = hs.stance_velocity_gain
        force_weight = hs.weight_force / m**2
        for name in problem.stance:
            effector = robot.effector(name)
            frame = robot.model.frames[robot.frame_id(name)].name
            normal = np.array([0.0, 0.0, 1.0])
            if effector.contact == "point":
                contact = tsid.ContactPoint(
                    name, self.wrapper, frame, normal, hs.friction, 0.0, problem.max_normal_force
                )
                contact.useLocalFrame(False)
                contact.setKp(0.0 * ones3)
                contact.setKd(kv * ones3)
                contact.setRegularizationTaskWeightVector(ones3)
            else:
                x, y = effector.half_size
                corners = np.array([[x, x, -x, -x], [y, -y, y, -y], [0.0, 0.0, 0.0, 0.0]])
                contact = tsid.Contact6d(
                    name, self.wrapper, frame, corners, normal, hs.friction, 0.0, problem.max_normal_force
                )
                contact.setKp(0.0 * ones6)
                contact.setKd(kv * ones6)
                contact.setRegularizationTaskWeightVector(ones6)
            contact.setReference(pin_data.oMf[robot.frame_id(name)])
            contact.setForceReference(problem.force_reference[name])
            self.formulation.addRigidContact(contact, force_weight, 1.0, False)  # motion: priority 0
            self._keep.append(contact)

        def sample(
            value: np.ndarray, feedforward: np.ndarray | None = None, derivative: bool = False
        ) -> object:
            """Constant reference; ``feedforward`` is its second derivative (or first, ``derivative``)."""
            ref = tsid.TrajectorySample(value.size)
            ff = np.zeros(value.size) if feedforward is None else np.asarray(feedforward, dtype=float)
            ref.value(value)
            ref.derivative(ff if derivative else np.zeros(value.size))
            ref.second_derivative(np.zeros(value.size) if derivative else ff)
            self._keep.append(ref)
            return ref

        def se3_sample(name: str, rotation: np.ndarray, position: np.ndarray) -> object:
            ref = tsid.TrajectorySE3Constant(name, pin.SE3(rotation, position)).computeNext()
            self._keep.append(ref)
            return ref

        com = tsid.TaskComEquality("com", self.wrapper)
        com.setKp(settings.com_kp * ones3)
        com.setKd(settings.lmom_kd * ones3)
        com.setReference(sample(problem.com, problem.momentum_rate_ff[:3] / m))
        self.formulation.addMotionTask(com, hs.weight_momentum_linear, 1, 0.0)
        self._keep.append(com)
        if hs.weight_momentum_angular > 0.0:
            am = tsid.TaskAMEquality("am", self.wrapper)
            am.setKp(settings.amom_kd * ones3)
            am.setKd(0.0 * ones3)
            am.setReference(sample(np.zeros(3), problem.momentum_rate_ff[3:], derivative=True))
            self.formulation.addMotionTask(am, hs.weight_momentum_angular / m**2, 1, 0.0)
            self._keep.append(am)
        n = robot.num_joints
        posture = tsid.TaskJointPosture("posture", self.wrapper)
        posture.setKp(hs.posture_kp * np.ones(n))
        posture.setKd(hs.posture_kd * np.ones(n))
        posture.setReference(sample(problem.posture))
        self.formulation.addMotionTask(posture, hs.weight_posture, 1, 0.0)
        self._keep.append(posture)
        base = tsid.TaskSE3Equality("base", self.wrapper, robot.base_frame)
        base.setKp(hs.base_kp * ones6)
        base.setKd(hs.base_kd * ones6)
        base.setMask(np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0]))
        base.setReference(se3_sample("base", problem.base_rotation, np.asarray(q0[:3], dtype=float)))
        self.formulation.addMotionTask(base, hs.weight_base_orientation, 1, 0.0)
        self._keep.append(base)
        for name, (position, rotation) in problem.swing.items():
            frame = robot.model.frames[robot.frame_id(name)].name
            task = tsid.TaskSE3Equality(f"swing_{name}", self.wrapper, frame)
            task.setKp(hs.swing_kp * ones6)
            task.setKd(hs.swing_kd * ones6)
            task.useLocalFrame(False)
            if robot.effector(name).contact == "point":
                task.setMask(np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]))
            task.setReference(se3_sample(f"swing_{name}", rotation, position))
            self.formulation.addMotionTask(task, problem.swing_weight, 1, 0.0)
            self._keep.append(task)
        bounds = tsid.TaskActuationBounds("tau_bounds", self.wrapper)
        tau_max = hs.torque_limit_scale * np.asarray(robot.tau_max, dtype=float)
        bounds.setBounds(-tau_max, tau_max)
        self.formulation.addActuationTask(bounds, 1.0, 0, 0.0)
        self._keep.append(bounds)
        self.solver = tsid.SolverHQuadProgFast("qp")
        self.formulation.computeProblemData(0.0, q0, v0)
        self.solver.resize(self.formulation.nVar, self.formulation.nEq, self.formulation.nIn)
        self.sizes = {
            "n_var": self.formulation.nVar,
            "n_eq": self.formulation.nEq,
            "n_in": self.formulation.nIn,
        }

    def tick(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, object]:
        """The timed work: problem data, solve, actuator forces."""
        hqp = self.formulation.computeProblemData(t, q, v)
        solution = self.solver.solve(hqp)
        return self.formulation.getActuatorForces(solution), solution

    def vertical_momentum_rate(self, q: np.ndarray, v: np.ndarray, solution: object) -> float:
        """m c̈_z [N] of the solution's accelerations (pinocchio, independent of TSID's tasks)."""
        import pinocchio as pin

        a = np.asarray(self.formulation.getAccelerations(solution))
        data = self.robot.model.createData()
        pin.centerOfMass(self.robot.model, data, q, v, a)
        return float(self.robot.mass * data.acom[0][2])

    def normal_force_sum(self, solution: object) -> float:
        """Σ over the stance contacts of the world-z contact force components [N]."""
        total = 0.0
        for name in self.problem.stance:
            f = np.asarray(self.formulation.getContactForce(name, solution)).reshape(-1, 3)
            total += float(f[:, 2].sum())
        return total


def balance_problem(robot: RobotModel, controller: Controller, state: MeasuredState) -> PeerProblem:
    """Our balance references (captured by ``controller``, else at ``state``) as a TSID problem."""
    import pinocchio as pin

    feet = [e.name for e in robot.end_effectors if e.role == "foot"]
    captured = controller._balance  # the references our ticks used (bench-only read)
    if captured is not None:
        com, posture, rotation = captured["com"], captured["q"], captured["rotation"]
        stance = [c.effector for c in captured["contacts"]]
    else:
        data = robot.model.createData()
        com = pin.centerOfMass(robot.model, data, state.q)
        posture = state.q[7:]
        rotation = _rotation(state.q[3:7])
        stance = feet
    share = robot.mass * GRAVITY / len(stance)
    return PeerProblem(
        stance=stance,
        com=np.array(com, dtype=float),
        posture=np.array(posture, dtype=float),
        base_rotation=np.array(rotation, dtype=float),
        force_reference={name: _force_reference(robot, name, share) for name in stance},
        max_normal_force=1e6,  # kd_feedback Contact default in balance
    )


def plan_problem(robot: RobotModel, plan: MotionPlan, stance: list[str]) -> PeerProblem:
    """The static plan's references (knot 0) as a TSID problem (what ``Controller`` executes)."""
    swing = {}
    for k, name in enumerate(plan.effectors):
        if name not in stance:
            rotation = _rotation(plan.effector_orientations[0, k])
            swing[name] = (np.array(plan.effector_positions[0, k], dtype=float), rotation)
    q = plan.q[0]
    share = robot.mass * GRAVITY / len(stance)
    return PeerProblem(
        stance=stance,
        com=np.array(plan.com[0], dtype=float),
        posture=np.array(q[7:], dtype=float),
        base_rotation=_rotation(q[3:7]),
        force_reference={name: _force_reference(robot, name, share) for name in stance},
        max_normal_force=3.0 * robot.mass * GRAVITY,  # Controller._execute_references, blend 1
        swing=swing,
        swing_weight=ControllerSettings().plan_swing_weight,
        # The controller's own feedforward ḣ_plan of this plan (its wrenches are not balanced about
        # the CoM once a foot swings: a non-zero k̇ reference, used by our momentum task).
        momentum_rate_ff=np.array(_plan_momentum_rate(plan.sample(float(plan.times[0])), robot.mass)),
    )


def _force_reference(robot: RobotModel, name: str, share: float) -> np.ndarray:
    f = np.zeros(3 if robot.effector(name).contact == "point" else 6)
    f[2] = share
    return f


def bench_peer(
    robot: RobotModel,
    configuration: str,
    problem: PeerProblem,
    states: list[MeasuredState],
    ours: dict,
    our_tau: list[np.ndarray],
) -> dict:
    """Replay ``states`` through the TSID problem; timings, sanity and the ratio to ``ours``."""
    peer = TsidPeer(robot, problem, states[0].q, states[0].v)
    tau0, solution0 = peer.tick(states[0].t, states[0].q, states[0].v)
    force_sum = peer.normal_force_sum(solution0)
    newton = peer.vertical_momentum_rate(states[0].q, states[0].v, solution0) + robot.mass * GRAVITY
    for state in states[:100]:  # warm up like ours
        peer.tick(state.t, state.q, state.v)
    times_us, cpu_us, failures, dtau = [], [], 0, []
    tau_max = np.asarray(robot.tau_max, dtype=float)
    for state, tau_ours in zip(states, our_tau, strict=True):
        start, cpu = time.perf_counter(), time.thread_time()
        tau, solution = peer.tick(state.t, state.q, state.v)
        times_us.append((time.perf_counter() - start) * 1e6)
        cpu_us.append((time.thread_time() - cpu) * 1e6)
        failures += int(solution.status != 0)  # type: ignore[attr-defined]
        dtau.append(float(np.max(np.abs(np.asarray(tau) - tau_ours) / tau_max)))
    mg = robot.mass * GRAVITY
    cpu_stats = percentiles(cpu_us)
    return {
        "peer": "tsid",
        "robot": robot.name,
        "configuration": configuration,
        "stance": problem.stance,
        "swing": list(problem.swing),
        "qp_size": peer.sizes,
        "failures": failures,
        **percentiles(times_us),
        "thread_cpu": cpu_stats,
        "ratio_ours_over_tsid": {
            "thread_cpu_p50": ours["thread_cpu"]["p50_us"] / cpu_stats["p50_us"],
            "thread_cpu_p99": ours["thread_cpu"]["p99_us"] / cpu_stats["p99_us"],
        },
        "sanity": {
            "first_state_force_sum_N": force_sum,
            "m_g_N": mg,
            "force_sum_over_mg": force_sum / mg,
            # The recorded standing state (all feet down): the contact forces carry the weight.
            "standing_force_sum_within_2_percent_of_mg": (
                bool(abs(force_sum / mg - 1.0) <= 0.02) if configuration == "all_stance" else None
            ),
            # Newton on the solution: Σ f_z = m (g + c̈_z), c̈ from TSID's own q̈ (the swing start
            # accelerates the CoM up, so there Σ f_z exceeds m g by design).
            "force_sum_over_m_g_plus_com_acc": force_sum / newton,
            "newton_within_2_percent": bool(abs(force_sum / newton - 1.0) <= 0.02),
            "first_state_torques_within_limits": bool(np.all(np.abs(tau0) <= tau_max * (1 + 1e-6))),
            "tau_vs_ours_max_over_tau_max": {
                "p50": float(np.percentile(dtau, 50)),
                "p90": float(np.percentile(dtau, 90)),
                "max": float(np.max(dtau)),
            },
        },
    }


def peer_hold(robot: RobotModel, seconds: float = 1.0) -> dict:
    """TSID alone in closed loop with the MuJoCo Simulator, balance references captured at the first
    state (all feet in stance): does it hold the robot up?"""
    import pinocchio as pin

    from kd_mujoco_bridge.simulator import Simulator

    sim = Simulator(robot)
    interface = SimulatorInterface(sim, robot)
    state = interface.read_state()
    problem = balance_problem(robot, Controller(robot), state)
    peer = TsidPeer(robot, problem, state.q, state.v)
    data = robot.model.createData()
    com0 = pin.centerOfMass(robot.model, data, state.q).copy()
    failures, ticks = 0, int(round(seconds / 0.001))
    for _ in range(ticks):
        state = interface.read_state()
        tau, solution = peer.tick(state.t, state.q, state.v)
        failures += int(solution.status != 0)  # type: ignore[attr-defined]
        interface.apply_torques(np.asarray(tau))
    com1 = pin.centerOfMass(robot.model, data, state.q)
    return {
        "robot": robot.name,
        "sim_sec": seconds,
        "failures": failures,
        "com_drift_m": float(np.linalg.norm(com1 - com0)),
        "com_height_change_m": float(com1[2] - com0[2]),
        "held": bool(failures == 0 and abs(float(com1[2] - com0[2])) < 0.02),
    }


def bench_ticks(name: str, ticks: int, peer: bool = False) -> tuple[list[dict], list[dict]]:
    from kd_mujoco_bridge.simulator import Simulator

    robot = load_robot(name)
    sim = Simulator(robot)
    interface = SimulatorInterface(sim, robot)
    controller = Controller(robot)
    for _ in range(200):  # warm up (first QP init per configuration)
        state = interface.read_state()
        interface.apply_torques(controller.tick(state).tau)
    states: list[MeasuredState] = []
    taus: list[np.ndarray] = []
    times_us, cpu_us, qp_us, shortcuts = [], [], [], 0
    for _ in range(ticks):
        state = interface.read_state()
        start, cpu = time.perf_counter(), time.thread_time()
        report = controller.tick(state)
        times_us.append((time.perf_counter() - start) * 1e6)
        cpu_us.append((time.thread_time() - cpu) * 1e6)
        qp_us.append(report.qp_time_us)
        shortcuts += bool(getattr(report, "shortcut", False))
        interface.apply_torques(report.tau)
        taus.append(report.tau.copy())
        states.append(MeasuredState(state.t, state.q.copy(), state.v.copy(), None))
    feet = [e.name for e in robot.end_effectors if e.role == "foot"]
    results = [
        {
            "robot": name,
            "configuration": "all_stance",
            "stance": feet,
            "method": "closed loop with the MuJoCo Simulator (balance)",
            "failures": controller.failures,
            **percentiles(times_us),
            "thread_cpu": percentiles(cpu_us),
            "hid_only": percentiles(qp_us),
            "shortcut_fraction": shortcuts / ticks,
        }
    ]
    peers = []
    if peer:
        peers.append(bench_peer(robot, "all_stance", balance_problem(robot, controller, states[0]),
                                states, results[-1], taus))  # fmt: skip
    swing = feet[-1]
    stance = feet[:-1]
    replay = Controller(robot)
    plan = static_plan(robot, states[0].q, stance, duration=states[-1].t + 10.0)
    replay.execute(plan)
    times_us, cpu_us, qp_us, shortcuts = [], [], [], 0
    taus = []
    for state in states[:100]:
        replay.tick(state)
    for state in states:
        start, cpu = time.perf_counter(), time.thread_time()
        report = replay.tick(state)
        times_us.append((time.perf_counter() - start) * 1e6)
        cpu_us.append((time.thread_time() - cpu) * 1e6)
        qp_us.append(report.qp_time_us)
        shortcuts += bool(getattr(report, "shortcut", False))
        taus.append(report.tau.copy())
    assert report.stance == tuple(stance), report.stance
    results.append(
        {
            "robot": name,
            "configuration": f"swing_{swing}",
            "stance": stance,
            "method": "open-loop replay of the closed-loop states, static plan with this contact set",
            "failures": replay.failures,
            **percentiles(times_us),
            "thread_cpu": percentiles(cpu_us),
            "hid_only": percentiles(qp_us),
            "shortcut_fraction": shortcuts / len(states),
        }
    )
    if peer:
        peers.append(bench_peer(robot, f"swing_{swing}", plan_problem(robot, plan, stance), states,
                                results[-1], taus))  # fmt: skip
    return results, peers


def bench_ros(name: str, sim_sec: float, executor: str) -> dict:
    from kdtools.launcher import Graph, NodeSpec
    from kdtools.ros_helpers import Client

    from kd_msgs.msg import BridgeStatus, ControllerStatus

    specs = [
        NodeSpec("mujoco_bridge", "kd_mujoco_bridge.node", {"robot": name, "mode": "lockstep"},
                 wait_services=["/mujoco_bridge/reset"], wait_topics=["/joint_states"]),
        NodeSpec("feedback", "kd_feedback.node", {"robot": name, "executor": executor},
                 wait_services=["/feedback/execute"]),
    ]  # fmt: skip
    with Graph(specs, timeout_sec=90.0) as graph, Client(graph.domain_id) as client:
        bridge: list[BridgeStatus] = []
        feedback: list[ControllerStatus] = []
        client.subscribe("/mujoco_bridge/status", BridgeStatus, bridge.append)
        client.subscribe("/feedback/status", ControllerStatus, feedback.append)
        client.spin_until(lambda: len(bridge) > 2 and len(feedback) > 2, 60.0)
        sim0, wall0 = bridge[-1].sim_time_sec, time.monotonic()
        client.spin_until(lambda: bridge[-1].sim_time_sec >= sim0 + sim_sec, 60.0 * sim_sec + 60.0)
        sim1, wall1 = bridge[-1].sim_time_sec, time.monotonic()
        last = bridge[-1]
        status = feedback[-1]
        return {
            "robot": name,
            "executor": executor,
            "sim_sec": float(sim1 - sim0),
            "wall_sec": float(wall1 - wall0),
            "rtf": float((sim1 - sim0) / (wall1 - wall0)),
            "late_commands": int(last.late_commands),
            "commands_applied": int(last.commands_applied),
            "feedback_qp_time_p99_us": float(status.qp_time_p99_us),
            "feedback_failures": int(status.qp_failures),
        }


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--json", required=True, help="output file")
    parser.add_argument("--ticks", type=int, default=5000)
    parser.add_argument("--robots", nargs="+", default=["solo12", "talos"])
    parser.add_argument("--ros-sim-sec", type=float, default=5.0)
    parser.add_argument("--executors", nargs="+", default=["poll", "split", "single", "multi"])
    parser.add_argument("--no-ros", action="store_true", help="skip the closed loop over ROS")
    parser.add_argument("--no-peer", action="store_true", help="skip the TSID peer")
    args = parser.parse_args()
    load = os.getloadavg()
    out: dict = {
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "loadavg_at_start": load},
        "ticks": [],
        "peer": [],
        "closed_loop": [],
    }
    usable, detail = (False, "skipped (--no-peer)") if args.no_peer else tsid_status()
    if usable:
        out["peer_info"] = {"peer": "tsid", "available": True, "module": detail, "notes": PEER_NOTES}
    else:
        out["peer_info"] = {
            "peer": "tsid",
            "available": False,
            "reason": f"TSID not usable: {detail}; no peer was run (ratio unavailable)",
            "install": f"{INSTALL_TSID} (bench-only, ~16 min source build the first time)",
        }
    out["peer_hold"] = []
    for name in args.robots:
        ticks, peers = bench_ticks(name, args.ticks, peer=usable)
        out["ticks"].extend(ticks)
        out["peer"].extend(peers)
        print(json.dumps(ticks, indent=1), flush=True)
        if peers:
            out["peer_hold"].append(peer_hold(load_robot(name)))
            print(json.dumps(peers + out["peer_hold"][-1:], indent=1), flush=True)
    if not args.no_ros:
        for name in args.robots:
            executors = args.executors if name == args.robots[0] else [args.executors[0]]
            for executor in executors:
                out["closed_loop"].append(bench_ros(name, args.ros_sim_sec, executor))
                print(json.dumps(out["closed_loop"][-1]), flush=True)
    out["machine"]["loadavg_at_end"] = os.getloadavg()
    path = Path(args.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
