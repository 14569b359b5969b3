"""What both dataset builders share: the build manifest (resume), atomic writes, lossless video,
validation of a finished folder, size on disk, seeding.

A build writes into its output folder in two phases:

1. **shards**: each unit of work (one simulated episode) is written to ``.build/shards/`` under a
   temporary name and renamed when complete, then recorded in ``.build/manifest.json`` (rewritten
   atomically). An interrupted build leaves whole shards only; rerunning the same command with the
   same settings skips them. A folder holding a build with other settings is refused.
2. **finalize**: the dataset's own files are written (each atomically) from the shards, and last the
   file that marks the folder complete (``meta/info.json`` for the authority dataset, ``data.yaml``
   for the tracking dataset), carrying a checksum of every other file. Then ``.build/`` is removed.

Opening checks that marker, the format version and every listed file's size and SHA-256, and names
what is missing or differs (``DatasetError``).
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import shutil
from collections.abc import Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

import av
import numpy as np

from bicast_sim.errors import BicastError
from bicast_sim.ray_cluster import RayExecutor, ray_session

BUILD_DIR = ".build"


class DatasetError(BicastError, ValueError):
    """A dataset folder that is incomplete, corrupt, from another version, or bad build settings."""


# ------------------------------------------------------------------------------------ file helpers
def atomic_write_bytes(path: Path, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def atomic_write_json(path: Path, obj) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=2, default=_json_default) + "\n").encode())


def partial_path(path: Path) -> Path:
    """A temporary sibling of ``path`` that keeps its suffix (writers pick the format from it)."""
    path = Path(path)
    return path.with_name(f".{path.stem}.partial{path.suffix}")


def _json_default(value):
    if isinstance(value, (np.integer, np.bool_)):
        return value.item()
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value)}")


def sha256_file(path: Path, block: int = 1 << 20) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(block):
            h.update(chunk)
    return h.hexdigest()


def size_on_disk(root: Path) -> int:
    """Bytes of all regular files under ``root``."""
    return sum(p.stat().st_size for p in Path(root).rglob("*") if p.is_file())


def human_size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def file_records(root: Path, relpaths: Iterable[str]) -> dict[str, dict]:
    """{relpath: {"bytes": size, "sha256": hex}} for the files of a finished dataset."""
    root = Path(root)
    return {
        rel: {"bytes": (root / rel).stat().st_size, "sha256": sha256_file(root / rel)}
        for rel in sorted(relpaths)
    }


def check_files(root: Path, records: dict[str, dict], what: str, checksums: bool = True) -> None:
    """Raise ``DatasetError`` naming every listed file that is missing, of another size or whose
    SHA-256 differs."""
    root = Path(root)
    missing = [rel for rel in records if not (root / rel).is_file()]
    if missing:
        raise DatasetError(f"{what} at {root} is incomplete: missing {', '.join(missing)}")
    bad = [rel for rel, r in records.items() if (root / rel).stat().st_size != r["bytes"]]
    if not bad and checksums:
        bad = [rel for rel, r in records.items() if sha256_file(root / rel) != r["sha256"]]
    if bad:
        raise DatasetError(
            f"{what} at {root} is corrupt: {', '.join(bad)} changed since it was written (size or SHA-256 differ)"
        )


def seed_for(*parts: int) -> int:
    """A 62-bit seed from integers (numpy's SeedSequence: independent streams per tuple)."""
    return int(
        np.random.SeedSequence([int(p) for p in parts]).generate_state(1, dtype=np.uint64)[0]
        >> np.uint64(2)
    )


# ------------------------------------------------------------------------------------ the manifest
class BuildManifest:
    """``.build/manifest.json`` of a build in progress: its settings and the finished shards.

    A shard is a file or folder in ``.build/shards/`` renamed into place when complete; the manifest lists each
    with its size and whatever the builder records (``info``). Shards found on disk but missing from the
    manifest (a stop between rename and manifest update) are adopted by the builder via ``add``.
    """

    def __init__(self, root: Path, kind: str, version: int, settings: dict):
        self.root = Path(root)
        self.dir = self.root / BUILD_DIR
        self.shard_dir = self.dir / "shards"
        self.path = self.dir / "manifest.json"
        self.kind, self.version = kind, version
        self.settings = json.loads(json.dumps(settings, default=_json_default))
        self.shards: dict[str, dict] = {}

    @classmethod
    def open_or_create(cls, root: Path, kind: str, version: int, settings: dict) -> BuildManifest:
        manifest = cls(root, kind, version, settings)
        if manifest.path.is_file():
            try:
                previous = json.loads(manifest.path.read_text())
            except json.JSONDecodeError as exc:
                raise DatasetError(
                    f"{manifest.path} is corrupt ({exc}); delete {manifest.dir} to rebuild from scratch"
                ) from None
            if previous.get("kind") != kind or previous.get("version") != version:
                raise DatasetError(
                    f"{root} holds an unfinished {previous.get('kind')!r} build of format version {previous.get('version')}, "
                    f"not {kind!r} version {version}; use another output folder"
                )
            if previous.get("settings") != manifest.settings:
                raise DatasetError(
                    f"{root} holds an unfinished build with other settings {previous.get('settings')}; "
                    f"rerun with those settings to resume, or use another output folder"
                )
            manifest.shards = previous.get("shards", {})
            # A shard listed but gone (deleted by hand) is simply redone.
            manifest.shards = {
                k: v
                for k, v in manifest.shards.items()
                if (manifest.shard_dir / v["file"]).exists()
            }
        manifest.shard_dir.mkdir(parents=True, exist_ok=True)
        manifest.save()
        return manifest

    def save(self) -> None:
        atomic_write_json(
            self.path,
            {
                "kind": self.kind,
                "version": self.version,
                "settings": self.settings,
                "shards": self.shards,
            },
        )

    def add(self, key: str, filename: str, info: dict) -> None:
        self.shards[key] = {
            "file": filename,
            "bytes": (self.shard_dir / filename).stat().st_size,
            **info,
        }
        self.save()

    def shard_path(self, key: str) -> Path:
        return self.shard_dir / self.shards[key]["file"]

    def remove(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)


def save_shard_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write an episode shard atomically (compressed npz)."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.partial.npz")
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, path)


# ------------------------------------------------------------------------------------ lossless video
def write_video_lossless(
    path: Path, frames: Iterable[np.ndarray], fps: int, width: int, height: int
) -> int:
    """Encode RGB uint8 frames (H, W, 3) into an mp4 with H.264 in lossless RGB mode (libx264rgb,
    qp 0): decoding gives back exactly the rendered pixels, so a network trained on the decoded
    frames sees what the online policy camera gives. Written under a temporary name, then renamed.
    Returns the number of frames."""

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = partial_path(path)
    n = 0
    container = av.open(str(tmp), "w")
    try:
        stream = container.add_stream("libx264rgb", rate=int(fps))
        stream.width, stream.height, stream.pix_fmt = int(width), int(height), "rgb24"
        # One encoder thread: x264's output then does not depend on the machine's core count.
        stream.options = {"qp": "0", "preset": "veryfast", "threads": "1"}
        for frame in frames:
            if frame.shape != (height, width, 3) or frame.dtype != np.uint8:
                raise ValueError(
                    f"video frame must be ({height}, {width}, 3) uint8, got {frame.shape} {frame.dtype}"
                )
            for packet in stream.encode(
                av.VideoFrame.from_ndarray(np.ascontiguousarray(frame), format="rgb24")
            ):
                container.mux(packet)
            n += 1
        for packet in stream.encode():
            container.mux(packet)
    finally:
        container.close()
    os.replace(tmp, path)
    return n


def read_video(path: Path, expected_frames: int | None = None) -> np.ndarray:
    """Decode every frame of an mp4 into (N, H, W, 3) uint8; a short or unreadable file raises
    ``DatasetError`` naming it."""

    try:
        with av.open(str(path)) as container:
            frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    except (av.error.FFmpegError, OSError, IndexError) as exc:
        raise DatasetError(f"video {path} cannot be decoded: {exc}") from None
    if expected_frames is not None and len(frames) != expected_frames:
        raise DatasetError(
            f"video {path} is corrupt: {len(frames)} frames decoded, {expected_frames} expected"
        )
    if not frames:
        raise DatasetError(f"video {path} holds no frames")
    return np.stack(frames)


# ------------------------------------------------------------------------------------ scheduling
SHARD_BACKENDS = ("local", "ray")


def run_shards(
    manifest: BuildManifest,
    budgets: dict[str, int],
    make_spec,
    worker,
    worker_args: tuple,
    workers: int = 1,
    progress=None,
    default_count: int = 300,
    min_shards: dict[str, int] | None = None,
    slack: int = 0,
    backend: str = "local",
    address: str | None = None,
) -> dict[str, list[str]]:
    """Produce shards until each task's shards, taken in order k = 0, 1, ..., add up to its budget.

        ``make_spec(task, k)`` gives the spec of a task's k-th shard (with ``.key``); ``worker(spec,
        shard_dir, *worker_args)`` runs it, writes the shard file atomically and returns ``(filename,
        info)`` with ``info["count"]`` the units (frames, images) it holds. What a shard holds depends only on
        its spec, and the selection is the shortest prefix per task that reaches the budget, so the result
        does not depend on ``workers`` or on interruptions; with ``workers > 1`` up to that many shards run
        at once in spawned processes (a few beyond the prefix may be computed and left unused). A task
        takes at least ``min_shards[task]`` shards (default 1); a task within ``slack`` units of its budget
        counts as full (no new episode is started for a handful of frames).
        ``progress(n)`` is called after each finished shard with the increase of the budget covered (it sums
    to the total budget, shards beyond the budgets not counted). Returns the selected keys per task.

    ``backend="ray"`` runs the shards as one-CPU Ray tasks (``bicast_sim.ray_cluster``: on the
    cluster at ``address``, or on a Ray instance of ``workers`` CPUs started here), as many at once as
    the cluster has CPUs; the workers write their shard files into the build folder themselves, so
    on a cluster of several machines it must lie on a file system they all share. The result is
    the same as with the local processes.
    """
    if backend not in SHARD_BACKENDS:
        raise ValueError(f"backend must be one of {SHARD_BACKENDS}, got {backend!r}")
    if address is not None and backend != "ray":
        raise ValueError("an address is for --backend ray")
    scheduler = _ShardScheduler(
        manifest, budgets, make_spec, progress, default_count, min_shards or {}, slack
    )
    if backend == "ray":
        with ray_session(address, workers) as cpus:
            return scheduler.run_parallel(worker, worker_args, cpus, RayExecutor())
    if workers <= 1:
        return scheduler.run_serial(worker, worker_args)
    # "spawn": each worker opens its own MuJoCo model and EGL context (forking a process that has
    # rendered deadlocks EGL).
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        return scheduler.run_parallel(worker, worker_args, workers, pool)


class _ShardScheduler:
    """The bookkeeping of ``run_shards``: which shard each task needs next, whether the prefixes
    are complete, and the progress covered; ``run_serial`` / ``run_parallel`` drive it."""

    def __init__(self, manifest, budgets, make_spec, progress, default_count, min_shards, slack):
        self.manifest, self.budgets, self.make_spec = manifest, budgets, make_spec
        self.progress, self.default_count = progress, default_count
        self.min_shards, self.slack = min_shards, slack
        self.known = manifest.shards
        self.in_flight: dict = {}  # future -> spec
        self.reported = 0

    def estimate(self) -> float:
        """The expected units of a shard not finished yet: the mean of the finished ones."""
        counts = [v["count"] for v in self.known.values()]
        return float(np.mean(counts)) if counts else float(self.default_count)

    def walk(self, task: str, submit=None) -> tuple[bool, list[str]]:
        """Walk the task's shards k = 0, 1, ... until the budget is reached, counting running
        shards at the estimate and offering each missing one to ``submit``; returns whether the
        prefix is complete (all finished) and its keys."""
        total, k, keys = 0.0, 0, []
        flying = {s.key for s in self.in_flight.values()}
        while total < self.budgets[task] - self.slack or k < self.min_shards.get(task, 1):
            spec = self.make_spec(task, k)
            if spec.key in self.known:
                total += self.known[spec.key]["count"]
                keys.append(spec.key)
            elif spec.key in flying or (submit is not None and submit(spec)):
                total += self.estimate()
            else:
                return False, keys
            k += 1
        complete = all(key in self.known for key in keys) and len(keys) == k
        return complete, keys

    def done(self) -> dict[str, list[str]] | None:
        """The selected keys per task once every task's prefix is complete, else None."""
        result = {}
        for task in self.budgets:
            complete, keys = self.walk(task)
            if not complete:
                return None
            result[task] = keys
        return result

    def covered(self) -> int:
        """Units of the budgets covered by finished shards of the prefixes (for progress)."""
        total = 0
        for task in self.budgets:
            s, k = 0, 0
            while (
                s < self.budgets[task] - self.slack
                and (key := self.make_spec(task, k).key) in self.known
            ):
                s += self.known[key]["count"]
                k += 1
            total += self.budgets[task] if s >= self.budgets[task] - self.slack else s
        return total

    def finish(self, spec, filename: str, info: dict) -> None:
        self.manifest.add(spec.key, filename, info)
        if self.progress is not None:
            now = self.covered()
            self.progress(now - self.reported)
            self.reported = now

    def run_serial(self, worker, worker_args: tuple) -> dict[str, list[str]]:
        """One shard at a time, in this process: the first missing shard of the first task."""
        while (result := self.done()) is None:
            pending: list = []

            def take_first(spec, pending: list = pending) -> bool:
                if pending:
                    return False
                pending.append(spec)
                return True

            for task in self.budgets:
                self.walk(task, submit=take_first)
                if pending:
                    break
            if not pending:
                raise RuntimeError("dataset scheduling stalled")
            self.finish(pending[0], *worker(pending[0], self.manifest.shard_dir, *worker_args))
        return result

    def run_parallel(self, worker, worker_args: tuple, workers: int, pool) -> dict[str, list[str]]:
        """Up to ``workers`` shards at once on ``pool`` (anything with ``submit(fn, *args)``
        returning a ``concurrent.futures.Future``: spawned processes or Ray tasks)."""
        in_flight = self.in_flight
        while True:
            result = self.done()
            if result is not None and not in_flight:
                return result

            def submit(spec) -> bool:
                if len(in_flight) >= workers:
                    return False
                future = pool.submit(worker, spec, self.manifest.shard_dir, *worker_args)
                in_flight[future] = spec
                return True

            if result is None:
                for task in self.budgets:
                    self.walk(task, submit=submit)
            if not in_flight:
                if result is None:  # nothing can be submitted: cannot happen, but never spin
                    raise RuntimeError("dataset scheduling stalled")
                return result
            finished, _ = wait(list(in_flight), return_when=FIRST_COMPLETED)
            for future in finished:
                spec = in_flight.pop(future)
                self.finish(spec, *future.result())
