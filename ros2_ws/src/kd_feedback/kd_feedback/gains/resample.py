r"""Resampling a motion plan on a finer time grid (for the whole-body gains).

The whole-body model is linearized with a zero-order hold of the controls over each step
(36). Planners use steps of up to 0.1 s (Talos stairs), over which the fast modes of a
humanoid grow by more than an order of magnitude (spectral radius of A_k about 17-33 on the
shipped Talos stairs plan at 0.1 s): the extended-state recursion then carries value blocks of
1e11 whose difference is the value, and the risk-sensitive terms break down for sigma ~ 1e-8.
The controller runs at 1 kHz, so the gains are computed on a grid with steps of at most
``max_step_sec`` (every plan knot kept, each interval split evenly), with the plan interpolated
as ``MotionPlan.sample`` does (linear, slerp for quaternions), and read back at the plan knots.
"""

from __future__ import annotations

import numpy as np

from kd_core.plan import MotionPlan


def fine_times(times: np.ndarray, max_step_sec: float) -> tuple[np.ndarray, np.ndarray]:
    """(fine times (M,), index in the fine grid of each plan knot (N,)); every knot is kept."""
    pieces = [times[:1]]
    knot_index = [0]
    for a, b in zip(times[:-1], times[1:]):
        count = max(1, int(np.ceil((b - a) / max_step_sec - 1e-9)))
        pieces.append(a + (b - a) * np.arange(1, count + 1) / count)
        knot_index.append(knot_index[-1] + count)
    out = np.concatenate(pieces)
    out[np.array(knot_index)] = times  # exact knot times
    return out, np.array(knot_index)


def resample_plan(plan: MotionPlan, max_step_sec: float) -> tuple[MotionPlan, np.ndarray]:
    """The plan on the fine grid of ``fine_times`` and the fine index of each original knot."""
    times, knot_index = fine_times(plan.times, max_step_sec)
    if times.shape[0] == plan.num_knots:
        return plan, knot_index
    samples = [plan.sample(float(t)) for t in times]
    # Contact activity of a fine step is that of the knot that ends its interval (the wrench of
    # knot j acts over (t_{j-1}, t_j], as in (4b)); at the knots themselves the plan's own value.
    active = np.zeros((times.shape[0], len(plan.effectors)), dtype=bool)
    j = 0
    for i in range(times.shape[0]):
        while j < plan.num_knots - 1 and knot_index[j] < i:
            j += 1
        active[i] = plan.contact_active[j]

    def stack(name: str) -> np.ndarray:
        return np.array([getattr(s, name) for s in samples])

    fine = MotionPlan(
        robot=plan.robot, times=times, com=stack("com"), lmom=stack("lmom"), amom=stack("amom"),
        effectors=plan.effectors, forces=stack("forces") * active[:, :, None],
        torques=stack("torques") * active[:, :, None], cops=stack("cops"),
        effector_positions=stack("effector_positions"), effector_orientations=stack("effector_orientations"),
        contact_active=active, joint_names=plan.joint_names, q=stack("q"), v=stack("v"), a=stack("a"),
        contact_plan=plan.contact_plan, terrain=plan.terrain, motion_name=plan.motion_name, plan_id=plan.plan_id,
    )  # fmt: skip
    return fine, knot_index
