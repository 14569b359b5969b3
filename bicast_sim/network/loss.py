"""The training loss of the paper:

    L = Σ_{i∈{L,R}} w_i [ Huber_i + λ_s Σ_{k=0}^{C-2} (α̂_{k+1}^i − α̂_k^i)² ] + λ₁ Σ|θ|

- ``Huber_i``: the Huber loss (transition ``huber_delta``, α units) between the predicted chunk and
  the label chunk of arm i, averaged over the valid chunk steps (steps past the episode's end are
  masked out) and the batch.
- the smoothness term: the squared differences between consecutive predicted steps of the chunk,
  summed over k as in the formula and averaged over the batch.
- the L1 term. The paper's literal Σ|θ| grows with the parameter count: at initialisation it is
  ~6e3 for the small network (296 k parameters) and ~9e5 for the paper's (114 M), so with
  λ₁ = 1e-3 it would be 6–900 against a data term of order 0.01 and would drive every weight to
  zero. ``l1_reduction="mean"`` (the default) applies λ₁ to the mean |θ| instead (Σ|θ| / n_params, a
  data-term-sized ~0.02·λ₁); ``"sum"`` keeps the literal formula. Biases and normalisation
  parameters are included, as the formula says "all θ".
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn


@dataclass(frozen=True)
class LossTerms:
    """The loss and its parts (tensors; ``total`` carries the gradient)."""

    total: torch.Tensor
    huber: torch.Tensor  # (2,) per arm, unweighted
    smooth: torch.Tensor  # (2,) per arm, unweighted and without λ_s
    l1: torch.Tensor  # the L1 penalty without λ₁ (mean or sum of |θ|)


def huber_per_arm(
    pred: torch.Tensor, target: torch.Tensor, valid: torch.Tensor, delta: float
) -> torch.Tensor:
    """pred, target (B, 2, C); valid (B, C) bool → (2,) mean Huber loss per arm over the valid steps."""
    elementwise = F.huber_loss(pred, target, reduction="none", delta=delta)  # (B, 2, C)
    mask = valid[:, None, :].to(pred.dtype)
    count = mask.sum(dim=(0, 2)).clamp_min(1.0)
    return (elementwise * mask).sum(dim=(0, 2)) / count


def smoothness_per_arm(pred: torch.Tensor) -> torch.Tensor:
    """pred (B, 2, C) → (2,) Σ_k (α̂_{k+1} − α̂_k)², averaged over the batch (0 when C = 1)."""
    if pred.shape[-1] < 2:
        return pred.new_zeros(2)
    return (pred[..., 1:] - pred[..., :-1]).pow(2).sum(-1).mean(0)


def l1_penalty(model: nn.Module, reduction: str = "mean") -> torch.Tensor:
    params = [p for p in model.parameters() if p.requires_grad]
    total = sum(p.abs().sum() for p in params)
    if reduction == "sum":
        return total
    if reduction == "mean":
        return total / sum(p.numel() for p in params)
    raise ValueError(f"l1 reduction must be 'mean' or 'sum', got {reduction!r}")


def authority_loss(
    pred,
    target,
    valid,
    model,
    *,
    w_left=0.6,
    w_right=0.4,
    lambda_s=0.1,
    lambda_1=1e-3,
    huber_delta=0.1,
    l1_reduction="mean",
) -> LossTerms:
    """The loss above for one batch: ``pred`` (B, 2, C) from the network, ``target`` (B, C, 2) as the
    dataset gives it, ``valid`` (B, C)."""
    target = target.transpose(1, 2)
    if target.shape != pred.shape:
        raise ValueError(
            f"labels {tuple(target.shape)} do not match predictions {tuple(pred.shape)}"
        )
    huber = huber_per_arm(pred, target, valid, huber_delta)
    smooth = smoothness_per_arm(pred)
    w = pred.new_tensor([w_left, w_right])
    l1 = l1_penalty(model, l1_reduction) if lambda_1 > 0 else pred.new_zeros(())
    total = (w * (huber + lambda_s * smooth)).sum() + lambda_1 * l1
    return LossTerms(total=total, huber=huber.detach(), smooth=smooth.detach(), l1=l1.detach())
