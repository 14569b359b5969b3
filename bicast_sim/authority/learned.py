"""Learned authority baselines as study conditions: ``ppo`` and ``mao``.

Both are stable-baselines3 PPO policies trained on ``BiCAST/SharedControl-v1`` (the study's metrics
as reward, ``env.shared_rewards``) over tasks A, B, C and a population of synthetic operators
(``benchmarks/tools/train_rl.py``; how each was trained, its seeds and curves are in
``policies/PPO_MODEL_CARD.md``). They see what the env's observation holds, built from the trial's
``AuthorityContext`` by ``authority.observation.shared_control_observation`` (the same function
the env uses), plus the goal of the trial's task, and act deterministically (the mean of the
Gaussian, the mode of the switch).

| condition | file | action | α |
|---|---|---|---|
| ``ppo`` | ``policies/ppo_shared_control.zip`` | a ∈ [−1, 1]² (``env.wrappers.NormalizedAlpha``) | α = 0.45 · (a + 1) ∈ [0, 0.9], continuous, per arm |
| ``mao`` | ``policies/mao_switch.zip`` | b ∈ {0, 1}² (``env.wrappers.BinaryAlpha``) | α = 0.9 · b: each arm switched between the operator and the blend's bound |

``mao`` after Mao & Zhang 2025 (ICRA, pp. 9088-9094), "Deep reinforcement learning-based
semi-autonomous control for magnetic micro-robot navigation with immersive manipulation", which
the Bi-CAST paper cites as a DRL-based *binary switching* framework that reduces task time but
switches abruptly. Assumed here (their paper was not available to this project; only the Bi-CAST
paper's description of it): the switch is a PPO policy on a binary action per arm, trained with
this project's reward and inputs (not theirs), and "autonomous" is the shared-control bound
α = 0.9, not 1 (the study's blend clips α to [0, 0.9]).

stable-baselines3 is the ``rl`` extra: without it, loading raises ``MissingExtraError`` naming
it; a missing model file raises ``FileNotFoundError``, one that stable-baselines3 cannot read or
whose spaces are not the env's ``ValueError``, each naming the file. ``threads`` (default 1) goes
to ``torch.set_num_threads``, as for the ``bicast`` condition (``None`` leaves torch's setting).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bicast_sim.authority.context import AuthorityContext
from bicast_sim.authority.observation import OBSERVATION_KEYS, shared_control_observation
from bicast_sim.errors import missing_extra
from bicast_sim.resources import data_path

ALPHA_MAX = 0.9  # the shared-control bound (control.blending.ALPHA_MAX_SHARED), SharedControl's box
PPO_FILE = "ppo_shared_control.zip"
MAO_FILE = "mao_switch.zip"


def load_sb3_model(path: str | Path):
    """A stable-baselines3 PPO model from ``path`` (a ``.zip`` saved by ``model.save``), on CPU."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"learned authority model {path} not found")
    try:
        from stable_baselines3 import PPO
    except ImportError as exc:
        missing = missing_extra(exc)
        if missing is not None:
            raise missing from None
        raise
    try:
        return PPO.load(path, device="cpu")
    except Exception as exc:  # zipfile, pickle, torch: whatever a bad file raises
        raise ValueError(
            f"learned authority model {path} cannot be read by stable-baselines3: "
            f"{type(exc).__name__}: {exc}"
        ) from exc


class _SB3Authority:
    name = "learned"
    uses_occlusion = True  # the observation's safety stream holds the IoU
    default_file = ""

    def __init__(self, goal_mm=None, path: str | Path | None = None, threads: int | None = 1):
        self.path = Path(path) if path is not None else data_path("policies", self.default_file)
        self.model = load_sb3_model(self.path)
        if threads is not None:  # as network.policy.BicastPolicy: a 20-input MLP gains nothing
            import torch

            torch.set_num_threads(int(threads))
        self._check_spaces()
        self.goal_mm = None if goal_mm is None else np.asarray(goal_mm, dtype=float)
        self.reset()

    def _check_spaces(self) -> None:
        from gymnasium import spaces

        obs = self.model.observation_space
        shapes = {"intent": (6,), "safety": (2,), "state": (12,)}
        if not isinstance(obs, spaces.Dict) or tuple(sorted(obs.spaces)) != tuple(
            sorted(OBSERVATION_KEYS)
        ):
            raise ValueError(
                f"learned authority model {self.path}: its observation space {obs} is not "
                "SharedControl-v1's (intent, safety, state)"
            )
        for key, shape in shapes.items():
            if obs[key].shape != shape:
                raise ValueError(
                    f"learned authority model {self.path}: observation {key!r} has shape "
                    f"{obs[key].shape}, SharedControl-v1's is {shape}"
                )
        self._check_action_space(self.model.action_space)

    def _check_action_space(self, space) -> None:
        raise NotImplementedError

    def reset(self) -> None:
        self._last: dict[str, np.ndarray] = {}

    def observation(self, context: AuthorityContext) -> dict[str, np.ndarray]:
        """The env's observation of this context (``authority.observation``); an entry the
        context leaves unknown (NaN) keeps its last known value (0 before any)."""
        obs = shared_control_observation(context, self.goal_mm)
        for key, value in obs.items():
            last = self._last.get(key, np.zeros_like(value))
            obs[key] = np.where(np.isnan(value), last, value).astype(np.float32)
            self._last[key] = obs[key]
        return obs

    def act(self, context: AuthorityContext) -> np.ndarray:
        action, _ = self.model.predict(self.observation(context), deterministic=True)
        return self.alpha(np.asarray(action).reshape(-1))

    def alpha(self, action: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class PPOAuthority(_SB3Authority):
    """The ``ppo`` condition: continuous α per arm from the shipped PPO policy
    (``policies/ppo_shared_control.zip``; ``path=`` for another). ``goal_mm`` is the trial's goal
    (x, y mm; the study passes its task's), else the context's ``extra["goal_mm"]``.

    The action a ∈ [−1, 1]² maps as ``NormalizedAlpha`` does, α = 0.45 · (a + 1), clipped to
    [0, 0.9] (SB3 clips the Gaussian's mean to the box already)."""

    name = "ppo"
    default_file = PPO_FILE

    def _check_action_space(self, space) -> None:
        from gymnasium import spaces

        if not (
            isinstance(space, spaces.Box)
            and space.shape == (2,)
            and np.allclose(space.low, -1)
            and np.allclose(space.high, 1)
        ):
            raise ValueError(
                f"learned authority model {self.path}: action space {space} is not "
                "NormalizedAlpha's Box(-1, 1, (2,))"
            )

    def alpha(self, action: np.ndarray) -> np.ndarray:
        return np.clip(0.5 * (action.astype(float) + 1.0) * ALPHA_MAX, 0.0, ALPHA_MAX)


class MaoSwitch(_SB3Authority):
    """The ``mao`` condition: a binary switch per arm, α_i ∈ {0, 0.9}, from the shipped PPO policy
    on ``BinaryAlpha``'s ``MultiBinary(2)`` action (``policies/mao_switch.zip``; ``path=`` for
    another). After Mao & Zhang 2025, with the assumptions in this module's docstring."""

    name = "mao"
    default_file = MAO_FILE

    def _check_action_space(self, space) -> None:
        from gymnasium import spaces

        if not (isinstance(space, spaces.MultiBinary) and space.shape == (2,)):
            raise ValueError(
                f"learned authority model {self.path}: action space {space} is not "
                "BinaryAlpha's MultiBinary(2)"
            )

    def alpha(self, action: np.ndarray) -> np.ndarray:
        return (action.astype(float) > 0.5) * ALPHA_MAX
