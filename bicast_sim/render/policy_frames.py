"""Frames for authority policies that read images: the policy camera's microscope RGB at the control
rate, as a window of the last f frames.

This is the one place where the online path (a trial or ``SharedControl-v1`` feeding
``AuthorityContext.frames``) and the authority dataset (``bicast_sim.datasets.authority``) get their
images, so a network trained on the dataset sees online exactly what it was trained on: the
``NavigateEnv.policy_camera`` frame (``image_size``, default 224 × 224, RGB uint8) rendered after each
control step (and after reset), oldest first, the window padded at the episode start by repeating the
first frame. The trials, the dataset builds and the live sessions make their env with
``antialiasing=False`` (no MSAA: 2.5× cheaper on software GL; the shipped network, trained on
anti-aliased frames, scores the same on them: ``benchmarks/results/policy_frame_check.json``).
"""

from __future__ import annotations

from collections import deque

import numpy as np


def policy_frame(env) -> np.ndarray:
    """The current (H, W, 3) uint8 frame of ``env``'s policy camera (a ``NavigateEnv``, wrapped or not)."""
    return env.unwrapped.policy_camera.rgb()


class FrameHistory:
    """The last ``n`` policy frames of an episode: call ``reset()`` at the episode start, then
    ``push(env)`` once per control step (after reset and after each step); it returns the (n, H, W, 3)
    window, oldest first, padded at the start by repeating the first frame."""

    def __init__(self, n: int):
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"frame window must be a positive integer, got {n!r}")
        self.n = int(n)
        self._frames: deque = deque(maxlen=self.n)

    def reset(self) -> None:
        self._frames.clear()

    def push(self, env=None, frame: np.ndarray | None = None) -> np.ndarray:
        """Add the env's current frame (or a given ``frame``) and return the window."""
        if (env is None) == (frame is None):
            raise ValueError("push needs exactly one of env or frame")
        self._frames.append(policy_frame(env) if frame is None else np.asarray(frame))
        return self.window()

    def window(self) -> np.ndarray:
        if not self._frames:
            raise ValueError("no frame pushed yet in this episode")
        frames = list(self._frames)
        return np.stack([frames[0]] * (self.n - len(frames)) + frames)
