"""The microscope against geometry it must reproduce: calibration, robot footprint, occlusion, the
phantom's free-space mask; and episode videos."""

import math

import av
import cv2
import numpy as np
import pytest

from bicast_sim.env import NavigateEnv
from bicast_sim.phantom import Phantom
from bicast_sim.physics.twin import Twin
from bicast_sim.render import Microscope
from bicast_sim.render.video import render_episode
from bicast_sim.resources import data_path


@pytest.fixture(scope="module")
def twin():
    tw = Twin(Phantom.from_file(data_path("envs", "vascular_tree.toml")))
    route = tw.phantom.route("A")
    p, t = route.point_at(6.0), route.tangent_at(6.0)
    tw.reset([p[0], p[1], math.atan2(t[1], t[0])])  # on route A, past the first bifurcation
    assert tw.wall_clearance_mm() > 0.2
    return tw


@pytest.fixture(scope="module")
def scope(twin):
    camera = Microscope(twin, 400, 300)
    yield camera
    camera.close()


def test_robot_silhouette_matches_its_footprint(twin, scope):
    masks = scope.robot_masks()
    mm2_per_px = scope.calibration.mm_per_px**2
    r, length = twin.config.robot.radius_mm, twin.config.robot.length_mm
    footprint = 2 * r * (length - 2 * r) + math.pi * r**2  # the capsule seen from above
    assert masks.silhouette.sum() * mm2_per_px == pytest.approx(footprint, rel=0.05)
    centroid_px = (
        np.argwhere(masks.silhouette).mean(axis=0)[::-1] + 0.5
    )  # (col, row) of pixel centres
    expected = scope.calibration.to_px(twin.robot_pose()[None, :2])[0]
    assert np.abs(centroid_px - expected).max() < 0.5


def test_rgb_shows_the_oil_exactly_where_the_free_space_mask_is(twin, scope):
    image = scope.rgb().astype(int)
    mask = twin.phantom.free_space_mask(
        scope.width_px, scope.height_px, bounds_mm=scope.calibration_bounds_mm()
    ).array
    red = (image[..., 0] > image[..., 1] + 60) & (image[..., 0] > image[..., 2] + 60)
    in_front = scope.robot_masks().silhouette | scope.tips_mask()
    assert 0 < in_front.sum() < 0.1 * in_front.size
    # The oil fills the lumen and nothing else (edge pixels may go either way: one pixel of margin).
    edge = cv2.dilate(mask.astype(np.uint8), np.ones((3, 3))) != cv2.erode(
        mask.astype(np.uint8), np.ones((3, 3))
    )
    assert (
        red[mask & ~in_front & ~edge].mean() > 0.999
    )  # measured 0.99996; a 2 px shift gives 0.9957
    assert red[~mask & ~in_front & ~edge].mean() < 0.001


def test_a_tip_over_the_robot_occludes_it(twin, scope):
    assert scope.robot_masks().occluded_fraction < 0.05  # the trap pose leaves the robot in view
    x, y, _ = twin.robot_pose()
    tips = twin.tips_mm()
    tips[1, :2] = [x, y]  # the right tip straight over the robot's centre
    moved = Twin(twin.phantom)
    moved.reset(twin.robot_pose(), tips_mm=tips)
    camera = Microscope(moved, 400, 300)
    masks = camera.robot_masks()
    # The Ø1 mm magnet (and its shaft) hides at least its own footprint of the 1.2 mm wide robot.
    assert masks.occluded_fraction > 0.15
    assert 0.0 < masks.visible_iou < 1.0
    camera.close()


def test_render_episode_writes_a_complete_mp4(tmp_path):
    env = NavigateEnv(task="A", render_mode="rgb_array", render_size=(160, 120), start_noise=False)
    actions = np.tile([1.0, 0, 0, 0, 1.0, 0, 0, 0], (5, 1))
    summary = render_episode(env, actions, tmp_path / "a.mp4", masks=True)
    video = cv2.VideoCapture(str(tmp_path / "a.mp4"))
    frames = int(video.get(cv2.CAP_PROP_FRAME_COUNT))
    width, height = (
        int(video.get(cv2.CAP_PROP_FRAME_WIDTH)),
        int(video.get(cv2.CAP_PROP_FRAME_HEIGHT)),
    )
    video.release()
    assert (summary.frames, frames, width, height) == (6, 6, 320, 120)
    assert summary.mean_occluded_fraction is not None
    # Browser-playable: H.264 in yuv420p, and the decoded pictures are the rendered ones (lossy,
    # so within a few grey levels on average).
    with av.open(str(tmp_path / "a.mp4")) as container:
        stream = container.streams.video[0]
        assert (stream.codec_context.name, stream.codec_context.pix_fmt) == ("h264", "yuv420p")
        first = next(container.decode(video=0)).to_ndarray(format="rgb24")
    env.reset(options={"nominal_start": True})
    expected = env.microscope.rgb().astype(float)
    assert np.abs(first[:, :160].astype(float) - expected).mean() < 3.0
    # A command source that fails half way leaves no video behind, complete-looking or partial.
    bad = actions.copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        render_episode(env, bad, tmp_path / "b.mp4")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mp4"]
    env.close()


def test_render_episode_refuses_an_odd_frame_size(tmp_path):
    env = NavigateEnv(task="A", render_mode="rgb_array", render_size=(161, 120))
    with pytest.raises(ValueError, match="even frame size, got 161×120"):
        render_episode(env, np.zeros((2, 8)), tmp_path / "odd.mp4")
    assert list(tmp_path.iterdir()) == []
    env.close()


def test_torchvision_imports_after_rendering():
    """Mesa's llvmpipe and triton's bundled LLVM: loading triton after the first GL context used to
    segfault the process (torchvision.ops imports it); the microscope loads it first."""
    import subprocess
    import sys

    code = (
        "from bicast_sim.env import NavigateEnv\n"
        "from bicast_sim.render.microscope import Microscope\n"
        "env = NavigateEnv(task='A'); env.reset(seed=0)\n"
        "assert Microscope(env.twin, 32, 32).rgb().shape == (32, 32, 3)\n"
        "import torchvision.ops\n"
        "print('ok')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.strip() == "ok", (
        done.returncode,
        done.stderr[-2000:],
    )


def test_without_multisampling_only_the_edges_change(twin, scope):
    """multisamples=0 renders the same scene without anti-aliasing: the same image away from the
    edges (the oil, the walls' insides), edge pixels different; the model's setting is left as it
    was; a bad count is refused by name."""
    plain = Microscope(twin, 400, 300, multisamples=0)
    assert twin.model.vis.quality.offsamples == 4  # set only while its context was made
    a, b = scope.rgb(), plain.rgb()
    plain.close()
    differ = np.any(a != b, axis=2)
    assert 0 < differ.mean() < 0.1  # some edge pixels, not the image
    assert twin.model.vis.quality.offsamples == 4
    # Edges are where the anti-aliased image is not flat: the differences lie next to them.
    gray = a.astype(float).mean(axis=2)
    edge = np.hypot(*np.gradient(gray)) > 1.0
    near_edge = cv2.dilate(edge.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    assert differ[near_edge].mean() > 10 * max(differ[~near_edge].mean(), 1e-4)
    for bad in (-1, 17, True, 2.0):
        with pytest.raises(ValueError, match="multisamples must be"):
            Microscope(twin, 400, 300, multisamples=bad)
