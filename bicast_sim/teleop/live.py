"""The live loop: one person, the twin at real time, the microscope view and the twin panel's state
published every control step.

A ``LiveLoop`` owns a physics thread. Each trial it is given (``start``) runs through the study's own
``study.trial.run_trial``, so a live trial is logged and scored exactly like a benchmark trial: the
operator is a ``DeviceOperator`` whose gate paces the loop to wall time (``Pacer``: step k is taken
at k·dt / speed after the start, ``speed`` = 1 is real time), holds it while the trial is paused (the
simulated clock stops with it), and raises ``TrialAbandoned`` when the trial is given up. After every
control step an observer renders the microscope at the page's size, encodes it as JPEG and hands the
frame and the twin state (pose, tips, planned path, α, haptic force, grip and intent, contacts,
time) to ``publish``.

The live microscope is the project's ``render.Microscope`` with MuJoCo's offscreen multisampling off
(``model.vis.quality.offsamples = 0`` while its context is made, then restored): on the software
renderer of a CPU machine that cuts an 800 × 600 frame from ≈ 30 ms to ≈ 10 ms (mean pixel change
0.4 of 255), which is what lets physics, frame and JPEG fit in one 33 ms control interval. The
policy camera of the bicast network keeps the model's setting, as in its dataset.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import cv2
import numpy as np

from bicast_sim.env import NavigateEnv
from bicast_sim.env.arm_assignment import arm_assignment_for
from bicast_sim.errors import BicastError
from bicast_sim.operators.fsr import FsrCalibration, MeasuredGrip
from bicast_sim.render import Microscope
from bicast_sim.render.occlusion import visible_iou
from bicast_sim.render.policy_frames import FrameHistory, frame_size_for
from bicast_sim.study.benchmark import _policy
from bicast_sim.study.trial import run_trial
from bicast_sim.teleop.devices import OVERRIDE_GRIP_N, REST_GRIP_N, DeviceOperator

log = logging.getLogger(__name__)

# Lateness (s) beyond which the pacer drops the lost time instead of catching up (3 control steps).
MAX_LAG_S = 0.1
# Frames per second sent however late the loop runs (below this the view is no longer live).
MIN_FPS = 10.0
# Conditions a person can drive under (study.benchmark.CONDITIONS) plus 'module:Class' policies.
LIVE_CONDITIONS = ("manual", "fixed", "discrete", "bicast", "oracle")


class TeleopError(BicastError, RuntimeError):
    """A teleoperation request that cannot be served (the message says what to do instead)."""


class TrialAbandoned(Exception):
    """Raised inside the physics thread when the running trial is given up (nothing is recorded)."""


@dataclass(frozen=True)
class LiveConfig:
    """The live view and pacing.

    width_px × height_px: the microscope frame sent to the page (the issue asks ≥ 800 × 600).
    jpeg_quality: 0-100 (OpenCV's scale). speed: simulated seconds per wall second; 1 is real time,
    more only for tests and demonstrations (frames are then rendered at most ``max_fps`` a second).
    max_fps: ceiling of the frame rate sent (the control rate, 30 Hz).
    """

    width_px: int = 800
    height_px: int = 600
    jpeg_quality: int = 80
    speed: float = 1.0
    max_fps: float = 30.0

    def __post_init__(self) -> None:
        for name in ("width_px", "height_px"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 16:
                raise ValueError(f"LiveConfig.{name} must be an integer ≥ 16, got {value!r}")
        if not (isinstance(self.jpeg_quality, int) and 1 <= self.jpeg_quality <= 100):
            raise ValueError(f"LiveConfig.jpeg_quality must be in 1-100, got {self.jpeg_quality!r}")
        for name in ("speed", "max_fps"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and 0 < value <= 100):
                raise ValueError(f"LiveConfig.{name} must be in (0, 100], got {value!r}")


def live_microscope(twin, width_px: int, height_px: int):
    """A ``Microscope`` for the live view, its GL context made without multisampling (see the
    module docstring); call in the thread that will render."""

    microscope = Microscope(twin, width_px, height_px, multisamples=0)
    microscope.renderer  # noqa: B018 - makes the context now, in this thread
    return microscope


class Pacer:
    """Wall-clock pacing of simulated time, with pause and abandon.

    ``wait(sim_time_s)`` returns when the wall clock reaches the start + (sim − sim at start)/speed;
    while paused it blocks, and on resuming the schedule restarts from the current step (no burst of
    catch-up steps). Late steps (the loop over budget) are not waited for; a step more than
    ``MAX_LAG_S`` late (a stall: a policy loading, the CPU taken) restarts the schedule there, so the
    operator never sees the robot race to catch up."""

    def __init__(self, speed: float = 1.0):
        self.speed = float(speed)
        self._cv = threading.Condition()
        self._paused: str | None = None
        self._abandon = False
        self._origin: tuple[float, float] | None = None  # (wall s, sim s)
        self.lag_s = 0.0  # how late the last step started (s)

    def restart(self) -> None:
        with self._cv:
            self._origin, self._abandon, self._paused = None, False, None

    def pause(self, reason: str) -> None:
        with self._cv:
            self._paused = reason
            self._cv.notify_all()

    def resume(self) -> None:
        with self._cv:
            self._paused = None
            self._origin = None  # re-anchored at the next step
            self._cv.notify_all()

    def abandon(self) -> None:
        with self._cv:
            self._abandon = True
            self._cv.notify_all()

    @property
    def paused(self) -> str | None:
        return self._paused

    def wait(self, sim_time_s: float) -> None:
        with self._cv:
            while self._paused is not None and not self._abandon:
                self._cv.wait(0.5)
            if self._abandon:
                raise TrialAbandoned()
            now = time.perf_counter()
            if self._origin is None:
                self._origin = (now, sim_time_s)
            due = self._origin[0] + (sim_time_s - self._origin[1]) / self.speed
            self.lag_s = max(0.0, now - due)
            if self.lag_s > MAX_LAG_S:  # a stall: drop the lost time rather than race to catch up
                self._origin, due = (now, sim_time_s), now
            while now < due and not self._abandon and self._paused is None:
                self._cv.wait(due - now)
                now = time.perf_counter()
            if self._abandon:
                raise TrialAbandoned()
        if self._paused is not None:
            self.wait(sim_time_s)


class SwitchablePolicy:
    """An authority policy that can be changed between two control steps (``switch``): the new one
    is made on the physics thread (``make(name)``), reset, and acts from the next step on.

    What the current policy reads is provided here, only while it reads it: the occlusion IoU
    (``render.occlusion.visible_iou``) and the policy-camera frame window
    (``render.policy_frames.FrameHistory``, pushed after each step as ``study.trial`` does; a switch
    starts the window anew, padded with its first frame as at an episode start). So free driving
    under manual control renders no policy frames."""

    name = "live"
    uses_occlusion = False  # computed here when the current policy needs it
    uses_frames = False

    def __init__(self, make: Callable[[str], object], condition: str, env):
        self._make, self.env = make, env
        self._cache: dict[str, object] = {}
        self.condition = condition
        self._pending: str | None = None
        self._lock = threading.Lock()
        self.current = self._get(condition)
        self._window = None
        self.history: list[tuple[float, str]] = [(0.0, condition)]  # (simulated s, condition)

    def _get(self, condition: str):
        if condition not in self._cache:
            self._cache[condition] = self._make(condition)
        return self._cache[condition]

    def switch(self, condition: str) -> None:
        with self._lock:
            self._pending = condition

    def reset(self) -> None:
        self.current.reset()
        self._window = None

    def act(self, context):

        with self._lock:
            pending, self._pending = self._pending, None
        if pending is not None and pending != self.condition:
            self.current = self._get(pending)
            self.current.reset()
            if self._window is not None:
                self._window.close()  # its camera's GL context, if it rendered its own
            self.condition, self._window = pending, None
            self.history.append((float(context.time_s), pending))
            log.info("authority switched to %s at t = %.2f s", pending, context.time_s)
        policy, changes = self.current, {}
        if getattr(policy, "uses_occlusion", True):
            changes["safety"] = np.array([visible_iou(self.env.twin), context.safety[1]])
        if getattr(policy, "uses_frames", False):
            if self._window is None:
                self._window = FrameHistory(getattr(policy, "window", 4), frame_size_for(policy))
            changes["frames"] = self._window.push(self.env)
        return policy.act(replace(context, **changes) if changes else context)


def make_policy(condition: str, task):
    """The authority policy of ``condition`` for ``task`` (as the benchmark makes it)."""

    if condition not in LIVE_CONDITIONS and ":" not in condition:
        raise TeleopError(
            f"unknown condition {condition!r}: use {', '.join(LIVE_CONDITIONS)} or 'module:Class'"
        )
    return _policy(condition, task)


@dataclass(frozen=True)
class TrialRequest:
    """One trial to run: ``task`` and ``condition`` (``switchable``: the condition may change live),
    the env seed, an identity ``key``, what to call with the ``TrialResult`` or on abandon, and the
    plant and perception it runs with (the benchmark's settings, for side-by-side studies)."""

    task: str
    condition: str
    seed: int
    key: str
    switchable: bool = False
    phantom: str | None = None
    on_done: Callable | None = None
    on_abandoned: Callable | None = None
    label: str = ""
    # The physics (NavigateEnv's plant: "nominal" or a drawn PlantParams) and what the pilot and
    # the policies see of the robot (study.trial.run_trial's perception: truth, tracker, model).
    plant: object = "nominal"
    perception: str = "truth"


class LiveLoop:
    """The physics thread of a teleoperation session (see the module docstring).

    ``publish(message: dict, jpeg: bytes | None)`` is called from the physics thread: a frame
    message with its JPEG, or a control message (trial start, result) with None."""

    def __init__(self, device, publish, config: LiveConfig | None = None):
        self.device, self.publish = device, publish
        self.config = config = config or LiveConfig()
        self.pacer = Pacer(config.speed)
        self._requests: list[TrialRequest] = []
        self._cv = threading.Condition()
        self._stop = False
        self.running: TrialRequest | None = None
        self.policy: SwitchablePolicy | None = None
        self.env_dt_s = 1.0 / 30.0
        self.sim_time_s = 0.0  # simulated time of the running trial's latest step (s)
        self.stats = LoopStats()
        self._thread = threading.Thread(target=self._run, name="bicast-physics", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ requests (any thread)
    def start(self, request: TrialRequest) -> None:
        with self._cv:
            if self.running is not None or self._requests:
                raise TeleopError(
                    f"trial {(self.running or self._requests[0]).key} is still running: "
                    "finish or abandon it first"
                )
            self._requests.append(request)
            self._cv.notify_all()

    def abandon(self) -> None:
        self.pacer.abandon()

    def pause(self, reason: str) -> None:
        """Hold the running trial (its simulated clock stops); the page is told why."""
        if self.running is not None:
            self.pacer.pause(reason)
            self.publish({"type": "paused", "reason": reason}, None)

    def resume(self) -> None:
        if self.pacer.paused is not None:
            self.pacer.resume()
            self.publish({"type": "resumed"}, None)

    def switch(self, condition: str) -> None:
        if self.running is None or self.policy is None:
            raise TeleopError("no trial is running whose condition could change")
        if not self.running.switchable:
            raise TeleopError(
                f"trial {self.running.key} belongs to the study: its condition is fixed"
            )
        if condition not in LIVE_CONDITIONS and ":" not in condition:
            raise TeleopError(
                f"unknown condition {condition!r}: use {', '.join(LIVE_CONDITIONS)} or 'module:Class'"
            )
        self.policy.switch(condition)

    def close(self) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify_all()
        self.pacer.abandon()
        self._thread.join(timeout=10)

    # ------------------------------------------------------------------ physics thread
    def _run(self) -> None:
        while True:
            with self._cv:
                while not self._requests and not self._stop:
                    self._cv.wait()
                if self._stop:
                    return
                request = self._requests.pop(0)
                self.running = request
            try:
                result = self._trial(request)
            except TrialAbandoned:
                log.warning("trial %s abandoned: nothing of it is recorded", request.key)
                self.publish({"type": "abandoned", "key": request.key}, None)
                result = None
            except Exception as exc:  # report it on the page; the loop stays up
                log.exception("trial %s failed", request.key)
                self.publish({"type": "notice", "level": "error", "message": str(exc)}, None)
                result = None
            try:  # still ``running`` while the trial is recorded
                if result is not None and request.on_done:
                    request.on_done(request, result)
                elif result is None and request.on_abandoned:
                    request.on_abandoned(request)
            except Exception as exc:
                log.exception("recording trial %s failed", request.key)
                message = f"recording trial {request.key} failed: {exc}"
                self.publish({"type": "notice", "level": "error", "message": message}, None)
            with self._cv:
                self.running = None
                self.policy = None

    def _trial(self, request: TrialRequest):

        left_over = arm_assignment_for(request.task, request.phantom)
        env = NavigateEnv(
            task=request.task,
            phantom=request.phantom,
            left_arm_over=left_over,
            plant=request.plant,
            antialiasing=False,  # policy frames as the study's trials render them
        )
        cfg = self.config
        self.env_dt_s = env.control_dt_s
        microscope = live_microscope(env.twin, cfg.width_px, cfg.height_px)
        if request.switchable:
            policy = SwitchablePolicy(lambda c: make_policy(c, env.task), request.condition, env)
            self.policy = policy
        else:
            policy = make_policy(request.condition, env.task)
        self.pacer.restart()
        self.sim_time_s = 0.0
        frames = _FrameSender(self, env, microscope, request)
        operator = DeviceOperator(self.device, gate=frames.gate)
        try:
            return run_trial(
                env,
                operator,
                policy,
                FsrCalibration((REST_GRIP_N,) * 2, (OVERRIDE_GRIP_N,) * 2),
                seed=request.seed,
                observers=(frames.observe,),
                perception=request.perception,
                sensor=MeasuredGrip(),
            )
        finally:
            microscope.close()
            env.close()


@dataclass
class LoopStats:
    """What the loop cost: control steps, CPU of the physics thread (s, ``time.thread_time``) and
    wall time (s) spent stepping, rendering and encoding, frames published."""

    steps: int = 0
    frames: int = 0
    cpu_s: float = 0.0
    busy_wall_s: float = 0.0
    render_s: float = 0.0

    def as_dict(self) -> dict:
        n = max(self.steps, 1)
        return {
            "steps": self.steps,
            "frames": self.frames,
            "cpu_ms_per_step": 1e3 * self.cpu_s / n,
            "busy_ms_per_step": 1e3 * self.busy_wall_s / n,
            "render_encode_ms_per_frame": 1e3 * self.render_s / max(self.frames, 1),
        }


class _FrameSender:
    """The gate (pacing) and the step observer of one live trial: renders and publishes frames."""

    def __init__(self, loop: LiveLoop, env, microscope, request: TrialRequest):
        self.loop, self.env, self.microscope, self.request = loop, env, microscope, request
        self.seq = 0
        self.path_sent = None
        self.last_frame_wall = -math.inf
        self.seq_shown = None  # the input sequence number of the last frame published
        self.step_started: tuple[float, float] | None = None

    def gate(self, obs) -> None:
        if self.seq == 0 and self.step_started is None:
            self._publish_frame(None, None)  # the start pose, before the first command
        if self.step_started is not None:  # close the accounting of the step just taken
            self._account()
        self.loop.sim_time_s = obs.time_s
        self.loop.pacer.wait(obs.time_s)
        self.step_started = (time.thread_time(), time.perf_counter())

    def _account(self) -> None:
        cpu0, wall0 = self.step_started
        stats = self.loop.stats
        stats.steps += 1
        stats.cpu_s += time.thread_time() - cpu0
        stats.busy_wall_s += time.perf_counter() - wall0
        self.step_started = None

    def observe(self, env, loop, step, iou, policy) -> None:
        self.seq += 1
        path = loop.pilot.path
        if path is not self.path_sent:
            self.path_sent = path
            self.loop.publish(
                {
                    "type": "path",
                    "key": self.request.key,
                    "path_mm": np.round(path.points_mm, 3).tolist(),
                },
                None,
            )
        # A frame at most every 1/max_fps; when the loop runs late (a loaded CPU) frames are skipped
        # before physics steps are, down to MIN_FPS, so that the simulated clock keeps real time.
        # The first step of a new input is always shown: that frame is the operator's latency.
        since = time.perf_counter() - self.last_frame_wall
        on_time = self.loop.pacer.lag_s < self.loop.env_dt_s
        seq = getattr(self.loop.device, "applied_seq", None)
        if (
            step.terminated
            or step.truncated
            or (seq != self.seq_shown and since >= 0.5 / self.loop.config.max_fps)
            or (since >= 0.9 / self.loop.config.max_fps and on_time)
            or since >= 1.0 / MIN_FPS
        ):
            self.seq_shown = seq
            self._publish_frame(loop, step)
        if step.terminated or step.truncated:
            self._account()

    def _publish_frame(self, loop, step) -> None:
        t0 = time.perf_counter()
        rgb = self.microscope.rgb()
        ok, jpeg = cv2.imencode(
            ".jpg", rgb[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, self.loop.config.jpeg_quality]
        )
        stats = self.loop.stats
        stats.render_s += time.perf_counter() - t0
        stats.frames += 1
        self.last_frame_wall = time.perf_counter()
        self.loop.publish(self._state(loop, step), jpeg.tobytes() if ok else None)

    def _state(self, loop, step) -> dict:
        env, request = self.env, self.request
        twin = env.twin
        policy = self.loop.policy
        state = {
            "type": "frame",
            "key": request.key,
            "label": request.label,
            "task": request.task,
            "condition": policy.condition if policy is not None else request.condition,
            "seq": self.seq,
            "input_seq": getattr(self.loop.device, "applied_seq", None),
            "t": round(twin.time_s, 4),
            "pose": np.round(twin.robot_pose(), 4).tolist(),
            "tips": np.round(twin.tips_mm(), 4).tolist(),
            "goal": np.round(env.task.goal_mm, 3).tolist(),
            "paused": self.loop.pacer.paused,
            "rumble": np.round(getattr(self.loop.device, "rumble", np.zeros(2)), 3).tolist(),
        }
        if step is None:
            state.update(alpha=[0.0, 0.0], haptic_N=[[0, 0], [0, 0]], grip_N=[0, 0])
            state.update(intent=[0, 0], contact=False, collisions=0, done=False)
            state.update(wall_distance_mm=None, goal_distance_mm=None, success=False)
            return state
        info = step.info
        state.update(
            alpha=np.round(step.alpha, 3).tolist(),
            haptic_N=np.round(step.haptic.total_N, 3).tolist(),
            grip_N=np.round(step.action.grip_force_N, 3).tolist(),
            intent=np.round(step.intent.intent_smoothed, 3).tolist(),
            contact=bool(info["contact"]),
            collisions=int(info["collisions"]),
            wall_distance_mm=round(float(info["wall_distance_mm"]), 3),
            goal_distance_mm=round(float(info["goal_distance_mm"]), 3),
            success=bool(info["success"]),
            done=bool(step.terminated or step.truncated),
        )
        return state
