"""The paper's network comparison and ablation tables, sized down for a 2-core CPU.

    MUJOCO_GL=egl python benchmarks/network_eval.py --data data/authority --groups modality
    MUJOCO_GL=egl python benchmarks/network_eval.py --data data/authority --groups modality,smoothness,chunk,backbone,comparison \
        --epochs 8 --heavy-epochs 2 --heavy-train-items 600

Each experiment trains with ``bicast_sim.network.train`` (the same code as ``bicast train``) on the
train split, picks the epoch with the lowest validation loss, and is scored on the **test** split with
``bicast_sim.network.evaluate`` (ensembled α against the mean-annotator label: MAE, RMSE, R²,
smoothness per arm). Results go to ``OUT/<experiment>.json`` (an experiment already there is not run
again, so the script resumes) and the tables to ``OUT/tables.md`` with the paper's figures beside.

Sizing (the paper trains 60 epochs of 224 px ResNet-50 windows on two A100s):
- every model sees 64 × 64 frames (the dataset's 224 px frames resized) and a Transformer of width
  64 + 16 + 16 = 96 with 2 layers (the shipped ``NetworkConfig.small()``);
- ``modality``, ``smoothness``, ``chunk`` vary the small configuration (four-layer CNN) and train
  ``--epochs`` epochs on ``--train-items`` windows;
- ``backbone`` (ResNet-18/34/50 inside that Transformer) and ``comparison`` (each architecture alone
  on the frames, vision only, mean-pooled over the window, the same heads; ViT and MViT in small
  forms) are heavier per frame and train ``--heavy-epochs`` on ``--heavy-train-items`` windows.
All runs use lr 1e-3 (not the paper's 1e-4: with so few epochs from scratch 1e-4 barely moves) unless
``--lr`` says otherwise; the rest of the loss as the paper. The tables print these settings.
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
import torch

from bicast_sim.network.checkpoint import load_checkpoint
from bicast_sim.network.config import NetworkConfig, TrainConfig
from bicast_sim.network.data import load_windows
from bicast_sim.network.evaluate import evaluate
from bicast_sim.network.train import train

SMALL = NetworkConfig.small()
VISION_ONLY_POOL = {"use_fsr": False, "use_safety": False, "fusion": "pool"}

# name → (group, label, config, heavy)
EXPERIMENTS = {
    "full": ("modality", "Vision + FSR + Safety", SMALL, False),
    "vision_fsr": ("modality", "Vision + FSR", SMALL.replace(use_safety=False), False),
    "vision_only": (
        "modality",
        "Vision only",
        SMALL.replace(use_fsr=False, use_safety=False),
        False,
    ),
    "lambda_s0": ("smoothness", "λ_s = 0", SMALL, False),
    "chunk1": ("chunk", "C = 1", SMALL.replace(chunk=1), False),
    "chunk10": ("chunk", "C = 10", SMALL.replace(chunk=10), False),
    "bb_resnet18": ("backbone", "ResNet-18", SMALL.replace(backbone="resnet18"), True),
    "bb_resnet34": ("backbone", "ResNet-34", SMALL.replace(backbone="resnet34"), True),
    "bb_resnet50": ("backbone", "ResNet-50", SMALL.replace(backbone="resnet50"), True),
    "cmp_cnn3": (
        "comparison",
        "3-layer CNN",
        SMALL.replace(backbone="cnn3", **VISION_ONLY_POOL),
        True,
    ),
    "cmp_resnet18": (
        "comparison",
        "ResNet-18",
        SMALL.replace(backbone="resnet18", **VISION_ONLY_POOL),
        True,
    ),
    "cmp_resnet50": (
        "comparison",
        "ResNet-50",
        SMALL.replace(backbone="resnet50", **VISION_ONLY_POOL),
        True,
    ),
    "cmp_tsm_resnet18": (
        "comparison",
        "TSM ResNet-18",
        SMALL.replace(backbone="tsm_resnet18", **VISION_ONLY_POOL),
        True,
    ),
    "cmp_r2plus1d": (
        "comparison",
        "R2Plus1D (r2plus1d_18)",
        SMALL.replace(backbone="r2plus1d_18", **VISION_ONLY_POOL),
        True,
    ),
    "cmp_mvit": (
        "comparison",
        "MViT (v2, 4 blocks)",
        SMALL.replace(backbone="mvit_v2_s", **VISION_ONLY_POOL),
        True,
    ),
    "cmp_vit": (
        "comparison",
        "Vision Transformer (4 layers, 192 wide)",
        SMALL.replace(backbone="vit", **VISION_ONLY_POOL),
        True,
    ),
}
GROUP_ORDER = ("comparison", "backbone", "modality", "smoothness", "chunk")

# The paper's Tables (comparison: per arm L, R; ablation: one value per configuration).
PAPER_COMPARISON = {
    "3-layer CNN": (0.2467, 0.2366, 0.2826, 0.2664, -0.051, -0.0031, 0.4934, 0.4671),
    "ResNet-18": (0.1307, 0.1033, 0.1813, 0.1400, 0.5675, 0.7232, 0.3195, 0.3173),
    "ResNet-50": (0.1498, 0.1077, 0.1982, 0.1370, 0.4833, 0.7347, 0.4079, 0.2861),
    "TSM ResNet-18": (0.1099, 0.1199, 0.1363, 0.1370, 0.5833, 0.6347, 0.3079, 0.3861),
    "R2Plus1D": (0.1608, 0.1036, 0.2107, 0.1244, 0.4157, 0.7813, 0.4984, 0.3889),
    "MViT": (0.1437, 0.1004, 0.2002, 0.1324, 0.4743, 0.7526, 0.4978, 0.2890),
    "Vision Transformer": (0.1327, 0.1014, 0.1941, 0.1376, 0.5042, 0.7324, 0.3910, 0.3276),
    "Bi-CAST": (0.0318, 0.0304, 0.0383, 0.0356, 0.9619, 0.9726, 0.2593, 0.2034),
}
PAPER_ABLATION = {
    "ResNet-18": (0.0646, 0.0740, 0.8929),
    "ResNet-34": (0.0364, 0.0450, 0.9125),
    "ResNet-50": (0.0311, 0.0370, 0.9673),
    "Vision only": (0.1196, 0.1364, 0.6541),
    "Vision + FSR": (0.0609, 0.0985, 0.7926),
    "Vision + FSR + Safety": (0.0311, 0.0370, 0.9673),
    "λ_s = 0": (0.0541, 0.0639, 0.9358),
    "C = 1": (0.0530, 0.1339, 0.9417),
    "C = 5": (0.0311, 0.0370, 0.9673),
    "C = 10": (0.0393, 0.1465, 0.8673),
}


def run_experiment(name: str, args, data_cache: dict, out: Path) -> dict:
    path = out / f"{name}.json"
    if path.is_file():
        return json.loads(path.read_text())
    group, label, config, heavy = EXPERIMENTS[name]
    epochs = args.heavy_epochs if heavy else args.epochs
    limit = args.heavy_train_items if heavy else args.train_items
    tc = TrainConfig(
        epochs=epochs,
        lr=args.lr,
        lambda_s=0.0 if name == "lambda_s0" else 0.1,
        max_train_items=limit,
        threads=args.threads,
        seed=args.seed,
    )
    key = (config.image_size, config.window)
    if key not in data_cache:  # read each split once (chunk 10 covers every C), shared by all runs
        data_cache[key] = {
            s: load_windows(
                args.data, s, config.window, 10, config.image_size, cache_dir=args.cache_dir
            )
            for s in ("train", "val", "test")
        }
    splits = data_cache[key]
    train_data = splits["train"]
    if limit:
        from bicast_sim.network.data import even_subset

        train_data = train_data.subset(even_subset(len(train_data), limit))
    run_dir = Path(args.runs) / name
    t0 = time.perf_counter()
    result = train(config, tc, train_data, splits["val"], run_dir, resume=True)
    seconds = time.perf_counter() - t0
    model, payload = load_checkpoint(result["best"])
    scored = evaluate(model, splits["test"])
    record = {
        "name": name,
        "group": group,
        "label": label,
        "config": config.to_dict(),
        "train": tc.to_dict(),
        "train_items": len(train_data),
        "test_items": scored["items"],
        "best_epoch": payload["meta"].get("best_epoch"),
        "train_seconds": seconds,
        "ensembled": scored["ensembled"],
        "raw": scored["raw"],
        "parameters": sum(p.numel() for p in model.parameters()),
    }
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(json.dumps(record, indent=2))
    tmp.replace(path)
    return record


def _fmt(x: float) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{x:.4f}"


def tables(records: dict, args) -> str:
    lines = ["# Authority network: comparison and ablation (sized down for CPU)", ""]
    lines.append(
        f"Command: `{args.command}`; machine: {platform.machine()}, {os.cpu_count()} shared cores, torch {torch.__version__}."
    )
    lines.append(
        f"Dataset: `{args.data}` (test split = task B episodes not used for training or validation). All frames 64 × 64."
    )
    lines.append(
        f"Light runs: {args.epochs} epochs on {args.train_items or 'all'} training windows; heavy runs (backbone, comparison): {args.heavy_epochs} epochs on {args.heavy_train_items or 'all'} windows; lr {args.lr}, batch 32, w_L 0.6, w_R 0.4, λ_s 0.1, λ₁ 1e-3 (on the mean |θ|), Huber δ 0.1."
    )
    lines.append(
        "Metrics of the ensembled α on the test split; smoothness = mean |α̂_{t+1} − α̂_t| (our definition). Paper rows: the paper's values (224 px, 60 epochs, real data)."
    )
    cmp_rows = [r for r in records.values() if r["group"] == "comparison"]
    full = records.get("full")
    if cmp_rows or full:
        lines += [
            "",
            "## Network comparison",
            "",
            "| Method | MAE L | MAE R | RMSE L | RMSE R | R² L | R² R | Smooth. L | Smooth. R | params | train windows × epochs |",
            "|---" * 11 + "|",
        ]
        for r in cmp_rows + (
            [dict(full, label="Bi-CAST (small: CNN + Transformer, all modalities)")] if full else []
        ):
            m = r["ensembled"]
            cells = [m[a][k] for k in ("mae", "rmse", "r2", "smoothness") for a in "LR"]
            lines.append(
                f"| {r['label']} | "
                + " | ".join(_fmt(c) for c in cells)
                + f" | {r['parameters'] / 1e6:.2f} M | {r['train_items']} × {r['train']['epochs']} |"
            )
        lines += [
            "",
            "Paper (Table: network comparison):",
            "",
            "| Method | MAE L | MAE R | RMSE L | RMSE R | R² L | R² R | Smooth. L | Smooth. R |",
            "|---" * 9 + "|",
        ]
        for name, v in PAPER_COMPARISON.items():
            lines.append(f"| {name} | " + " | ".join(f"{x:.4f}" for x in v) + " |")
    lines += [
        "",
        "## Ablation",
        "",
        "| Group | Configuration | MAE | RMSE | R² | paper MAE | paper RMSE | paper R² | train windows × epochs |",
        "|---" * 9 + "|",
    ]
    group_names = {
        "backbone": "Visual backbone",
        "modality": "Input modality",
        "smoothness": "Smoothness",
        "chunk": "Chunk size",
    }
    for group in ("backbone", "modality", "smoothness", "chunk"):
        rows = [r for r in records.values() if r["group"] == group]
        if group == "chunk" and full:
            rows = sorted(rows + [dict(full, label="C = 5")], key=lambda r: r["config"]["chunk"])
        if group == "smoothness" and full:
            rows = rows + [dict(full, label="λ_s = 0.1")]
        for r in rows:
            m = r["ensembled"]
            mean = [np.mean([m[a][k] for a in "LR"]) for k in ("mae", "rmse", "r2")]
            paper = PAPER_ABLATION.get(r["label"], (None, None, None))
            lines.append(
                f"| {group_names[group]} | {r['label']} | "
                + " | ".join(_fmt(x) for x in mean)
                + " | "
                + " | ".join(_fmt(x) for x in paper)
                + f" | {r['train_items']} × {r['train']['epochs']} |"
            )
    lines.append("")
    lines.append(
        "Ablation values are the means of the two arms (the paper gives one value per configuration)."
    )
    return "\n".join(lines) + "\n"


def main() -> None:
    import sys

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="data/authority")
    parser.add_argument("--out", default="benchmarks/results/network_eval")
    parser.add_argument(
        "--runs", default="runs/network_eval", help="training run folders (checkpoints, curves)"
    )
    parser.add_argument("--cache-dir", default="runs/cache")
    parser.add_argument(
        "--groups", default="modality", help=f"comma-separated: {', '.join(GROUP_ORDER)}"
    )
    parser.add_argument(
        "--only", help="comma-separated experiment names (default: all of the groups)"
    )
    parser.add_argument("--epochs", type=int, default=8)
    parser.add_argument("--train-items", type=int, default=0)
    parser.add_argument("--heavy-epochs", type=int, default=2)
    parser.add_argument("--heavy-train-items", type=int, default=600)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    args.command = "python benchmarks/network_eval.py " + " ".join(sys.argv[1:])
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    groups = [g.strip() for g in args.groups.split(",") if g.strip()]
    unknown = set(groups) - set(GROUP_ORDER)
    if unknown:
        parser.error(f"unknown group(s) {sorted(unknown)}; choose from {GROUP_ORDER}")
    names = [n for n, e in EXPERIMENTS.items() if e[0] in groups or (n == "full" and groups)]
    if args.only:
        names = [n for n in args.only.split(",") if n in EXPERIMENTS]
    data_cache: dict = {}
    for name in names:
        t0 = time.perf_counter()
        r = run_experiment(name, args, data_cache, out)
        m = r["ensembled"]
        print(
            f"{name:>18}: MAE {m['L']['mae']:.4f}/{m['R']['mae']:.4f} R² {m['L']['r2']:.3f}/{m['R']['r2']:.3f} ({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    records = {p.stem: json.loads(p.read_text()) for p in sorted(out.glob("*.json"))}
    (out / "tables.md").write_text(tables(records, args))
    print(f"-> {out / 'tables.md'}")


if __name__ == "__main__":
    main()
