"""Authority policies behind one small interface: ``reset()``, then ``act(context) -> (α_L, α_R)``
once per control step.

The context carries what the paper's network sees (frames, grip-intent features, the safety metrics
[IoU, d_min]) and the state. The baselines of the paper use little of it:

| name | α_L, α_R |
|---|---|
| ``manual`` | 0, 0: the operator alone |
| ``fixed`` | 0.5, 0.5 |
| ``discrete`` | 0.7, 0.7, switched hard to 0 (and kept there for the episode) once the robot is closer than 5 mm to the goal |
| ``autonomous`` | 1, 1: the planner alone, the autonomy layer's reference mode (not a shared-control condition) |
| ``oracle`` | a privileged context rule from the paper's four annotation factors, three synthetic annotators averaged (``bicast_sim.authority.oracle``) |
| ``zhong``, ``li``, ``raphalen`` | the related-work schemes: risk sigmoid of the wall distance, bidirectional trust with a receding horizon, a control-barrier-function safety filter (``bicast_sim.authority.baselines``) |
| ``ppo``, ``mao`` | learned baselines: stable-baselines3 PPO trained on ``SharedControl-v1``, continuous α and a binary switch after Mao & Zhang 2025 (``bicast_sim.authority.learned``; the ``rl`` extra; they take ``goal_mm=``) |

Your own policy: any class with ``reset()`` and ``act(context)``, named by import path,
``load_policy("mypkg.mymodule:MyPolicy")``. Shared-control blending clips α to [0, 0.9] and reports it.
"""

from __future__ import annotations

import importlib

import numpy as np

from bicast_sim.authority.baselines import LiBidirectionalTrust, RaphalenBarrier, ZhongRiskSigmoid
from bicast_sim.authority.context import AuthorityContext, AuthorityPolicy
from bicast_sim.authority.learned import MaoSwitch, PPOAuthority
from bicast_sim.authority.oracle import OraclePolicy
from bicast_sim.errors import missing_extra


class _Constant:
    name = "constant"
    alpha = 0.0
    # Whether ``act`` reads the occlusion IoU of the context (computing it costs ~1 ms a step); a
    # policy without this attribute is given it.
    uses_occlusion = False

    def reset(self) -> None:
        pass

    def act(self, context: AuthorityContext) -> np.ndarray:
        return np.full(2, self.alpha)


class ManualPolicy(_Constant):
    """α = 0 on both arms: manual teleoperation."""

    name = "manual"
    alpha = 0.0


class AutonomousPolicy(_Constant):
    """α = 1 on both arms: full autonomy, the reference mode (outside the shared-control bound)."""

    name = "autonomous"
    alpha = 1.0


class FixedPolicy(_Constant):
    """A constant α on both arms (the paper's fixed condition: 0.5)."""

    name = "fixed"

    def __init__(self, alpha: float = 0.5):
        if not np.isfinite(alpha) or not 0.0 <= alpha <= 1.0:
            raise ValueError(f"FixedPolicy alpha must be in [0, 1], got {alpha!r}")
        self.alpha = float(alpha)


class DiscretePolicy:
    """α = 0.7 on both arms until the robot first comes within 5 mm of the goal, then 0 for the rest
    of the episode: the paper's discrete switching baseline (the operator takes over near the goal)."""

    name = "discrete"
    uses_occlusion = False

    def __init__(self, alpha: float = 0.7, switch_distance_mm: float = 5.0):
        if not 0.0 <= alpha <= 1.0 or not switch_distance_mm > 0:
            raise ValueError("DiscretePolicy needs alpha in [0, 1] and switch_distance_mm > 0")
        self.alpha, self.switch_distance_mm = float(alpha), float(switch_distance_mm)
        self.reset()

    def reset(self) -> None:
        self.switched = False

    def act(self, context: AuthorityContext) -> np.ndarray:
        if not np.isfinite(context.goal_distance_mm):
            raise ValueError(f"goal distance must be finite, got {context.goal_distance_mm!r}")
        self.switched |= context.goal_distance_mm < self.switch_distance_mm
        return np.zeros(2) if self.switched else np.full(2, self.alpha)


BUILTIN = {
    "manual": ManualPolicy,
    "fixed": FixedPolicy,
    "discrete": DiscretePolicy,
    "autonomous": AutonomousPolicy,
    "zhong": ZhongRiskSigmoid,
    "li": LiBidirectionalTrust,
    "raphalen": RaphalenBarrier,
    "ppo": PPOAuthority,
    "mao": MaoSwitch,
}


def load_policy(spec: str, **kwargs) -> AuthorityPolicy:
    """A policy by name (``manual``, ``fixed``, ``discrete``, ``autonomous``, ``zhong``, ``li``,
    ``raphalen``, ``ppo``, ``mao``, ``oracle``) or import path
    (``package.module:ClassName``); keyword arguments go to its constructor."""
    if not isinstance(spec, str) or not spec:
        raise ValueError(f"policy must be a name or 'module:Class', got {spec!r}")
    if spec in BUILTIN:
        return BUILTIN[spec](**kwargs)
    if spec == "oracle":  # privileged: needs phantom= and route= (see bicast_sim.authority.oracle)
        return OraclePolicy(**kwargs)
    if ":" not in spec:
        raise ValueError(
            f"unknown policy {spec!r}: use one of {sorted([*BUILTIN, 'oracle'])} or 'package.module:ClassName'"
        )
    module_name, _, attr = spec.partition(":")
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # ImportError, or whatever the module raises as it runs
        missing = missing_extra(exc) if isinstance(exc, ImportError) else None
        if missing is not None:
            raise missing from None
        raise ValueError(
            f"policy {spec!r}: cannot import module {module_name!r}: {type(exc).__name__}: {exc}"
        ) from exc
    cls = getattr(module, attr, None)
    if cls is None:
        raise ValueError(f"policy {spec!r}: module {module_name!r} has no {attr!r}")
    if not callable(cls):
        raise ValueError(  # noqa: TRY004 - the CLI's one-line refusals are ValueErrors
            f"policy {spec!r}: {attr!r} is a {type(cls).__name__}, not a class"
        )
    try:
        policy = cls(**kwargs)
    except Exception as exc:  # user code: one line naming the policy and the exception
        raise ValueError(f"policy {spec!r}: {attr}() raised {type(exc).__name__}: {exc}") from exc
    if not isinstance(policy, AuthorityPolicy):
        # ValueError, as every other refusal of a policy spec here (the CLI reports those).
        raise ValueError(f"policy {spec!r} must provide name, reset() and act(context)")  # noqa: TRY004
    return policy
