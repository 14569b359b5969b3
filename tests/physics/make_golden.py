"""Regenerate tests/physics/golden/manoeuvres.npz: ``python -m tests.physics.make_golden``.

Only after a deliberate, reviewed physics change: the golden files guard against accidental ones.
"""

from pathlib import Path

import numpy as np

from bicast_sim.phantom import Phantom
from bicast_sim.resources import data_path
from tests.physics.test_integration import golden_manoeuvres

if __name__ == "__main__":
    out = Path(__file__).parent / "golden"
    out.mkdir(exist_ok=True)
    trajectories = golden_manoeuvres(Phantom.from_file(data_path("envs", "vascular_tree.toml")))
    np.savez_compressed(out / "manoeuvres.npz", **trajectories)
    print({k: v.shape for k, v in trajectories.items()}, "->", out / "manoeuvres.npz")
