"""The ``bicast`` condition: the trained authority network run online, once per control step.

    policy = BicastPolicy()                      # the shipped small model, policies/bicast_small.pt
    policy = BicastPolicy("runs/small/best.pt")  # any checkpoint of a per-frame configuration
    policy.reset(); alpha = policy.act(context)  # context.frames: (f, H, W, 3) uint8, newest last

Each step only the newest frame (``context.frames[-1]``) goes through the image backbone; its feature,
the FSR features and the safety metrics are kept for the last f steps, and the fusion Transformer and
heads run on that window. At the start of an episode the window is filled by repeating the first
step, as the dataset does. The chunk predictions are combined by the causal temporal ensembling
(``network.ensemble``), so α_t is a weighted mean of the predictions made for step t in the last C steps.

Frames: the trial renders ``frame_size_px`` square frames for it (twice the network's input size,
at most 224 px: 128 px for the shipped 64-px network), not the env's 224-px policy camera.

Threads: ``threads`` (default 1) is passed to ``torch.set_num_threads``: the small network is faster
on one thread than split across two, and the study runs one policy per worker process.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import torch

from bicast_sim.authority.context import AuthorityContext
from bicast_sim.network.checkpoint import load_checkpoint
from bicast_sim.network.ensemble import TemporalEnsembler
from bicast_sim.resources import data_path

DEFAULT_MODEL = "bicast_small.pt"
MAX_FRAME_SIZE_PX = 224  # the authority dataset's frame size


class BicastPolicy:
    name = "bicast"
    uses_occlusion = True  # reads the safety IoU
    uses_frames = True  # the trial renders the microscope window for it

    def __init__(self, checkpoint: str | None = None, threads: int | None = 1):
        if checkpoint is None:
            checkpoint = data_path("policies", DEFAULT_MODEL)
        if threads is not None:
            torch.set_num_threads(int(threads))
        self._torch = torch
        self.model, payload = load_checkpoint(checkpoint)
        self.checkpoint = str(checkpoint)
        self.meta = payload.get("meta", {})
        c = self.model.config
        if not c.per_frame:
            raise ValueError(
                f"checkpoint {checkpoint}: backbone {c.backbone!r} sees whole clips; the online policy needs a per-frame backbone"
            )
        self.window, self.chunk = c.window, c.chunk
        # Frames rendered at twice the input size (capped at the dataset's 224 px) and resized by the
        # network's own antialiased resize: 2 × 2 rendered pixels per input pixel, as the 224-px
        # training frames had ≥ 3.5 × 3.5. Scored on the test split in policy_frame_check.json.
        self.frame_size_px = min(2 * c.image_size, MAX_FRAME_SIZE_PX)

        self._ensembler = TemporalEnsembler(c.chunk, c.ensemble_decay)
        self.reset()

    def reset(self) -> None:
        self._visual: deque = deque(maxlen=self.window)
        self._fsr: deque = deque(maxlen=self.window)
        self._safety: deque = deque(maxlen=self.window)
        self._ensembler.reset()
        self.last_chunk: np.ndarray | None = None

    def act(self, context: AuthorityContext) -> np.ndarray:
        torch = self._torch
        frames = context.frames
        if frames is None:
            raise ValueError(
                "the bicast policy needs the microscope frames in the context (the trial renders them for policies with uses_frames = True)"
            )
        frames = np.asarray(frames)
        if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
            raise ValueError(
                f"context.frames must be (f, H, W, 3) uint8, got {frames.shape} {frames.dtype}"
            )
        intent = np.asarray(context.intent_features, dtype=np.float32)
        if intent.shape != (2, 3):
            raise ValueError(f"context.intent_features must be (2, 3), got {intent.shape}")
        safety = np.asarray(context.safety, dtype=np.float32)
        if safety.shape != (2,):
            raise ValueError(f"context.safety must be (2,), got {safety.shape}")
        with torch.inference_mode():
            newest = (
                torch.from_numpy(np.array(frames[-1])).permute(2, 0, 1)[None].float()  # own copy
                / 255.0
            )
            feature = self.model.encode_frames(newest)[0]
            fsr = torch.from_numpy(intent.reshape(6))
            saf = torch.from_numpy(safety)
            if not self._visual:  # episode start: the window repeats the first step
                for _ in range(self.window - 1):
                    self._visual.append(feature)
                    self._fsr.append(fsr)
                    self._safety.append(saf)
            self._visual.append(feature)
            self._fsr.append(fsr)
            self._safety.append(saf)
            chunk = self.model.fuse(
                torch.stack(list(self._visual))[None],
                torch.stack(list(self._fsr))[None],
                torch.stack(list(self._safety))[None],
            )[0]
        self.last_chunk = chunk.numpy().astype(float)
        return self._ensembler.push(self.last_chunk)
