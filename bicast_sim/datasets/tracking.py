"""The tracking dataset: microscope images with exact instance masks from segmentation rendering, in
the YOLO segmentation format (Ultralytics).

    bicast dataset tracking --out data/tracking --images 1500 --workers 2

Frames come from seeded shared-control episodes of tasks A, B and C (``datasets.episodes``, the same
varied authorities as the authority dataset), every other control step, a third of the images per
task (whole episodes, the last of each task cut where its share is full: exactly ``images``). Each image (PNG, lossless, ``width`` × ``height``, default 800 × 600) has a label file with one
line per instance, ``class x1 y1 x2 y2 ...`` in coordinates normalised by the image width and height:

| class | instance | mask |
|---|---|---|
| 0 ``robot`` | the millirobot | its **visible** pixels (tips and shafts in front removed), from MuJoCo's segmentation buffer |
| 1 ``tip`` | each manipulator's tip magnet with its shaft (left, right) | their visible pixels |

An instance cut into several parts (a shaft across the robot) is one polygon: the parts' outlines
joined by zero-width bridges (as Ultralytics merges multi-part masks), so filling it gives back the
parts. Images are split 8:1:1 into train/val/test by a seeded permutation of all images (neighbouring
frames of one episode can fall in different splits). ``bicast.json`` holds the format version, the
settings, per-image ground truth (task, episode, frame, robot pose, geometric occlusion IoU) and every
file's SHA-256; ``data.yaml`` is written last and marks the folder complete.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import mujoco
import numpy as np

from bicast_sim.datasets.common import (
    BUILD_DIR,
    BuildManifest,
    DatasetError,
    atomic_write_bytes,
    atomic_write_json,
    check_files,
    file_records,
    human_size,
    run_shards,
    seed_for,
    size_on_disk,
)
from bicast_sim.datasets.episodes import EpisodeSpec, FrameState, run_episode
from bicast_sim.physics.model import GROUP_LID

KIND = "tracking"
FORMAT_VERSION = 1
CLASSES = ("robot", "tip")
TASKS = ("A", "B", "C")
SPLITS = ("train", "val", "test")
SPLIT_SHARES = (0.8, 0.1, 0.1)
META_FILE = "bicast.json"
YAML_FILE = "data.yaml"


@dataclass(frozen=True)
class TrackingBuildSettings:
    images: int = 1500
    seed: int = 0
    width: int = 800
    height: int = 600
    every: int = 2  # keep every n-th control step
    time_limit_s: float = 30.0

    def __post_init__(self) -> None:
        if not isinstance(self.images, int) or self.images < 10:
            raise ValueError(f"images must be an integer ≥ 10, got {self.images!r}")
        for name in ("width", "height"):
            v = getattr(self, name)
            if not isinstance(v, int) or not 64 <= v <= 1600:
                raise ValueError(f"{name} must be an integer in [64, 1600] px, got {v!r}")
        if not isinstance(self.every, int) or self.every < 1:
            raise ValueError(f"every must be a positive integer, got {self.every!r}")
        if not self.time_limit_s >= 0.5:
            raise ValueError(f"time_limit_s must be ≥ 0.5 s, got {self.time_limit_s!r}")

    def budgets(self) -> dict[str, int]:
        b = dict.fromkeys(TASKS, self.images // 3)
        b["C"] += self.images - sum(b.values())
        return b

    def as_dict(self) -> dict:
        return {
            "images": self.images,
            "seed": self.seed,
            "width": self.width,
            "height": self.height,
            "every": self.every,
            "time_limit_s": self.time_limit_s,
        }


@dataclass(frozen=True)
class TrackingReport:
    root: Path
    images: int
    instances: int
    split_images: dict
    bytes: int
    seconds: float
    resumed_shards: int

    def summary(self) -> str:
        splits = ", ".join(f"{k} {v}" for k, v in self.split_images.items())
        return (
            f"{self.root}: {self.images} images ({splits}), {self.instances} instance polygons, "
            f"{human_size(self.bytes)} on disk, built in {self.seconds:.0f} s"
            + (
                f" ({self.resumed_shards} episodes resumed from an earlier run)"
                if self.resumed_shards
                else ""
            )
        )


# ------------------------------------------------------------------------------------ masks → polygons
def instance_masks(microscope) -> dict[str, np.ndarray]:
    """Visible masks of the robot and of each tip (magnet + shaft) from one segmentation render (the
    lid hidden, as ``Microscope.robot_masks``' visible pass)."""

    model = microscope.twin.model
    renderer = microscope._scene((GROUP_LID,))  # the microscope's own scene setup (field of view)
    renderer.enable_segmentation_rendering()
    try:
        seg = renderer.render()
    finally:
        renderer.disable_segmentation_rendering()
    is_geom = seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
    ids = np.where(is_geom, seg[..., 0], -1)
    masks = {"robot": np.isin(ids, microscope.robot_geoms)}
    for side in ("left", "right"):
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"tip_{side}")
        geoms = [g for g in microscope.tip_geoms if model.geom_bodyid[g] == body]
        masks[f"tip_{side}"] = np.isin(ids, geoms)
    return masks


def mask_polygon(
    mask: np.ndarray, min_area_px: float = 4.0, epsilon_px: float = 0.5
) -> np.ndarray | None:
    """One polygon (N, 2) in pixel coordinates (x = column, y = row) outlining a boolean mask; parts
    are joined by zero-width bridges between their closest points. None for an empty mask."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    parts = [
        cv2.approxPolyDP(c, epsilon_px, True).reshape(-1, 2).astype(float)
        for c in contours
        if cv2.contourArea(c) >= min_area_px or len(c) >= 8
    ]
    parts = [p for p in parts if len(p) >= 3]
    if not parts:
        return None
    parts.sort(key=lambda p: -len(p))
    polygon = parts[0]
    for part in parts[1:]:
        # Bridge from the polygon's closest vertex to the part's closest vertex, around the part, back.
        d = np.linalg.norm(polygon[:, None, :] - part[None, :, :], axis=-1)
        i, j = np.unravel_index(int(np.argmin(d)), d.shape)
        loop = np.vstack([part[j:], part[: j + 1]])
        polygon = np.vstack([polygon[: i + 1], loop, polygon[i:]])
    return polygon


def polygon_mask(polygon: np.ndarray, shape) -> np.ndarray:
    """Rasterise a polygon in pixel coordinates (as Ultralytics' ``polygon2mask``: cv2.fillPoly)."""
    img = np.zeros(shape, np.uint8)
    cv2.fillPoly(img, [np.rint(np.asarray(polygon)).astype(np.int32)], 1)
    return img > 0


def label_lines(masks: dict[str, np.ndarray], width: int, height: int) -> list[str]:
    lines = []
    for name, mask in masks.items():
        cls = CLASSES.index("robot" if name == "robot" else "tip")
        poly = mask_polygon(mask)
        if poly is None:
            continue
        xy = np.clip(poly / np.array([width, height]), 0.0, 1.0)
        lines.append(" ".join([str(cls), *(f"{v:.6f}" for v in xy.reshape(-1))]))
    return lines


def read_labels(path: Path) -> list[tuple[int, np.ndarray]]:
    """(class, normalised polygon (N, 2)) per line of a YOLO segmentation label file."""
    out = []
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        values = line.split()
        if not values:
            continue
        if len(values) < 7 or len(values) % 2 == 0:
            raise DatasetError(f"{path}:{n}: a segmentation label needs a class and ≥ 3 x y pairs")
        out.append((int(values[0]), np.array(values[1:], dtype=float).reshape(-1, 2)))
    return out


# ------------------------------------------------------------------------------------ recording
def record_tracking_episode(
    spec: EpisodeSpec, shard_dir: Path, width: int, height: int, every: int
) -> tuple[str, dict]:
    """Run one episode; write every ``every``-th frame's PNG and label file into a shard folder that
    is renamed into place when complete."""
    shard_dir = Path(shard_dir)
    name = f"episode-{spec.key}"
    tmp = shard_dir / f".{name}.partial"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    images = []

    def on_frame(s: FrameState) -> None:
        if s.t % every:
            return
        mic = s.env.microscope
        rgb = mic.rgb()
        masks = instance_masks(mic)
        stem = f"{spec.task}{spec.k:04d}_{s.t:05d}"
        ok, png = cv2.imencode(".png", np.ascontiguousarray(rgb[..., ::-1]))
        if not ok:
            raise RuntimeError(f"PNG encoding failed for {stem}")
        (tmp / f"{stem}.png").write_bytes(png.tobytes())
        lines = label_lines(masks, width, height)
        (tmp / f"{stem}.txt").write_text("\n".join(lines) + ("\n" if lines else ""))
        images.append(
            {
                "stem": stem,
                "task": spec.task,
                "episode": spec.key,
                "frame": s.t,
                "time_s": float(s.info["time_s"]),
                "robot_pose": [float(v) for v in s.info["robot_pose"]],
                "occlusion_iou": float(s.iou),
                "instances": len(lines),
            }
        )

    meta = run_episode(spec, on_frame, {"render_size": (width, height)})
    (tmp / "images.json").write_text(json.dumps({"episode": meta, "images": images}))
    final = shard_dir / name
    shutil.rmtree(final, ignore_errors=True)
    os.replace(tmp, final)
    return name, {**meta, "count": len(images), "task": spec.task, "k": spec.k}


# ------------------------------------------------------------------------------------ building
def build_tracking_dataset(
    root,
    settings: TrackingBuildSettings = TrackingBuildSettings(),
    workers: int = 1,
    progress=None,
    backend: str = "local",
    address: str | None = None,
) -> TrackingReport:
    """Build (or resume, or confirm) the tracking dataset at ``root``; ``backend``/``address`` as
    ``build_authority_dataset``'s."""
    root = Path(root)
    start = time.perf_counter()
    if (root / YAML_FILE).is_file():
        meta = open_tracking_meta(root)
        if meta["settings"] != settings.as_dict():
            raise DatasetError(
                f"{root} already holds a complete tracking dataset with other settings {meta['settings']}; use another --out"
            )
        return _report(root, meta, time.perf_counter() - start, resumed=len(meta["episodes"]))
    if root.exists() and any(root.iterdir()) and not (root / BUILD_DIR).is_dir():
        raise DatasetError(
            f"{root} is not empty and holds no tracking dataset build; use an empty or new folder"
        )
    manifest = BuildManifest.open_or_create(root, KIND, FORMAT_VERSION, settings.as_dict())
    resumed = len(manifest.shards)
    selected = run_shards(
        manifest,
        settings.budgets(),
        lambda task, k: EpisodeSpec(task, k, settings.seed, settings.time_limit_s),
        record_tracking_episode,
        (settings.width, settings.height, settings.every),
        workers=workers,
        backend=backend,
        address=address,
        progress=progress,
        default_count=150,
    )
    meta = _finalize(root, manifest, settings, selected, time.perf_counter() - start)
    manifest.remove()
    return _report(root, meta, time.perf_counter() - start, resumed)


def _report(root: Path, meta: dict, seconds: float, resumed: int) -> TrackingReport:
    images = meta["images"]
    split_images = {s: sum(1 for im in images if im["split"] == s) for s in SPLITS}
    return TrackingReport(
        root,
        len(images),
        sum(im["instances"] for im in images),
        split_images,
        size_on_disk(root),
        seconds,
        resumed,
    )


def _finalize(
    root: Path,
    manifest: BuildManifest,
    settings: TrackingBuildSettings,
    selected,
    build_seconds: float,
) -> dict:
    images, episodes = [], []
    budgets = settings.budgets()
    for task in TASKS:
        taken = 0
        for key in selected[task]:
            shard = manifest.shard_path(key)
            try:
                content = json.loads((shard / "images.json").read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise DatasetError(
                    f"shard {shard} is damaged ({exc}); delete it to redo that episode"
                ) from None
            # Whole episodes; the last one of a task is cut where the task's share is full.
            kept = content["images"][: budgets[task] - taken]
            taken += len(kept)
            episodes.append(
                {
                    "key": key,
                    **content["episode"],
                    "images": len(kept),
                    "truncated": len(kept) < len(content["images"]),
                }
            )
            for im in kept:
                images.append({**im, "_shard": shard})
    # Seeded 8:1:1 split of all images.
    n = len(images)
    order = np.random.default_rng(seed_for(settings.seed, 99)).permutation(n)
    n_val, n_test = round(SPLIT_SHARES[1] * n), round(SPLIT_SHARES[2] * n)
    split_of = np.empty(n, dtype=object)
    split_of[order[:n_val]] = "val"
    split_of[order[n_val : n_val + n_test]] = "test"
    split_of[order[n_val + n_test :]] = "train"
    files = []
    for im, split in zip(images, split_of, strict=True):
        im["split"] = str(split)
        for folder, ext in (("images", ".png"), ("labels", ".txt")):
            rel = f"{folder}/{split}/{im['stem']}{ext}"
            dst = root / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            if dst.exists():
                dst.unlink()
            os.link(im["_shard"] / f"{im['stem']}{ext}", dst)  # same file system: no copy
            files.append(rel)
        del im["_shard"]

    meta = {
        "kind": KIND,
        "format_version": FORMAT_VERSION,
        "settings": settings.as_dict(),
        "classes": list(CLASSES),
        "episodes": episodes,
        "images": images,
        "build_seconds": round(build_seconds, 1),
        "files": file_records(root, files),
    }
    atomic_write_json(root / META_FILE, meta)
    yaml_text = (
        "# bicast-sim tracking dataset (YOLO segmentation format); bicast.json holds the ground truth\n"
        "train: images/train\nval: images/val\ntest: images/test\n"
        f"nc: {len(CLASSES)}\nnames:\n" + "".join(f"  {i}: {c}\n" for i, c in enumerate(CLASSES))
    )
    atomic_write_bytes(root / YAML_FILE, yaml_text.encode())
    return meta


def open_tracking_meta(root, checksums: bool = True) -> dict:
    """Check a tracking dataset folder; ``DatasetError`` names what is missing, corrupt or of
    another version. Returns ``bicast.json``'s content."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"no tracking dataset at {root}: the folder does not exist")
    for name in (YAML_FILE, META_FILE):
        if not (root / name).is_file():
            hint = (
                " (an interrupted build: rerun `bicast dataset tracking` with the same --out and settings to resume)"
                if (root / BUILD_DIR).is_dir()
                else ""
            )
            raise DatasetError(f"tracking dataset at {root} is incomplete: {name} is missing{hint}")
    try:
        meta = json.loads((root / META_FILE).read_text())
    except json.JSONDecodeError as exc:
        raise DatasetError(
            f"tracking dataset at {root} is corrupt: {META_FILE} is not valid JSON ({exc})"
        ) from None
    if meta.get("kind") != KIND:
        raise DatasetError(
            f"{root} is not a bicast tracking dataset ({META_FILE} kind is {meta.get('kind')!r})"
        )
    if meta.get("format_version") != FORMAT_VERSION:
        raise DatasetError(
            f"tracking dataset at {root} is of format version {meta.get('format_version')}, this version of bicast_sim reads {FORMAT_VERSION}; rebuild it"
        )
    check_files(root, meta["files"], "tracking dataset", checksums=checksums)
    return meta
