"""The Optuna loss-weight search runs, stores its study (resumable) and reports the best weights."""

import json

from bicast_sim.network.config import TrainConfig
from bicast_sim.network.data import load_windows
from bicast_sim.network.search import SPACE, search
from tests.network.fake_dataset import FakeAuthorityWindows
from tests.network.test_model import TINY


def test_search_two_trials_and_resume(tmp_path):
    train_w = load_windows(
        None,
        "train",
        4,
        5,
        TINY.image_size,
        dataset=FakeAuthorityWindows(episodes=2, length=20, seed=0),
    )
    val_w = load_windows(
        None,
        "val",
        4,
        5,
        TINY.image_size,
        dataset=FakeAuthorityWindows(episodes=1, length=20, seed=1),
    )
    base = TrainConfig(epochs=1, batch_size=16, lr=1e-3)
    best = search(TINY, base, train_w, val_w, tmp_path, trials=2)
    assert best["trials"] == 2 and SPACE["w_left"][0] <= best["w_left"] <= SPACE["w_left"][1]
    assert abs(best["w_left"] + best["w_right"] - 1) < 1e-9 and best["value"] > 0
    assert json.loads((tmp_path / "best.json").read_text())["trials"] == 2
    assert len((tmp_path / "trials.csv").read_text().splitlines()) == 3
    again = search(TINY, base, train_w, val_w, tmp_path, trials=3)  # resumes: one more trial only
    assert again["trials"] == 3
    assert not [p for p in tmp_path.iterdir() if p.is_dir()]  # trial run folders are removed
