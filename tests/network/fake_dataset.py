"""A small stand-in for ``bicast_sim.datasets.authority.AuthorityWindows`` with the same item
contract, whose labels are learnable from the inputs: α_L follows the position of a bright square in
the frame (vision), α_R follows the right hand's grip force (FSR) and drops near a wall (safety)."""

from __future__ import annotations

import numpy as np
import torch


class FakeAuthorityWindows:
    def __init__(
        self,
        episodes: int = 6,
        length: int = 30,
        window: int = 4,
        chunk: int = 5,
        size: int = 48,
        seed: int = 0,
    ):
        rng = np.random.default_rng(seed)
        self.window, self.chunk = window, chunk
        self.rows = []  # (episode, frame)
        self.data = {}
        for e in range(episodes):
            p = np.linspace(0, 1, length)
            force = np.cumsum(rng.normal(0, 0.3, length))
            dmin = 1.5 + np.sin(np.linspace(0, 3 * np.pi, length) + e)
            frames = np.zeros((length, 3, size, size), np.float32)
            for t in range(length):
                x = int(4 + p[t] * (size - 12))
                frames[t, :, size // 2 - 3 : size // 2 + 3, x : x + 6] = 1.0
            fsr = np.zeros((length, 6), np.float32)
            fsr[:, 3] = force
            fsr[:, 4] = np.gradient(force)
            safety = np.stack([np.ones(length), dmin], 1).astype(np.float32)
            alpha = (
                np.stack([0.2 + 0.6 * p, 0.45 + 0.3 * np.tanh(force) - 0.1 * (dmin < 1.0)], 1)
                .clip(0, 0.9)
                .astype(np.float32)
            )
            self.data[e] = (frames, fsr, safety, alpha)
            self.rows += [(e, t) for t in range(length)]

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, i: int) -> dict:
        e, t = self.rows[i]
        frames, fsr, safety, alpha = self.data[e]
        n = len(alpha)
        past = np.maximum(0, t - self.window + 1 + np.arange(self.window))
        ahead = t + np.arange(self.chunk)
        valid = ahead < n
        ahead = np.minimum(ahead, n - 1)
        return {
            "frames": torch.from_numpy(frames[past]),
            "fsr": torch.from_numpy(fsr[past]),
            "safety": torch.from_numpy(safety[past]),
            "state": torch.zeros(self.window, 10),
            "alpha": torch.from_numpy(alpha[ahead]),
            "alpha_annotators": torch.from_numpy(np.repeat(alpha[ahead][None], 3, 0)),
            "valid": torch.from_numpy(valid),
            "episode_index": torch.tensor(e),
            "frame_index": torch.tensor(t),
        }
