"""The per-process costmap cache: one build per lumen and size, the same map a fresh build gives."""

import numpy as np

from bicast_sim.control.autonomy import phantom_costmap
from bicast_sim.control.costmap import Costmap
from bicast_sim.phantom import Phantom
from bicast_sim.resources import data_path


def test_one_costmap_per_lumen_and_size():
    path = data_path("envs", "vascular_tree.toml")
    a, b = Phantom.from_file(path), Phantom.from_file(path)  # two builds of the same file
    assert a is not b
    size = (200, 150)
    cached = phantom_costmap(a, size)
    assert phantom_costmap(b, size) is cached
    assert phantom_costmap(a, (160, 120)) is not cached
    fresh = Costmap.from_mask(a.free_space_mask(*size))
    np.testing.assert_array_equal(cached.distance_mm, fresh.distance_mm)
    np.testing.assert_array_equal(cached.cost, fresh.cost)
