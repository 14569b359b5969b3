"""Shared-control blending of the operator's and the autonomous planner's commands, per arm.

    u_i = α_i · u_robot,i + (1 − α_i) · u_human,i,      α_i ∈ [0, ALPHA_MAX_SHARED]

The shared-control conditions bound each arm's authority to 0.9 (the human always keeps a share); an
α outside is clipped and reported, a NaN raises. Full autonomy (α = 1) is a separate, named mode,
``full_autonomy``: the reference of the autonomy layer, not a shared-control condition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ALPHA_MAX_SHARED = 0.9


@dataclass(frozen=True)
class Blend:
    """One blended command: ``command`` (2, 4) mm/s, the ``alpha`` (2,) applied, which were clipped."""

    command: np.ndarray
    alpha: np.ndarray
    alpha_clipped: np.ndarray


def _commands(u, name: str) -> np.ndarray:
    u = np.asarray(u, dtype=float)
    if u.shape != (2, 4):
        raise ValueError(f"{name} must have shape (2, 4) (arm × X, Y, Z, D in mm/s), got {u.shape}")
    if not np.all(np.isfinite(u)):
        raise ValueError(f"{name} has non-finite values: {u.tolist()}")
    return u


def blend(u_robot, u_human, alpha, alpha_max: float = ALPHA_MAX_SHARED) -> Blend:
    """Blend per arm (left, right) with authorities ``alpha`` (2,) bounded to [0, alpha_max]."""
    u_robot, u_human = _commands(u_robot, "u_robot"), _commands(u_human, "u_human")
    a = np.asarray(alpha, dtype=float).reshape(-1)
    if a.shape != (2,):
        raise ValueError(f"alpha must hold two values (left, right), got shape {np.shape(alpha)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"alpha must be finite, got {a.tolist()}")
    if not 0.0 <= alpha_max <= 1.0:
        raise ValueError(f"alpha_max must be in [0, 1], got {alpha_max}")
    clipped = (a < 0.0) | (a > alpha_max)
    a = np.clip(a, 0.0, alpha_max)
    command = a[:, None] * u_robot + (1.0 - a[:, None]) * u_human
    return Blend(command=command, alpha=a, alpha_clipped=clipped)


def full_autonomy(u_robot) -> Blend:
    """The autonomous reference mode: the planner's command alone (α = 1 on both arms)."""
    u_robot = _commands(u_robot, "u_robot")
    return Blend(command=u_robot.copy(), alpha=np.ones(2), alpha_clipped=np.zeros(2, dtype=bool))
