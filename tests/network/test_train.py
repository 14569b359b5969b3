"""A tiny end-to-end run on the fake dataset: the loss falls, resume continues, evaluation scores."""

import json

import numpy as np
import pytest

from bicast_sim.network.checkpoint import load_checkpoint
from bicast_sim.network.config import TrainConfig
from bicast_sim.network.data import even_subset, load_windows
from bicast_sim.network.evaluate import alpha_plot, evaluate
from bicast_sim.network.train import train
from tests.network.fake_dataset import FakeAuthorityWindows
from tests.network.test_model import TINY


@pytest.fixture(scope="module")
def data():
    train_ds, val_ds = (
        FakeAuthorityWindows(episodes=6, seed=0),
        FakeAuthorityWindows(episodes=2, seed=1),
    )
    return (
        load_windows(None, "train", 4, 5, TINY.image_size, dataset=train_ds),
        load_windows(None, "val", 4, 5, TINY.image_size, dataset=val_ds),
    )


def test_windows_follow_the_contract(data):
    train_w, _ = data
    assert (
        train_w.frames.shape == (180, 4, 3, 32, 32)
        and train_w.frames.dtype.is_floating_point is False
    )
    assert train_w.alpha.shape == (180, 5, 2) and train_w.valid[29].tolist() == [
        True,
        False,
        False,
        False,
        False,
    ]
    assert even_subset(10, 3).tolist() == [0, 4, 9] and len(even_subset(10, 0)) == 10


def test_training_reduces_the_loss_and_resumes(data, tmp_path):
    train_w, val_w = data
    tc = TrainConfig(epochs=6, batch_size=16, lr=3e-3, threads=2)
    result = train(TINY, tc, train_w, val_w, tmp_path / "run")
    h = result["history"]
    assert h[-1]["train_loss"] < 0.5 * h[0]["train_loss"]
    assert h[-1]["val_loss"] < h[0]["val_loss"]
    logged = json.loads((tmp_path / "run" / "log.json").read_text())
    assert [r["epoch"] for r in logged] == list(range(1, 7)) and (
        tmp_path / "run" / "log.csv"
    ).is_file()
    # a rerun without --resume is refused; with it and more epochs it continues from epoch 6
    with pytest.raises(ValueError, match="resume"):
        train(TINY, tc, train_w, val_w, tmp_path / "run")
    with pytest.raises(ValueError, match="other settings"):
        train(
            TINY,
            TrainConfig(epochs=8, batch_size=8, lr=3e-3),
            train_w,
            val_w,
            tmp_path / "run",
            resume=True,
        )
    more = train(
        TINY,
        TrainConfig(epochs=7, batch_size=16, lr=3e-3, threads=2),
        train_w,
        val_w,
        tmp_path / "run",
        resume=True,
    )
    assert [r["epoch"] for r in more["history"]] == list(range(1, 8))
    model, _ = load_checkpoint(result["best"])
    scored = evaluate(model, val_w)
    m = scored["ensembled"]
    assert scored["episodes"] == 2 and set(m) == {"L", "R"}
    assert all(np.isfinite(m[a][k]) for a in "LR" for k in ("mae", "rmse", "r2", "smoothness"))
    assert m["L"]["mae"] < 0.15  # α_L is a visible ramp: learnt within a few epochs
    assert alpha_plot(scored, tmp_path / "alpha.png").stat().st_size > 1000


def test_random_shift_moves_whole_windows():
    import torch

    from bicast_sim.network.train import random_shift

    x = torch.rand(3, 4, 3, 12, 12)
    assert random_shift(x, 0, torch.Generator()) is x
    y = random_shift(x, 2, torch.Generator().manual_seed(1))
    assert y.shape == x.shape
    for b in range(3):  # each window is a crop of its edge-padded self, the same for all its frames
        padded = torch.nn.functional.pad(
            x[b].reshape(1, 12, 12, 12), (2, 2, 2, 2), mode="replicate"
        )[0]
        hits = [
            (dy, dx)
            for dy in range(5)
            for dx in range(5)
            if torch.equal(padded[:, dy : dy + 12, dx : dx + 12], y[b].reshape(12, 12, 12))
        ]
        assert len(hits) == 1
