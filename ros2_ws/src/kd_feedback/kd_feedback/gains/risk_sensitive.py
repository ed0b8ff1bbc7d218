r"""Algorithm 2: risk-sensitive nonlinear control with process and measurement noise.

Repeat until convergence (thesis Sec. 5.4.3):

1. nominal :math:`x^n, u^n` (zero-noise rollout),
2. linearization (36)-(37) and quadratic cost expansion (38)-(39) (``problem.linearize``),
3. forward estimation pass (40)-(41) (``compute_estimator_gains``),
4. backward pass (42)-(43) with regularization :math:`\lambda I` on H
   (``risk_sensitive_backward_pass``), :math:`\lambda` adapted by an outer loop,
5. line search on the feedforward: rollout of
   :math:`u = u^n + \alpha l + L(\hat x - x^n)` (zero noise, so :math:`\hat x = x`), clipped to
   the control bounds.

Acceptance test of the line search. The quantity minimized is the risk-sensitive cost, not
the deterministic cost (23): with :math:`\sigma \ne 0` the two have different minimizers, so
a test on (23) would reject the risk-sensitive steps. The merit of a trajectory is therefore
the risk-sensitive cost of executing it with its own locally optimal feedback L and no
feedforward, evaluated on its own linearization (``BackwardPassResult.merit``); a step is
accepted when the merit decreases. The candidate's linearization and backward pass are the
next iteration's, so the test costs nothing extra once a step is accepted. For sigma = 0 the
merit is the deterministic cost (23), as in iLQR/iLQG: the risk-neutral nominal is then
independent of the noise (certainty equivalence), and candidates cost only a rollout.

Breakdown. If the nominal cannot be evaluated because :math:`I - \sigma M` is not positive
definite (see ``backward_pass``), the risk-sensitive problem has no solution at this sigma;
``RiskSensitiveBreakdown`` is raised with the largest admissible sigma, found by bisection on
the same linearization (``largest_admissible_sigma``). A candidate of the line search that
breaks down is simply rejected.

For sigma = 0 the recursion reduces to iLQR / TV-LQR for any measurement noise (separation
principle: the sum of the blocks of S follows the standard Riccati recursion).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from kd_core.errors import SolverFailed
from kd_feedback.gains.backward_pass import (
    FORMS,
    BackwardPassResult,
    BreakdownDetected,
    NotPositiveDefinite,
    certainty_equivalent_backward_pass,
    risk_sensitive_backward_pass,
)
from kd_feedback.gains.errors import InvalidPlan, RiskSensitiveBreakdown
from kd_feedback.gains.estimator import EstimatorPass, compute_estimator_gains
from kd_feedback.gains.problem import LinearQuadraticModel, OptimalControlProblem

# A rejected line-search candidate: breakdown, indefinite H, or a numerically broken rollout.
_CANDIDATE_FAILURES = (
    BreakdownDetected,
    NotPositiveDefinite,
    np.linalg.LinAlgError,
    FloatingPointError,
    InvalidPlan,
)


@dataclass(frozen=True)
class RiskSensitiveSettings:
    """Settings of ``solve_risk_sensitive``.

    Attributes:
        sigma: risk sensitivity (24); 0 = risk neutral (iLQR / TV-LQR).
        form: ``"first_order"`` (thesis: S + sigma S Sigma S) or ``"exact"`` ((S^-1 - sigma Sigma)^-1).
        max_iterations: outer iterations of Algorithm 2 (0: one backward pass at the initial nominal).
        tolerance: stop when the merit decreases by less than tolerance * (1 + |merit|).
        regularization_init, regularization_min, regularization_max, regularization_factor: the
            lambda loop (lambda below regularization_min is set to 0).
        line_search: step lengths alpha tried in order.
        breakdown_margin: required smallest eigenvalue of I - sigma M.
        time_limit_sec: wall-clock limit of the iterations (the last accepted iterate is returned).
        divergence_limit: a line-search candidate with a state entry above this is rejected.
        warm_start: for sigma != 0, first solve the risk-neutral problem (sigma = 0) and start the
            risk-sensitive iterations from its solution ("start with a stable control law",
            Algorithm 2): far from the optimum the value scale, hence the admissible sigma, can be
            very different, and the iterates of a cold start may cross breakdown regions.
    """

    sigma: float = 0.0
    form: str = "first_order"
    max_iterations: int = 100
    tolerance: float = 1e-7
    regularization_init: float = 0.0
    regularization_min: float = 1e-8
    regularization_max: float = 1e10
    regularization_factor: float = 10.0
    line_search: tuple[float, ...] = (1.0, 0.5, 0.25, 0.1, 0.03, 0.01, 0.003, 0.001)
    breakdown_margin: float = 1e-6
    time_limit_sec: float = 60.0
    warm_start: bool = True
    divergence_limit: float = 1e8

    def validate(self) -> None:
        if self.form not in FORMS:
            raise ValueError(f"form={self.form!r}; valid: {FORMS}")
        if not np.isfinite(self.sigma):
            raise ValueError(f"sigma={self.sigma} must be finite")
        if self.regularization_init < 0.0 or self.regularization_min <= 0.0:
            raise ValueError("regularization_init must be >= 0 and regularization_min > 0")
        if not 0.0 < self.breakdown_margin < 1.0:
            raise ValueError(f"breakdown_margin={self.breakdown_margin} must be in (0, 1)")


@dataclass(frozen=True)
class RiskSensitiveResult:
    """Result of ``solve_risk_sensitive``.

    Attributes (N steps):
        states: (N+1, n) nominal states; controls: (N, m) nominal controls.
        L: (N, m, n) feedback gains on the estimate: u = u^n + L (x_hat - x^n).
        l: (N, m) remaining feedforward step (about zero at convergence).
        K: (N, n, p) estimation gains; Sigma: (N+1, n, n) estimation covariances.
        S: (N+1, 2n, 2n) value Hessians on the extended state.
        cost: deterministic cost (23) of the nominal; merit: its risk-sensitive merit (the cost for
            sigma = 0).
        iterations, converged, status, regularization, solve_time_sec, merit_history.
    """

    states: np.ndarray
    controls: np.ndarray
    L: np.ndarray
    l: np.ndarray
    K: np.ndarray
    Sigma: np.ndarray
    S: np.ndarray
    free: np.ndarray
    cost: float
    merit: float
    iterations: int
    converged: bool
    status: str
    regularization: float
    solve_time_sec: float
    sigma: float
    form: str
    merit_history: tuple[float, ...] = field(default_factory=tuple)


def largest_admissible_sigma(
    model: LinearQuadraticModel,
    estimator: EstimatorPass,
    sigma: float,
    settings: RiskSensitiveSettings,
    regularization: float = 0.0,
    controls: np.ndarray | None = None,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
    relative_tolerance: float = 1e-3,
) -> float:
    """Largest sigma in [0, sigma] (or [sigma, 0] if negative) for which the backward pass on
    ``model`` does not break down, by bisection to ``relative_tolerance``."""
    good, bad = 0.0, float(sigma)
    for _ in range(60):
        if abs(bad - good) <= relative_tolerance * max(abs(good), 1e-300):
            break
        mid = 0.5 * (good + bad)
        try:
            risk_sensitive_backward_pass(
                model, estimator.K, mid, settings.form, regularization, controls, lower, upper,
                settings.breakdown_margin,
            )  # fmt: skip
            good = mid
        except BreakdownDetected:
            bad = mid
        except NotPositiveDefinite:
            bad = mid
    return good


def _evaluate(
    problem: OptimalControlProblem,
    states: np.ndarray,
    controls: np.ndarray,
    settings: RiskSensitiveSettings,
    regularization: float,
) -> tuple[LinearQuadraticModel, EstimatorPass, BackwardPassResult]:
    model = problem.linearize(states, controls)
    estimator = compute_estimator_gains(model)
    backward = risk_sensitive_backward_pass(
        model, estimator.K, settings.sigma, settings.form, regularization, controls,
        problem.control_lower, problem.control_upper, settings.breakdown_margin,
    )  # fmt: skip
    return model, estimator, backward


def _closed_loop_rollout(
    problem: OptimalControlProblem,
    states: np.ndarray,
    controls: np.ndarray,
    bp: BackwardPassResult,
    alpha: float,
) -> tuple[np.ndarray, np.ndarray]:
    new_x = np.zeros_like(states)
    new_u = np.zeros_like(controls)
    new_x[0] = problem.x0
    for k in range(problem.horizon):
        u = controls[k] + alpha * bp.l[k] + bp.L[k] @ (new_x[k] - states[k])
        new_u[k] = problem.clip_controls(u)
        new_x[k + 1] = problem.dynamics(k, new_x[k], new_u[k])
    return new_x, new_u


def _breakdown_error(
    problem: OptimalControlProblem, states: np.ndarray, controls: np.ndarray, settings: RiskSensitiveSettings,
    regularization: float, knot: int,
) -> RiskSensitiveBreakdown:  # fmt: skip
    model = problem.linearize(states, controls)
    estimator = compute_estimator_gains(model)
    sigma_max = largest_admissible_sigma(
        model, estimator, settings.sigma, settings, regularization, controls,
        problem.control_lower, problem.control_upper,
    )  # fmt: skip
    return RiskSensitiveBreakdown(
        f"risk-sensitive breakdown: sigma={settings.sigma:g} makes I - sigma W^T S W indefinite at "
        f"knot {knot} (form={settings.form!r}); the largest admissible value found for this problem is "
        f"sigma_max={sigma_max:.6g} (valid range: sigma < sigma_max; reduce sigma or the noise)",
        sigma=settings.sigma,
        sigma_max=sigma_max,
        knot=knot,
    )


def _regularize_further(settings: RiskSensitiveSettings, lam: float, where: str) -> float:
    """The next lambda after H + lambda I was indefinite ``where``; ``SolverFailed`` past regularization_max."""
    lam = max(settings.regularization_min, lam * settings.regularization_factor)
    if lam > settings.regularization_max:
        raise SolverFailed(
            f"H + lambda I indefinite {where} up to lambda={settings.regularization_max:g}"
        ) from None
    return lam


def solve_risk_sensitive(
    problem: OptimalControlProblem,
    settings: RiskSensitiveSettings | None = None,
    initial_controls: np.ndarray | None = None,
) -> RiskSensitiveResult:
    """Algorithm 2 on ``problem`` (see the module docstring).

    Raises:
        RiskSensitiveBreakdown: sigma too large for the noise and value scale at the nominal.
        InvalidCovariance: a noise covariance of the problem is not symmetric PSD.
        SolverFailed: H + lambda I stays indefinite up to regularization_max at the first nominal.
    """
    settings = settings or RiskSensitiveSettings()
    settings.validate()
    start = time.perf_counter()
    if settings.warm_start and settings.sigma != 0.0 and settings.max_iterations > 0:
        warm = solve_risk_sensitive(
            problem, replace(settings, sigma=0.0, warm_start=False), initial_controls=initial_controls
        )
        initial_controls = warm.controls
    controls = problem.clip_controls(
        np.array(problem.initial_controls() if initial_controls is None else initial_controls, dtype=float)
    )
    if controls.shape != (problem.horizon, problem.control_dim):
        raise ValueError(
            f"initial controls have shape {controls.shape}, expected {(problem.horizon, problem.control_dim)}"
        )
    states = problem.rollout(controls)
    lam = settings.regularization_init
    while True:
        try:
            model, estimator, bp = _evaluate(problem, states, controls, settings, lam)
            break
        except BreakdownDetected as exc:
            raise _breakdown_error(problem, states, controls, settings, lam, exc.knot) from None
        except (np.linalg.LinAlgError, FloatingPointError) as exc:
            raise SolverFailed(f"linearization of the initial nominal failed: {exc}") from exc
        except NotPositiveDefinite as exc:
            lam = _regularize_further(settings, lam, f"at knot {exc.knot}")
    neutral = settings.sigma == 0.0

    def merit_of(x: np.ndarray, u: np.ndarray, backward: BackwardPassResult) -> float:
        return problem.total_cost(x, u) if neutral else backward.merit

    merit = merit_of(states, controls, bp)
    history = [merit]
    converged = False
    status = "max_iterations"
    iterations = 0
    for iteration in range(1, settings.max_iterations + 1):
        iterations = iteration
        if time.perf_counter() - start > settings.time_limit_sec:
            status = "time_limit"
            break
        expected_full = -(bp.dV[0] + bp.dV[1])
        if expected_full < settings.tolerance * (1.0 + abs(merit)):
            converged, status = True, "converged (predicted decrease below tolerance)"
            break
        accepted = None
        for alpha in settings.line_search:
            cand_x, cand_u = _closed_loop_rollout(problem, states, controls, bp, alpha)
            if not (np.all(np.isfinite(cand_x)) and np.all(np.isfinite(cand_u))):
                continue
            if np.max(np.abs(cand_x)) > settings.divergence_limit:
                continue
            if neutral and not problem.total_cost(cand_x, cand_u) < merit:
                continue
            try:
                with np.errstate(all="raise"):
                    cand = _evaluate(problem, cand_x, cand_u, settings, lam)
            except _CANDIDATE_FAILURES:
                continue
            cand_merit = merit_of(cand_x, cand_u, cand[2])
            if cand_merit < merit:
                accepted = (cand_x, cand_u, cand, cand_merit)
                break
        if accepted is None:
            lam = max(settings.regularization_min, lam * settings.regularization_factor)
            if lam > settings.regularization_max:
                status = "no further decrease (line search failed up to the maximal regularization)"
                break
            try:
                model, estimator, bp = _evaluate(problem, states, controls, settings, lam)
            except _CANDIDATE_FAILURES:
                status = "no further decrease (the regularized backward pass broke down)"
                break
            continue
        old_merit = merit
        states, controls, (model, estimator, bp), merit = accepted
        history.append(merit)
        decrease = old_merit - merit
        lam = lam / settings.regularization_factor
        if lam < settings.regularization_min:
            lam = 0.0
        if decrease < settings.tolerance * (1.0 + abs(merit)):
            converged, status = True, "converged (merit decrease below tolerance)"
            break
    # Final gains: those of the local LQ problem at the final nominal, with the smallest
    # regularization that keeps H + lambda I positive definite. The lambda of the line-search loop
    # is a step-size device; after a run of rejected steps it can be huge, and gains computed with
    # it would be (H + lambda I)^-1 G ~ 0, not the feedback law of the problem.
    lam = settings.regularization_init
    while True:
        try:
            model, estimator, bp = _evaluate(problem, states, controls, settings, lam)
            break
        except NotPositiveDefinite:
            lam = _regularize_further(settings, lam, "at the final nominal")
        except BreakdownDetected as exc:
            raise _breakdown_error(problem, states, controls, settings, lam, exc.knot) from None
    return RiskSensitiveResult(
        states=states, controls=controls, L=bp.L, l=bp.l, K=estimator.K, Sigma=estimator.Sigma, S=bp.S,
        free=bp.free, cost=problem.total_cost(states, controls), merit=merit, iterations=iterations,
        converged=converged, status=status, regularization=lam,
        solve_time_sec=time.perf_counter() - start, sigma=settings.sigma, form=settings.form,
        merit_history=tuple(history),
    )  # fmt: skip


def risk_sensitive_gains(
    problem: OptimalControlProblem,
    states: np.ndarray,
    controls: np.ndarray,
    settings: RiskSensitiveSettings | None = None,
) -> RiskSensitiveResult:
    """One pass of Algorithm 2 along a given nominal (no re-optimization of the nominal).

    Used for motion plans: the plan is the nominal, the tracking cost is centered on it (so the
    feedforward l is about zero) and only the time-varying gains are wanted. Linearization,
    estimator forward pass and backward pass as in ``solve_risk_sensitive``; lambda is raised
    from ``regularization_init`` only if H + lambda I is indefinite. For sigma = 0 without control
    bounds the gains do not depend on the estimator (separation principle) and the
    n-dimensional ``certainty_equivalent_backward_pass`` is used (then ``S`` is n x n).

    Raises:
        RiskSensitiveBreakdown: with the largest admissible sigma on this nominal.
        SolverFailed: H + lambda I indefinite up to regularization_max.
    """
    settings = settings or RiskSensitiveSettings()
    settings.validate()
    start = time.perf_counter()
    model = problem.linearize(states, controls)
    lam = settings.regularization_init
    fast = settings.sigma == 0.0 and (problem.control_lower is None or problem.control_upper is None)
    # The sigma = 0 gains do not use the estimator; its gains are still returned (cheap for small
    # n, and they describe the filter the gains assume), except for large states.
    if fast and model.state_dim > 40:
        N, n, p = model.horizon, model.state_dim, model.F.shape[1]
        estimator = EstimatorPass(K=np.zeros((N, n, p)), Sigma=np.zeros((N + 1, n, n)))
    else:
        estimator = compute_estimator_gains(model)
    while True:
        try:
            if fast:
                bp = certainty_equivalent_backward_pass(model, lam)
            else:
                bp = risk_sensitive_backward_pass(
                    model, estimator.K, settings.sigma, settings.form, lam, controls,
                    problem.control_lower, problem.control_upper, settings.breakdown_margin,
                )  # fmt: skip
            break
        except BreakdownDetected as exc:
            raise _breakdown_error(problem, states, controls, settings, lam, exc.knot) from None
        except (FloatingPointError, np.linalg.LinAlgError) as exc:
            raise SolverFailed(f"risk-sensitive gains along the nominal: {exc}") from exc
        except NotPositiveDefinite as exc:
            lam = _regularize_further(settings, lam, f"at knot {exc.knot}")
    return RiskSensitiveResult(
        states=np.asarray(states), controls=np.asarray(controls), L=bp.L, l=bp.l, K=estimator.K,
        Sigma=estimator.Sigma, S=bp.S, free=bp.free, cost=problem.total_cost(states, controls), merit=bp.merit,
        iterations=0, converged=True, status="gains along the given nominal", regularization=lam,
        solve_time_sec=time.perf_counter() - start, sigma=settings.sigma, form=settings.form,
        merit_history=(bp.merit,),
    )  # fmt: skip
