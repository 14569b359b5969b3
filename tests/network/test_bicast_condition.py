"""``benchmark --condition bicast`` with the shipped model: a trial runs online with rendered frames,
and α stays within the shared-control bound and follows the context (not a constant)."""

import csv

import numpy as np

from bicast_sim.cli import main
from bicast_sim.resources import data_path


def test_shipped_model_is_small_and_loads():
    from bicast_sim.network.policy import BicastPolicy

    path = data_path("policies", "bicast_small.pt")
    assert path.stat().st_size <= 20 * 1024 * 1024
    policy = BicastPolicy()
    assert policy.model.config.per_frame and policy.window == 4
    # It asks the trial for frames at twice its 64-px input (capped at the dataset's 224 px).
    assert policy.model.config.image_size == 64 and policy.frame_size_px == 128
    assert (path.parent / "MODEL_CARD.md").is_file()


def test_bicast_condition_runs_a_trial(tmp_path):
    out = tmp_path / "study"
    args = [
        "benchmark",
        "--condition",
        "bicast",
        "--task",
        "A",
        "--participants",
        "1",
        "--experienced",
        "0",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    with open(out / "trials.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and rows[0]["condition"] == "bicast"
    log = np.load(next((out / "trials").glob("*.npz")))
    alpha = log["alpha"]
    assert alpha.shape[1] == 2 and np.all(alpha >= 0) and np.all(alpha <= 0.9)
    assert alpha.std(axis=0).min() > 1e-3  # it reacts to the context
    assert np.all(
        np.isfinite(log["iou"])
    )  # the policy reads the occlusion IoU, so the trial computes it
