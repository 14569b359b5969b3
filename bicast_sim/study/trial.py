"""One trial of the study: a synthetic operator, the autonomous planner and an authority policy
share the two arms (``operators.shared_control``: pilot, haptics, operator, FSR intent, blending);
the policy sets α each control step from the context (intent features, safety metrics [IoU, d_min],
state), and the trial is logged and scored.

What the controller knows about the robot comes from one pose estimator (``perception.estimators``,
``perception=``): the pilot's pose (its tracking and its replanning trigger) and the policy's safety
stream [IoU, d_min] and pose alike.

- ``"truth"``: the twin's pose and wall clearance, the geometric occlusion IoU (``render.occlusion``);
  no rendering, no delay (the behaviour from before the estimators, bit for bit).
- ``"tracker"``: the RGB tracker on the microscope rendered every control step, with the camera's
  and the processing latency (slow: it renders and tracks each step).
- ``"model"``: the perception model fitted to the tracker (its errors, losses and latency), no
  rendering.

The log keeps the truth (``robot_pose``, ``iou``, ``wall_distance_mm``) and, beside it, what was
perceived: ``perceived_pose``, ``perceived_iou``, ``perceived_wall_distance_mm``,
``perception_status`` (index into ``perception.estimators.STATUSES``) and
``perception_frame_time_s`` (capture time of the frame the controller used).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bicast_sim.authority import AuthorityContext
from bicast_sim.authority.guard import PolicyGuard, PolicyTimeout, check_timeout
from bicast_sim.operators.fsr import FsrCalibration
from bicast_sim.operators.shared_control import SharedControlLoop
from bicast_sim.perception.estimators import (
    ESTIMATORS,
    STATUSES,
    CalibrationError,
    make_estimator,
)
from bicast_sim.render.occlusion import visible_iou
from bicast_sim.render.policy_frames import FrameHistory, frame_size_for
from bicast_sim.study.metrics import (
    TrialMetrics,
    corrective_effort,
    count_contact_events,
    override_grip_time_s,
    trial_metrics,
)


@dataclass
class TrialLog:
    """Per-control-step arrays of one trial (SI-ish units in the names)."""

    time_s: list = field(default_factory=list)
    robot_pose: list = field(default_factory=list)
    tips_mm: list = field(default_factory=list)
    alpha: list = field(default_factory=list)
    u_robot: list = field(default_factory=list)
    u_human: list = field(default_factory=list)
    grip_N: list = field(default_factory=list)
    intent: list = field(default_factory=list)
    haptic_N: list = field(default_factory=list)
    iou: list = field(default_factory=list)
    wall_distance_mm: list = field(default_factory=list)
    contact: list = field(default_factory=list)
    perceived_pose: list = field(default_factory=list)
    perceived_iou: list = field(default_factory=list)
    perceived_wall_distance_mm: list = field(default_factory=list)
    perception_status: list = field(default_factory=list)
    perception_frame_time_s: list = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class TrialResult:
    metrics: TrialMetrics
    corrective_effort_mm_s: float
    override_grip_time_s: float
    log: dict
    left_arm_over: str
    failure: str | None = None  # why the trial stopped early (a policy timeout), else None


def check_policy_timeout(timeout_s) -> float:
    """A per-step policy time limit (s): > 0, ``math.inf`` for none."""
    return check_timeout(timeout_s)


def run_trial(
    env,
    operator,
    policy,
    calibration: FsrCalibration,
    seed: int,
    costmap=None,
    observers=(),
    perception: str = "truth",
    calibration_error: CalibrationError | None = None,
    sensor=None,
    policy_timeout_s: float = math.inf,
) -> TrialResult:
    """Run one episode of ``env`` (a ``NavigateEnv`` whose ``left_arm_over`` suits its task) with the
    given operator (``reset()``, ``act(observation)``) and authority policy (``reset()``,
    ``act(context)``), the pilot and the policy seeing the robot through the ``perception``
    estimator ("truth", "tracker" or "model"; its noise seeded by ``seed``) with the microscope's
    ``calibration_error`` (default: the env's plant's camera registration error, ``env.plant.camera``,
    for every mode but "truth", which is the simulator's own pose). Each of ``observers`` is called after every control step
    as ``observer(env, loop, step, iou, policy)`` (the loop's ``SharedStep``, the true IoU; e.g. the
    rerun twin recorder or the twin stream of ``bicast_sim.viz``); observers must not change the
    trial. ``sensor`` reads the grip (``SharedControlLoop``: default the simulated FSR;
    ``MeasuredGrip()`` for a person's device, ``bicast_sim.teleop``).

    The policy runs under ``authority.guard.PolicyGuard``: a call longer than ``policy_timeout_s``
    ends the trial, which is then failed (``failure`` says why; its metrics are NaN and success
    False); an exception or an answer that is not two finite real α is a ``PolicyError``."""
    if perception not in ESTIMATORS:
        raise ValueError(f"perception must be one of {ESTIMATORS}, got {perception!r}")
    guarded = PolicyGuard(policy, policy_timeout_s)
    try:
        return _run(
            env,
            operator,
            guarded,
            calibration,
            seed,
            costmap,
            observers,
            perception,
            calibration_error,
            sensor,
        )
    except PolicyTimeout as exc:
        return _failed_result(env, exc, guarded)


def _run(
    env,
    operator,
    guarded,
    calibration,
    seed,
    costmap,
    observers,
    perception,
    calibration_error,
    sensor,
):
    policy = guarded.policy
    base = env.unwrapped
    guarded.log = log = TrialLog()
    _, info = env.reset(seed=seed)
    needs_iou = getattr(policy, "uses_occlusion", True)
    if calibration_error is None and perception != "truth":
        calibration_error = base.plant.camera
    # "truth" computes the IoU only for policies that read it (manual, fixed, discrete do not).
    estimator = make_estimator(
        perception, base, seed=seed, needs_iou=needs_iou, calibration_error=calibration_error
    )
    estimator.start(info)
    # Frames only for policies that read them (a 224-px frame costs ~3.7 ms on software GL, 128 px
    # ~2.0 ms), from the same policy camera and window as the authority dataset
    # (render.policy_frames), at the size the policy asks for.
    window = (
        FrameHistory(getattr(policy, "window", 4), frame_size_for(policy))
        if getattr(policy, "uses_frames", False)
        else None
    )
    try:
        loop = SharedControlLoop(
            base,
            operator,
            calibration,
            seed,
            info,
            costmap=costmap,
            pose_source=estimator.pose_mm,
            sensor=sensor,
        )
        guarded.reset()
        alpha = guarded.act(
            _context(estimator.context_info(info), loop.features, 1.0, window, base)
        )
        done = False
        while not done:
            step = loop.step(alpha)
            info = step.info
            done = step.terminated or step.truncated
            seen = estimator.observe(info)
            # The true geometric IoU for the log, from the estimator where it computed it this step.
            if estimator.last_true_iou is not None:
                iou = estimator.last_true_iou if needs_iou else float("nan")
            else:
                iou = visible_iou(base.twin) if needs_iou else float("nan")
            log.time_s.append(info["time_s"])
            log.robot_pose.append(info["robot_pose"])
            log.tips_mm.append(info["tips"])
            log.alpha.append(step.alpha)
            log.u_robot.append(step.u_robot)
            log.u_human.append(step.action.u_human)
            log.grip_N.append(step.action.grip_force_N)
            log.intent.append(step.intent.intent_smoothed)
            log.haptic_N.append(step.haptic.total_N)
            log.iou.append(iou)
            log.wall_distance_mm.append(info["wall_distance_mm"])
            log.contact.append(info["contact"])
            log.perceived_pose.append(seen.pose)
            log.perceived_iou.append(seen.iou)
            log.perceived_wall_distance_mm.append(seen.d_min_mm)
            log.perception_status.append(STATUSES.index(seen.status))
            log.perception_frame_time_s.append(seen.frame_time_s)
            for observe in observers:
                observe(base, loop, step, iou, policy)
            alpha = guarded.act(
                _context(estimator.context_info(info), step.intent.features, seen.iou, window, base)
            )
    finally:
        estimator.close()
        if window is not None:
            window.close()
    a = log.arrays()
    metrics = trial_metrics(
        a["time_s"], a["robot_pose"][:, :2], a["contact"], bool(info["success"])
    )
    return TrialResult(
        metrics=metrics,
        corrective_effort_mm_s=corrective_effort(a["u_human"], a["time_s"]),
        override_grip_time_s=override_grip_time_s(a["intent"], a["time_s"]),
        log=a,
        left_arm_over=base.left_arm_over,
    )


def _failed_result(env, exc: PolicyTimeout, guarded: PolicyGuard) -> TrialResult:
    """A trial the policy stopped: the log up to there, NaN metrics, no success."""
    a = guarded.log.arrays() if hasattr(guarded, "log") else TrialLog().arrays()
    contact = np.asarray(a["contact"], dtype=bool)
    nan = float("nan")
    metrics = TrialMetrics(
        completion_time_s=nan,
        path_length_cm=nan,
        avg_speed_cm_s=nan,
        collisions=count_contact_events(contact) if contact.size else 0,
        ldlj=nan,
        success=False,
    )
    return TrialResult(
        metrics=metrics,
        corrective_effort_mm_s=nan,
        override_grip_time_s=nan,
        log=a,
        left_arm_over=env.unwrapped.left_arm_over,
        failure=f"policy timeout: {exc}",
    )


def _context(
    info: dict, features: np.ndarray, iou: float, window: FrameHistory | None = None, env=None
) -> AuthorityContext:
    return AuthorityContext.from_info(
        info, features, iou, None if window is None else window.push(env)
    )
