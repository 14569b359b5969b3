"""Costmap: the distance transform against analytic wall distances, and where the cost is inf."""

from __future__ import annotations

import numpy as np
import pytest

from bicast_sim.control import Costmap, traversal_cost
from bicast_sim.phantom import Mask, Phantom, PixelCalibration, phantom_from_dict
from tests.phantom.conftest import straight_channel


@pytest.fixture(scope="module")
def channel():
    """A straight 2 mm channel along +x from (0, 0) to (10, 0), rasterised at 0.02 mm/px."""
    phantom = Phantom(phantom_from_dict(straight_channel(10.0, 2.0)))
    mask = phantom.free_space_mask(700, 250, bounds_mm=(-2.0, -2.5, 12.0, 2.5))
    return phantom, Costmap.from_mask(mask)


def test_distance_of_straight_channel_is_analytic(channel):
    phantom, costmap = channel
    s = costmap.calibration.mm_per_px
    h, w = costmap.distance_mm.shape
    cols, rows = np.meshgrid(np.arange(w), np.arange(h))
    centres = costmap.calibration.to_mm(np.stack([cols, rows], axis=-1) + 0.5)
    # Away from the round caps the wall distance is 1 − |y|.
    straight = (centres[..., 0] > 1.5) & (centres[..., 0] < 8.5) & (np.abs(centres[..., 1]) < 1.0)
    analytic = 1.0 - np.abs(centres[..., 1][straight])
    assert np.max(np.abs(costmap.distance_mm[straight] - analytic)) <= s
    # ... and it agrees with the phantom's exact signed distance everywhere in the lumen.
    inside = costmap.distance_mm > 0
    exact = phantom.signed_distance_mm(centres[inside])
    assert np.max(np.abs(costmap.distance_mm[inside] - exact)) <= s


def test_cost_is_inf_exactly_where_the_robot_cannot_fit(channel):
    _, costmap = channel
    d = costmap.distance_mm
    blocked = d < costmap.robot_radius_mm + costmap.clearance_mm
    assert np.array_equal(~np.isfinite(costmap.cost), blocked)
    assert np.all(np.isinf(costmap.cost[d == 0]))  # walls
    free = costmap.cost[~blocked]
    expected = 1.0 + costmap.weight * np.exp(
        -(d[~blocked] - costmap.robot_radius_mm) / costmap.decay_mm
    )
    np.testing.assert_allclose(free, expected)
    assert free.min() >= 1.0


def test_traversal_cost_formula():
    d = np.array([0.0, 0.69, 0.7, 1.0, 10.0])
    c = traversal_cost(d, 0.6, 0.1, 2.0, 0.25)
    assert np.isinf(c[:2]).all()
    np.testing.assert_allclose(c[2:], 1 + 2 * np.exp(-(d[2:] - 0.6) / 0.25))


def test_planning_grid_matches_the_mask_distance(channel):
    _, costmap = channel
    grid = costmap.grid
    assert grid.calibration.mm_per_px == pytest.approx(0.05)
    h, w = grid.shape
    cols, rows = np.meshgrid(np.arange(w), np.arange(h))
    centres = grid.calibration.to_mm(np.stack([cols, rows], axis=-1) + 0.5)
    np.testing.assert_allclose(grid.distance_mm, costmap.distance_at(centres))
    assert np.array_equal(np.isfinite(grid.cost), grid.distance_mm >= costmap.min_distance_mm)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"robot_radius_mm": 0.0},
        {"clearance_mm": -0.1},
        {"decay_mm": float("nan")},
        {"planning_cell_mm": 0.0},
    ],
)
def test_bad_parameters_raise(kwargs):
    mask = Mask(np.ones((4, 4), dtype=bool), PixelCalibration((0.0, 4.0), 1.0))
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        Costmap.from_mask(mask, **kwargs)


def test_empty_mask_raises():
    mask = Mask(np.zeros((4, 4), dtype=bool), PixelCalibration((0.0, 4.0), 1.0))
    with pytest.raises(ValueError, match="no free-space pixel"):
        Costmap.from_mask(mask)
