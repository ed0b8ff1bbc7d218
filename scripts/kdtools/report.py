"""The main job's report: tracking figures, plots like thesis Fig. 15/37, and the video.

All measured quantities are recomputed from the recorded states with pinocchio
(CoM r = c(q), centroidal momentum h = A(q) v), so the report judges what the
simulated robot really did, not what the controller believed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from kd_core.plan import MotionPlan
from kd_core.robots import RobotModel
from kd_core.stamps import stamp_to_sec

FALL_TILT_RAD = np.deg2rad(30.0)


@dataclass
class MeasuredRun:
    """States of the run, one row per simulation step (sim time)."""

    t: np.ndarray  # (T,) sim time [s]
    q: np.ndarray  # (T, nq)
    v: np.ndarray  # (T, nv)
    com: np.ndarray  # (T, 3)
    lmom: np.ndarray  # (T, 3)
    amom: np.ndarray  # (T, 3)
    contact_t: np.ndarray  # (C,) sim time of contact messages
    contact_force: np.ndarray  # (C, E, 3) measured contact force per effector [N], world
    in_contact: np.ndarray  # (C, E) bool


def measured_run(robot: RobotModel, joint_states: list[Any], base_states: list[Any], wrenches: list[Any],
                 effectors: tuple[str, ...]) -> MeasuredRun:  # fmt: skip
    """Pair /joint_states and /base_state by stamp and compute the centroidal state."""
    bases = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in base_states}
    index = {name: i for i, name in enumerate(robot.joint_names)}
    rows_t, rows_q, rows_v = [], [], []
    for js in joint_states:
        key = (js.header.stamp.sec, js.header.stamp.nanosec)
        base = bases.get(key)
        if base is None:
            continue
        q = np.zeros(robot.nq)
        v = np.zeros(robot.nv)
        p, o = base.pose.pose.position, base.pose.pose.orientation
        q[:7] = [p.x, p.y, p.z, o.x, o.y, o.z, o.w]
        lin, ang = base.twist.twist.linear, base.twist.twist.angular
        v[:6] = [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]
        for name, pos, vel in zip(js.name, js.position, js.velocity, strict=False):
            i = index.get(name)
            if i is not None:
                q[7 + i] = pos
                v[6 + i] = vel
        rows_t.append(stamp_to_sec(js.header.stamp))
        rows_q.append(q)
        rows_v.append(v)
    t = np.array(rows_t)
    order = np.argsort(t)
    t, qs, vs = t[order], np.array(rows_q)[order], np.array(rows_v)[order]
    data = robot.create_data()
    com = np.zeros((t.size, 3))
    h = np.zeros((t.size, 6))
    for k in range(t.size):
        pin.computeCentroidalMomentum(robot.model, data, qs[k], vs[k])
        com[k] = data.com[0]
        h[k] = data.hg.vector
    ct, cf, cc = [], [], []
    for w in wrenches:
        names = list(w.effectors)
        forces = np.zeros((len(effectors), 3))
        contact = np.zeros(len(effectors), dtype=bool)
        for e, name in enumerate(effectors):
            if name in names:
                j = names.index(name)
                f = w.wrenches[j].force
                forces[e] = [f.x, f.y, f.z]
                contact[e] = bool(w.in_contact[j]) if j < len(w.in_contact) else False
        ct.append(stamp_to_sec(w.header.stamp))
        cf.append(forces)
        cc.append(contact)
    return MeasuredRun(
        t=t, q=qs, v=vs, com=com, lmom=h[:, :3], amom=h[:, 3:],
        contact_t=np.array(ct), contact_force=np.array(cf).reshape(-1, len(effectors), 3),
        in_contact=np.array(cc, dtype=bool).reshape(-1, len(effectors)),
    )  # fmt: skip


def tilt(q: np.ndarray) -> float:
    """Angle between the base z axis and the world z axis [rad]."""
    rotation = pin.Quaternion(q[3:7]).normalized().toRotationMatrix()
    return float(np.arccos(np.clip(rotation[2, 2], -1.0, 1.0)))


def tracking_summary(plan: MotionPlan, run: MeasuredRun, plan_start: float, robot: RobotModel,
                     fall_height_m: float) -> dict[str, Any]:  # fmt: skip
    """Tracking RMS/max errors during the plan, falls and flight statistics."""
    inside = (run.t >= plan_start) & (run.t <= plan_start + plan.duration)
    summary: dict[str, Any] = {}
    if not np.any(inside):
        return {"tracked_samples": 0}
    samples = [plan.sample(t - plan_start) for t in run.t[inside]]
    for name, attr in (("com", "com"), ("lmom", "lmom"), ("amom", "amom")):
        desired = np.array([getattr(s, attr) for s in samples])
        error = np.linalg.norm(getattr(run, attr)[inside] - desired, axis=1)
        unit = "m" if name == "com" else ("kg_m_per_s" if name == "lmom" else "kg_m2_per_s")
        summary[f"{name}_rms_{unit}"] = float(np.sqrt(np.mean(error**2)))
        summary[f"{name}_max_{unit}"] = float(np.max(error))
    summary["tracked_samples"] = int(np.sum(inside))
    heights = run.q[:, 2]
    tilts = np.array([tilt(q) for q in run.q])
    fallen = (heights < fall_height_m) | (tilts > FALL_TILT_RAD)
    summary["fell"] = bool(np.any(fallen))
    summary["first_fall_time_sec"] = float(run.t[np.argmax(fallen)]) if np.any(fallen) else None
    summary["min_base_height_m"] = float(np.min(heights))
    summary["max_tilt_deg"] = float(np.rad2deg(np.max(tilts)))
    # Flight: planned intervals with no effector in contact vs measured all-off time.
    grid = np.arange(0.0, plan.duration, 1e-3)
    effectors = plan.effectors
    planned_off = np.array([not any(plan.contact_plan.is_active(e, t) for e in effectors) for t in grid])
    flight_sec = float(np.sum(planned_off) * 1e-3)
    summary["planned_flight_sec"] = flight_sec
    if flight_sec > 0 and run.contact_t.size:
        measured_off = ~np.any(run.in_contact, axis=1)
        times = run.contact_t - plan_start
        idx = np.clip(np.searchsorted(times, grid[planned_off]), 0, times.size - 1)
        summary["flight_fraction_all_feet_off"] = float(np.mean(measured_off[idx]))
        summary["measured_all_off_sec"] = float(
            np.sum(measured_off & (times >= 0) & (times <= plan.duration)) * 1e-3
        )
    return summary


def plot_report(plan: MotionPlan, run: MeasuredRun, plan_start: float, out_dir: Path) -> list[Path]:
    """PNG plots: CoM, linear and angular momentum planned vs measured; forces; activations; timesteps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def save(fig: Any, file_name: str) -> Path:
        fig.tight_layout()
        path = out_dir / file_name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path

    files = []
    t_run = run.t - plan_start
    for name, label, unit in (("com", "CoM", "m"), ("lmom", "linear momentum", "kg m/s"),
                              ("amom", "angular momentum", "kg m²/s")):  # fmt: skip
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for i, axis in enumerate("xyz"):
            axes[i].plot(plan.times, getattr(plan, name)[:, i], "k--", label="planned")
            axes[i].plot(t_run, getattr(run, name)[:, i], "C0", label="measured (MuJoCo)")
            axes[i].set_ylabel(f"{axis} [{unit}]")
            axes[i].grid(alpha=0.3)
        axes[0].legend(loc="best")
        axes[0].set_title(f"{label}: plan vs execution")
        axes[-1].set_xlabel("plan time [s]")
        files.append(save(fig, f"{name}.png"))
    fig, axes = plt.subplots(len(plan.effectors), 1, figsize=(8, 1.8 * len(plan.effectors) + 1), sharex=True)
    axes = np.atleast_1d(axes)
    t_contact = run.contact_t - plan_start
    for e, name in enumerate(plan.effectors):
        axes[e].plot(plan.times, plan.forces[:, e, 2], "k--", label="planned f_z")
        if run.contact_force.size:
            axes[e].plot(t_contact, run.contact_force[:, e, 2], "C1", label="measured f_z")
        axes[e].set_ylabel(f"{name} [N]")
        axes[e].grid(alpha=0.3)
    axes[0].legend(loc="best")
    axes[0].set_title("normal contact forces")
    axes[-1].set_xlabel("plan time [s]")
    files.append(save(fig, "contact_forces.png"))
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for e in range(len(plan.effectors)):
        ax1.fill_between(
            plan.times, e + 0.1, e + 0.9, where=plan.contact_active[:, e], step="mid", color=f"C{e}"
        )
    ax1.set_yticks(np.arange(len(plan.effectors)) + 0.5, plan.effectors)
    ax1.set_title("effector activations (planned contacts)")
    ax2.step(plan.times[1:], np.diff(plan.times) * 1e3, where="post")
    ax2.set_ylabel("Δt [ms]")
    ax2.set_xlabel("plan time [s]")
    ax2.set_title("optimized timesteps")
    ax2.grid(alpha=0.3)
    files.append(save(fig, "activations_timesteps.png"))
    return files


def render_video(robot: RobotModel, plan: MotionPlan, run: MeasuredRun, path: Path, fps: int = 30,
                 width: int = 640, height: int = 480) -> int:  # fmt: skip
    """Replay the recorded states in MuJoCo offscreen (OSMesa) and write an MP4; returns frames."""
    import imageio.v2 as imageio
    import mujoco

    from kd_mujoco_bridge import Simulator

    sim = Simulator(robot, plan.terrain if len(plan.terrain) else None)
    renderer = sim.make_renderer(width, height)
    camera = sim.tracking_camera()
    frames = 0
    try:
        writer = imageio.get_writer(str(path), fps=fps, codec="libx264", quality=7, macro_block_size=16)
        try:
            for t in np.arange(run.t[0], run.t[-1], 1.0 / fps):
                k = int(np.clip(np.searchsorted(run.t, t), 0, run.t.size - 1))
                sim.set_state(run.q[k], run.v[k])
                mujoco.mj_forward(sim.model, sim.data)
                renderer.update_scene(sim.data, camera)
                writer.append_data(renderer.render())
                frames += 1
        finally:
            writer.close()
    finally:
        renderer.close()
    return frames
