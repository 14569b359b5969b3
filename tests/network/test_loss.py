"""Each loss term against hand-computed values."""

import pytest
import torch
from torch import nn

from bicast_sim.network.loss import authority_loss, huber_per_arm, l1_penalty, smoothness_per_arm


def test_huber_masks_invalid_steps():
    pred = torch.tensor([[[0.5, 0.5, 0.5], [0.2, 0.2, 0.2]]])  # (B=1, 2, C=3)
    target = torch.tensor([[[0.45, 0.8, 0.9], [0.2, 0.3, 0.2]]])
    valid = torch.tensor([[True, True, False]])
    h = huber_per_arm(pred, target, valid, delta=0.1)
    # left: |e| = 0.05 → 0.5·0.05² = 0.00125 ; |e| = 0.3 → 0.1·(0.3 − 0.05) = 0.025 ; mean = 0.013125
    # right: 0 ; |e| = 0.1 → 0.5·0.01 = 0.005 (at the transition both forms agree) ; mean 0.0025
    torch.testing.assert_close(h, torch.tensor([0.013125, 0.0025]))


def test_smoothness_sums_over_the_chunk():
    pred = torch.tensor([[[0.1, 0.3, 0.6], [0.5, 0.5, 0.5]], [[0.0, 0.0, 0.0], [0.0, 0.2, 0.0]]])
    s = smoothness_per_arm(pred)
    # left: (0.04 + 0.09 + 0 + 0) / 2 = 0.065 ; right: (0 + 0 + 0.04 + 0.04) / 2 = 0.04
    torch.testing.assert_close(s, torch.tensor([0.065, 0.04]))
    assert smoothness_per_arm(torch.rand(4, 2, 1)).tolist() == [0.0, 0.0]


def test_l1_mean_and_sum():
    layer = nn.Linear(2, 1)
    with torch.no_grad():
        layer.weight.copy_(torch.tensor([[1.0, -2.0]]))
        layer.bias.fill_(-3.0)
    assert float(l1_penalty(layer, "sum").detach()) == pytest.approx(6.0)
    assert float(l1_penalty(layer, "mean").detach()) == pytest.approx(2.0)


def test_total_combines_the_terms():
    layer = nn.Linear(1, 1)
    with torch.no_grad():
        layer.weight.fill_(2.0)
        layer.bias.fill_(0.0)
    pred = torch.tensor([[[0.5, 0.7], [0.1, 0.1]]])
    target_bc2 = torch.tensor(
        [[[0.5, 0.1], [0.1, 0.1]]]
    )  # (B, C, 2) as the dataset gives it: L 0.5, 0.1; R 0.1, 0.1
    valid = torch.ones(1, 2, dtype=torch.bool)
    terms = authority_loss(
        pred,
        target_bc2,
        valid,
        layer,
        w_left=0.6,
        w_right=0.4,
        lambda_s=0.1,
        lambda_1=1e-3,
        huber_delta=1.0,
        l1_reduction="sum",
    )
    # left: errors 0, 0.6 → huber (δ=1) = (0 + 0.18) / 2 = 0.09 ; smooth 0.04 ; right: errors 0, 0 → 0 ; smooth 0
    expected = 0.6 * (0.09 + 0.1 * 0.04) + 0.4 * 0.0 + 1e-3 * 2.0
    assert float(terms.total) == pytest.approx(expected, rel=1e-5)
    torch.testing.assert_close(terms.huber, torch.tensor([0.09, 0.0]))
    with pytest.raises(ValueError, match="do not match"):
        authority_loss(pred, torch.zeros(1, 3, 2), valid, layer)
