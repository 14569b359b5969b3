"""Control: the path planner (distance-transform costmap → minimum-cost centerline → dual-tip
waypoints) and its checks. Lengths in mm, microscope frame (x right, y up)."""

from bicast_sim.control.costmap import Costmap, PlanningGrid, traversal_cost
from bicast_sim.control.planner import (
    ArmClearanceReport,
    ArmCollisionError,
    DualTipPlan,
    PlannedPath,
    PlanningError,
    check_arm_clearance,
    needs_replan,
    plan_path,
    tip_waypoints,
    tip_waypoints_for,
)

__all__ = [
    "ArmClearanceReport",
    "ArmCollisionError",
    "Costmap",
    "DualTipPlan",
    "PlannedPath",
    "PlanningError",
    "PlanningGrid",
    "check_arm_clearance",
    "needs_replan",
    "plan_path",
    "tip_waypoints",
    "tip_waypoints_for",
    "traversal_cost",
]
