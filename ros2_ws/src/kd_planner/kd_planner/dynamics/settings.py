r"""Settings of the centroidal dynamics optimizer (problem (4), Sec. 3.2).

Units. The optimizer works in normalized units (thesis Sec. 3.2.0.3, "errors
are normalized to make them comparable"): forces in robot weights
f_hat = f / (m g0), linear and angular momentum per unit mass l_hat = l / m
[m/s] and k_hat = k / m [m^2/s], normal torques per unit mass tau_hat = tau / m,
timesteps relative to the nominal one delta = Delta / dt. Every weight below
multiplies a squared quantity in those units, summed over knots.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

HEURISTICS = ("trust_region", "soft_constraint")
FRICTION_CONES = ("soc", "linear")


@dataclass(frozen=True)
class DynamicsWeights:
    """Weights of the cost (4a) (normalized units, see the module docstring).

    Attributes:
        com_final, lmom_final, amom_final: final CoM / momentum targets (user rewards of (4a)).
        com_via, lmom_via: default weights of via points without their own weight.
        com_track: running pull of the CoM toward the straight line from com0 to the final target
            (0 disables it).
        com_height: the same pull on the z component only (keeps the CoM height during walks).
        lmom, amom: running regularization of l_hat and k_hat.
        force: running regularization of f_hat; force_rate: of f_hat(t) - f_hat(t-1) while in contact.
        cop: regularization of the CoP offset z [m] from the sole centre; torque: of tau_hat.
        time: regularization of (delta - 1), i.e. of timesteps away from the nominal dt.
        contact_location: pull of optimized contact locations toward the file's nominal ones [m].
        relaxation: linear cost on a_bar - lin(p) (the height of the auxiliary variables of (11)
            above their supporting hyperplane), a tie-breaker that drives the convex relaxation
            towards the boundary of (11a) (kept small).
    """

    com_final: float = 1.0e3
    lmom_final: float = 1.0e2
    amom_final: float = 1.0e2
    com_via: float = 1.0e3
    lmom_via: float = 1.0e1
    com_track: float = 0.0
    com_height: float = 0.0
    lmom: float = 1.0e-2
    amom: float = 1.0
    force: float = 1.0e-2
    force_rate: float = 1.0e-1
    cop: float = 1.0e1
    torque: float = 1.0e1
    time: float = 1.0
    contact_location: float = 1.0e1
    relaxation: float = 1.0e-2

    @staticmethod
    def names() -> list[str]:
        return [f.name for f in fields(DynamicsWeights)]


@dataclass(frozen=True)
class ExternalForce:
    """A known external wrench applied at the CoM over [t_start, t_end] (nominal time) [s, N, N m]."""

    t_start: float
    t_end: float
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class DynamicsSettings:
    """How problem (4) is set up and solved.

    Attributes:
        heuristic: "trust_region" (Sec. 3.2.0.2, linear support constraint, sigma ~ c^i) or
            "soft_constraint" (underestimator cost with weight eta per phase).
        time_optimization: timesteps Delta_t are variables in [dt_min, dt_max] (4f).
        contact_optimization: contact locations are variables constrained to their surface (13).
        friction_cone: "soc" (4i) or "linear" (inscribed pyramid, 4 faces).
        cop_box_scale: fraction in (0, 1] of the sole half-size allowed for the CoP (4g).
        max_effector_com_distance: effector name (or "default") -> l_max [m] of (4h).
        max_normal_force: upper bound of the normal force [robot weights] (0 = none).
        weights: cost weights of (4a).
        max_iterations: total sequential convex iterations (both phases).
        phase1_iterations: at most this many iterations of phase 1 (full quadratic approximation).
        tolerance: convergence threshold on the residual e of (12a) (normalized units).
        objective_tolerance: convergence also needs the relative change of the cost (4a) between
            the last two iterations to be at most this.
        time_limit_sec: wall-clock budget of one solve; the best iterate is returned when it runs out.
        trust_region_sigma0, trust_region_decay: sigma_i = sigma0 * decay^i (trust region).
        soft_eta_phase1, soft_eta_phase2: eta of the soft-constraint cost per phase, in [1e4, 1e6].
        time_trust_region: bound on |delta - delta_prev| in phase 2 (first-order time terms),
            shrunk by trust_region_decay each iteration.
        min_improvement: relative residual decrease below which 3 consecutive iterations count as
            insufficient improvement (stop).
        external_forces: known wrenches at the CoM.
    """

    heuristic: str = "trust_region"
    time_optimization: bool = False
    contact_optimization: bool = False
    friction_cone: str = "soc"
    cop_box_scale: float = 0.9
    max_effector_com_distance: dict[str, float] = field(default_factory=dict)
    max_normal_force: float = 0.0
    weights: DynamicsWeights = field(default_factory=DynamicsWeights)
    max_iterations: int = 30
    phase1_iterations: int = 10
    tolerance: float = 1.0e-4
    objective_tolerance: float = 1.0e-2
    time_limit_sec: float = 60.0
    trust_region_sigma0: float = 0.01
    trust_region_decay: float = 0.3
    soft_eta_phase1: float = 1.0e4
    soft_eta_phase2: float = 1.0e5
    time_trust_region: float = 0.3
    min_improvement: float = 1.0e-3
    external_forces: tuple[ExternalForce, ...] = ()

    def distance_limit(self, effector: str) -> float | None:
        """l_max of (4h) for ``effector`` [m], or None when unconstrained."""
        if effector in self.max_effector_com_distance:
            return float(self.max_effector_com_distance[effector])
        if "default" in self.max_effector_com_distance:
            return float(self.max_effector_com_distance["default"])
        return None
