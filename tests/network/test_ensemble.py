"""Causal exponential temporal weighting against a hand-computed case."""

import math

import numpy as np
import pytest

from bicast_sim.network.ensemble import TemporalEnsembler, ensemble_sequence, ensemble_weights


def test_weights():
    np.testing.assert_allclose(ensemble_weights(3, 0.0), [1 / 3] * 3)
    w = ensemble_weights(2, math.log(2))  # ω ∝ 1, 1/2
    np.testing.assert_allclose(w, [2 / 3, 1 / 3])
    with pytest.raises(ValueError):
        ensemble_weights(0, 1.0)


def test_hand_computed_sequence():
    # C = 3, decay ln 2: ω ∝ 1, 1/2, 1/4 for the predictions made 0, 1, 2 steps ago.
    # chunk predicted at step s for step s + k: left = 10 s + k, right = 0.5
    chunks = np.array([[[10 * s + k for k in range(3)], [0.5] * 3] for s in range(4)], dtype=float)
    alpha = ensemble_sequence(chunks, math.log(2))
    # t = 0: only chunk 0, position 0 → 0
    # t = 1: chunk 1 pos 0 (10), chunk 0 pos 1 (1): (1·10 + 0.5·1) / 1.5 = 7
    # t = 2: chunk 2 pos 0 (20), chunk 1 pos 1 (11), chunk 0 pos 2 (2): (20 + 5.5 + 0.5) / 1.75 = 14.857142…
    # t = 3: chunk 3 pos 0 (30), chunk 2 pos 1 (21), chunk 1 pos 2 (12); chunk 0 is out: (30 + 10.5 + 3) / 1.75
    np.testing.assert_allclose(alpha[:, 0], [0.0, 7.0, 26 / 1.75, 43.5 / 1.75])
    np.testing.assert_allclose(alpha[:, 1], 0.5)


def test_online_equals_offline_and_reset():
    rng = np.random.default_rng(1)
    chunks = rng.uniform(0, 0.9, (12, 2, 5))
    ens = TemporalEnsembler(5, 0.5)
    online = np.stack([ens.push(c) for c in chunks])
    np.testing.assert_allclose(online, ensemble_sequence(chunks, 0.5))
    ens.reset()
    np.testing.assert_allclose(ens.push(chunks[3]), chunks[3][:, 0])
    assert np.all(online <= 0.9)  # a convex combination keeps the bound
    with pytest.raises(ValueError, match="chunk must be"):
        ens.push(np.zeros((2, 4)))
