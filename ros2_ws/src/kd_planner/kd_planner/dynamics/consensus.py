r"""Consensus target of the kino-dynamic loop (thesis Fig. 3, cost phi_consensus of (4a)).

The kinematics optimizer hands back, per knot (N + 1 knots matched by index),
the CoM, linear and angular momentum of its whole-body motion (and optionally
the effector positions); the dynamics optimizer adds

    sum_t  w_r ||r_t - r_t^des||^2 + w_l ||l_t - l_t^des||^2 / m^2 + w_k ||k_t - k_t^des||^2 / m^2
         + w_p ||p_e - p_e,t^des||^2   (contact locations, only when they are optimized)

to its cost (normalized units of ``DynamicsWeights``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kd_core.errors import InvalidMotion


@dataclass(frozen=True)
class ConsensusTarget:
    """Desired centroidal trajectory from kinematics.

    Attributes:
        com, lmom, amom: (N + 1, 3) CoM [m], l [kg m/s], k [kg m^2/s] at the knots.
        com_weight, lmom_weight, amom_weight: weights (normalized units).
        effector_positions: (N + 1, E, 3) effector positions [m] in the trajectory's effector
            order, or None; effector_weight: its weight.
    """

    com: np.ndarray
    lmom: np.ndarray
    amom: np.ndarray
    com_weight: float = 1.0e2
    lmom_weight: float = 1.0e1
    amom_weight: float = 1.0e1
    effector_positions: np.ndarray | None = None
    effector_weight: float = 1.0e1

    def validate(self, knots: int, effectors: int) -> None:
        """Raise ``InvalidMotion`` unless the arrays have N + 1 = ``knots`` + 1 rows."""
        for name in ("com", "lmom", "amom"):
            value = np.asarray(getattr(self, name))
            if value.shape != (knots + 1, 3) or not np.all(np.isfinite(value)):
                raise InvalidMotion(
                    f"consensus target: {name} has shape {value.shape}, expected ({knots + 1}, 3) finite"
                )
        if self.effector_positions is not None:
            value = np.asarray(self.effector_positions)
            if value.shape != (knots + 1, effectors, 3) or not np.all(np.isfinite(value)):
                raise InvalidMotion(
                    f"consensus target: effector_positions has shape {value.shape}, "
                    f"expected ({knots + 1}, {effectors}, 3) finite"
                )
        for name in ("com_weight", "lmom_weight", "amom_weight", "effector_weight"):
            w = getattr(self, name)
            if not np.isfinite(w) or w < 0.0:
                raise InvalidMotion(f"consensus target: {name}={w} must be finite and >= 0")
