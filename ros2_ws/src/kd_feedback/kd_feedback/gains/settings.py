r"""Settings of the robot gain designer (``compute_gains``): weights, noise, risk sensitivity.

All weights and noise levels are given relative to characteristic scales so one set of
defaults serves a 2.5 kg quadruped and a 90 kg humanoid (m: robot mass, g = 9.81 m/s^2):

- centroidal state h = (r, l, k): scales :math:`r_0` [m], :math:`l_0 = m v_0` [kg m/s],
  :math:`k_0 = m v_0 \ell_0` [kg m^2/s]; :math:`Q = \mathrm{diag}(w_r/r_0^2, w_l/l_0^2, w_k/k_0^2)`,
- wrenches: :math:`R = \mathrm{diag}(w_f/(m g)^2 I_3, w_\tau/(m g \ell_0)^2 I_3)` per effector,
- noise: :math:`\Omega = \omega\,\mathrm{diag}(r_0^2, l_0^2, k_0^2)` per second (C = √Δt I),
  :math:`\Gamma = \gamma\,\mathrm{diag}(r_0^2, l_0^2, k_0^2)` per knot,
  :math:`\Sigma_0 = \varsigma_0\,\mathrm{diag}(r_0^2, l_0^2, k_0^2)`,
- whole body: joint and base scales :math:`q_0` [rad or m], :math:`\dot q_0` [rad/s or m/s],
  torque scale :math:`\tau_{max}` of each joint, the base torque slack weighted
  ``slack_weight`` times more than a joint torque (heavily penalized, Sec. 5.5.2).

Default sigma = 0 (TV-LQR, certainty equivalent): the admissible risk sensitivity depends on the
value scale of each plan, and a service must not fail on its defaults. With sigma > 0 the gains
depend on the noise (stiffer under process noise); a sigma beyond the plan's limit raises
``RiskSensitiveBreakdown`` naming the largest admissible value. Measured with the default noise
levels: sigma = 1e-3 works for both problems on the shipped Solo12 jump and for the centroidal
problem of the Talos stairs, whose whole-body problem admits sigma < 1.5e-4 (set ``wb_sigma``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kd_core.validation import check_sign
from kd_feedback.gains.backward_pass import FORMS
from kd_feedback.gains.errors import InvalidCovariance


@dataclass(frozen=True)
class GainSettings:
    """Settings of ``compute_gains`` (see the module docstring for the scaling).

    Attributes:
        sigma: risk sensitivity sigma of (24) (0: TV-LQR, certainty equivalent).
        form: ``"first_order"`` (thesis) or ``"exact"`` noise adjustment.
        regularization: lambda added to H (0 = none; the plan is the nominal, no iterations).
        breakdown_margin: required smallest eigenvalue of I - sigma W^T S W.
        time_limit_sec: wall-clock budget; exceeded -> ``SolverFailed``.

        com_scale_m, velocity_scale_mps, lever_arm_m: r_0, v_0, l_0 of the centroidal scales.
        com_weight, lmom_weight, amom_weight: w_r, w_l, w_k; final_weight: Q_N = final_weight * Q.
        force_weight, torque_weight: w_f, w_tau.
        process_noise, measurement_noise, initial_covariance: omega, gamma, varsigma_0 (centroidal).

        whole_body: compute K_q (False: K_q is not returned).
        wb_sigma: risk sensitivity of the whole-body problem (None: ``sigma``).
        wb_max_step_sec: largest step of the grid the whole-body gains are computed on (``resample``).
        joint_position_scale, joint_velocity_scale: q_0 [rad], qdot_0 [rad/s] of the joints;
        base_position_scale, base_velocity_scale: the same for the floating base [m, rad; m/s, rad/s].
        joint_weight, base_weight: weights of the joint and base state errors.
        wb_momentum_weight: weight of the centroidal momentum and CoM errors in the whole-body cost
            (phi_track^kin of Fig. 32), scaled like the centroidal state.
        wb_torque_weight: joint torques, R = wb_torque_weight / tau_max^2.
        slack_weight: base torque slack, R = slack_weight * wb_torque_weight / (m g)^2.
        wb_force_weight: contact wrenches in the whole-body problem.
        noise_joints: joint-name substrings that receive the whole-body noise (empty: all joints),
            e.g. ("leg",) for the legs of Talos (Sec. 5.6.3.2), ("HFE", "KFE") for Solo12.
        wb_process_noise, wb_measurement_noise, wb_initial_covariance: omega, gamma, varsigma_0 of
            the selected joints, relative to (q_0^2, qdot_0^2).
        wb_other_noise: the same relative level on every other coordinate (base and other joints).
    """

    sigma: float = 0.0
    form: str = "first_order"
    regularization: float = 0.0
    breakdown_margin: float = 1e-6
    time_limit_sec: float = 30.0

    com_scale_m: float = 0.01
    velocity_scale_mps: float = 0.05
    lever_arm_m: float = 0.1
    com_weight: float = 1.0
    lmom_weight: float = 0.3
    amom_weight: float = 0.3
    final_weight: float = 10.0
    force_weight: float = 0.05
    torque_weight: float = 0.05
    process_noise: float = 1.0
    measurement_noise: float = 0.1
    initial_covariance: float = 1.0

    whole_body: bool = True
    wb_sigma: float | None = None
    wb_max_step_sec: float = 0.025
    joint_position_scale: float = 0.02
    joint_velocity_scale: float = 0.5
    base_position_scale: float = 0.01
    base_velocity_scale: float = 0.1
    joint_weight: float = 1.0
    base_weight: float = 1.0
    wb_momentum_weight: float = 0.1
    wb_torque_weight: float = 0.1
    slack_weight: float = 1e6
    wb_force_weight: float = 0.01
    noise_joints: tuple[str, ...] = ()
    wb_process_noise: float = 1.0
    wb_measurement_noise: float = 0.1
    wb_initial_covariance: float = 1.0
    wb_other_noise: float = 0.01

    def validate(self) -> None:
        """Raise ``ValueError`` (bad option) or ``InvalidCovariance`` (bad noise level) naming the field."""
        if self.form not in FORMS:
            raise ValueError(f"GainSettings.form={self.form!r}; valid: {FORMS}")
        if not np.isfinite(self.sigma):
            raise ValueError(f"GainSettings.sigma={self.sigma} must be finite")
        if self.wb_sigma is not None and not np.isfinite(self.wb_sigma):
            raise ValueError(f"GainSettings.wb_sigma={self.wb_sigma} must be finite or None")
        if not 0.0 < self.breakdown_margin < 1.0:
            raise ValueError(f"GainSettings.breakdown_margin={self.breakdown_margin} must be in (0, 1)")
        positive = ("com_scale_m", "velocity_scale_mps", "lever_arm_m", "joint_position_scale",
                    "joint_velocity_scale", "base_position_scale", "base_velocity_scale", "time_limit_sec", "wb_max_step_sec",
                    "force_weight", "torque_weight", "wb_torque_weight", "slack_weight", "wb_force_weight")  # fmt: skip
        for name in positive:
            check_sign(f"GainSettings.{name}", getattr(self, name), strict=True, error=ValueError)
        nonnegative = ("regularization", "com_weight", "lmom_weight", "amom_weight", "final_weight",
                       "joint_weight", "base_weight", "wb_momentum_weight")  # fmt: skip
        for name in nonnegative:
            check_sign(f"GainSettings.{name}", getattr(self, name), error=ValueError)
        noises = ("process_noise", "measurement_noise", "initial_covariance", "wb_process_noise",
                  "wb_measurement_noise", "wb_initial_covariance", "wb_other_noise")  # fmt: skip
        for name in noises:
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise InvalidCovariance(
                    f"GainSettings.{name}={value} is a variance level and must be finite and >= 0"
                )
