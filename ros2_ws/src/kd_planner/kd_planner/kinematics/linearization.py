r"""Batched residuals and Jacobians of the kinematics problem, the fast path of (17) and (18).

``KinematicProblem.blocks`` is the readable definition of the weighted residual
blocks rho_b,t (one knot, dictionaries of Jacobians). This module evaluates the
same residuals for many knots at once with a fixed row layout, so the per-knot
IK (17) and the horizon problem (18) assemble J^T J and J^T rho with a few
stacked matrix products instead of Python loops over blocks:

    rows = [com 3 | per effector: position 3, consensus 3 (if any), orientation 3 (flat)
            | posture nv | momentum 6 | velocity nv | acceleration nv]

An effector that is not tracked at a knot (FREE, or no consensus target there)
keeps its rows with weight zero: zero residual and zero Jacobian, so the cost
and the normal equations equal those of ``blocks``. Only the last
6 + 2 nv rows depend on dq_{t-1} (``J1``) and only the last nv rows on
dq_{t-2} (``J2``). Pinocchio is called once per knot:
``computeCentroidalDynamicsDerivatives`` gives dh/dq, the centroidal momentum
matrix A(q) (its d(hdot)/d(a) output) and the CoM; ``computeJointJacobians`` and
``updateFramePlacements`` then give every effector Jacobian (one
LOCAL_WORLD_ALIGNED call per effector; the local angular Jacobian is R^T times
its angular rows).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from kd_planner.kinematics.problem import KinematicProblem
from kd_planner.kinematics.swing import FREE, STANCE, SWING


@dataclass
class Linearization:
    """Residuals (and Jacobians) of the knots ``knots`` (every knot >= 1).

    Attributes:
        knots: (K,) knot indices t.
        residual: (K, m) weighted residuals in the module's row layout.
        cost: (K,) sum of squares per knot.
        J0: (K, m, nv) d rho_t / d dq_t, or None (residual-only evaluation).
        J1: (K, 6 + 2 nv, nv) d rho_t / d dq_{t-1} of the last 6 + 2 nv rows, or None.
        J2: (K, nv, nv) d rho_t / d dq_{t-2} of the last nv rows, or None.
        Entries of J1/J2 for knot 0 (held fixed) are zero.
    """

    knots: np.ndarray
    residual: np.ndarray
    cost: np.ndarray
    J0: np.ndarray | None = None
    J1: np.ndarray | None = None
    J2: np.ndarray | None = None
    structured: StructuredJacobians | None = None


@dataclass
class StructuredJacobians:
    """The Jacobians of ``linearize(..., structured=True)`` in factored form.

    For a free-flyer with one-degree-of-freedom joints every tangent-space
    difference Jacobian is block diagonal: a 6x6 base block and +-identity on the
    joints. The posture, velocity and acceleration rows (3 nv of the m rows per
    knot) are weighted such matrices, so only their base blocks are kept and the
    normal equations use 6x6 products and scalars instead of (3 nv x nv) dense
    rows; the other rows (CoM, effectors, momentum) stay dense.

    Attributes:
        dense_rows: (nd,) row indices of the dense rows (CoM, effectors, momentum).
        Jd: (K, nd, nv) their d rho_t / d dq_t; Jm1: (K, 6, nv) momentum d rho_t / d dq_{t-1}.
        posture, velocity, acceleration: row slices of the factored rows.
        Bp: (K, 6, 6) base block of d(q_t (-) q_ref)/d dq_t.
        B1, B0: (K, 6, 6) base blocks of dv_t/d dq_t, dv_t/d dq_{t-1}; P1, P0 those of v_{t-1}
            (zero at knot 1); inv_dt, inv_dtp: (K,) 1/Delta_t of v_t and v_{t-1} (0 at knot 1).
        wpost, wv: (nv,) weights; wa: (K,) sqrt(w_acc) / Delta_t.
        m1, m2: (K,) 1 where the knot t-1 (t-2) is a variable (not knot 0, and exists).
    """

    dense_rows: np.ndarray
    Jd: np.ndarray
    Jm1: np.ndarray
    posture: slice
    velocity: slice
    acceleration: slice
    Bp: np.ndarray
    B1: np.ndarray
    B0: np.ndarray
    P1: np.ndarray
    P0: np.ndarray
    inv_dt: np.ndarray
    inv_dtp: np.ndarray
    wpost: np.ndarray
    wv: np.ndarray
    wa: np.ndarray
    m1: np.ndarray
    m2: np.ndarray


def _block_diagonal(D: np.ndarray, sign: float) -> bool:
    """True if every D (K, nv, nv) is [6x6 block, 0; 0, sign * I] (free-flyer + 1-dof joints)."""
    nj = D.shape[1] - 6
    return bool(
        not np.any(D[:, :6, 6:])
        and not np.any(D[:, 6:, :6])
        and np.array_equal(D[:, 6:, 6:], np.broadcast_to(sign * np.eye(nj), (D.shape[0], nj, nj)))
    )


@dataclass
class _Layout:
    """Row layout and per-knot weights/targets of the effector rows (cached per consensus state)."""

    consensus_positions: np.ndarray | None
    consensus_mask: np.ndarray | None
    n_eff: int
    # per used effector: (effector, rows of its position copies, orientation row or -1)
    effectors: list[tuple[int, list[int], int]]
    weights: np.ndarray  # (N, n_eff)
    targets: np.ndarray  # (N, n_eff); zero on orientation rows
    wpost: np.ndarray
    wv: np.ndarray
    scale: np.ndarray


def _layout(problem: KinematicProblem) -> _Layout:
    cached = problem._linearization_layout
    if (
        isinstance(cached, _Layout)
        and cached.consensus_positions is problem.consensus_positions
        and cached.consensus_mask is problem.consensus_mask
    ):
        return cached
    s = problem.settings
    refs = problem.references
    n = problem.num_knots
    nv = problem.nv
    modes = refs.modes
    consensus = problem.consensus_mask is not None and problem.consensus_positions is not None
    weights: list[np.ndarray] = []
    targets: list[np.ndarray] = []
    effectors = []
    row = 3
    for e in range(len(refs.effectors)):
        if not np.any(modes[:, e] != FREE):
            continue
        stance = modes[:, e] == STANCE
        swing = modes[:, e] == SWING
        w = np.where(stance, np.sqrt(s.weight_contact), np.where(swing, np.sqrt(s.weight_swing), 0.0))
        weights.append(np.repeat(w[:, None], 3, axis=1))
        targets.append(refs.positions[:, e])
        rows = [row]
        row += 3
        if consensus:
            assert problem.consensus_mask is not None and problem.consensus_positions is not None
            w = np.where(swing & problem.consensus_mask[:, e], np.sqrt(s.consensus_rho), 0.0)
            weights.append(np.repeat(w[:, None], 3, axis=1))
            targets.append(problem.consensus_positions[:, e])
            rows.append(row)
            row += 3
        orientation_row = -1
        if problem.flat[e]:
            w = np.where(
                stance,
                np.sqrt(s.weight_contact_orientation),
                np.where(swing, np.sqrt(s.weight_swing_orientation), 0.0),
            )
            weights.append(np.repeat(w[:, None], 3, axis=1))
            targets.append(np.zeros((n, 3)))
            orientation_row = row
            row += 3
        effectors.append((e, rows, orientation_row))
    layout = _Layout(
        consensus_positions=problem.consensus_positions,
        consensus_mask=problem.consensus_mask,
        n_eff=row - 3,
        effectors=effectors,
        weights=np.concatenate(weights, axis=1) if weights else np.zeros((n, 0)),
        targets=np.concatenate(targets, axis=1) if targets else np.zeros((n, 0)),
        wpost=np.concatenate(
            [
                np.zeros(3),
                np.full(3, np.sqrt(s.weight_base_orientation)),
                np.full(nv - 6, np.sqrt(s.weight_posture)),
            ]
        ),
        wv=np.concatenate(
            [np.full(6, np.sqrt(s.weight_base_velocity)), np.full(nv - 6, np.sqrt(s.weight_velocity))]
        ),
        scale=np.concatenate([np.full(3, np.sqrt(s.weight_lmom)), np.full(3, np.sqrt(s.weight_amom))])
        / problem.evaluator.mass,
    )
    problem._linearization_layout = layout
    return layout


def linearize(
    problem: KinematicProblem,
    q: np.ndarray,
    knots: np.ndarray | list[int],
    derivatives: bool = True,
    neighbours: bool = True,
    structured: bool = False,
) -> Linearization:
    """Weighted residuals of the knots (>= 1) at the trajectory q (N, nq), see the module docstring.

    Args:
        derivatives: also the Jacobians (else only residuals and costs).
        neighbours: with ``derivatives``, also J1 and J2 (the horizon problem
            needs them; the per-knot IK (17) only J0).
        structured: with ``neighbours``, return the Jacobians as ``StructuredJacobians``
            (J0/J1/J2 None) when the robot's difference Jacobians have that structure.
    """
    model = problem.robot.model
    data = problem.evaluator.data
    s = problem.settings
    knots = np.asarray(knots, dtype=int)
    kcount = knots.shape[0]
    nv = model.nv
    lay = _layout(problem)
    n_eff = lay.n_eff
    frame_ids = problem.evaluator.frame_ids
    ref_rot = problem._reference_rotations
    q_ref = problem.q_ref
    zeros_nv = np.zeros(nv)
    lwa = pin.LOCAL_WORLD_ALIGNED
    # Intervals (t-1, t) needed: those of the knots and of their predecessors (accelerations).
    knot_list = knots.tolist()
    intervals = sorted(set(knot_list) | {t - 1 for t in knot_list if t >= 2})
    index = {t: i for i, t in enumerate(intervals)}
    n_int = len(intervals)
    dq_int = np.empty((n_int, nv))
    D1_int = np.empty((n_int, nv, nv)) if derivatives else None
    D0_int = np.empty((n_int, nv, nv)) if derivatives and neighbours else None
    for i, t in enumerate(intervals):
        qa, qb = q[t - 1], q[t]
        dq_int[i] = pin.difference(model, qa, qb)
        if D1_int is not None:
            D1_int[i] = pin.dDifference(model, qa, qb, pin.ARG1)
        if D0_int is not None:
            D0_int[i] = pin.dDifference(model, qa, qb, pin.ARG0)
    dt_int = problem.dts[np.asarray(intervals) - 1]
    v_int = dq_int / dt_int[:, None]
    # Per-knot pinocchio quantities.
    m_rows = 3 + n_eff + 3 * nv + 6
    r = np.empty((kcount, m_rows))
    J0 = np.zeros((kcount, m_rows, nv)) if derivatives else None
    com = np.empty((kcount, 3))
    A = np.empty((kcount, 6, nv))
    dh = np.empty((kcount, 6, nv)) if derivatives else None
    P = np.zeros((kcount, n_eff))
    Dpost = np.empty((kcount, nv, nv)) if derivatives else None
    weights = lay.weights[knots]
    row_post = 3 + n_eff
    for k, t in enumerate(knot_list):
        qt = q[t]
        if dh is not None:
            out = pin.computeCentroidalDynamicsDerivatives(model, data, qt, v_int[index[t]], zeros_nv)
            dh[k] = out[0]
            A[k] = out[3]
            pin.computeJointJacobians(model, data, qt)
            pin.updateFramePlacements(model, data)
        else:
            A[k] = pin.ccrba(model, data, qt, v_int[index[t]])
            pin.framesForwardKinematics(model, data, qt)
        com[k] = data.com[0]
        for e, rows, orow in lay.effectors:
            placement = data.oMf[frame_ids[e]]
            J = pin.getFrameJacobian(model, data, frame_ids[e], lwa) if J0 is not None else None
            for row in rows:
                P[k, row - 3 : row] = placement.translation
                if J0 is not None and J is not None:
                    J0[k, row : row + 3] = J[:3]
            if orow >= 0 and weights[k, orow - 3] != 0.0:
                R = placement.rotation
                R_err = ref_rot[t, e].T @ R
                P[k, orow - 3 : orow] = pin.log3(R_err)
                if J0 is not None and J is not None:
                    J0[k, orow : orow + 3] = pin.Jlog3(R_err) @ (R.T @ J[3:])
        dpost = pin.difference(model, q_ref, qt)
        r[k, row_post : row_post + nv] = lay.wpost * dpost
        if Dpost is not None:
            Dpost[k] = pin.dDifference(model, q_ref, qt, pin.ARG1)
    # CoM and effector rows.
    w_com = np.sqrt(s.weight_com)
    r[:, :3] = w_com * (com - problem.com_des[knots])
    r[:, 3:row_post] = weights * (P - lay.targets[knots])
    if J0 is not None:
        J0[:, :3] = (w_com / problem.evaluator.mass) * A[:, :3]
        J0[:, 3:row_post] *= weights[:, :, None]
    # Momentum, velocity, acceleration: the rows that also depend on dq_{t-1}, dq_{t-2}.
    row = row_post + nv
    row_v = row + 6
    row_a = row_v + nv
    cur = np.array([index[t] for t in knot_list])
    v_t = v_int[cur]
    dt = dt_int[cur]
    h = np.einsum("kij,kj->ki", A, v_t)
    r[:, row:row_v] = lay.scale * (h - problem.momentum_des[knots])
    r[:, row_v:row_a] = lay.wv * v_t
    wa = np.sqrt(s.weight_acceleration)
    has_prev = knots >= 2
    prev = np.array([index[t - 1] if t >= 2 else 0 for t in knot_list])
    v_prev = np.where(has_prev[:, None], v_int[prev], problem.v0[None, :])
    r[:, row_a:] = (wa / dt)[:, None] * (v_t - v_prev)
    J1 = J2 = None
    cost = np.einsum("ki,ki->k", r, r)
    if J0 is None or D1_int is None or dh is None or Dpost is None:
        return Linearization(knots=knots, residual=r, cost=cost)
    D1 = D1_int[cur] / dt[:, None, None]  # dv_t/d dq_t
    J_mom = lay.scale[None, :, None] * (A @ D1 + dh)
    if (
        structured
        and D0_int is not None
        and _block_diagonal(Dpost, 1.0)
        and _block_diagonal(D1_int, 1.0)
        and _block_diagonal(D0_int, -1.0)
    ):
        J0[:, row:row_v] = J_mom
        dense_rows = np.r_[0:row_post, row:row_v]
        inv_dt = 1.0 / dt
        dtp = np.where(has_prev, dt_int[prev], np.inf)
        inv_dtp = np.where(has_prev, 1.0 / dtp, 0.0)
        B0 = D0_int[cur, :6, :6] * inv_dt[:, None, None]
        m1 = (knots != 1).astype(float)
        st = StructuredJacobians(
            dense_rows=dense_rows,
            Jd=J0[:, dense_rows],
            Jm1=(m1[:, None, None] * lay.scale[None, :, None]) * (A @ (D0_int[cur] * inv_dt[:, None, None])),
            posture=slice(row_post, row_post + nv),
            velocity=slice(row_v, row_a),
            acceleration=slice(row_a, row_a + nv),
            Bp=Dpost[:, :6, :6].copy(),
            B1=D1_int[cur, :6, :6] * inv_dt[:, None, None],
            B0=B0,
            P1=D1_int[prev, :6, :6] * inv_dtp[:, None, None],
            P0=D0_int[prev, :6, :6] * inv_dtp[:, None, None],
            inv_dt=inv_dt,
            inv_dtp=inv_dtp,
            wpost=lay.wpost,
            wv=lay.wv,
            wa=wa * inv_dt,
            m1=m1,
            m2=(has_prev & (knots != 2)).astype(float),
        )
        return Linearization(knots=knots, residual=r, cost=cost, structured=st)
    J0[:, row_post : row_post + nv] = lay.wpost[None, :, None] * Dpost
    J0[:, row:row_v] = J_mom
    J0[:, row_v:row_a] = lay.wv[None, :, None] * D1
    J0[:, row_a:] = (wa / dt)[:, None, None] * D1
    if D0_int is not None:
        D0 = D0_int[cur] / dt[:, None, None]  # dv_t/d dq_{t-1}
        J1 = np.empty((kcount, 6 + 2 * nv, nv))
        J1[:, :6] = lay.scale[None, :, None] * (A @ D0)
        J1[:, 6 : 6 + nv] = lay.wv[None, :, None] * D0
        dtp3 = np.where(has_prev, dt_int[prev], 1.0)[:, None, None]
        P1 = np.where(has_prev[:, None, None], D1_int[prev] / dtp3, 0.0)  # dv_{t-1}/d dq_{t-1}
        P0 = np.where(has_prev[:, None, None], D0_int[prev] / dtp3, 0.0)  # dv_{t-1}/d dq_{t-2}
        J1[:, 6 + nv :] = (wa / dt)[:, None, None] * (D0 - P1)
        J2 = -(wa / dt)[:, None, None] * P0
        # Knot 0 is fixed: no step there.
        J1[knots == 1] = 0.0
        J2[knots == 2] = 0.0
    return Linearization(knots=knots, residual=r, cost=cost, J0=J0, J1=J1, J2=J2)


def linearize_knot(problem: KinematicProblem, q: np.ndarray, t: int) -> tuple[np.ndarray, np.ndarray, float]:
    """(rho_t, d rho_t / d dq_t, cost) of one knot t >= 1: ``linearize(problem, q, [t], neighbours=False)``
    written for a single knot (the inner loop of the per-knot IK (17), where numpy's per-call
    overhead of the batched form dominates)."""
    model = problem.robot.model
    data = problem.evaluator.data
    s = problem.settings
    nv = model.nv
    lay = _layout(problem)
    n_eff = lay.n_eff
    frame_ids = problem.evaluator.frame_ids
    dt = problem.dts[t - 1]
    qt = q[t]
    dq = pin.difference(model, q[t - 1], qt)
    v_t = dq / dt
    D1 = pin.dDifference(model, q[t - 1], qt, pin.ARG1) / dt
    m_rows = 3 + n_eff + 3 * nv + 6
    r = np.empty(m_rows)
    J0 = np.zeros((m_rows, nv))
    dh, _, _, A = pin.computeCentroidalDynamicsDerivatives(model, data, qt, v_t, np.zeros(nv))
    pin.computeJointJacobians(model, data, qt)
    pin.updateFramePlacements(model, data)
    w_com = np.sqrt(s.weight_com)
    r[:3] = w_com * (data.com[0] - problem.com_des[t])
    J0[:3] = (w_com / problem.evaluator.mass) * A[:3]
    weights = lay.weights[t]
    P = np.zeros(n_eff)
    for e, rows, orow in lay.effectors:
        fid = frame_ids[e]
        placement = data.oMf[fid]
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        for row in rows:
            P[row - 3 : row] = placement.translation
            J0[row : row + 3] = J[:3]
        if orow >= 0 and weights[orow - 3] != 0.0:
            R = placement.rotation
            R_err = problem._reference_rotations[t, e].T @ R
            P[orow - 3 : orow] = pin.log3(R_err)
            J0[orow : orow + 3] = pin.Jlog3(R_err) @ (R.T @ J[3:])
    row = 3 + n_eff
    r[3:row] = weights * (P - lay.targets[t])
    J0[3:row] *= weights[:, None]
    r[row : row + nv] = lay.wpost * pin.difference(model, problem.q_ref, qt)
    J0[row : row + nv] = lay.wpost[:, None] * pin.dDifference(model, problem.q_ref, qt, pin.ARG1)
    row += nv
    r[row : row + 6] = lay.scale * (A @ v_t - problem.momentum_des[t])
    J0[row : row + 6] = lay.scale[:, None] * (A @ D1 + dh)
    row += 6
    r[row : row + nv] = lay.wv * v_t
    J0[row : row + nv] = lay.wv[:, None] * D1
    row += nv
    wa = np.sqrt(s.weight_acceleration) / dt
    v_prev = pin.difference(model, q[t - 2], q[t - 1]) / problem.dts[t - 2] if t >= 2 else problem.v0
    r[row:] = wa * (v_t - v_prev)
    J0[row:] = wa * D1
    return r, J0, float(r @ r)


def trajectory_cost(problem: KinematicProblem, q: np.ndarray) -> float:
    """The true (nonlinear) cost of (18a) at the trajectory q (N, nq)."""
    knots = np.arange(1, problem.num_knots)
    return float(np.sum(linearize(problem, q, knots, derivatives=False).cost))
