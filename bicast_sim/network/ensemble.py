"""Causal exponential temporal weighting of overlapping chunk predictions (the paper's
α_t^i = Σ_{k=0}^{C-1} ω_k · α̂_{t−k,i,k}).

At step t the chunk predicted k steps ago holds, at its position k, a prediction for step t. The
weights ω_k ∝ exp(−m·k) favour the newest prediction (k = 0) and are normalised over the chunks that
exist: at the start of an episode only min(t + 1, C) of them do. m = 0 is the plain mean; m → ∞ is
the newest prediction alone. (ACT's temporal ensembling weights the other way, the oldest most; the
paper only says "exponential"; we favour the newest, which follows a context change within a step
while the older chunks still smooth it.)
"""

from __future__ import annotations

from collections import deque

import numpy as np


def ensemble_weights(available: int, decay: float) -> np.ndarray:
    """ω_0 … ω_{available−1}, normalised, ω_k ∝ exp(−decay·k)."""
    if available < 1:
        raise ValueError(f"need at least one prediction, got {available}")
    w = np.exp(-float(decay) * np.arange(available))
    return w / w.sum()


class TemporalEnsembler:
    """Online: ``push(chunk)`` once per step with that step's (2, C) chunk prediction; returns α_t (2,)."""

    def __init__(self, chunk: int, decay: float):
        if chunk < 1 or not np.isfinite(decay) or decay < 0:
            raise ValueError(
                f"TemporalEnsembler needs chunk ≥ 1 and a finite decay ≥ 0, got {chunk}, {decay}"
            )
        self.chunk, self.decay = int(chunk), float(decay)
        self.reset()

    def reset(self) -> None:
        self._history: deque[np.ndarray] = deque(maxlen=self.chunk)  # newest first

    def push(self, chunk: np.ndarray) -> np.ndarray:
        chunk = np.asarray(chunk, dtype=float)
        if chunk.shape != (2, self.chunk):
            raise ValueError(f"chunk must be (2, {self.chunk}), got {chunk.shape}")
        self._history.appendleft(chunk)
        w = ensemble_weights(len(self._history), self.decay)
        # the chunk made k steps ago (history[k]) predicts this step at its position k
        return sum(w[k] * self._history[k][:, k] for k in range(len(self._history)))


def ensemble_sequence(chunks: np.ndarray, decay: float) -> np.ndarray:
    """Offline, one episode: chunks (T, 2, C) predicted at steps 0 … T−1 → α (T, 2)."""
    chunks = np.asarray(chunks, dtype=float)
    if chunks.ndim != 3 or chunks.shape[1] != 2:
        raise ValueError(f"chunks must be (T, 2, C), got {chunks.shape}")
    ens = TemporalEnsembler(chunks.shape[2], decay)
    return np.stack([ens.push(c) for c in chunks]) if len(chunks) else np.zeros((0, 2))
