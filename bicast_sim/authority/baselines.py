"""Related-work authority schemes as study conditions: ``zhong``, ``li`` and ``raphalen``.

The Bi-CAST paper's related work (its Table I and §II) names the schemes a context-aware method
must beat. Three are rules that can be written against the study's policy interface: they see
only the ``AuthorityContext`` (the perceived safety stream [IoU, d_min], the FSR features
[F, ΔF, σ] per hand, the perceived pose, the goal distance, the time), never the twin's truth
when the study runs with a perception model, and return (α_L, α_R), which the shared-control
blend clips to [0, 0.9]. None of the papers publishes values for this platform; every number here
is a free parameter unless its docstring says otherwise, and what had to be assumed is written
down per class (and in ``docs/baselines.md``).

| condition | after | α from |
|---|---|---|
| ``zhong`` | Zhong et al. 2026, IEEE T-Cyb, "Adaptive shared cascade navigation control of magnetic microrobots in unstructured dynamic environments" | a sigmoid of the wall distance d_min (collision risk) |
| ``li`` | Li et al. 2024, IEEE RA-L 9(6):5615, "Reconciling conflicting intents: bidirectional trust-based variable autonomy for mobile robots" | two Kalman-filtered trusts (robot in operator, operator in robot) through a receding-horizon QP |
| ``raphalen`` | Raphalen et al. 2025, IROS, "Haptic shared control of a pair of microrobots for telemanipulation using constrained optimization" | a control-barrier-function condition on d_min: α raised when it would be violated |

Mao & Zhang 2025 (ICRA, DRL-based binary switching) needs a policy learned on this platform: it is
the ``mao`` condition of ``bicast_sim.authority.learned``, beside the continuous ``ppo``.
"""

from __future__ import annotations

import math

import numpy as np

from bicast_sim.authority.context import AuthorityContext

ALPHA_MAX = 0.9  # the shared-control bound (control.blending.ALPHA_MAX_SHARED)


def _check(name: str, value, low: float = 0.0, high: float = math.inf, open_low=False) -> float:
    """A finite number in [low, high] (``open_low``: above low), else one ValueError naming it."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok:
        ok = (value > low if open_low else value >= low) and value <= high
    if not ok:
        bound = f"{'(' if open_low else '['}{low:g}, {high:g}]"
        raise ValueError(f"{name} must be a finite number in {bound}, got {value!r}")
    return float(value)


def _alpha_range(cls: str, alpha_min, alpha_max) -> tuple[float, float]:
    lo = _check(f"{cls} alpha_min", alpha_min, 0.0, ALPHA_MAX)
    hi = _check(f"{cls} alpha_max", alpha_max, 0.0, ALPHA_MAX)
    if lo > hi:
        raise ValueError(f"{cls} needs alpha_min ≤ alpha_max, got {lo:g} > {hi:g}")
    return lo, hi


def _wall_distance(context: AuthorityContext) -> float:
    """The perceived wall distance d_min (mm) of the context's safety stream (NaN if unknown,
    +inf with no wall in sight)."""
    return float(context.safety[1])


class ZhongRiskSigmoid:
    """Risk-sigmoid allocation after Zhong et al. 2026 (IEEE T-Cyb): the autonomy's share rises
    smoothly with the collision risk, here the proximity of the robot to the wall.

    α_L = α_R = α_min + (α_max − α_min) / (1 + exp((d − d₀) / s)), d = d_min of the context (mm).

    So α = (α_min + α_max) / 2 at d = d₀, → α_max against the wall, → α_min in free space.

    Parameters (all free: the paper's outer loop modulates authority by real-time collision risk
    with a sigmoid, whose constants belong to its platform):
    - ``midpoint_mm`` d₀ = 0.3 mm: between the clearance of a centred robot here (0.4-0.7 mm) and
      that at a side-wall contact (≲ 0.25 mm).
    - ``width_mm`` s = 0.05 mm: α goes from 12 % to 88 % of its range over d₀ ± 0.1 mm.
    - ``alpha_min`` = 0.2, ``alpha_max`` = 0.9 (the blend's bound).

    Assumed: the risk is the distance alone (the paper's risk also weighs the approach to moving
    obstacles; the phantom's walls do not move); both arms get the same α (d_min is the robot's);
    an unknown d_min (NaN) keeps the last α (α_min at the start).
    """

    name = "zhong"
    uses_occlusion = False

    def __init__(
        self,
        midpoint_mm: float = 0.3,
        width_mm: float = 0.05,
        alpha_min: float = 0.2,
        alpha_max: float = ALPHA_MAX,
    ):
        self.midpoint_mm = _check("ZhongRiskSigmoid midpoint_mm", midpoint_mm, -10.0, 10.0)
        self.width_mm = _check("ZhongRiskSigmoid width_mm", width_mm, 0.0, 10.0, open_low=True)
        self.alpha_min, self.alpha_max = _alpha_range("ZhongRiskSigmoid", alpha_min, alpha_max)
        self.reset()

    def reset(self) -> None:
        self._alpha = self.alpha_min

    def alpha_at(self, d_mm: float) -> float:
        """α at wall distance ``d_mm`` (mm)."""
        z = (d_mm - self.midpoint_mm) / self.width_mm
        risk = 0.5 * (1.0 - math.tanh(0.5 * z))  # 1 / (1 + e^z), without overflow
        return self.alpha_min + (self.alpha_max - self.alpha_min) * risk

    def act(self, context: AuthorityContext) -> np.ndarray:
        d = _wall_distance(context)
        if not math.isnan(d):
            self._alpha = self.alpha_at(d)
        return np.full(2, self._alpha)


class LiBidirectionalTrust:
    """Trust-based allocation after Li et al. 2024 (IEEE RA-L 9(6):5615), simplified.

    Li et al. build a state-space model of *bidirectional* computational trust from several trust
    factors with Kalman filtering, and set the degree of automation by a variable-weight receding
    horizon optimisation. Here, per control step:

    1. Two scalar trusts in [0, 1], each a Kalman filter of a random walk (process variance
       ``process_var``, measurement variance ``measurement_var``) on one measured factor:
       - the robot's trust in the operator, T_rh (one for both arms), measured by how clear of the
         wall the robot is kept: z_rh = clip((d_min − d_unsafe) / (d_safe − d_unsafe), 0, 1);
       - the operator's trust in the robot, T_hr,i per arm, measured by the hand not squeezing to
         override: z_hr,i = 1 − clip((F_i − F_rest,i) / F_span, 0, 1), with F_i the hand's FSR force
         and F_rest,i the lowest force of that hand so far in the episode (its resting grip).
    2. The allocation the trusts ask for: α*_i = α_min + (α_max − α_min) · (T_hr,i + 1 − T_rh) / 2
       (more autonomy when the operator trusts the robot and the robot distrusts the operator).
    3. Receding horizon: the α sequence a_1 … a_N minimising
       Σ_j w_i (a_j − α*_i)² + λ (a_j − a_{j−1})², a_0 the last α, with the tracking weight
       varying with the trusts' confidence, w_i = 1 / (1 + P_hr,i + P_rh) (P the filters' variances,
       so uncertain trusts move α less); the first element is applied and the problem solved again
       next step (a linear system of size N).

    Parameters (free unless noted): ``d_unsafe_mm`` 0.15, ``d_safe_mm`` 0.6 (a centred robot's
    clearance here), ``force_span_N`` 2.0 (an override squeeze over the resting grip, ~1.5-4.5 N
    for the default population), ``process_var`` 0.01 and ``measurement_var`` 0.1 per step (trust
    time scale of ~0.1-0.3 s at 30 Hz), ``horizon`` N = 10 steps (0.33 s), ``rate_weight``
    λ = 5, ``alpha_min`` 0.1, ``alpha_max`` 0.9, initial trusts 0.5 with variance 1.

    Assumed (the paper's trust factors, model and weights are those of a mobile robot): the two
    factors above stand for its several; the random-walk model predicts the trusts constant over
    the horizon; the operator's trust is read from its grip alone (the FSR is this platform's
    intent channel), the robot's from the wall clearance alone; a NaN d_min skips that update.
    """

    name = "li"
    uses_occlusion = False

    def __init__(
        self,
        d_unsafe_mm: float = 0.15,
        d_safe_mm: float = 0.6,
        force_span_N: float = 2.0,
        process_var: float = 0.01,
        measurement_var: float = 0.1,
        horizon: int = 10,
        rate_weight: float = 5.0,
        alpha_min: float = 0.1,
        alpha_max: float = ALPHA_MAX,
    ):
        cls = "LiBidirectionalTrust"
        self.d_unsafe_mm = _check(f"{cls} d_unsafe_mm", d_unsafe_mm, -10.0, 10.0)
        self.d_safe_mm = _check(f"{cls} d_safe_mm", d_safe_mm, -10.0, 10.0)
        if self.d_safe_mm <= self.d_unsafe_mm:
            raise ValueError(
                f"{cls} needs d_safe_mm > d_unsafe_mm, got {d_safe_mm} ≤ {d_unsafe_mm}"
            )
        self.force_span_N = _check(f"{cls} force_span_N", force_span_N, 0.0, 100.0, open_low=True)
        self.process_var = _check(f"{cls} process_var", process_var, 0.0, 10.0, open_low=True)
        self.measurement_var = _check(
            f"{cls} measurement_var", measurement_var, 0.0, 10.0, open_low=True
        )
        if isinstance(horizon, bool) or not isinstance(horizon, int) or not 1 <= horizon <= 1000:
            raise ValueError(f"{cls} horizon must be an integer in [1, 1000], got {horizon!r}")
        self.horizon = horizon
        self.rate_weight = _check(f"{cls} rate_weight", rate_weight, 0.0, 1e6)
        self.alpha_min, self.alpha_max = _alpha_range(cls, alpha_min, alpha_max)
        self.reset()

    def reset(self) -> None:
        self.trust_rh, self.var_rh = 0.5, 1.0  # robot's trust in the operator, its variance
        self.trust_hr, self.var_hr = np.full(2, 0.5), np.ones(2)  # operator's in the robot, per arm
        self._rest_N = np.full(2, np.inf)
        self._alpha: np.ndarray | None = None

    def _kalman(self, trust, var, z):
        var = var + self.process_var
        gain = var / (var + self.measurement_var)
        return np.clip(trust + gain * (z - trust), 0.0, 1.0), (1.0 - gain) * var

    def target(self) -> np.ndarray:
        """α*_i from the current trusts."""
        share = 0.5 * (self.trust_hr + 1.0 - self.trust_rh)
        return self.alpha_min + (self.alpha_max - self.alpha_min) * share

    def first_move(self, previous: float, target: float, weight: float) -> float:
        """a_1 of the receding-horizon problem (class docstring, step 3)."""
        n, lam = self.horizon, self.rate_weight
        # Normal equations of Σ w (a_j − a*)² + λ (a_j − a_{j−1})², j = 1 … N: tridiagonal.
        m = np.diag(np.full(n, weight + 2.0 * lam))
        m[-1, -1] = weight + lam
        idx = np.arange(n - 1)
        m[idx, idx + 1] = m[idx + 1, idx] = -lam
        rhs = np.full(n, weight * target)
        rhs[0] += lam * previous
        return float(np.linalg.solve(m, rhs)[0])

    def act(self, context: AuthorityContext) -> np.ndarray:
        d = _wall_distance(context)
        if not math.isnan(d):
            z_rh = min(1.0, max(0.0, (d - self.d_unsafe_mm) / (self.d_safe_mm - self.d_unsafe_mm)))
            self.trust_rh, self.var_rh = self._kalman(self.trust_rh, self.var_rh, z_rh)
        force = np.asarray(context.intent_features, dtype=float)[:, 0]
        self._rest_N = np.minimum(self._rest_N, force)
        z_hr = 1.0 - np.clip((force - self._rest_N) / self.force_span_N, 0.0, 1.0)
        self.trust_hr, self.var_hr = self._kalman(self.trust_hr, self.var_hr, z_hr)
        target = self.target()
        if self._alpha is None:
            self._alpha = target.copy()
        else:
            weight = 1.0 / (1.0 + self.var_hr + self.var_rh)
            self._alpha = np.array(
                [
                    self.first_move(a, t, w)
                    for a, t, w in zip(self._alpha, target, weight, strict=True)
                ]
            )
        self._alpha = np.clip(self._alpha, self.alpha_min, self.alpha_max)
        return self._alpha.copy()


class RaphalenBarrier:
    """Control-barrier-function safety after Raphalen et al. 2025 (IROS): the operator drives
    (with the platform's haptic cues), and authority goes to the planner only when a barrier on the
    wall distance would be violated.

    Barrier h = d_min − d_safe (mm), safe set h ≥ 0. The CBF condition is ḣ + γ·h ≥ 0 (the
    clearance may shrink at most at rate γ·h as the robot nears the boundary). With ψ = ḣ + γ·h,
    ḣ the rate of the perceived d_min (backward difference over the context's time, low-passed
    with time constant τ):

        α = α_nominal                                         if ψ ≥ 0
        α = α_nominal + (α_max − α_nominal) · min(1, −ψ / ψ_scale)   if ψ < 0

    both arms alike; ``last_psi`` holds the step's ψ (mm/s).

    Parameters (free): ``d_safe_mm`` 0.3 (above the largest clearance at which side-wall contacts
    were seen here, ~0.25 mm, so that the barrier acts before a contact),
    ``gamma_per_s`` γ = 5 s⁻¹, ``psi_scale_mm_s`` 0.5 mm/s (the violation at which the planner has
    the full α_max), ``rate_time_constant_s`` τ = 0.1 s (0: no low-pass), ``alpha_nominal`` 0
    (the operator alone while safe), ``alpha_max`` 0.9.

    Assumed: Raphalen et al. solve a constrained optimisation (a QP with CBF constraints) on the
    microrobots' commanded motion. The study's interface sets α only and cannot reshape the
    operator's command, so the filter acts by blending towards the planner, whose command keeps
    clearance; the minimal intervention is kept (α leaves its nominal value exactly when the
    barrier condition fails, in proportion to the violation). ḣ is measured, not predicted from a
    model of the command; an unknown d_min (NaN) keeps the last α.
    """

    name = "raphalen"
    uses_occlusion = False

    def __init__(
        self,
        d_safe_mm: float = 0.3,
        gamma_per_s: float = 5.0,
        psi_scale_mm_s: float = 0.5,
        rate_time_constant_s: float = 0.1,
        alpha_nominal: float = 0.0,
        alpha_max: float = ALPHA_MAX,
    ):
        cls = "RaphalenBarrier"
        self.d_safe_mm = _check(f"{cls} d_safe_mm", d_safe_mm, -10.0, 10.0)
        self.gamma_per_s = _check(f"{cls} gamma_per_s", gamma_per_s, 0.0, 1e3, open_low=True)
        self.psi_scale_mm_s = _check(
            f"{cls} psi_scale_mm_s", psi_scale_mm_s, 0.0, 1e3, open_low=True
        )
        self.rate_time_constant_s = _check(
            f"{cls} rate_time_constant_s", rate_time_constant_s, 0.0, 10.0
        )
        self.alpha_nominal, self.alpha_max = _alpha_range(cls, alpha_nominal, alpha_max)
        self.reset()

    def reset(self) -> None:
        self._last: tuple[float, float] | None = None  # (time s, d mm)
        self.rate_mm_s = 0.0
        self.last_psi = math.inf
        self._alpha = self.alpha_nominal

    def alpha_for(self, psi: float) -> float:
        """α for the barrier value ψ = ḣ + γ·h (mm/s)."""
        if psi >= 0.0:
            return self.alpha_nominal
        return self.alpha_nominal + (self.alpha_max - self.alpha_nominal) * min(
            1.0, -psi / self.psi_scale_mm_s
        )

    def act(self, context: AuthorityContext) -> np.ndarray:
        d, t = _wall_distance(context), float(context.time_s)
        if math.isnan(d):
            return np.full(2, self._alpha)
        if math.isinf(d):  # no wall in sight: safe (h = ±inf), nothing to differentiate
            self.last_psi = d
            self._alpha = self.alpha_for(d)
            return np.full(2, self._alpha)
        if self._last is not None and t > self._last[0]:
            raw = (d - self._last[1]) / (t - self._last[0])
            if self.rate_time_constant_s > 0:
                k = 1.0 - math.exp(-(t - self._last[0]) / self.rate_time_constant_s)
                self.rate_mm_s += k * (raw - self.rate_mm_s)
            else:
                self.rate_mm_s = raw
        self._last = (t, d)
        h = d - self.d_safe_mm
        self.last_psi = self.rate_mm_s + self.gamma_per_s * h
        self._alpha = self.alpha_for(self.last_psi)
        return np.full(2, self._alpha)
