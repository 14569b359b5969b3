"""The geometric occlusion estimate against the rendered segmentation masks."""

import math

import numpy as np
import pytest

from bicast_sim.phantom import Phantom
from bicast_sim.physics.twin import Twin
from bicast_sim.render import Microscope
from bicast_sim.render.occlusion import visible_iou
from bicast_sim.resources import data_path


@pytest.mark.parametrize("tip_shift", [None, (0.0, 0.0), (0.6, 0.3), (-1.0, 0.2)])
def test_geometric_iou_matches_the_rendered_masks(tip_shift):
    twin = Twin(Phantom.from_file(data_path("envs", "vascular_tree.toml")))
    route = twin.phantom.route("A")
    p, t = route.point_at(6.0), route.tangent_at(6.0)
    pose = [p[0], p[1], math.atan2(t[1], t[0])]
    tips = twin.trap_tip_positions(pose)
    if tip_shift is not None:  # the right tip moved over the robot, by this much from its centre
        tips[1, :2] = np.asarray(pose[:2]) + tip_shift
    twin.reset(pose, tips_mm=tips)
    camera = Microscope(twin, 800, 600)
    rendered = camera.robot_masks().visible_iou
    camera.close()
    # Measured: within 0.02 (the visible areas agree to 0.2 %; the rendered silhouette is ~2.5 %
    # smaller than the analytic capsule + magnet-ends footprint, a difference not yet explained).
    assert visible_iou(twin) == pytest.approx(rendered, abs=0.03)
