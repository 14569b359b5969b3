"""Seeded shared-control episodes for the datasets: a synthetic operator and the autonomous pilot share
the arms (``operators.shared_control.SharedControlLoop``, the same step the benchmark's trials use)
under a *driving* authority that varies from episode to episode, so the recorded frames cover the
situations the authority network will meet.

Driving authorities (one per episode, drawn from the episode's seed):

| kind | α_L, α_R |
|---|---|
| ``piecewise`` (drawn twice as often) | each arm its own random piecewise-constant α ∈ U(0, 0.9), held for U(1, 4) s |
| ``fixed`` | one constant α ∈ U(0.2, 0.8) on both arms |
| ``discrete`` | the paper's discrete baseline (0.7, then 0 within 5 mm of the goal) |
| ``oracle`` | the oracle rule (mean of the three synthetic annotators) |
| ``manual`` | 0: the operator alone |

The participant is drawn from the study's seeded population (8 operators, 2 experienced, population
seed 0), with a random trial index (learning state). Everything about episode ``k`` of task ``T``
comes from (dataset seed, task, k), so it is the same whichever worker runs it and whenever.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bicast_sim.authority import AuthorityContext, load_policy
from bicast_sim.datasets.common import seed_for
from bicast_sim.env import NavigateEnv
from bicast_sim.env.arm_assignment import arm_assignment_for
from bicast_sim.operators.fsr import FsrCalibration
from bicast_sim.operators.human import SyntheticOperator
from bicast_sim.operators.population import draw_population
from bicast_sim.operators.shared_control import SharedControlLoop
from bicast_sim.perception.estimators import NO_CALIBRATION_ERROR, make_estimator
from bicast_sim.render.occlusion import visible_iou

TASK_CODES = {"A": 1, "B": 2, "C": 3}
DRIVERS = ("piecewise", "piecewise", "fixed", "discrete", "oracle", "manual")
POPULATION = (8, 2, 0)  # size, experienced, seed: the study's participants


@dataclass(frozen=True)
class EpisodeSpec:
    """Episode ``k`` of ``task`` in a dataset built with ``seed``."""

    task: str
    k: int
    seed: int
    time_limit_s: float

    @property
    def key(self) -> str:
        return f"{self.task}-{self.k:04d}"

    @property
    def episode_seed(self) -> int:
        return seed_for(self.seed, TASK_CODES[self.task], self.k)


@dataclass
class FrameState:
    """What the recorder sees at control step t (before the authority for step t → t+1 acts)."""

    t: int
    env: object
    info: dict
    intent_features: np.ndarray  # (2, 3) [F, dF, sigma] per hand (N)
    iou: float  # geometric visible IoU (render.occlusion), 0-1
    alpha: np.ndarray  # (2,) the driving authority chosen from this frame (applied to step t → t+1)
    done: bool  # the episode ended at this frame (no step follows)
    # [IoU, d_min (mm)] as the perception reports it (what a policy sees in a study with the same
    # --perception); the labels keep the true ``iou`` and pose
    perceived_safety: tuple[float, float] = (float("nan"), float("nan"))


class PiecewiseAlpha:
    """Per arm, a random α ∈ U(0, 0.9) held for U(1, 4) s, then redrawn."""

    name = "piecewise"
    uses_occlusion = False

    def __init__(
        self, seed: int, lo: float = 0.0, hi: float = 0.9, hold_s: tuple[float, float] = (1.0, 4.0)
    ):
        self.seed, self.lo, self.hi, self.hold_s = seed, lo, hi, hold_s
        self.reset()

    def reset(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        self.alpha = self.rng.uniform(self.lo, self.hi, size=2)
        self.until = self.rng.uniform(*self.hold_s, size=2)

    def act(self, context) -> np.ndarray:
        for i in range(2):
            if context.time_s >= self.until[i]:
                self.alpha[i] = self.rng.uniform(self.lo, self.hi)
                self.until[i] = context.time_s + self.rng.uniform(*self.hold_s)
        return self.alpha.copy()


def _driver(kind: str, rng: np.random.Generator, task, seed: int):

    if kind == "piecewise":
        return PiecewiseAlpha(seed)
    if kind == "fixed":
        return load_policy("fixed", alpha=float(rng.uniform(0.2, 0.8)))
    if kind == "oracle":
        return load_policy("oracle", phantom=task.phantom, route=task.route, seed=seed)
    return load_policy(kind)


def context_of(info: dict, features: np.ndarray, iou: float, frames=None):
    """The ``AuthorityContext`` of a frame, built as ``study.trial`` builds it."""

    return AuthorityContext.from_info(info, features, iou, frames)


def run_episode(
    spec: EpisodeSpec,
    on_frame: Callable[[FrameState], None],
    env_kwargs: dict | None = None,
    perception: str = "truth",
) -> dict:
    """Run one seeded shared-control episode, calling ``on_frame`` at every control step (the reset
    state first, then after each step). The pilot, the driving policy and the frame's
    ``perceived_safety`` see the robot through the ``perception`` estimator, as ``study.trial``
    does. Returns what the episode was (driver, participant, ...)."""

    if spec.task not in TASK_CODES:
        raise ValueError(f"task must be one of {sorted(TASK_CODES)}, got {spec.task!r}")
    seed = spec.episode_seed
    rng = np.random.default_rng(seed)
    kind = DRIVERS[int(rng.integers(len(DRIVERS)))]
    participant = int(rng.integers(POPULATION[0]))
    trial_index = int(rng.integers(12))
    params = draw_population(*POPULATION)[participant]
    left_over = arm_assignment_for(spec.task)
    env = NavigateEnv(
        task=spec.task,
        left_arm_over=left_over,
        time_limit_s=spec.time_limit_s,
        antialiasing=False,  # policy frames as the study's trials render them (render.policy_frames)
        **(env_kwargs or {}),
    )
    try:
        _, info = env.reset(seed=seed)
        operator = SyntheticOperator(
            params,
            env.task.route,
            env.nominal_config,
            env.control_dt_s,
            trial_index=trial_index,
            seed=seed,
            left_over=left_over,
        )
        calibration = FsrCalibration((params.grip_baseline_N,) * 2, (params.override_grip_N,) * 2)
        estimator = make_estimator(
            perception,
            env,
            seed=seed_for(seed, 3),
            calibration_error=NO_CALIBRATION_ERROR if perception == "truth" else env.plant.camera,
        )
        seen = estimator.start(info)
        loop = SharedControlLoop(
            env, operator, calibration, seed, info, pose_source=estimator.pose_mm
        )
        driver = _driver(kind, rng, env.task, seed_for(seed, 1))
        driver.reset()
        t, done, features = 0, False, loop.features.copy()
        while True:
            iou = visible_iou(env.twin)
            context = context_of(estimator.context_info(info), features, seen.iou)
            alpha = np.asarray(driver.act(context), dtype=float)
            safety = (float(seen.iou), float(seen.d_min_mm))
            on_frame(FrameState(t, env, info, features, iou, alpha, done, safety))
            if done:
                break
            step = loop.step(alpha)
            info, features = step.info, step.intent.features.copy()
            seen = estimator.observe(info)
            done = step.terminated or step.truncated
            t += 1
        return {
            "driver": kind,
            "participant": participant,
            "trial_index": trial_index,
            "left_arm_over": left_over,
            "success": bool(info["success"]),
            "collisions": int(info["collisions"]),
            "duration_s": float(info["time_s"]),
        }
    finally:
        env.close()
