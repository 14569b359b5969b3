"""One trial of the study: a synthetic operator, the autonomous planner and an authority policy
share the two arms through the blending law, with haptic feedback and grip-force intent.

Per control step (30 Hz):

1. the pilot proposes u_robot (2, 4) from the plan;
2. the haptic force per arm (repulsion from the wall + (1 − α) · guidance to the path) acts on the
   operator's hands; the operator, who sees the robot through the microscope with its own delay and
   noise, answers with u_human (2, 4) and its grip forces;
3. the FSR sensors read the grip forces; the intent pipeline gives [F, ΔF, σ] per hand;
4. the policy sets α from the context (intent features, safety metrics [IoU, d_min], state);
5. u = α·u_robot + (1 − α)·u_human per arm (α bounded to [0, 0.9]) drives the environment.

The safety IoU comes from the geometric occlusion estimate (``render.occlusion``), the robot's
visible footprint against its silhouette, so trials run without rendering.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bicast_sim.authority import AuthorityContext
from bicast_sim.control.autonomy import AutonomousPilot, goal_for_plan
from bicast_sim.control.blending import blend
from bicast_sim.control.haptics import haptic_force, haptic_inputs
from bicast_sim.operators.fsr import FsrCalibration, FsrSensor, IntentPipeline
from bicast_sim.render.occlusion import visible_iou
from bicast_sim.study.metrics import TrialMetrics, corrective_effort, override_grip_time_s, trial_metrics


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

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class TrialResult:
    metrics: TrialMetrics
    corrective_effort_mm_s: float
    override_grip_time_s: float
    log: dict
    left_arm_over: str


def run_trial(env, operator, policy, calibration: FsrCalibration, seed: int, costmap=None) -> TrialResult:
    """Run one episode of ``env`` (a ``NavigateEnv`` whose ``left_arm_over`` suits its task) with the
    given operator (``reset()``, ``act(observation)``) and authority policy (``reset()``,
    ``act(context)``)."""
    from bicast_sim.operators.human import OperatorObservation

    base = env.unwrapped
    obs, info = env.reset(seed=seed)
    twin, dt = base.twin, base.control_dt_s
    pilot = AutonomousPilot(twin, goal_for_plan(base.task), costmap=costmap)
    operator.reset()
    policy.reset()
    sensor = FsrSensor(seed=seed)
    intent = IntentPipeline(calibration)
    alpha = np.asarray(policy.act(_context(info, np.zeros((2, 3)), 1.0)), dtype=float)
    log = TrialLog()
    terminated = truncated = False
    while not (terminated or truncated):
        u_robot = pilot.command(dt)
        h_in = haptic_inputs(twin, pilot.path)
        haptic = haptic_force(h_in.distance_mm, h_in.normal, h_in.path_error_mm, np.clip(alpha, 0.0, 1.0))
        action = operator.act(
            OperatorObservation(
                time_s=info["time_s"],
                robot_pose=info["robot_pose"],
                tips_mm=info["tips"],
                haptic_force_N=haptic.total_N,
                u_robot=u_robot,
                alpha=alpha,
                decision_point=_at_decision_point(base, info),
                haptic_repulsion_N=haptic.repulsion_N,
            )
        )
        sample = intent.update(sensor.read(action.grip_force_N, dt))
        iou = visible_iou(twin)
        alpha = np.asarray(policy.act(_context(info, sample.features, iou)), dtype=float)
        command = blend(u_robot, action.u_human, alpha).command
        _, _, terminated, truncated, info = env.step(command.reshape(-1))
        log.time_s.append(info["time_s"])
        log.robot_pose.append(info["robot_pose"])
        log.tips_mm.append(info["tips"])
        log.alpha.append(np.clip(alpha, 0.0, 0.9))
        log.u_robot.append(u_robot)
        log.u_human.append(action.u_human)
        log.grip_N.append(action.grip_force_N)
        log.intent.append(sample.intent_smoothed)
        log.haptic_N.append(haptic.total_N)
        log.iou.append(iou)
        log.wall_distance_mm.append(info["wall_distance_mm"])
        log.contact.append(info["contact"])
    a = log.arrays()
    metrics = trial_metrics(a["time_s"], a["robot_pose"][:, :2], a["contact"], bool(info["success"]))
    return TrialResult(
        metrics=metrics,
        corrective_effort_mm_s=corrective_effort(a["u_human"], a["time_s"]),
        override_grip_time_s=override_grip_time_s(a["intent"], a["time_s"]),
        log=a,
        left_arm_over=base.left_arm_over,
    )


# The operator treats the robot as at a decision point within these distances (mm) of a bifurcation
# still ahead, or of the goal (free parameters of the grip rule, see operators.human).
DECISION_RADIUS_MM = 1.5
GOAL_RADIUS_MM = 3.0


def _at_decision_point(env, info: dict) -> bool:
    if info["goal_distance_mm"] < GOAL_RADIUS_MM:
        return True
    route, pose = env.task.route, info["robot_pose"]
    s = route.project(pose[:2])
    for name in route.bifurcations:
        p = np.asarray(env.task.phantom.graph.nodes[name]["pos"], dtype=float)
        if route.project(p) >= s and np.hypot(*(p - pose[:2])) < DECISION_RADIUS_MM:
            return True
    return False


def _context(info: dict, features: np.ndarray, iou: float) -> AuthorityContext:
    return AuthorityContext(
        time_s=info["time_s"],
        goal_distance_mm=info["goal_distance_mm"],
        robot_pose=info["robot_pose"],
        tips_mm=info["tips"],
        intent_features=features,
        safety=np.array([iou, info["wall_distance_mm"]]),
    )
