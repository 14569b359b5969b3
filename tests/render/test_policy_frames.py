"""Policy frames at the size a policy asks for (render.policy_frames): the window renders its own
camera of that size on the env's twin, with the env's MSAA setting; the env's camera otherwise."""

import numpy as np
import pytest

from bicast_sim.env import NavigateEnv
from bicast_sim.render import Microscope
from bicast_sim.render.policy_frames import FrameHistory, frame_size_for, policy_frame


@pytest.fixture(scope="module")
def env():
    env = NavigateEnv(task="A", image_size=(64, 64), antialiasing=False, start_noise=False)
    env.reset(seed=0)
    yield env
    env.close()


def test_a_smaller_size_renders_its_own_camera(env):
    window = FrameHistory(3, size_px=32)
    frames = window.push(env)
    assert frames.shape == (3, 32, 32, 3) and frames.dtype == np.uint8
    reference = Microscope(env.twin, 32, 32, multisamples=0)
    np.testing.assert_array_equal(frames[-1], reference.rgb())
    # The same field as the env's 64-px camera: the 64-px frame averaged 2 × 2 is close to it.
    big = policy_frame(env).astype(float).reshape(32, 2, 32, 2, 3).mean(axis=(1, 3))
    assert np.abs(big - frames[-1]).mean() < 12.0
    env.step(env.action_space.sample() * 0.0)
    moved = window.push(env)
    assert moved.shape == (3, 32, 32, 3)
    window.close()
    reference.close()


def test_the_env_size_or_none_uses_the_env_camera(env):
    for size in (None, 64):
        frames = FrameHistory(2, size_px=size).push(env)
        np.testing.assert_array_equal(frames[-1], policy_frame(env))


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "64"])
def test_bad_sizes_are_refused(bad):
    with pytest.raises(ValueError, match="frame size"):
        FrameHistory(4, size_px=bad)

    class Policy:
        frame_size_px = bad

    with pytest.raises(ValueError, match="frame_size_px"):
        frame_size_for(Policy())


def test_policies_without_a_size_get_none():
    assert frame_size_for(object()) is None
