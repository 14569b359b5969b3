"""The authority dataset: a tiny build reopened through the torch Dataset contract, the online
frame equivalence, resume after an interruption, and refusal of bad folders."""

import json
import shutil

import numpy as np
import pyarrow.parquet as pq
import pytest

from bicast_sim.datasets import DatasetError
from bicast_sim.datasets.authority import (
    DATA_FILE,
    INFO_FILE,
    AuthorityBuildSettings,
    AuthorityWindows,
    build_authority_dataset,
    load_frames,
    open_authority_info,
)
from bicast_sim.datasets.common import read_video, write_video_lossless

TINY = AuthorityBuildSettings(frames=120, seed=3, image_size=64, time_limit_s=2.0)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("auth") / "ds"
    seen = []
    report = build_authority_dataset(root, TINY, progress=seen.append)
    return root, report, seen


def test_tiny_build_layout_and_report(tiny):
    root, report, seen = tiny
    info = json.loads((root / INFO_FILE).read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 30
    for rel in (
        DATA_FILE,
        "meta/episodes/chunk-000/file-000.parquet",
        "meta/tasks.parquet",
        "meta/stats.json",
        "videos/observation.images.microscope/chunk-000/file-000.mp4",
    ):
        assert (root / rel).is_file(), rel
    assert not (root / ".build").exists()  # shards are gone once the dataset is complete
    assert report.frames == info[
        "total_frames"
    ] and TINY.frames - 4 * 30 <= report.frames <= TINY.frames == sum(seen)
    assert report.bytes > 0 and "on disk" in report.summary()
    table = pq.read_table(root / DATA_FILE)
    assert table.num_rows == report.frames
    assert np.array_equal(table["index"].to_numpy(), np.arange(report.frames))
    np.testing.assert_allclose(
        table["timestamp"].to_numpy(), table["frame_index"].to_numpy() / 30, atol=1e-6
    )


def test_what_stock_lerobot_policies_read_and_learn(tiny):
    """LeRobot's stock policies learn ``action`` and read ``observation.state``, the images and
    ``observation.environment_state``: here ``action`` is the label (the authority to imitate, not
    the one that drove the episode, which is ``driver.alpha``), and the environment state is the
    FSR intent followed by the safety metrics, with names and stats like every feature."""
    root, _, _ = tiny
    table = pq.read_table(root / DATA_FILE)

    def column(key, width):
        return np.asarray(table[key].combine_chunks().flatten()).reshape(-1, width)

    np.testing.assert_array_equal(column("action", 2), column("label.alpha", 2))
    env_state = column("observation.environment_state", 8)
    np.testing.assert_array_equal(env_state[:, :6], column("observation.fsr", 6))
    np.testing.assert_array_equal(env_state[:, 6:], column("observation.safety", 2))
    # the driving authority is kept, and it is not the label
    assert not np.array_equal(column("driver.alpha", 2), column("action", 2))
    info = json.loads((root / INFO_FILE).read_text())
    stats = json.loads((root / "meta/stats.json").read_text())
    names = info["features"]["observation.environment_state"]["names"]
    assert names[:6] == ["F_L_N", "dF_L_N", "sigma_L_N", "F_R_N", "dF_R_N", "sigma_R_N"]
    assert names[6:] == ["iou", "d_min_mm"]
    for key in ("action", "driver.alpha", "observation.environment_state"):
        assert key in stats and len(stats[key]["mean"]) == len(info["features"][key]["names"])


def test_split_by_task(tiny):
    root, _, _ = tiny
    info = open_authority_info(root)
    episodes = info["bicast"]["episodes"]
    assert {e["task"] for e in episodes if e["split"] == "train"} == {"A", "C"}
    assert {e["task"] for e in episodes if e["split"] in ("val", "test")} == {"B"}
    for split in ("val", "test"):
        assert any(e["split"] == split for e in episodes)
    for split, rng in info["splits"].items():
        lo, hi = (int(x) for x in rng.split(":"))
        assert all(e["split"] == split for e in episodes[lo:hi])


def test_window_contract(tiny):
    root, _, _ = tiny
    ds = AuthorityWindows(root, split="train", window=4, chunk=5, image_size=64)
    assert len(ds) == sum(e["length"] for e in ds.episodes)
    item = ds[0]
    shapes = {
        "frames": (4, 3, 64, 64),
        "fsr": (4, 6),
        "safety": (4, 2),
        "state": (4, 10),
        "alpha": (5, 2),
        "alpha_annotators": (3, 5, 2),
        "valid": (5,),
    }
    for key, shape in shapes.items():
        assert tuple(item[key].shape) == shape, key
    for key in ("frames", "fsr", "safety", "state", "alpha", "alpha_annotators"):
        assert str(item[key].dtype) == "torch.float32", key
    assert str(item["valid"].dtype) == "torch.bool"
    assert float(item["frames"].min()) >= 0.0 and float(item["frames"].max()) <= 1.0
    # First frame of an episode: the window repeats it; labels are the mean of the annotators.
    assert int(item["frame_index"]) == 0
    assert all(
        np.array_equal(item["frames"][0].numpy(), item["frames"][k].numpy()) for k in range(4)
    )
    np.testing.assert_allclose(
        item["alpha"].numpy(), item["alpha_annotators"].numpy().mean(axis=0), atol=1e-6
    )
    # Window in the middle: the frames are consecutive rows of the video, oldest first.
    frames = load_frames(root, 64)
    mid = ds[10]
    g = int(ds.indices[10])
    np.testing.assert_allclose(
        mid["frames"].numpy(), frames[g - 3 : g + 1].transpose(0, 3, 1, 2) / 255.0, atol=1e-6
    )
    table = pq.read_table(root / DATA_FILE)
    fsr = np.asarray(table["observation.fsr"].combine_chunks().flatten()).reshape(-1, 6)
    np.testing.assert_array_equal(mid["fsr"].numpy(), fsr[g - 3 : g + 1])
    # Last frame of an episode: only the first label is valid, the rest repeat it.
    last = ds.episodes[0]["length"] - 1
    end = ds[last]
    assert end["valid"].tolist() == [True, False, False, False, False]
    assert np.all(end["alpha"].numpy() == end["alpha"].numpy()[0])
    # Other image sizes are resized once and cached.
    small = AuthorityWindows(root, split="val", window=2, chunk=1, image_size=32, checksums=False)
    assert tuple(small[0]["frames"].shape) == (2, 3, 32, 32)


def test_frames_are_what_the_online_policy_camera_gives(tiny):
    """Frame 0 of episode 0 is the policy camera right after the episode's seeded reset, rendered as
    the study's trials render it (no MSAA), and not the anti-aliased frame."""
    from bicast_sim.datasets.episodes import EpisodeSpec
    from bicast_sim.env import NavigateEnv
    from bicast_sim.env.arm_assignment import arm_assignment_for
    from bicast_sim.render.policy_frames import FrameHistory

    root, _, _ = tiny
    spec = EpisodeSpec("A", 0, TINY.seed, TINY.time_limit_s)
    windows = {}
    for antialiasing in (False, True):
        env = NavigateEnv(
            task="A",
            left_arm_over=arm_assignment_for("A"),
            image_size=(64, 64),
            plant=TINY.plant,
            antialiasing=antialiasing,
        )
        env.reset(seed=spec.episode_seed)
        windows[antialiasing] = FrameHistory(4).push(env)
        env.close()
    frames = load_frames(root)
    window = windows[False]
    assert np.array_equal(window[-1], frames[0]) and np.array_equal(window[0], frames[0])
    assert not np.array_equal(windows[True][-1], frames[0])


def test_lossless_video_roundtrip(tmp_path):
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, size=(7, 32, 48, 3), dtype=np.uint8)
    write_video_lossless(tmp_path / "v.mp4", frames, 30, 48, 32)
    assert np.array_equal(read_video(tmp_path / "v.mp4", expected_frames=7), frames)
    with pytest.raises(DatasetError, match="frames decoded"):
        read_video(tmp_path / "v.mp4", expected_frames=8)


def test_resume_after_interruption_equals_uninterrupted(tiny, tmp_path):
    root, _, _ = tiny
    other = tmp_path / "resumed"

    class Stop(Exception):
        pass

    def stop_after_first(n):
        raise Stop

    with pytest.raises(Stop):
        build_authority_dataset(other, TINY, progress=stop_after_first)
    with pytest.raises(DatasetError, match=r"incomplete: meta/info\.json is missing.*resume"):
        AuthorityWindows(other)
    manifest = json.loads((other / ".build" / "manifest.json").read_text())
    assert len(manifest["shards"]) == 1
    report = build_authority_dataset(other, TINY)
    assert report.resumed_shards == 1
    assert pq.read_table(other / DATA_FILE).equals(pq.read_table(root / DATA_FILE))
    assert np.array_equal(load_frames(other), load_frames(root))
    # Rerunning on the complete folder is a no-op; other settings are refused.
    assert build_authority_dataset(other, TINY).frames == report.frames
    with pytest.raises(DatasetError, match="other settings"):
        build_authority_dataset(
            other, AuthorityBuildSettings(frames=130, seed=3, image_size=64, time_limit_s=2.0)
        )


def test_refuses_incomplete_corrupt_and_other_versions(tiny, tmp_path):
    root, _, _ = tiny

    def copy(name):
        dst = tmp_path / name
        shutil.copytree(root, dst, ignore=shutil.ignore_patterns("cache"))
        return dst

    gone = copy("gone")
    (gone / "meta" / "stats.json").unlink()
    with pytest.raises(DatasetError, match=r"incomplete: missing meta/stats\.json"):
        AuthorityWindows(gone)
    corrupt = copy("corrupt")
    data = bytearray((corrupt / DATA_FILE).read_bytes())
    data[len(data) // 2] ^= 0xFF
    (corrupt / DATA_FILE).write_bytes(bytes(data))
    with pytest.raises(DatasetError, match=f"corrupt: {DATA_FILE}"):
        AuthorityWindows(corrupt)
    for name, edit, message in (
        ("version", lambda i: i["bicast"].update(format_version=99), "format version 99"),
        ("lerobot", lambda i: i.update(codebase_version="v2.1"), "'v2.1'"),
        ("foreign", lambda i: i.pop("bicast"), "not a bicast authority dataset"),
    ):
        folder = copy(name)
        info = json.loads((folder / INFO_FILE).read_text())
        edit(info)
        (folder / INFO_FILE).write_text(json.dumps(info))
        with pytest.raises(DatasetError, match=message):
            AuthorityWindows(folder)
    with pytest.raises(DatasetError, match="does not exist"):
        AuthorityWindows(tmp_path / "nothing")
    with pytest.raises(ValueError, match="split"):
        AuthorityWindows(root, split="training")
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "x.txt").write_text("mine")
    with pytest.raises(DatasetError, match="not empty"):
        build_authority_dataset(tmp_path / "busy", TINY)
