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

A policy may ask for a smaller frame (``frame_size_px``, e.g. the shipped network, which resizes
every frame to 64 px, asks for 128 px: two rendered pixels per input pixel each way); the window then
renders its own camera of that size from the env's twin, with the env's MSAA setting. The same
check scores the shipped network on 128-px frames: see docs/performance.md.
"""

from __future__ import annotations

from collections import deque

import numpy as np


def policy_frame(env) -> np.ndarray:
    """The current (H, W, 3) uint8 frame of ``env``'s policy camera (a ``NavigateEnv``, wrapped or not)."""
    return env.unwrapped.policy_camera.rgb()


def _frame_size(size, what: str) -> int | None:
    """``size`` as a positive int, or None; one clear error (naming ``what``) for anything else."""
    if size is None:
        return None
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
        raise ValueError(f"{what} must be a positive integer or None, got {size!r}")
    return int(size)


def frame_size_for(policy) -> int | None:
    """The square frame size (px) a policy asks for (``frame_size_px``), or None for the env's own
    policy camera."""
    return _frame_size(
        getattr(policy, "frame_size_px", None), f"{type(policy).__name__}.frame_size_px"
    )


class FrameHistory:
    """The last ``n`` policy frames of an episode: call ``reset()`` at the episode start, then
    ``push(env)`` once per control step (after reset and after each step); it returns the (n, H, W, 3)
    window, oldest first, padded at the start by repeating the first frame. With ``size_px`` the
    frames are ``size_px`` square from a camera of that size on the env's twin (see the module
    docstring); without it, the env's policy camera's. ``close()`` frees that camera's GL context."""

    def __init__(self, n: int, size_px: int | None = None):
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"frame window must be a positive integer, got {n!r}")
        self.n = int(n)
        self.size_px = _frame_size(size_px, "frame size")
        self._frames: deque = deque(maxlen=self.n)
        self._camera = None  # (twin, Microscope) when size_px differs from the env's camera

    def reset(self) -> None:
        self._frames.clear()

    def push(self, env=None, frame: np.ndarray | None = None) -> np.ndarray:
        """Add the env's current frame (or a given ``frame``) and return the window."""
        if (env is None) == (frame is None):
            raise ValueError("push needs exactly one of env or frame")
        self._frames.append(self._render(env) if frame is None else np.asarray(frame))
        return self.window()

    def _render(self, env) -> np.ndarray:
        inner = env.unwrapped
        if self.size_px is None or tuple(inner.image_size) == (self.size_px, self.size_px):
            return policy_frame(env)
        if self._camera is None or self._camera[0] is not inner.twin:
            from bicast_sim.render.microscope import Microscope

            self.close()
            samples = None if inner.antialiasing else 0
            camera = Microscope(inner.twin, self.size_px, self.size_px, multisamples=samples)
            self._camera = (inner.twin, camera)
        return self._camera[1].rgb()

    def close(self) -> None:
        if self._camera is not None:
            self._camera[1].close()
            self._camera = None

    def window(self) -> np.ndarray:
        if not self._frames:
            raise ValueError("no frame pushed yet in this episode")
        frames = list(self._frames)
        return np.stack([frames[0]] * (self.n - len(frames)) + frames)
