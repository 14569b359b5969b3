"""Building the authority dataset: recording each seeded episode into a shard (resumable, in
worker processes), then writing the LeRobot files (``write``)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from bicast_sim.authority.oracle import annotate, annotation_factors
from bicast_sim.datasets.authority.layout import FORMAT_VERSION, INFO_FILE, KIND, SLACK_FRAMES
from bicast_sim.datasets.authority.read import open_authority_info
from bicast_sim.datasets.authority.settings import AuthorityBuildSettings, BuildReport
from bicast_sim.datasets.authority.write import write_dataset
from bicast_sim.datasets.common import (
    BuildManifest,
    DatasetError,
    run_shards,
    save_shard_npz,
    seed_for,
    size_on_disk,
)
from bicast_sim.datasets.episodes import EpisodeSpec, FrameState, run_episode
from bicast_sim.render.policy_frames import policy_frame

# The per-frame streams of an episode shard (and ``full``, the optional full-size frame), as the
# dataset writer reads them; the teleop demos export writes the same shards.
SHARD_STREAMS = (
    "frames",
    "fsr",
    "safety",
    "state",
    "sim_time_s",
    "contact",
    "environment_state",
    "action",
    "label_alpha",
    "label_annotators",
)


def record_authority_episode(
    spec: EpisodeSpec,
    shard_dir: Path,
    image_size: int,
    full_size,
    plant: str = "nominal",
    perception: str = "truth",
) -> tuple[str, dict]:
    """Run one episode and write its shard (frames and per-frame streams) atomically."""

    label_rng = np.random.default_rng(seed_for(spec.episode_seed, 2))
    rows: dict[str, list] = {k: [] for k in (*SHARD_STREAMS, "full")}

    def on_frame(s: FrameState) -> None:
        info = s.info
        rows["frames"].append(policy_frame(s.env))
        if full_size is not None:
            rows["full"].append(s.env.microscope.rgb())
        rows["fsr"].append(np.asarray(s.intent_features, dtype=float).reshape(6))
        rows["safety"].append(list(s.perceived_safety))  # what a policy sees in the study
        rows["state"].append(
            [*info["robot_pose"], *np.asarray(info["tips"]).reshape(6), info["goal_distance_mm"]]
        )
        rows["sim_time_s"].append([info["time_s"]])
        rows["contact"].append([float(info["contact"])])
        rows["environment_state"].append([*rows["fsr"][-1], *rows["safety"][-1]])
        rows["action"].append(s.alpha)  # the α that drove the episode (`driver.alpha`)
        task = s.env.task
        labels = annotate(
            annotation_factors(
                task.phantom, task.route, info["robot_pose"], float(np.clip(s.iou, 0.0, 1.0))
            ),
            label_rng,
        )
        rows["label_alpha"].append(labels.mean(axis=0))
        rows["label_annotators"].append(labels.reshape(6))

    env_kwargs = {"image_size": (image_size, image_size), "plant": plant}
    if full_size is not None:
        env_kwargs["render_size"] = tuple(full_size)
    meta = run_episode(spec, on_frame, env_kwargs, perception=perception)
    arrays = {
        k: np.asarray(v, dtype=np.uint8 if k in ("frames", "full") else np.float32)
        for k, v in rows.items()
        if v
    }
    filename = f"episode-{spec.key}.npz"
    save_shard_npz(Path(shard_dir) / filename, arrays)
    return filename, {**meta, "count": len(rows["frames"]), "task": spec.task, "k": spec.k}


def build_authority_dataset(
    root,
    settings: AuthorityBuildSettings = AuthorityBuildSettings(),  # noqa: B008 (frozen)
    workers: int = 1,
    progress=None,
    backend: str = "local",
    address: str | None = None,
) -> BuildReport:
    """Build (or resume, or confirm) the authority dataset at ``root``. ``progress(n)`` gets the
    frames of each finished episode. Raises ``DatasetError`` when ``root`` holds something else.
    ``backend``/``address``: where the episodes run (``datasets.common.run_shards``: local
    processes, or Ray tasks); the dataset is the same."""
    root = Path(root)
    start = time.perf_counter()
    if (root / INFO_FILE).is_file():
        info = open_authority_info(root)
        if info["bicast"]["settings"] != settings.as_dict():
            raise DatasetError(
                f"{root} already holds a complete authority dataset with other settings {info['bicast']['settings']}; use another --out"
            )
        return _report(root, info, time.perf_counter() - start, resumed=info["total_episodes"])
    if root.exists() and any(root.iterdir()) and not (root / ".build").is_dir():
        raise DatasetError(
            f"{root} is not empty and holds no authority dataset build; use an empty or new folder"
        )
    manifest = BuildManifest.open_or_create(root, KIND, FORMAT_VERSION, settings.as_dict())
    resumed = len(manifest.shards)

    def make_spec(stream: str, k: int) -> EpisodeSpec:
        if stream.startswith("B/"):  # B's val and test episodes: disjoint seeds (even, odd k)
            return EpisodeSpec(
                "B", 2 * k + (stream == "B/test"), settings.seed, settings.time_limit_s
            )
        return EpisodeSpec(stream, k, settings.seed, settings.time_limit_s)

    selected = run_shards(
        manifest,
        settings.budgets(),
        make_spec,
        record_authority_episode,
        (
            settings.image_size,
            None if settings.full_size is None else tuple(settings.full_size),
            settings.plant,
            settings.perception,
        ),
        workers=workers,
        progress=progress,
        slack=SLACK_FRAMES,
        backend=backend,
        address=address,
    )
    info = write_dataset(
        root, manifest, settings, selected, build_seconds=time.perf_counter() - start
    )
    manifest.remove()
    return _report(root, info, time.perf_counter() - start, resumed)


def _report(root: Path, info: dict, seconds: float, resumed: int) -> BuildReport:
    episodes = info["bicast"]["episodes"]
    split_frames = {
        s: sum(e["length"] for e in episodes if e["split"] == s) for s in ("train", "val", "test")
    }
    return BuildReport(
        root,
        info["total_frames"],
        info["total_episodes"],
        split_frames,
        size_on_disk(root),
        seconds,
        resumed,
    )
