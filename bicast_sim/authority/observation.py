"""The observation of ``BiCAST/SharedControl-v1`` from an ``AuthorityContext``: one function that
the env builds its observation with and that a learned study condition (``authority.learned``)
calls on the trial's context, so a policy trained in the env sees the same inputs in the study.

| key | shape | from the context | unit |
|---|---|---|---|
| ``intent`` | (6,) | ``intent_features`` flattened: [F, ΔF, σ] left, then right | N |
| ``safety`` | (2,) | ``safety``: [IoU, d_min], d_min clipped to ±``WALL_DISTANCE_BOUND_MM`` | –, mm |
| ``state`` | (12,) | ``robot_pose`` (x, y, yaw), ``tips_mm`` (2 × 3), the goal (x, y), d_min clipped | mm, rad |

All ``float32``. The goal is not in the context the study's trial builds (a trial's goal is its
task's, fixed for the episode), so it is an argument, ``goal_mm``: the env passes its task's
goal, the study condition the goal of the trial's task (``benchmark`` constructs the policy with
``task.goal_mm``); a context whose ``extra`` has ``"goal_mm"`` gives it instead.

What differs between env and study is not the mapping but the context: the env's is the twin's
truth (``--perception truth``); the study's default ``--perception model`` gives the perceived
pose and d_min, and the trial's first context has IoU 1 before any frame.
"""

from __future__ import annotations

import numpy as np

from bicast_sim.authority.context import AuthorityContext

# The observation's wall-distance bound (mm): env.navigate.WALL_DISTANCE_BOUND_MM, repeated here
# because the authority layer sits below the envs (tests/authority/test_learned.py checks they agree).
WALL_DISTANCE_BOUND_MM = 10.0
OBSERVATION_KEYS = ("intent", "safety", "state")


def shared_control_observation(
    context: AuthorityContext, goal_mm: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """``SharedControl-v1``'s observation dict (``intent`` (6,), ``safety`` (2,), ``state`` (12,),
    float32) from ``context`` and the episode's goal ``goal_mm`` (x, y mm; default
    ``context.extra["goal_mm"]``). Raises ``ValueError`` without a goal or with a goal that is not
    two finite numbers."""
    if goal_mm is None:
        goal_mm = context.extra.get("goal_mm")
    if goal_mm is None:
        raise ValueError(
            "the SharedControl observation needs the goal (x, y mm): pass goal_mm or put "
            "'goal_mm' in the context's extra"
        )
    goal = np.asarray(goal_mm, dtype=float).reshape(-1)
    if goal.shape != (2,) or not np.all(np.isfinite(goal)):
        raise ValueError(f"goal_mm must be two finite numbers (mm), got {goal_mm!r}")
    iou, d_min = float(context.safety[0]), float(context.safety[1])
    wall = np.clip(d_min, -WALL_DISTANCE_BOUND_MM, WALL_DISTANCE_BOUND_MM)
    state = np.concatenate(
        [
            np.asarray(context.robot_pose, dtype=float).reshape(3),
            np.asarray(context.tips_mm, dtype=float).reshape(6),
            goal,
            [wall],
        ]
    )
    return {
        "intent": np.asarray(context.intent_features, dtype=np.float32).reshape(6),
        "safety": np.array([iou, wall], dtype=np.float32),
        "state": state.astype(np.float32),
    }
