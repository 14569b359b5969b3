"""``BiCAST/SharedControl-v1``: choose each arm's authority while a synthetic operator and the
autonomous planner share the two manipulators."""

from __future__ import annotations

from collections import deque
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from bicast_sim.authority.context import AuthorityContext
from bicast_sim.authority.observation import shared_control_observation
from bicast_sim.env.arm_assignment import arm_assignment_for
from bicast_sim.env.navigate import WALL_DISTANCE_BOUND_MM, NavigateEnv
from bicast_sim.env.shared_rewards import RewardTracker, SharedControlReward
from bicast_sim.operators.fsr import FsrCalibration, FsrSensorConfig
from bicast_sim.operators.human import SyntheticOperator
from bicast_sim.operators.population import draw_population
from bicast_sim.operators.shared_control import SharedControlLoop
from bicast_sim.render.occlusion import visible_iou


class SharedControlEnv(gym.Env):
    """Research on authority policies: the action is (α_L, α_R); the environment runs, per control
    step, the autonomous pilot (u_robot), the haptic feedback with the current α, a seeded synthetic
    operator (u_human and grip forces), the FSR intent pipeline, and the blending law
    u_i = α_i·u_robot,i + (1 − α_i)·u_human,i on the twin (``bicast_sim.study.trial`` does the same
    for the benchmark's conditions).

    ## Action space
    ``Box(0, 0.9, (2,), float32)``: α_L, α_R. Values outside are clipped and flagged in
    ``info["alpha_clipped"]``; NaN raises ``ValueError``.

    ## Observation space (the authority network's three input streams plus state)
    | key | shape | unit | meaning |
    |---|---|---|---|
    | ``intent`` | (6,) | N | [F, ΔF, σ] of the left hand, then of the right, from the FSR pipeline (window 3) |
    | ``safety`` | (2,) | –, mm | [IoU of the robot's visible footprint with its silhouette, d_min to the wall] |
    | ``state`` | (12,) | mm, rad | robot pose (x, y, yaw), tips (2 × 3), goal (x, y), wall distance |
    | ``frames`` | (f, H, W, 3) uint8 | – | the last ``frames`` microscope images at ``image_size`` (only with ``frames > 0``) |

    ``intent``, ``safety`` and ``state`` are ``float32`` with finite bounds (F in [0, 20] N, the
    FSR's range; ΔF in [−20, 20] N; σ in [0, 10] N; d_min and the wall distance clipped to ±10 mm;
    the state as ``Navigate-v0``'s); the physics and ``info`` stay float64.

    Every entry but ``frames`` is one-dimensional, so with ``frames=0`` (the default)
    stable-baselines3's ``MultiInputPolicy`` takes the dict as it is (its image encoder expects one
    (H, W, 3) image, not a window of them); ``env.unwrapped.loop.features`` keeps the (2, 3)
    per-hand layout of ``intent``.

    ## Rewards and episode end
    The study's own metrics, paid per control step (``bicast_sim.env.shared_rewards``): progress
    along the route, time, new wall contacts and time in contact, path length, the jerk of the
    speed profile, the operator's corrective effort and its grip above baseline (the disagreement
    cost), and a success bonus (goal reached with ≤ 5 contacts). ``reward`` (a
    ``SharedControlReward`` or a dict of its fields) sets the weights; the defaults and their units
    are in its docstring. Each step's terms are in ``info["reward_terms"]`` (they sum to the
    reward). Terminates at the goal, truncates at ``time_limit_s``.

    ## Authority policies of the study
    ``env.authority_context()`` is the ``AuthorityContext`` a study policy (``load_policy``) would
    see now (the twin's pose and wall distance, the FSR features, the geometric occlusion IoU), so
    ``policy.act(env.authority_context())`` runs any of the benchmark's conditions in the env.

    ## Normalised actions
    ``bicast_sim.env.wrappers.NormalizedAlpha(env)`` takes actions in [−1, 1] and maps them
    linearly onto [0, 0.9] (what stable-baselines3 recommends for its policies).

    ## Arguments
    ``task``, ``phantom``, ``time_limit_s`` as ``Navigate-v0``; ``participant`` (index into the seeded
    population of ``participants``, ``experienced`` of them experienced, drawn from ``population_seed``);
    ``frames`` (window length, 0 = no images; the paper's network uses 4), ``image_size`` and
    ``antialiasing`` (``Navigate-v0``'s: False renders the frames as the study's trials do);
    ``reward`` (above).

    ## Version history
    - v0 (0.1.0): first release, with ``Navigate-v0``'s reward (progress, contacts, success) and a
      (2, 3) ``intent``. No longer registered (``gymnasium.make`` names v1 instead).
    - v1: the reward replaced by the study's
      metrics (``SharedControlReward``; the old one said nothing about authority: constant α 0,
      0.45 and 0.9 returned 17.21, 17.16 and 17.14 on task A), its terms in
      ``info["reward_terms"]`` instead of ``info["reward_*"]``; ``intent`` flattened to (6,).
    """

    # gymnasium's class attribute; __init__ replaces it with a copy, never mutates it.
    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}  # noqa: RUF012

    def __init__(
        self,
        task: str = "A",
        phantom: str | Path | None = None,
        participant: int = 0,
        participants: int = 8,
        experienced: int = 2,
        population_seed: int = 0,
        frames: int = 0,
        image_size: tuple[int, int] = (224, 224),
        time_limit_s: float = 60.0,
        render_mode: str | None = None,
        reward: SharedControlReward | dict | None = None,
        antialiasing: bool = True,
    ):
        self.reward_config = SharedControlReward.of(reward)

        population = draw_population(participants, experienced, seed=population_seed)
        if not 0 <= participant < len(population):
            raise ValueError(
                f"participant must be in [0, {len(population) - 1}], got {participant}"
            )
        if frames < 0:
            raise ValueError(f"frames must be ≥ 0, got {frames}")
        self.params = population[participant]
        self.left_arm_over = arm_assignment_for(task, None if phantom is None else str(phantom))
        self.inner = NavigateEnv(
            task=task,
            phantom=phantom,
            time_limit_s=time_limit_s,
            left_arm_over=self.left_arm_over,
            obs_mode="both" if frames else "state",
            image_size=image_size,
            render_mode=render_mode,
            antialiasing=antialiasing,
        )
        self.render_mode, self.n_frames = render_mode, frames
        self.metadata = {**self.metadata, "render_fps": self.inner.metadata["render_fps"]}
        self.action_space = spaces.Box(0.0, 0.9, shape=(2,), dtype=np.float32)
        # Finite bounds from the sources: an FSR reading lies in [0, F_max] (the sensor clips to
        # its range), so ΔF in [−F_max, F_max] and the window's SD in [0, F_max / 2]; the state
        # concatenates the inner env's bounded pose, tips, goal and wall distance.
        f_max = FsrSensorConfig().range_N[1]
        inner = self.inner.observation_space
        state_keys = ("robot_pose", "tips", "goal", "wall_distance")
        entries = {
            "intent": spaces.Box(
                np.tile(np.array([0.0, -f_max, 0.0], dtype=np.float32), 2),
                np.tile(np.array([f_max, f_max, f_max / 2], dtype=np.float32), 2),
                dtype=np.float32,
            ),
            "safety": spaces.Box(
                np.array([0.0, -WALL_DISTANCE_BOUND_MM], dtype=np.float32),
                np.array([1.0, WALL_DISTANCE_BOUND_MM], dtype=np.float32),
                dtype=np.float32,
            ),
            "state": spaces.Box(
                np.concatenate([inner[k].low.reshape(-1) for k in state_keys]),
                np.concatenate([inner[k].high.reshape(-1) for k in state_keys]),
                dtype=np.float32,
            ),
        }
        if frames:
            w, h = image_size
            entries["frames"] = spaces.Box(0, 255, shape=(frames, h, w, 3), dtype=np.uint8)
        self.observation_space = spaces.Dict(entries)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        trial_seed = int(self.np_random.integers(2**62))
        obs, info = self.inner.reset(seed=trial_seed, options=options)
        p = self.params
        operator = SyntheticOperator(
            p,
            self.inner.task.route,
            self.inner.nominal_config,
            self.inner.control_dt_s,
            seed=trial_seed,
            left_over=self.left_arm_over,
        )
        calibration = FsrCalibration((p.grip_baseline_N,) * 2, (p.override_grip_N,) * 2)
        self.loop = SharedControlLoop(self.inner, operator, calibration, trial_seed, info)
        self._frames = deque(maxlen=max(1, self.n_frames))
        self.reward_tracker = RewardTracker(self.reward_config, self.inner.control_dt_s)
        self.reward_tracker.reset(info["robot_pose"][:2])
        self._route_s = self._route_position(info)
        self._collisions = int(info["collisions"])
        return self._observation(obs), info

    def step(self, action):
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be two finite authorities (α_L, α_R), got {action!r}")
        step = self.loop.step(a)
        # The inner env's own reward terms (Navigate-v0's) are not this env's: left out.
        info = {k: v for k, v in step.info.items() if not k.startswith("reward_")}
        terms = self._reward_terms(step)
        info = {
            **info,
            "reward_terms": terms,
            "alpha": step.alpha,
            "alpha_clipped": step.alpha_clipped,
            "u_human": step.action.u_human,
            "u_robot": step.u_robot,
            "grip_force_N": step.action.grip_force_N,
            # I = grip above baseline (0-1) per hand, and its window mean Ī (the study's override
            # grip time thresholds Ī at 0.5).
            "grip_intent": step.intent.intent,
            "grip_intent_smoothed": step.intent.intent_smoothed,
            "haptic_force_N": step.haptic.total_N,
        }
        return (
            self._observation(step.observation),
            float(sum(terms.values())),
            step.terminated,
            step.truncated,
            info,
        )

    def _route_position(self, info: dict) -> float:
        return float(self.inner.task.route.project(info["robot_pose"][:2]))

    def _reward_terms(self, step) -> dict[str, float]:
        info = step.info
        s = self._route_position(info)
        progress_mm, self._route_s = s - self._route_s, s
        # A new contact is one the inner env counted (the study's rising edges of the contact log).
        collisions = int(info["collisions"])
        new_contact, self._collisions = collisions > self._collisions, collisions
        return self.reward_tracker.terms(
            time_s=info["time_s"],
            position_mm=info["robot_pose"][:2],
            progress_mm=progress_mm,
            contact=bool(info["contact"]),
            new_contact=new_contact,
            reached=bool(info["success"]),
            collisions=collisions,
            u_human=step.action.u_human,
            intent=step.intent.intent,
        )

    def authority_context(self, frames: np.ndarray | None = None) -> AuthorityContext:
        """What a study authority policy sees at this step (after ``reset`` or ``step``): the
        twin's pose and wall distance (the study's ``--perception truth``), the FSR features, the
        geometric occlusion IoU and, for policies that read them, ``frames`` (e.g. a
        ``render.policy_frames.FrameHistory`` window of ``env.inner``); pass it to ``policy.act``."""
        return AuthorityContext.from_info(
            self.loop.info, self.loop.features, visible_iou(self.inner.twin), frames
        )

    def _observation(self, inner_obs: dict) -> dict:
        # One mapping for the env and the study's learned conditions (authority.observation).
        obs = shared_control_observation(self.authority_context(), self.inner.task.goal_mm)
        if self.n_frames:
            self._frames.append(inner_obs["pixels"])
            while len(self._frames) < self.n_frames:
                self._frames.appendleft(self._frames[0])
            obs["frames"] = np.stack(self._frames)
        return obs

    def render(self):
        return self.inner.render()

    def close(self):
        self.inner.close()
