"""Wrappers for learning code on top of the envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class NormalizedAlpha(gym.ActionWrapper):
    """Actions in [−1, 1] mapped linearly onto the wrapped env's action box (for
    ``SharedControl-v1``: α in [0, 0.9], so −1 → 0, 0 → 0.45, 1 → 0.9); what stable-baselines3
    recommends for its policies. Actions outside [−1, 1] map outside the box and are clipped (and
    flagged) by the env; a non-finite action raises ``ValueError``."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        box = env.action_space
        if not isinstance(box, spaces.Box) or not (
            np.all(np.isfinite(box.low)) and np.all(np.isfinite(box.high))
        ):
            raise TypeError(
                f"NormalizedAlpha needs an env with a finite Box action space, got {box}"
            )
        self._low = box.low.astype(np.float64)
        self._span = (box.high - box.low).astype(np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=box.shape, dtype=np.float32)

    def action(self, action):
        a = np.asarray(action, dtype=float)
        if a.shape != self.action_space.shape or not np.all(np.isfinite(a)):
            raise ValueError(
                f"action must be {self.action_space.shape[0]} finite numbers in [-1, 1], got {action!r}"
            )
        return self._low + (a + 1.0) * 0.5 * self._span

    def reverse_action(self, action):
        return 2.0 * (np.asarray(action, dtype=float) - self._low) / self._span - 1.0


class BinaryAlpha(gym.ActionWrapper):
    """A binary authority switch per arm: ``MultiBinary(2)`` actions b ∈ {0, 1}², mapped to
    α_i = b_i · ``alpha_high`` (0: the operator alone on that arm; 1: the blend's bound 0.9 by
    default). For learning a Mao-style switch (``bicast_sim.authority.learned.MaoSwitch``) with
    policies that take a discrete action; anything but two values in {0, 1} raises ``ValueError``."""

    def __init__(self, env: gym.Env, alpha_high: float = 0.9):
        super().__init__(env)
        box = env.action_space
        if not isinstance(box, spaces.Box) or box.shape != (2,):
            raise TypeError(f"BinaryAlpha needs an env with a (2,) Box action space, got {box}")
        if not (
            np.isfinite(alpha_high)
            and np.all(box.low <= alpha_high)
            and np.all(alpha_high <= box.high)
        ):
            raise ValueError(
                f"BinaryAlpha alpha_high must lie in the env's action box, got {alpha_high!r}"
            )
        self.alpha_high = float(alpha_high)
        self.action_space = spaces.MultiBinary(2)

    def action(self, action):
        b = np.asarray(action)
        if b.shape != (2,) or not np.all((b == 0) | (b == 1)):
            raise ValueError(f"action must be two switches in {{0, 1}}, got {action!r}")
        return b.astype(float) * self.alpha_high
