"""``bicast train``, ``bicast evaluate`` and ``bicast search`` (registered by ``bicast_sim.cli``).

bicast train --data data/authority --config small --out runs/small [--epochs 60] [--resume]
bicast train --data data/authority --config paper --set backbone=resnet18 --out runs/r18
bicast evaluate --checkpoint runs/small/best.pt --data data/authority --split test --out runs/small/eval
bicast search --data data/authority --config small --trials 20 --epochs 3 --out runs/search
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import fields
from pathlib import Path

from bicast_sim.network.config import ConfigError, NetworkConfig, TrainConfig

TRAIN_FLAGS = (
    "epochs",
    "batch_size",
    "lr",
    "weight_decay",
    "w_left",
    "w_right",
    "lambda_s",
    "lambda_1",
    "l1_reduction",
    "huber_delta",
    "seed",
    "max_train_items",
    "max_eval_items",
    "threads",
    "augment_shift_px",
)


def _value(text: str):
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("none", "null"):
        return None
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def network_config(
    name: str, overrides: list[str] | None, pretrained: str | None = None
) -> NetworkConfig:
    changes = {}
    known = {f.name for f in fields(NetworkConfig)}
    for item in overrides or []:
        key, sep, value = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or key not in known:
            raise ConfigError(
                f"--set {item!r}: expected FIELD=VALUE with FIELD one of {sorted(known)}"
            )
        changes[key] = _value(value.strip())
    if pretrained:
        changes["pretrained_path"] = pretrained
    if name == "small":
        return NetworkConfig.small(**changes)
    if name == "paper":
        return NetworkConfig(**changes)
    raise ConfigError(f"--config must be 'small' or 'paper', got {name!r}")


def train_config(args) -> TrainConfig:
    values = {k: getattr(args, k) for k in TRAIN_FLAGS if getattr(args, k, None) is not None}
    return TrainConfig(**values)


def _bar(total: int, desc: str, unit: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit)


def _load(args, config: NetworkConfig, split: str, limit: int):
    from bicast_sim.network.data import load_windows

    chunk = max(config.chunk, 5)
    from bicast_sim.datasets.authority import AuthorityWindows

    n = len(
        AuthorityWindows(args.data, split=split, window=config.window, chunk=chunk, image_size=224)
    )
    with _bar(min(n, limit) if limit else n, f"reading {split}", "window") as bar:
        return load_windows(
            args.data,
            split,
            config.window,
            chunk,
            config.image_size,
            limit=limit,
            cache_dir=args.cache_dir,
            progress=bar.update,
        )


def cmd_train(args) -> int:
    from bicast_sim.network.train import train

    config = network_config(args.config, args.set, args.pretrained)
    tc = train_config(args)
    train_data = _load(args, config, "train", tc.max_train_items)
    val_data = _load(args, config, "val", tc.max_eval_items)
    start = time.perf_counter()
    with _bar(tc.epochs, f"training {config.backbone}", "epoch") as bar:

        def progress(row):
            bar.update(1)
            bar.set_postfix(
                train=f"{row['train_loss']:.4f}",
                val=f"{row['val_loss']:.4f}",
                mae=f"{row['val_mae_L']:.3f}/{row['val_mae_R']:.3f}",
            )

        result = train(
            config,
            tc,
            train_data,
            val_data,
            args.out,
            resume=args.resume,
            progress=progress,
            meta={"data": str(args.data), "command": "bicast " + " ".join(sys.argv[1:])},
        )
    print(
        f"trained {len(result['history'])} epochs ({time.perf_counter() - start:.0f} s this run) -> {result['best']} (val loss {result['best_val_loss']:.4f}), curves in {Path(args.out) / 'log.csv'}"
    )
    return 0


def cmd_evaluate(args) -> int:
    from bicast_sim.network.checkpoint import load_checkpoint
    from bicast_sim.network.evaluate import alpha_plot, evaluate, metrics_line, write_result

    model, _payload = load_checkpoint(args.checkpoint)
    data = _load(
        args, model.config, args.split, 0
    )  # every window: the ensembling needs consecutive steps
    result = evaluate(model, data)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_result(
        result,
        out / f"eval_{args.split}.json",
        {
            "checkpoint": str(args.checkpoint),
            "data": str(args.data),
            "split": args.split,
            "config": model.config.to_dict(),
        },
    )
    plot = alpha_plot(
        result,
        out / f"alpha_{args.split}.png",
        title=f"{Path(args.checkpoint).name} on {args.split}: predicted (red) vs label (blue)",
    )
    print(f"{args.split}: {result['items']} windows in {result['episodes']} episodes")
    print("  ensembled " + metrics_line(result))
    print("  raw chunk " + metrics_line(result, "raw"))
    print(f"-> {out / f'eval_{args.split}.json'}, {plot}")
    return 0


def cmd_search(args) -> int:
    from bicast_sim.network.search import search

    config = network_config(args.config, args.set, args.pretrained)
    tc = train_config(args)
    train_data = _load(args, config, "train", tc.max_train_items)
    val_data = _load(args, config, "val", tc.max_eval_items)
    with _bar(args.trials, "search", "trial") as bar:
        best = search(
            config,
            tc,
            train_data,
            val_data,
            args.out,
            args.trials,
            progress=lambda r: bar.update(1),
        )
    print(json.dumps(best, indent=2))
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--data",
        default="data/authority",
        help="authority dataset folder (bicast dataset authority)",
    )
    p.add_argument("--cache-dir", help="keep the decoded, resized windows here for later runs")


def _model_and_training(p: argparse.ArgumentParser, epochs_default: int | None = None) -> None:
    p.add_argument(
        "--config", default="small", help="small (CPU, shipped) or paper (ResNet-50, 224 px, GPU)"
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="FIELD=VALUE",
        help="override a NetworkConfig field, e.g. --set backbone=resnet18 --set use_fsr=false",
    )
    p.add_argument(
        "--pretrained",
        help="local torchvision ResNet state-dict file (e.g. ImageNet weights you have); never downloaded",
    )
    p.add_argument("--epochs", type=int, default=epochs_default)
    p.add_argument("--batch-size", dest="batch_size", type=int)
    p.add_argument("--lr", type=float)
    p.add_argument("--weight-decay", dest="weight_decay", type=float)
    p.add_argument("--w-left", dest="w_left", type=float)
    p.add_argument("--w-right", dest="w_right", type=float)
    p.add_argument("--lambda-s", dest="lambda_s", type=float)
    p.add_argument("--lambda-1", dest="lambda_1", type=float)
    p.add_argument("--l1-reduction", dest="l1_reduction", choices=("mean", "sum"))
    p.add_argument("--huber-delta", dest="huber_delta", type=float)
    p.add_argument("--seed", type=int)
    p.add_argument(
        "--max-train-items",
        dest="max_train_items",
        type=int,
        help="train on this many windows spread over the split (0: all)",
    )
    p.add_argument(
        "--max-eval-items",
        dest="max_eval_items",
        type=int,
        help="validate on this many windows (0: all)",
    )
    p.add_argument("--threads", type=int, help="torch threads (default 1)")
    p.add_argument(
        "--augment-shift-px",
        dest="augment_shift_px",
        type=int,
        help="random shift of the training windows, px (default 0)",
    )


def add_parsers(sub) -> None:
    train = sub.add_parser("train", help="train the authority network on the authority dataset")
    _common(train)
    _model_and_training(train)
    train.add_argument(
        "--out", required=True, help="run folder: last.pt, best.pt, log.csv, log.json"
    )
    train.add_argument("--resume", action="store_true", help="continue the run in --out")
    train.set_defaults(func=cmd_train)
    ev = sub.add_parser(
        "evaluate", help="MAE, RMSE, R², smoothness per arm of a checkpoint on a split"
    )
    _common(ev)
    ev.add_argument("--checkpoint", required=True)
    ev.add_argument("--split", default="test", choices=("train", "val", "test"))
    ev.add_argument("--out", default="eval", help="folder for eval_SPLIT.json and alpha_SPLIT.png")
    ev.set_defaults(func=cmd_evaluate)
    se = sub.add_parser("search", help="Optuna search over the loss weights and λ's")
    _common(se)
    _model_and_training(se, epochs_default=3)
    se.add_argument("--trials", type=int, default=20)
    se.add_argument(
        "--out", required=True, help="folder: search.db (resumable), trials.csv, best.json"
    )
    se.set_defaults(func=cmd_search)
