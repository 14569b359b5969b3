"""Does the shipped authority network need anti-aliased policy frames? (issue #15, bicast online)

    MUJOCO_GL=egl python benchmarks/paper/policy_frame_check.py --data data/authority_r3
    MUJOCO_GL=egl python benchmarks/paper/policy_frame_check.py --data data/authority_r3 --limit 200

The policy frame (224 × 224) is rendered with 4× MSAA by default; without it Mesa's software renderer
is 2-3× faster. This script re-renders every frame of the dataset's test split from its recorded
state (robot pose and both tips: ``observation.state``) with the policy camera at each setting, and
evaluates the shipped network (``policies/bicast_small.pt``) on

- the dataset's own frames (decoded from its video: what the network was trained and tested on),
- the frames re-rendered at 224 px with 4× MSAA (the envs' default),
- the frames re-rendered at 224 px without MSAA,
- the frames rendered without MSAA at twice the network's input size (128 px for the shipped
  64-px network: what the study's trials render for it, ``BicastPolicy.frame_size_px``) and at the
  input size itself (no supersampling at all),

with the study's metrics (``network.evaluate``: MAE, R² of the ensembled α per arm), and times the
renderers side by side. The network resizes every frame to its input (antialiased bilinear), so the
pixel differences are reported at that size. Writes benchmarks/results/policy_frame_check.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pyarrow.parquet as pq
import torch

from bicast_sim.network.checkpoint import load_checkpoint
from bicast_sim.network.data import load_windows
from bicast_sim.network.evaluate import evaluate
from bicast_sim.network.model import resize_frames
from bicast_sim.phantom import Phantom
from bicast_sim.physics.twin import Twin
from bicast_sim.render import Microscope
from bicast_sim.resources import data_path


def _states(root: Path) -> dict[tuple[int, int], np.ndarray]:
    """(episode, frame) → observation.state (x, y, yaw, tips L xyz, tips R xyz, goal distance)."""
    table = pq.read_table(
        sorted((root / "data").rglob("*.parquet")),
        columns=["episode_index", "frame_index", "observation.state"],
    ).to_pydict()
    return {
        (int(e), int(f)): np.asarray(s, dtype=float)
        for e, f, s in zip(
            table["episode_index"], table["frame_index"], table["observation.state"], strict=True
        )
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="an authority dataset (format 1 or 2)")
    parser.add_argument("--checkpoint", default=str(data_path("policies", "bicast_small.pt")))
    parser.add_argument("--limit", type=int, default=0, help="test windows (0: all)")
    parser.add_argument("--out", default="benchmarks/results/policy_frame_check.json")
    args = parser.parse_args()
    torch.set_num_threads(1)
    root = Path(args.data)
    model, _ = load_checkpoint(args.checkpoint)
    c = model.config
    windows = load_windows(root, "test", c.window, c.chunk, 224, limit=args.limit)
    states = _states(root)

    twin = Twin(Phantom.from_file(data_path("envs", "vascular_tree.toml")))
    size = c.image_size
    cameras = {
        "msaa4": Microscope(twin, 224, 224),
        "msaa0": Microscope(twin, 224, 224, 0),
        f"msaa0_{2 * size}": Microscope(twin, 2 * size, 2 * size, 0),
        f"msaa0_{size}": Microscope(twin, size, size, 0),
    }
    rendered: dict[str, dict] = {name: {} for name in cameras}
    seconds = dict.fromkeys(cameras, 0.0)
    needed = sorted(
        {
            (int(e), max(0, int(f) - k))
            for e, f in zip(windows.episode, windows.frame, strict=True)
            for k in range(c.window)
        }
    )
    for key in needed:
        state = states[key]
        twin.reset(state[:3], tips_mm=state[3:9].reshape(2, 3))
        for name, camera in cameras.items():
            start = time.perf_counter()
            image = camera.rgb()
            seconds[name] += time.perf_counter() - start
            rendered[name][key] = torch.from_numpy(image).permute(2, 0, 1)

    def with_frames(name: str):
        frames = torch.stack(
            [
                torch.stack(
                    [
                        rendered[name][(int(e), max(0, int(f) - (c.window - 1 - j)))]
                        for j in range(c.window)
                    ]
                )
                for e, f in zip(windows.episode, windows.frame, strict=True)
            ]
        )
        return type(windows)(**{**windows.__dict__, "frames": frames})

    variants = {"dataset": windows, **{name: with_frames(name) for name in cameras}}
    result = {
        "dataset": str(root),
        "checkpoint": args.checkpoint,
        "test_windows": len(windows),
        "frames_rendered": len(needed),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
        "render_ms_per_frame": {k: 1e3 * v / len(needed) for k, v in seconds.items()},
        "network_input_px": size,
        "pixel_mae_vs_dataset_at_network_input": {},
        "metrics": {},
    }
    for name, data in variants.items():
        metrics = evaluate(model, data)["ensembled"]
        result["metrics"][name] = {
            arm: {k: metrics[arm][k] for k in ("mae", "r2")} for arm in metrics
        }
        if name != "dataset":
            diff = resize_frames(data.frames.float(), size) - resize_frames(
                windows.frames.float(), size
            )
            result["pixel_mae_vs_dataset_at_network_input"][name] = float(diff.abs().mean())
    print(json.dumps(result, indent=2))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
