"""The occlusion-uncertainty metric and the tracker's error measures."""

from __future__ import annotations

import math

import numpy as np


def mask_iou(a: np.ndarray, b: np.ndarray) -> float:
    """IoU of two boolean masks of the same shape (0 when both are empty)."""
    a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    if a.shape != b.shape:
        raise ValueError(f"masks must have the same shape, got {a.shape} and {b.shape}")
    union = int((a | b).sum())
    return int((a & b).sum()) / union if union else 0.0


def position_error_mm(estimate, truth) -> float:
    """Distance (mm) between the (x, y) of two poses."""
    return float(math.hypot(estimate[0] - truth[0], estimate[1] - truth[1]))


def heading_error_deg(estimate, truth, axial: bool = False) -> float:
    """|yaw difference| in degrees, wrapped to [0, 180]; with ``axial`` modulo a half turn, [0, 90]
    (the footprint is symmetric, so the image alone gives only the axis)."""
    d = abs(math.degrees(math.remainder(float(estimate[2]) - float(truth[2]), 2 * math.pi)))
    return min(d, 180.0 - d) if axial else d
