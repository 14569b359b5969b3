"""Open an authority dataset with stock LeRobot and train one of its policies on it, offline.

Run with the LeRobot environment's python (``benchmarks/tools/lerobot_env.sh`` makes it; this
project's own venv cannot hold lerobot 0.4.4, whose torch cap is below ours), on a dataset built with
the project's venv (``bicast dataset authority``):

    bash benchmarks/tools/lerobot_env.sh .venv-lerobot
    bicast dataset authority --out /tmp/auth --frames 300 --image-size 96 --time-limit 4
    .venv-lerobot/bin/python benchmarks/tools/lerobot_roundtrip.py /tmp/auth \\
        --out /tmp/auth_roundtrip.json --steps 200 --batch-size 8 --lr 1e-4

(``benchmarks/results/lerobot_roundtrip_fit.json`` is that run; ``lerobot_roundtrip.json`` the same
script on a 1000-frame, 224 px build with ``--steps 50``.)

It imports lerobot, torch, pyarrow and PyAV, never bicast_sim, and checks, writing each result to
``--out`` (JSON; exit status 1 when a check fails):

1. ``LeRobotDataset(repo_id, root=DATASET)`` opens the folder from disk (no hub access): metadata,
   episodes, tasks, stats, the frame table; every feature key a stock policy reads is there with
   its stats, and LeRobot's own feature typing (``dataset_to_policy_features``) makes the images
   VISUAL, ``observation.state`` STATE, ``observation.environment_state`` ENV and ``action`` ACTION.
2. ``action`` as LeRobot serves it equals the label α (``label.alpha``) read from the parquet with
   pyarrow, for every frame, and is not the α that drove the episode (``driver.alpha``); its stats
   (what LeRobot's normaliser uses) are the label's.
3. ``observation.environment_state`` equals the FSR intent followed by the safety metrics, and
   decoded images equal PyAV's decoding of the mp4 bit for bit.
4. ``delta_timestamps`` windows: 4 past observations, a chunk of 5 future actions = the next 5
   labels of the episode (padded, and flagged ``action_is_pad``, past its end).
5. ``lerobot-train`` (LeRobot's own training entry, this environment's) trains ``--policy`` (ACT by
   default, backbone not pretrained: nothing is downloaded) on the train split for ``--steps`` on
   the CPU, with ``HF_HUB_OFFLINE=1``; the per-step losses are parsed from its log and must be
   finite; the saved checkpoint's config lists the input features the policy read and its output
   (``action``), and its normaliser's action statistics are the label's. ACT runs without its VAE,
   so that its loss is only the L1 distance from the label chunk (in label SDs; the JSON gives the
   L1 of always predicting the mean beside it), and the environment state is normalised (LeRobot's
   presets leave the ENV type as it is).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path

IMAGE_KEY = "observation.images.microscope"
DATA_FILE = "data/chunk-000/file-000.parquet"
OBS_KEYS = (IMAGE_KEY, "observation.state", "observation.environment_state")
PACKAGES = ("lerobot", "torch", "torchvision", "torchcodec", "datasets", "huggingface-hub", "av")
STEP_LINE = re.compile(r"step:(\d+)\s.*?\sloss:([-+0-9.eEnaif]+)")


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("dataset", type=Path, help="a bicast authority dataset folder (format 2)")
    p.add_argument("--out", type=Path, required=True, help="JSON file for the results")
    p.add_argument("--repo-id", default="local/bicast_authority", help="LeRobot's name for it")
    p.add_argument("--policy", default="act", choices=("act", "diffusion"), help="stock policy")
    p.add_argument("--steps", type=int, default=30, help="training steps")
    p.add_argument("--batch-size", type=int, default=4)
    p.add_argument("--seed", type=int, default=1000, help="lerobot-train's seed")
    p.add_argument("--lr", type=float, help="learning rate (default: the policy's preset)")
    p.add_argument("--work-dir", type=Path, help="lerobot-train's output (default: a temp folder)")
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    import torch

    torch.set_num_threads(1)
    result = {
        "dataset": str(args.dataset),
        "versions": {"python": platform.python_version(), **versions()},
        "checks": {},
    }
    start = time.perf_counter()
    result["dataset_summary"], frames = check_dataset(args.dataset, args.repo_id, result["checks"])
    result["windows"] = check_windows(args.dataset, args.repo_id, frames, result["checks"])
    result["read_seconds"] = round(time.perf_counter() - start, 1)
    with tempfile.TemporaryDirectory(prefix="lerobot_train_") as tmp:
        work = args.work_dir or Path(tmp) / "run"
        result["training"] = train(args, frames, work, result["checks"])
    result["ok"] = all(c["ok"] for c in result["checks"].values())
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    for name, check in result["checks"].items():
        print(f"{'ok  ' if check['ok'] else 'FAIL'} {name}")
    t = result["training"]
    print(
        f"{t['policy']}: {t['steps_logged']} steps, loss {t['loss_first']:.4g} -> {t['loss_last']:.4g}"
        f" in {t['seconds']:.0f} s; results in {args.out}"
    )
    return 0 if result["ok"] else 1


def versions() -> dict:
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def record(checks: dict, name: str, ok: bool, **values) -> None:
    checks[name] = {"ok": bool(ok), **values}


def columns(root: Path) -> dict:
    """Our parquet's per-frame arrays, read with pyarrow alone (not through LeRobot)."""
    import numpy as np
    import pyarrow.parquet as pq

    table = pq.read_table(root / DATA_FILE)
    out = {}
    for name in table.column_names:
        col = table[name].combine_chunks()
        if hasattr(col.type, "list_size"):
            out[name] = np.asarray(col.flatten()).reshape(-1, col.type.list_size)
        else:
            out[name] = col.to_numpy(zero_copy_only=False)
    return out


def check_dataset(root: Path, repo_id: str, checks: dict):
    import numpy as np
    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.datasets.utils import dataset_to_policy_features

    info = json.loads((root / "meta/info.json").read_text())
    t = time.perf_counter()
    ds = LeRobotDataset(repo_id, root=root)
    open_s = time.perf_counter() - t
    meta = ds.meta
    ours = columns(root)
    summary = {
        "codebase_version": info["codebase_version"],
        "bicast_format_version": info["bicast"]["format_version"],
        "frames": len(ds),
        "episodes": meta.total_episodes,
        "fps": meta.fps,
        "splits": info["splits"],
        "bicast_settings": info["bicast"]["settings"],
        "open_seconds": round(open_s, 2),
        "features": sorted(meta.features),
    }
    record(
        checks,
        "opens_from_disk",
        len(ds) == info["total_frames"] == len(ours["index"])
        and meta.total_episodes == info["total_episodes"],
        frames=len(ds),
    )
    wanted = (*OBS_KEYS, "action")
    typed = dataset_to_policy_features(meta.features)
    types = {k: typed[k].type.name for k in wanted if k in typed}
    record(
        checks,
        "policy_feature_types",
        types
        == {
            IMAGE_KEY: "VISUAL",
            "observation.state": "STATE",
            "observation.environment_state": "ENV",
            "action": "ACTION",
        },
        types=types,
        shapes={k: list(typed[k].shape) for k in wanted if k in typed},
    )
    stats_ok = all(
        k in meta.stats and {"mean", "std", "min", "max"} <= set(meta.stats[k]) for k in wanted
    )
    record(checks, "stats_read", stats_ok, keys=[k for k in wanted if k in meta.stats])

    served = torch.stack(list(ds.hf_dataset.with_format("torch")["action"])).numpy()
    label, driver = ours["label.alpha"], ours["driver.alpha"]
    record(
        checks,
        "action_is_the_label",
        np.array_equal(served, label) and not np.array_equal(served, driver),
        frames=len(served),
        max_abs_action_minus_label=float(np.abs(served - label).max()),
        mean_abs_action_minus_driver=float(np.abs(served - driver).mean()),
    )
    s = meta.stats
    record(
        checks,
        "action_stats_are_the_label_stats",
        all(np.allclose(s["action"][k], s["label.alpha"][k]) for k in ("mean", "std", "min", "max"))
        and not np.allclose(s["action"]["mean"], s["driver.alpha"]["mean"]),
        action_mean=np.asarray(s["action"]["mean"]).tolist(),
        driver_mean=np.asarray(s["driver.alpha"]["mean"]).tolist(),
    )
    env = torch.stack(list(ds.hf_dataset.with_format("torch")["observation.environment_state"]))
    expected = np.concatenate([ours["observation.fsr"], ours["observation.safety"]], axis=1)
    record(
        checks,
        "environment_state_is_fsr_then_safety",
        np.array_equal(env.numpy(), expected),
        names=meta.features["observation.environment_state"]["names"],
    )
    picks = sorted({0, len(ds) // 2, len(ds) - 1})
    reference = decode_with_pyav(root / f"videos/{IMAGE_KEY}/chunk-000/file-000.mp4", picks)
    same = []
    for i in picks:
        img = ds[i][IMAGE_KEY]  # (3, H, W) float in [0, 1]
        got = (img.permute(1, 2, 0).numpy() * 255.0).round().astype(np.uint8)
        same.append(bool(np.array_equal(got, reference[i])))
    record(checks, "images_bit_identical_to_pyav", all(same), frames_checked=picks)
    episodes = info["bicast"]["episodes"]
    lo, hi = (int(x) for x in info["splits"]["train"].split(":"))
    train_eps = [e["episode_index"] for e in episodes if lo <= e["episode_index"] < hi]
    return summary, {"label": label, "episodes": episodes, "train_episodes": train_eps}


def decode_with_pyav(path: Path, picks: list[int]) -> dict:
    """Frames ``picks`` of the mp4, decoded in order by PyAV (RGB, uint8)."""
    import av

    out = {}
    with av.open(str(path)) as container:
        for i, frame in enumerate(container.decode(video=0)):
            if i in picks:
                out[i] = frame.to_ndarray(format="rgb24")
            if i >= max(picks):
                break
    return out


def check_windows(root: Path, repo_id: str, frames: dict, checks: dict) -> dict:
    """delta_timestamps as a policy asks for them: 4 observations up to t, actions t .. t+4."""
    import numpy as np
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    fps = json.loads((root / "meta/info.json").read_text())["fps"]
    past = [k / fps for k in (-3, -2, -1, 0)]
    ahead = [k / fps for k in range(5)]
    delta = dict.fromkeys(OBS_KEYS, past) | {"action": ahead}
    ds = LeRobotDataset(repo_id, root=root, delta_timestamps=delta)
    label = frames["label"]
    ep = frames["episodes"][0]
    # frame 10 of the first episode, and its last frame (the chunk runs past the end)
    results = {}
    ok = True
    for name, g in (("inside", ep["from"] + 10), ("episode_end", ep["to"] - 1)):
        item = ds[g]
        rows = np.minimum(g + np.arange(5), ep["to"] - 1)
        pad = (g + np.arange(5)) >= ep["to"]
        shapes = {k: list(item[k].shape) for k in (*OBS_KEYS, "action")}
        chunk_ok = np.array_equal(item["action"].numpy(), label[rows])
        pad_ok = np.array_equal(item["action_is_pad"].numpy(), pad)
        ok &= chunk_ok and pad_ok
        results[name] = {"index": int(g), "shapes": shapes, "action_pad": pad.tolist()}
    h = ds.meta.features[IMAGE_KEY]["shape"][0]
    ok &= results["inside"]["shapes"] == {
        IMAGE_KEY: [4, 3, h, h],
        "observation.state": [4, 10],
        "observation.environment_state": [4, 8],
        "action": [5, 2],
    }
    record(checks, "delta_timestamps_windows", ok, **results)
    return {"delta_timestamps": delta}


def train(args, frames: dict, work: Path, checks: dict) -> dict:
    """LeRobot's own ``lerobot-train`` on the train split, offline, one thread."""
    import numpy as np

    train_episodes = frames["train_episodes"]

    exe = Path(sys.executable).with_name("lerobot-train")
    cmd = [
        str(exe),
        f"--dataset.repo_id={args.repo_id}",
        f"--dataset.root={args.dataset}",
        f"--dataset.episodes={json.dumps(train_episodes)}",
        f"--policy.type={args.policy}",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        f"--steps={args.steps}",
        f"--batch_size={args.batch_size}",
        f"--seed={args.seed}",
        "--num_workers=0",
        "--log_freq=1",
        "--eval_freq=0",
        "--save_checkpoint=true",
        f"--save_freq={args.steps}",
        "--wandb.enable=false",
        f"--output_dir={work}",
    ]
    # LeRobot leaves a feature type its policy's normalization_mapping does not name unnormalised,
    # and neither ACT's nor diffusion's names ENV: the environment state (forces in N, IoU, mm) is
    # normalised here like the robot state.
    if args.policy == "act":
        # The ResNet-18 backbone from scratch (ImageNet weights would be a download); a smaller
        # transformer than the default, chunks of 10 actions; no VAE, so that the logged loss is
        # the L1 distance of the predicted chunk from the label chunk (in label standard deviations)
        # and nothing else.
        mapping = dict.fromkeys(("VISUAL", "STATE", "ENV", "ACTION"), "MEAN_STD")
        cmd += [
            "--policy.pretrained_backbone_weights=null",
            "--policy.use_vae=false",
            "--policy.chunk_size=10",
            "--policy.n_action_steps=10",
            "--policy.dim_model=256",
            "--policy.dim_feedforward=1024",
        ]
    else:  # diffusion: its backbone is not pretrained by default; a small U-Net, no crop
        mapping = {"VISUAL": "MEAN_STD", "STATE": "MIN_MAX", "ENV": "MIN_MAX", "ACTION": "MIN_MAX"}
        cmd += [
            "--policy.horizon=8",
            "--policy.n_action_steps=4",
            "--policy.down_dims=[64,128,256]",
            "--policy.crop_shape=null",
        ]
    cmd.append(f"--policy.normalization_mapping={json.dumps(mapping)}")
    if args.lr is not None:
        cmd += [f"--policy.optimizer_lr={args.lr}"]
        if args.policy == "act":
            cmd += [f"--policy.optimizer_lr_backbone={args.lr}"]
    env = {
        **os.environ,
        "HF_HUB_OFFLINE": "1",
        "HF_DATASETS_OFFLINE": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "WANDB_MODE": "disabled",
    }
    t = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - t
    log = done.stdout + done.stderr
    losses = [float(m.group(2)) for m in STEP_LINE.finditer(log)]
    finite = bool(losses) and all(math.isfinite(x) for x in losses)
    k = max(1, min(5, len(losses) // 4))
    out = {
        "policy": args.policy,
        "command": " ".join(["lerobot-train", *cmd[1:]]).replace(str(work), "<work>"),
        "returncode": done.returncode,
        "seconds": round(seconds, 1),
        "steps_logged": len(losses),
        "losses": losses,
        "loss_first": losses[0] if losses else float("nan"),
        "loss_last": losses[-1] if losses else float("nan"),
        f"loss_mean_first_{k}": float(np.mean(losses[:k])) if losses else None,
        f"loss_mean_last_{k}": float(np.mean(losses[-k:])) if losses else None,
        "loss_decreased": bool(losses) and float(np.mean(losses[-k:])) < float(np.mean(losses[:k])),
    }
    if args.policy == "act":
        # what the L1 loss would be for a policy that always predicts the label's mean
        stats = json.loads((args.dataset / "meta/stats.json").read_text())["action"]
        rows = np.concatenate(
            [
                np.arange(e["from"], e["to"])
                for e in frames["episodes"]
                if e["episode_index"] in train_episodes
            ]
        )
        z = (frames["label"][rows] - np.asarray(stats["mean"])) / np.asarray(stats["std"])
        out["l1_of_always_predicting_the_mean"] = float(np.abs(z).mean())
    record(
        checks,
        "lerobot_train_runs_offline",
        done.returncode == 0 and len(losses) == args.steps and finite,
        returncode=done.returncode,
        log_tail=None if done.returncode == 0 else log[-3000:],
    )
    model_dir = work / "checkpoints" / "last" / "pretrained_model"
    config = model_dir / "config.json"
    if config.is_file():
        cfg = json.loads(config.read_text())
        ins = {k: v["type"] for k, v in cfg["input_features"].items()}
        outs = {k: v["type"] for k, v in cfg["output_features"].items()}
        out["input_features"], out["output_features"] = ins, outs
        action_stats = normaliser_action_stats(model_dir)
        out["normaliser_action_mean"] = action_stats
        label_mean = json.loads((args.dataset / "meta/stats.json").read_text())["label.alpha"][
            "mean"
        ]
        record(
            checks,
            "policy_reads_images_state_environment_and_learns_action",
            outs == {"action": "ACTION"}
            and ins.get(IMAGE_KEY) == "VISUAL"
            and ins.get("observation.state") == "STATE"
            and ins.get("observation.environment_state") == "ENV"
            and action_stats is not None
            and np.allclose(action_stats, label_mean, atol=1e-6),
        )
    else:
        record(
            checks,
            "policy_reads_images_state_environment_and_learns_action",
            False,
            why=f"no {config}",
        )
    return out


def normaliser_action_stats(model_dir: Path):
    """The action mean in the saved pre-processor's normaliser state (from the dataset's stats)."""
    from safetensors.numpy import load_file

    for f in sorted(model_dir.glob("policy_preprocessor_step_*normalizer*.safetensors")):
        state = load_file(str(f))
        if "action.mean" in state:
            return state["action.mean"].tolist()
    return None


if __name__ == "__main__":
    sys.exit(main())
