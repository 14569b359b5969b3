"""The robot's occlusion by the tips and shafts from geometry alone (no rendering).

The microscope looks straight down (orthographic), so what hides the robot is the top-down footprint
of each tip magnet (a disc of its radius) and of each shaft (the projection of a capsule along −d̂
from the magnet's top) lying above it. The visible part is the robot's footprint (a capsule) minus
their union; IoU(visible, silhouette) = visible area / silhouette area. Against the rendered
segmentation masks (``Microscope.robot_masks``) it agrees within 0.02 in IoU (the visible areas to
0.2 %; the rendered silhouette comes out ~2.5 % smaller than this analytic one, not yet explained;
tests/render/test_occlusion.py), at ~1 ms a call without any rendering (0.1 ms where no occluder
reaches the robot: the shapes are built once per configuration and only placed).
"""

from __future__ import annotations

import functools
import math

import shapely
import shapely.affinity

from bicast_sim.physics.manipulator import shaft_directions


@functools.lru_cache(maxsize=64)
def _robot_shape(robot) -> shapely.Polygon:
    """The robot's silhouette in its own frame (centre at the origin, head along +x), mm."""
    half = robot.capsule_half_length_mm
    parts = [shapely.LineString([(-half, 0.0), (half, 0.0)]).buffer(robot.radius_mm, quad_segs=16)]
    l2, r = 0.5 * robot.magnet.length_mm, 0.5 * robot.magnet.diameter_mm
    for sign in (1.0, -1.0):
        c = sign * robot.magnet_offset_mm
        parts.append(shapely.box(c - l2, -r, c + l2, r))
    return shapely.union_all(parts)


@functools.lru_cache(maxsize=64)
def _arm_shapes(manipulator, tip_magnet) -> tuple[shapely.Geometry, ...]:
    """Each arm's occluder (its tip's disc and its shaft's footprint) relative to its tip, mm."""
    shapes = []
    for d in shaft_directions(manipulator):
        end = -manipulator.shaft_length_mm * d[:2]
        disc = shapely.Point(0.0, 0.0).buffer(0.5 * tip_magnet.diameter_mm, quad_segs=16)
        shaft = shapely.LineString([(0.0, 0.0), tuple(end)]).buffer(
            0.5 * manipulator.shaft_diameter_mm, quad_segs=16
        )
        shapes.append(shapely.union_all([disc, shaft]))
    return tuple(shapes)


def robot_footprint(twin) -> shapely.Geometry:
    """Top-down silhouette of the robot: its resin capsule and the two magnet cylinders, whose flat
    ends stand out of the capsule's rounded ends (the shape is built once per robot and placed)."""
    x, y, yaw = (float(v) for v in twin.robot_pose())
    c, s = math.cos(yaw), math.sin(yaw)
    return shapely.affinity.affine_transform(_robot_shape(twin.config.robot), [c, -s, s, c, x, y])


def _arm_occluders(twin) -> list[shapely.Geometry]:
    cfg = twin.config
    tips = twin.tips_mm()
    return [
        shapely.affinity.translate(shape, float(tip[0]), float(tip[1]))
        for shape, tip in zip(_arm_shapes(cfg.manipulator, cfg.tip_magnet), tips, strict=True)
    ]


def occluders_footprint(twin) -> shapely.Geometry:
    """Union of the tips' and shafts' top-down footprints (mm)."""
    return shapely.union_all(_arm_occluders(twin))


def visible_iou(twin) -> float:
    """IoU of the robot's visible footprint with its full silhouette, in [0, 1]."""
    robot = robot_footprint(twin)
    # Only the occluders whose bounding boxes reach the robot's can hide part of it (most control
    # steps: none, or one arm's).
    x0, y0, x1, y1 = robot.bounds
    reaching = [
        o
        for o in _arm_occluders(twin)
        if not (o.bounds[0] > x1 or o.bounds[2] < x0 or o.bounds[1] > y1 or o.bounds[3] < y0)
    ]
    if not reaching:
        return 1.0
    hidden = robot.intersection(shapely.union_all(reaching) if len(reaching) > 1 else reaching[0])
    return float(min(1.0, max(0.0, 1.0 - hidden.area / robot.area)))  # (areas can round past 1)
