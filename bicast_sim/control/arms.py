"""The two manipulators along a dual-tip plan: their clearance from each other and their travel,
which robot end each holds, and when the robot has strayed from its path (mm)."""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import numpy as np

from bicast_sim.control.costmap import Costmap
from bicast_sim.control.path import PlannedPath
from bicast_sim.control.tips import DualTipPlan, trap_tips
from bicast_sim.errors import BicastError
from bicast_sim.physics.manipulator import shaft_directions

log = logging.getLogger(__name__)


class ArmCollisionError(BicastError, RuntimeError):
    """The two manipulators would collide or leave their travel along a dual-tip plan."""

    def __init__(self, report: ArmClearanceReport):
        super().__init__(report.summary())
        self.report = report


# --------------------------------------------------------------------------------------------
# dual-arm clearance


@dataclass(frozen=True, eq=False)
class ArmClearanceReport:
    """How close the two arms come along a plan, and whether the tips stay inside their travel.

    Attributes:
        distance_mm: (M,) surface-to-surface distance between the arms at each sample (mm;
            negative = overlap): the smallest over tip–tip, tip–shaft and shaft–shaft.
        min_distance_mm: its minimum.
        worst_index: the sample where it is reached.
        min_clearance_mm: the required clearance (mm).
        travel_excess_mm: (M,) how far the worse tip is beyond its travel (mm; ≤ 0 inside).
        collision_ok: ``min_distance_mm ≥ min_clearance_mm``.
        travel_ok: every tip inside ±travel/2 of its home on every axis.
    """

    distance_mm: np.ndarray
    min_distance_mm: float
    worst_index: int
    min_clearance_mm: float
    travel_excess_mm: np.ndarray
    collision_ok: bool
    travel_ok: bool

    @property
    def ok(self) -> bool:
        return self.collision_ok and self.travel_ok

    def summary(self) -> str:
        text = (
            f"arms come within {self.min_distance_mm:.3f} mm of each other at sample "
            f"{self.worst_index} (required ≥ {self.min_clearance_mm} mm)"
        )
        if not self.travel_ok:
            worst = int(np.argmax(self.travel_excess_mm))
            text += (
                f"; a tip leaves the manipulators' travel by {self.travel_excess_mm[worst]:.3f} mm "
                f"at sample {worst}"
            )
        return text

    def raise_if_unsafe(self) -> None:
        """Raise :class:`ArmCollisionError` unless ``ok``."""
        if not self.ok:
            raise ArmCollisionError(self)


def segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Distances between 3D segments p0–p1 and q0–q1, row-wise over (M, 3) arrays (M,).

    The closest points by clamping the line–line parameters (Ericson, Real-Time Collision
    Detection, §5.1.9); degenerate (zero-length) segments are handled.
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e = np.sum(d1 * d1, axis=-1), np.sum(d2 * d2, axis=-1)
    b, c, f = np.sum(d1 * d2, axis=-1), np.sum(d1 * r, axis=-1), np.sum(d2 * r, axis=-1)
    eps = 1e-12
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > eps, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        s = np.where(a > eps, s, 0.0)
        t = np.where(e > eps, (b * s + f) / e, 0.0)
        # t out of [0, 1]: clamp it and recompute s for the clamped t.
        t_c = np.clip(t, 0.0, 1.0)
        s = np.where((t != t_c) & (a > eps), np.clip((b * t_c - c) / a, 0.0, 1.0), s)
        # q a point: the closest point of p to it.
        s = np.where((e <= eps) & (a > eps), np.clip(-c / a, 0.0, 1.0), s)
    t = t_c
    gap = (p0 + s[..., None] * d1) - (q0 + t[..., None] * d2)
    return np.linalg.norm(gap, axis=-1)


def arm_segments(
    tips_mm: np.ndarray, direction: np.ndarray, tip_length_mm: float, shaft_length_mm: float
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """(tip segment, shaft segment) of one arm at tip centres (M, 3): the tip magnet is vertical,
    ``tip_length_mm`` long; the shaft leaves its top along −``direction`` (the D axis towards the
    mount) for ``shaft_length_mm``."""
    half = np.array([0.0, 0.0, 0.5 * tip_length_mm])
    bottom, top = tips_mm - half, tips_mm + half
    return (bottom, top), (top, top - shaft_length_mm * np.asarray(direction, dtype=float))


def check_arm_clearance(
    plan: DualTipPlan,
    manipulator_config,
    home_mm: np.ndarray,
    tip_radius_mm: float = 0.5,
    shaft_radius_mm: float = 0.5,
    min_clearance_mm: float = 0.5,
    tip_length_mm: float = 2.0,
) -> ArmClearanceReport:
    """Check the two arms along a plan: clearance between them and the tips' travel.

    Each arm is a vertical tip capsule (axis ``tip_length_mm`` long, the tip magnet's 2 mm, radius
    ``tip_radius_mm``) and a shaft capsule (radius ``shaft_radius_mm``) from the magnet's top
    ``manipulator_config.shaft_length_mm`` up along −d̂ (``shaft_directions``: the left shaft rises
    towards −x, the right towards +x, at ``shaft_angle_deg``). At every sample the
    surface distance (3D segment–segment distance minus both radii) over tip–tip, tip–shaft and
    shaft–shaft pairs must be ≥ ``min_clearance_mm``. Travel: every tip within ±``travel_mm``/2 of
    its home (``bicast_sim.physics.model.tip_home_positions``, (2, 3) left then right) on X, Y, Z
    with the D axis at 0, as ``Twin.reset`` places them.

    Note that the arms cannot pass each other: where the robot heads within ~17° of −x (the left
    arm over the tail is then on the +x side) the shafts cross above the robot and collide.
    """

    home = np.asarray(home_mm, dtype=float).reshape(2, 3)
    directions = shaft_directions(manipulator_config)
    shaft_length = float(manipulator_config.shaft_length_mm)
    (lt0, lt1), (ls0, ls1) = arm_segments(
        plan.left_tips, directions[0], tip_length_mm, shaft_length
    )
    (rt0, rt1), (rs0, rs1) = arm_segments(
        plan.right_tips, directions[1], tip_length_mm, shaft_length
    )
    pairs = (
        (segment_distance(lt0, lt1, rt0, rt1), 2 * tip_radius_mm),
        (segment_distance(lt0, lt1, rs0, rs1), tip_radius_mm + shaft_radius_mm),
        (segment_distance(ls0, ls1, rt0, rt1), shaft_radius_mm + tip_radius_mm),
        (segment_distance(ls0, ls1, rs0, rs1), 2 * shaft_radius_mm),
    )
    distance = np.min(np.stack([dist - radii for dist, radii in pairs]), axis=0)
    worst = int(np.argmin(distance))
    half_travel = 0.5 * float(manipulator_config.travel_mm)
    offsets = np.stack([plan.left_tips - home[0], plan.right_tips - home[1]], axis=1)  # (M, 2, 3)
    excess = np.abs(offsets).max(axis=(1, 2)) - half_travel
    report = ArmClearanceReport(
        distance_mm=distance,
        min_distance_mm=float(distance[worst]),
        worst_index=worst,
        min_clearance_mm=float(min_clearance_mm),
        travel_excess_mm=excess,
        collision_ok=bool(distance[worst] >= min_clearance_mm),
        travel_ok=bool(np.all(excess <= 1e-9)),
    )
    if not report.ok:
        log.info("arm clearance: %s", report.summary())
    return report


# --------------------------------------------------------------------------------------------
# replanning


def needs_replan(path: PlannedPath, robot_pose, max_deviation_mm: float = 0.75) -> bool:
    """True when the robot centre (pose x, y in mm; yaw ignored) is more than
    ``max_deviation_mm`` from the path."""
    pose = np.asarray(robot_pose, dtype=float)
    return bool(path.distance_to(pose[:2]) > max_deviation_mm)


ARM_ASSIGNMENTS = ("tail", "head")  # which end of the robot the left arm holds


def assign_left_arm(plan: DualTipPlan, left_over: str) -> DualTipPlan:
    """The plan with the left arm over the robot's ``left_over`` end ("tail": as planned).

    The anti-parallel robot is the same after a half turn, so holding its head with the left arm is
    relabelling head and tail: the tips swap and the recorded heading turns by π.
    """
    if left_over not in ARM_ASSIGNMENTS:
        raise ValueError(f"left_over must be one of {ARM_ASSIGNMENTS}, got {left_over!r}")
    if left_over == "tail":
        return plan
    poses = plan.robot_poses.copy()
    poses[:, 2] += np.pi
    return dataclasses.replace(
        plan,
        robot_poses=poses,
        left_tips=plan.right_tips,
        right_tips=plan.left_tips,
        head_mm=plan.tail_mm,
        tail_mm=plan.head_mm,
    )


def choose_arm_assignment(
    plan: DualTipPlan, manipulator_config, home_mm, **check
) -> tuple[str, DualTipPlan, ArmClearanceReport]:
    """Try the left arm over the tail, then over the head; return the first assignment whose arms keep
    their clearance and travel along the whole plan (or, if neither does, the one with the larger
    minimum clearance, its report saying so)."""
    tried = []
    for left_over in ARM_ASSIGNMENTS:
        candidate = assign_left_arm(plan, left_over)
        report = check_arm_clearance(candidate, manipulator_config, home_mm, **check)
        if report.ok:
            return left_over, candidate, report
        tried.append((report.min_distance_mm, left_over, candidate, report))
    _, left_over, candidate, report = max(tried, key=lambda t: t[0])
    return left_over, candidate, report


def body_clearance_mm(
    costmap: Costmap, poses: np.ndarray, robot_length_mm: float = 4.0, robot_radius_mm: float = 0.6
) -> np.ndarray:
    """Clearance (M,) between the robot's capsule at each pose (M, 3) and the nearest wall (mm;
    negative where the body would cut into a wall), from the costmap's distance transform."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    half = 0.5 * robot_length_mm - robot_radius_mm
    s = np.linspace(-half, half, 9)
    axis = np.stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])], axis=1)
    points = poses[:, None, :2] + s[None, :, None] * axis[:, None, :]
    return costmap.distance_at(points).min(axis=1) - robot_radius_mm


def relax_tight_poses(
    plan: DualTipPlan,
    costmap: Costmap,
    robot_length_mm: float = 4.0,
    robot_radius_mm: float = 0.6,
    margin_mm: float = 0.1,
    max_shift_mm: float = 0.8,
    max_turn_deg: float = 25.0,
    smooth_mm: float = 0.6,
) -> DualTipPlan:
    """Move the robot poses that would cut a wall to their max-clearance pose (docs/notes/PHYSICS_NOTES.md: "in
    tight corners, the max-clearance pose instead"), and place the tips from them.

    In a turn tighter than the rod, both magnets on the path put the chord across the inner wall. For
    every pose with body clearance below ``margin_mm`` a grid search over a shift along the chord's
    normal (±``max_shift_mm``) and a turn (±``max_turn_deg``) finds the pose of largest clearance;
    the corrections are then smoothed along the plan (a moving average over ``smooth_mm`` of head
    arclength) so the tips do not jump. Poses with enough clearance stay on the path.
    """
    poses = plan.robot_poses.copy()
    clearance = body_clearance_mm(costmap, poses, robot_length_mm, robot_radius_mm)
    tight = np.flatnonzero(clearance < margin_mm)
    if tight.size == 0:
        return plan
    shifts = np.linspace(-max_shift_mm, max_shift_mm, 33)
    turns = np.radians(np.linspace(-max_turn_deg, max_turn_deg, 21))
    correction = np.zeros((len(poses), 3))
    # Every tight pose's grid (shift-major, as d in shifts for t in turns), scored in one call.
    x, y, yaw = (poses[tight, k][:, None] for k in range(3))
    normal = np.array([[-np.sin(a), np.cos(a)] for a in poses[tight, 2].tolist()])
    d, t = np.repeat(shifts, len(turns))[None, :], np.tile(turns, len(shifts))[None, :]
    grids = np.stack(
        np.broadcast_arrays(x + d * normal[:, :1], y + d * normal[:, 1:], yaw + t), axis=-1
    )
    scores = body_clearance_mm(costmap, grids.reshape(-1, 3), robot_length_mm, robot_radius_mm)
    n = grids.shape[1]
    for k, i in enumerate(tight):
        grid, score = grids[k], scores[k * n : (k + 1) * n]
        # Prefer the smallest change among the poses within 0.02 mm of the best clearance.
        best = score.max()
        near = np.flatnonzero(score >= best - 0.02)
        x0, y0, yaw0 = poses[i]
        change = np.hypot(grid[near, 0] - x0, grid[near, 1] - y0) + 0.5 * np.abs(
            grid[near, 2] - yaw0
        )
        correction[i] = grid[near[np.argmin(change)]] - poses[i]
    step = float(np.median(np.diff(plan.arclength_mm))) if len(plan) > 1 else 0.1
    width = max(1, round(smooth_mm / step))
    kernel = np.ones(2 * width + 1) / (2 * width + 1)
    smoothed = np.stack(
        [
            np.convolve(np.pad(correction[:, k], width, mode="edge"), kernel, mode="valid")
            for k in range(3)
        ],
        axis=1,
    )
    poses += smoothed
    left, right = trap_tips(poses, plan.reach_mm, plan.tip_height_mm)
    return dataclasses.replace(plan, robot_poses=poses, left_tips=left, right_tips=right)
