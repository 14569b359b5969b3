"""``BiCAST/Navigate-v0``: steer the magnetic millirobot to a target by moving both tip magnets."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from bicast_sim.env.rewards import RewardConfig
from bicast_sim.env.tasks import Task, resolve_task
from bicast_sim.errors import BicastError
from bicast_sim.physics.config import TwinConfig
from bicast_sim.physics.manipulator import ARMS, AXES
from bicast_sim.physics.plant import PLANT_MODES, PlantParams, PlantRanges, plant_for
from bicast_sim.physics.twin import Twin
from bicast_sim.render import Microscope

OBS_MODES = ("state", "pixels", "both")
ACTION_LABELS = tuple(f"{arm}_{axis}" for arm in ARMS for axis in AXES)

# Start-pose perturbation drawn at each reset: lateral offset (mm) and heading (rad), both clipped.
START_OFFSET_SD_MM, START_OFFSET_MAX_MM = 0.15, 0.3
START_YAW_SD_RAD, START_YAW_MAX_RAD = math.radians(3.0), math.radians(6.0)
# The observation's wall distance is clipped to ±10 mm (free: wider than any channel of the phantoms,
# so only a robot far outside the lumen is clipped; ``info["wall_distance_mm"]`` is never clipped).
WALL_DISTANCE_BOUND_MM = 10.0


def _short(value, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class ResetNeeded(BicastError, gym.error.ResetNeeded):
    """``step`` before the first ``reset`` or after the episode ended."""


class NavigateEnv(gym.Env):
    """Bring the 4 mm two-magnet robot through the oil-filled phantom to a target, with two
    micromanipulators whose tip magnets drag it (the Bi-CAST platform, simulated in MuJoCo).

    ## Action space
    ``Box(-v, v, (8,), float32)``: velocity commands in mm/s for the X, Y, Z and D axes of the left
    arm, then of the right arm (``ACTION_LABELS``); D moves along the arm's 45° shaft. ``v`` is the
    platform's speed limit (5 mm/s per axis). Each command is held for one control interval. Values
    outside the box are clipped and flagged in ``info["action_clipped"]`` (8 bools); NaN or
    infinite values raise ``ValueError``. The stages' travel (±10 mm) and a floor 0.2 mm above the
    lid are enforced too and flagged in ``info["platform_clipped"]``.

    ## Observation space
    A ``Dict``. With ``obs_mode="state"`` (default) or ``"both"``:

    | key | shape | unit | meaning |
    |---|---|---|---|
    | ``robot_pose`` | (3,) | mm, mm, rad | robot centre x, y and heading (tail → head), microscope frame |
    | ``tips`` | (2, 3) | mm | tip magnet centres, left then right |
    | ``goal`` | (2,) | mm | goal point of the robot centre |
    | ``wall_distance`` | (1,) | mm | signed distance from the robot's surface to the nearest side wall, clipped to ±10 mm |

    The state entries are ``float32`` with finite bounds (the phantom's extent plus 15 mm; the
    heading in [−π, π]); the physics itself runs in float64 and ``info`` keeps float64 values.

    With ``obs_mode="pixels"`` or ``"both"``: ``pixels``, ``(H, W, 3) uint8``, the microscope frame at the
    policy resolution ``image_size`` (default 224 × 224), rendered offscreen.

    ## Rewards
    ``reward = progress + step + contact + success``, each term also in ``info``
    (``reward_progress``, ``reward_step``, ``reward_contact``, ``reward_success``), weighted by
    ``reward`` (a ``RewardConfig``; its defaults):
    - progress: +1 per mm the robot centre advances along the route (its projection on the centerline);
    - step: 0 per control step (a time penalty when set);
    - contact: −0.05 per control step in contact with a side wall, −1 for each new contact;
    - success: +10 on the step that reaches the goal.

    ## Episode end
    Terminates on success: the robot centre within ``reward.success_tolerance_mm`` (0.75 mm) of
    the goal point, which is the route's
    end less half a body length and 0.5 mm (a target node is a closed channel end). Truncates after
    ``time_limit_s`` of simulated time (default 60 s).

    After an episode has ended (terminated or truncated), and before the first ``reset()``, ``step``
    raises :class:`ResetNeeded` (a ``gymnasium.error.ResetNeeded``, as Gymnasium's
    ``OrderEnforcing`` wrapper does before the first reset): stepping on would keep paying the success
    bonus for a goal already reached. Vector envs reset their sub-envs themselves (autoreset).

    ## Info (every step, and after reset)
    ``robot_pose``, ``tips`` (2 × 3 mm), ``wall_distance_mm``, ``contact`` (touching a side wall now),
    ``collisions`` (distinct side-wall contacts so far; the lid the robot rides on is no wall),
    ``goal_distance_mm``, ``success``, ``vertical_force_uN`` (the tips' pull onto the lid),
    ``pitch_torque_uNmm``, ``lifted`` (the robot has dropped off the lid), ``time_s``, and after a step
    ``action_clipped``, ``platform_clipped`` and the reward terms. With ``magnetic_info=False`` the two
    wrench entries are left out (they cost a reference wrench evaluation per step, about as much as
    the rest of the info; ``env.twin.magnetic_wrench()`` still gives them on request).

    ## Arguments
    - ``task``: "A", "B", "C" (also "1"/"2"/"3", "easy"/"medium"/"hard"), or a target of ``phantom``.
    - ``phantom``: path of a phantom file (.toml/.json); default the paper-style tree of ``envs/``.
    - ``model``: "planar" (fast main model) or "free" (6-DOF check model, ~10× slower).
    - ``control_hz``: control rate (default 30, the microscope's); physics runs in substeps.
    - ``obs_mode``: "state", "pixels" or "both"; ``image_size``: (width, height) of ``pixels``.
    - ``render_mode``: None or "rgb_array" (the full microscope frame, ``render_size`` default 1600 × 1200).
    - ``time_limit_s``: simulated seconds before truncation.
    - ``start_noise``: perturb the start pose at each reset from the env's seeded generator.
    - ``magnetics``: "auto", "plugin" or "python" (see ``bicast_sim.physics.twin``).
    - ``reward``: the reward weights and success tolerance (``RewardConfig``; default its defaults).
    - ``left_arm_over``: the robot end the left arm's tip holds at reset, "tail" (default) or "head"
      (the arms cannot pass each other; ``bicast_sim.control.planner.choose_arm_assignment`` tells
      which one a route needs: task C needs "head").
    - ``plant``: "nominal" (default: the physics is the model), "randomized" (a plant drawn at each
      reset from the seeded generator, ``bicast_sim.physics.plant.PlantRanges``), a ``PlantRanges``
      or a fixed ``PlantParams``. ``env.plant`` is the episode's plant; ``env.task.phantom`` and
      ``env.nominal_config`` stay the nominal model that planners should use.
    - ``magnetic_info``: report ``vertical_force_uN`` and ``pitch_torque_uNmm`` in ``info``
      (default True; the study's trials, which never read them, turn it off).
    - ``antialiasing``: render ``pixels`` (the policy camera) with the model's 4× MSAA (default
      True). The study's trials and the dataset builds turn it off: 2.5× faster on Mesa's software
      renderer (9.4 → 3.7 ms a 224 px frame), and the shipped authority network's test MAE and R²
      are unchanged on such frames (``benchmarks/paper/policy_frame_check.py``).

    ``reset(options={"nominal_start": True})`` starts from the unperturbed start pose.

    ## Vector environments
    Works in ``SyncVectorEnv`` and ``AsyncVectorEnv``; renderers are opened lazily, in the process
    that renders. A process that has already rendered must not fork workers that render (EGL
    deadlocks in the child): use ``AsyncVectorEnv(..., context="spawn")`` then.

    ## Version history
    - v0: first release; ``step`` without ``reset`` after the episode's end raises ``ResetNeeded``
      (it used to go on and pay the success bonus again on every further step).
    """

    # gymnasium's class attribute; __init__ replaces it with a copy, never mutates it.
    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}  # noqa: RUF012

    def __init__(
        self,
        task: str = "A",
        phantom: str | Path | None = None,
        model: str = "planar",
        control_hz: float = 30.0,
        obs_mode: str = "state",
        image_size: tuple[int, int] = (224, 224),
        render_mode: str | None = None,
        render_size: tuple[int, int] = (1600, 1200),
        time_limit_s: float = 60.0,
        start_noise: bool = True,
        magnetics: str = "auto",
        config: TwinConfig | None = None,
        left_arm_over: str = "tail",
        reward: RewardConfig | None = None,
        plant: str | PlantRanges | PlantParams = "nominal",
        magnetic_info: bool = True,
        antialiasing: bool = True,
    ):
        if obs_mode not in OBS_MODES:
            raise ValueError(f"obs_mode must be one of {OBS_MODES}, got {obs_mode!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if not (
            isinstance(control_hz, (int, float))
            and math.isfinite(control_hz)
            and 0 < control_hz <= 1000
        ):
            raise ValueError(f"control_hz must be in (0, 1000], got {control_hz!r}")
        if not (math.isfinite(time_limit_s) and time_limit_s > 0):
            raise ValueError(f"time_limit_s must be > 0, got {time_limit_s!r}")
        if left_arm_over not in ("tail", "head"):
            raise ValueError(f"left_arm_over must be 'tail' or 'head', got {left_arm_over!r}")
        if reward is not None and not isinstance(reward, RewardConfig):
            raise TypeError(f"reward must be a RewardConfig, got {type(reward).__name__}")
        self.left_arm_over = left_arm_over
        self.magnetic_info = bool(magnetic_info)
        self.antialiasing = bool(antialiasing)
        self.reward_config = reward or RewardConfig()
        config = config or TwinConfig()
        self.task: Task = resolve_task(task, phantom, config.robot.length_mm, config)
        # What the planner, the pilot and the haptics believe: the phantom file and ``config``. The
        # physics twin gets the plant (``physics.plant``): nominal, fixed, or drawn at each reset.
        self.nominal_config = config
        if not isinstance(plant, (PlantRanges, PlantParams)) and plant not in PLANT_MODES:
            raise ValueError(
                f"plant must be one of {PLANT_MODES}, a PlantRanges or a PlantParams, got {plant!r}"
            )
        self.plant_mode = plant
        self._twin_args = {"kind": model, "magnetics_mode": magnetics}
        self.plant = plant_for(plant, None, len(self.task.phantom.spec.vessels))
        self.twin = self._build_twin(self.plant)
        self.obs_mode, self.render_mode = obs_mode, render_mode
        self.image_size, self.render_size = tuple(image_size), tuple(render_size)
        self.time_limit_s, self.start_noise = float(time_limit_s), bool(start_noise)
        steps = max(1, round(1.0 / control_hz / self.twin.timestep_s))
        self.control_dt_s = steps * self.twin.timestep_s  # whole physics steps
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.control_dt_s)}
        limit = config.manipulator.speed_limit_mm_s
        self.action_space = spaces.Box(-limit, limit, shape=(8,), dtype=np.float32)
        self.observation_space = self._make_observation_space()
        self._policy_camera = self._full_camera = None
        self._progress_s = 0.0
        self._clearance, self._clearance_at = 0.0, None
        self._in_contact = False
        self._collisions = 0
        self._episode_over = True  # until the first reset

    def _build_twin(self, plant: PlantParams) -> Twin:
        return Twin(
            plant.phantom(self.task.phantom),
            plant.twin_config(self.nominal_config),
            **self._twin_args,
        )

    def _draw_plant(self) -> None:
        """A randomized plant is drawn at every reset from the env's seeded generator; the twin is
        rebuilt (and the cameras reopened) only when the plant changed."""
        if isinstance(self.plant_mode, PlantParams) or self.plant_mode == "nominal":
            return
        plant_seed = int(self.np_random.integers(0, 2**62))
        plant = plant_for(self.plant_mode, plant_seed, len(self.task.phantom.spec.vessels))
        if plant != self.plant:
            self.plant = plant
            self.twin = self._build_twin(plant)
            for camera in (self._policy_camera, self._full_camera):
                if camera is not None:
                    camera.close()
            self._policy_camera = self._full_camera = None

    # ------------------------------------------------------------------------------------ spaces
    def _make_observation_space(self) -> spaces.Dict:
        xmin, ymin, xmax, ymax = self.task.phantom.bounds_mm
        lo_xy, hi_xy = min(xmin, ymin) - 15.0, max(xmax, ymax) + 15.0
        entries: dict[str, spaces.Space] = {}
        if self.obs_mode in ("state", "both"):
            entries["robot_pose"] = spaces.Box(
                np.array([lo_xy, lo_xy, -math.pi], dtype=np.float32),
                np.array([hi_xy, hi_xy, math.pi], dtype=np.float32),
                dtype=np.float32,
            )
            entries["tips"] = spaces.Box(lo_xy, hi_xy, shape=(2, 3), dtype=np.float32)
            entries["goal"] = spaces.Box(lo_xy, hi_xy, shape=(2,), dtype=np.float32)
            entries["wall_distance"] = spaces.Box(
                -WALL_DISTANCE_BOUND_MM, WALL_DISTANCE_BOUND_MM, shape=(1,), dtype=np.float32
            )
        if self.obs_mode in ("pixels", "both"):
            w, h = self.image_size
            entries["pixels"] = spaces.Box(0, 255, shape=(h, w, 3), dtype=np.uint8)
        return spaces.Dict(entries)

    # ------------------------------------------------------------------------------------ cameras
    @property
    def policy_camera(self):
        if self._policy_camera is None:
            self._policy_camera = Microscope(
                self.twin, *self.image_size, multisamples=None if self.antialiasing else 0
            )
        return self._policy_camera

    @property
    def microscope(self):
        """The full-resolution microscope (created on first use, in the process that renders)."""
        if self._full_camera is None:
            self._full_camera = Microscope(self.twin, *self.render_size)
        return self._full_camera

    # ------------------------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        self._draw_plant()
        pose = self.twin.start_pose(self.task.target)
        if self.start_noise and not options.get("nominal_start", False):
            normal = np.array([-math.sin(pose[2]), math.cos(pose[2])])
            offset = np.clip(
                self.np_random.normal(0.0, START_OFFSET_SD_MM),
                -START_OFFSET_MAX_MM,
                START_OFFSET_MAX_MM,
            )
            yaw = np.clip(
                self.np_random.normal(0.0, START_YAW_SD_RAD), -START_YAW_MAX_RAD, START_YAW_MAX_RAD
            )
            pose = pose + np.array([*(offset * normal), yaw])
        self.twin.reset(
            pose, tips_mm=self.twin.trap_tip_positions(pose, left_over=self.left_arm_over)
        )
        self._clearance_at = None
        self._progress_s = self._route_position()
        self._in_contact = False
        self._collisions = 0
        self._episode_over = False
        return self._observation(), self._info()

    def step(self, action):
        if self._episode_over:
            raise ResetNeeded(
                "NavigateEnv.step: the episode has ended (or never started): call reset() first"
            )
        raw = np.asarray(action)
        if raw.dtype.kind not in "biuf":  # complex, strings, objects: never cast silently
            raise ValueError(
                f"action must be 8 real numbers (mm/s), got {raw.dtype} values {_short(action)}"
            )
        action = raw.astype(np.float64)
        if action.shape != (8,):
            raise ValueError(
                f"action must have shape (8,) (left X,Y,Z,D then right X,Y,Z,D in mm/s), got {action.shape}"
            )
        if not np.all(np.isfinite(action)):
            bad = [ACTION_LABELS[i] for i in np.flatnonzero(~np.isfinite(action))]
            raise ValueError(f"action has non-finite values for {bad}: {action.tolist()}")
        low, high = (
            self.action_space.low.astype(np.float64),
            self.action_space.high.astype(np.float64),
        )
        clipped = (action < low) | (action > high)
        report = self.twin.step(np.clip(action, low, high).reshape(2, 4), self.control_dt_s)

        contact = self.twin.wall_contacts() > 0
        new_contact = contact and not self._in_contact
        self._collisions += int(new_contact)
        self._in_contact = contact
        s = self._route_position()
        progress_mm = s - self._progress_s
        self._progress_s = s
        goal_distance = self._goal_distance()
        success = goal_distance <= self.reward_config.success_tolerance_mm
        terms = self.reward_config.terms(progress_mm, contact, new_contact, success)
        reward = sum(terms.values())
        truncated = (not success) and self.twin.time_s >= self.time_limit_s - 1e-9
        self._episode_over = success or truncated
        info = self._info(contact=contact, goal_distance=goal_distance)
        info.update(terms)
        info["action_clipped"] = clipped
        platform = report.travel_clipped.copy()
        platform[:, 2] |= report.lid_clipped  # the lid floor stops the Z stage
        info["platform_clipped"] = platform.reshape(-1)
        return self._observation(), float(reward), bool(success), bool(truncated), info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self.microscope.rgb()

    def close(self):
        for camera in (self._policy_camera, self._full_camera):
            if camera is not None:
                camera.close()
        self._policy_camera = self._full_camera = None

    # ------------------------------------------------------------------------------------ helpers
    def _route_position(self) -> float:
        return float(self.task.route.project(self.twin.robot_pose()[:2]))

    def _goal_distance(self) -> float:
        return float(np.hypot(*(self.twin.robot_pose()[:2] - self.task.goal_mm)))

    def _observation(self) -> dict:
        # The physics runs in float64; observations are float32 (what learning code expects; it
        # resolves these millimetre values to better than 0.01 µm), the wall distance clipped to
        # its finite bound.
        obs = {}
        if self.obs_mode in ("state", "both"):
            obs["robot_pose"] = self.twin.robot_pose().astype(np.float32)
            obs["tips"] = self.twin.tips_mm().astype(np.float32)
            obs["goal"] = self.task.goal_mm.astype(np.float32)
            wall = np.clip(self._wall_distance(), -WALL_DISTANCE_BOUND_MM, WALL_DISTANCE_BOUND_MM)
            obs["wall_distance"] = np.array([wall], dtype=np.float32)
        if self.obs_mode in ("pixels", "both"):
            obs["pixels"] = self.policy_camera.rgb()
        return obs

    def _wall_distance(self) -> float:
        """The robot's wall clearance, computed once per simulated instant (obs and info share it)."""
        if self._clearance_at != self.twin.time_s:
            self._clearance, self._clearance_at = self.twin.wall_clearance_mm(), self.twin.time_s
        return self._clearance

    def _info(self, contact: bool | None = None, goal_distance: float | None = None) -> dict:
        if self.magnetic_info:
            wrench = self.twin.magnetic_wrench()  # refreshes the kinematics too
        else:
            # The kinematics at the stepped state all the same: renderers and observers read the
            # poses in mjData (mj_step leaves them at the start of its last step).
            mujoco.mj_kinematics(self.twin.model, self.twin.data)
        contact = self.twin.wall_contacts() > 0 if contact is None else contact
        goal_distance = self._goal_distance() if goal_distance is None else goal_distance
        info = {
            "robot_pose": self.twin.robot_pose(),
            "tips": self.twin.tips_mm(),
            "wall_distance_mm": self._wall_distance(),
            "contact": bool(contact),
            "collisions": self._collisions,
            "goal_distance_mm": goal_distance,
            "success": goal_distance <= self.reward_config.success_tolerance_mm,
        }
        if self.magnetic_info:
            info["vertical_force_uN"] = wrench.vertical_force_uN
            info["pitch_torque_uNmm"] = wrench.pitch_torque_uNmm
        info["lifted"] = self.twin.off_lid()
        info["time_s"] = self.twin.time_s
        return info
